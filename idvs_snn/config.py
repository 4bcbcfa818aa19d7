"""Typed configuration of the SNN-AFT model (``configs/model/snn_aft_*.yaml``, ``model.name: snn_aft``).

``SnnAftConfig`` is an ``idvs.models.config.ModelConfig`` (the RGB / LiDAR backbones, the transformer width,
the decoder and heads are configured exactly as InterFuserDVS's) plus the event path: the discretizer's bins,
the spiking neuron, the SNN's initialisation, the AFT's time encoding and depth and the firing-rate
regulariser. Flat fields, so a checkpoint's JSON metadata rebuilds it (``model_config_from_json``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from idvs.configio import require
from idvs.models.config import ModelConfig
from idvs_snn.discretizer import BinSpec
from idvs_snn.neurons import NeuronConfig


@dataclass(frozen=True)
class SnnAftConfig(ModelConfig):
    """InterFuserDVS's fields (``ModelConfig``) + the event path. ``dvs_backbone`` / ``dvs_stage`` and the
    ``backbone_*`` widths give the SEW-ResNet's architecture (= the ANN DVS backbone's, for ANN->SNN transfer);
    ``dvs_init`` must be "scratch": the SNN's initialisation is ``snn_init``."""

    name: str = "snn_aft"
    dvs_init: Literal["rgb", "scratch"] = "scratch"
    bins: int = 4  # T time bins per frame (idvs_snn.discretizer)
    window_us: int = 100_000  # [us] the bins' window, ending at the frame (<= the stored 2-step event window)
    bin_clip: float = 2.0  # [events] per pixel, polarity and bin: input = clip(count, 0, m) / m (ours)
    neuron: Literal["spikingjelly", "snntorch"] = "spikingjelly"
    tau: float = 2.0  # LIF membrane time constant [bins] (SEW-ResNet)
    v_threshold: float = 1.0
    surrogate_alpha: float = 2.0  # ATan
    detach_reset: bool = True
    # "ann": the SEW-ResNet takes the trained ANN DVS backbone's weights where key and shape match, when
    # training starts from an interfuser_dvs checkpoint (--init-from); "scratch": it keeps its random init
    snn_init: Literal["ann", "scratch"] = "ann"
    time_encoding: Literal["time2vec", "sine"] = "time2vec"  # of each bin's dt to the frame (AFT source encoding)
    time_dim: int = 16  # Time2Vec / sine features before the projection to embed_dim
    aft_layers: int = 1  # fusion (joint attention) layers over slow + fast tokens
    # "encoder": the AFT's layers start as the --init-from interfuser_dvs run's trained encoder layers (same
    # shapes) and its pose / time projections at zero, so the joint attention begins as the ANN's fusion of the
    # frame tokens (session 29); "scratch": fresh
    aft_init: Literal["scratch", "encoder"] = "scratch"
    rate_reg_weight: float = 0.0  # firing-rate regulariser: + w * mean over neurons of the firing rate (ours)

    def __post_init__(self) -> None:
        super().__post_init__()
        require(bool(self.dvs_views), "snn_aft: needs DVS views (dvs_views)")
        require(self.dvs_init == "scratch", "snn_aft: dvs_init must be 'scratch' (the SNN's init is snn_init)")
        self.bin_spec  # noqa: B018 (validates bins / window_us)
        self.neuron_config  # noqa: B018
        require(self.bin_clip > 0.0, "bin_clip: must be > 0")
        require(self.snn_init in ("ann", "scratch"), f"snn_init: 'ann' or 'scratch', got {self.snn_init!r}")
        require(self.time_encoding in ("time2vec", "sine"), f"time_encoding: 'time2vec' or 'sine', got "
                f"{self.time_encoding!r}")
        require(self.time_dim >= 2 and self.time_dim % 2 == 0, "time_dim: need an even number >= 2")
        require(self.aft_layers >= 1, "aft_layers: need >= 1")
        require(self.aft_init in ("scratch", "encoder"), f"aft_init: 'scratch' or 'encoder', got {self.aft_init!r}")
        require(self.rate_reg_weight >= 0.0, "rate_reg_weight: must be >= 0")

    @property
    def uses_events(self) -> bool:
        return True

    @property
    def bin_spec(self) -> BinSpec:
        return BinSpec(bins=self.bins, window_us=self.window_us)

    @property
    def neuron_config(self) -> NeuronConfig:
        return NeuronConfig(kind=self.neuron, tau=self.tau, v_threshold=self.v_threshold,
                            surrogate_alpha=self.surrogate_alpha, detach_reset=self.detach_reset)

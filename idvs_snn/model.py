"""SNN-AFT (registered as model ``snn_aft``): InterFuserDVS's frame branches, decoder and heads with the DVS
branch replaced by discretizer -> SEW-ResNet -> Asynchronous Fusion Transformer.

    Sample (raw events per DVS view, time_us; RGB views, LiDAR BEV)
      prepare_batch: events -> dvs_bins (B, T, 2, H, W) = clip(count, 0, m) / m    (idvs_snn.discretizer)
      RGB / LiDAR: idvs Backbone -> idvs Tokenizer -> slow tokens (B, N_s, D)
      DVS: dvs_bins -> the view square (idvs.models.interfuser.square_view, per bin) -> SEWResNet -> (T, B, C, h, w)
      AFT(slow, spikes, bin times) -> memory -> idvs QueryDecoder -> idvs Heads -> ModelOutput

State-dict keys follow InterFuserDVS's (``rgb_backbone.*``, ``lidar_backbone.*``, ``dvs_backbone.body.*``,
``tokenizer.*``, ``decoder.*``, ``heads.*``), so ``--init-from`` an interfuser_dvs run loads every shared
tensor, the SNN included (ANN->SNN transfer, ``snn_init: ann``), and the AFT starts fresh.
"""

from __future__ import annotations

from dataclasses import replace

import torch
from torch import nn

from idvs.configio import ConfigError
from idvs.data.collect import load_collect_config
from idvs.data.dataset import Sample
from idvs.data.shards import camera_roles, focus_camera
from idvs.models.backbones import (
    DVS_CHANNELS,
    LIDAR_CHANNELS,
    RGB_CHANNELS,
    Backbone,
    CheckpointInit,
    init_from_checkpoint,
)
from idvs.models.interfuser import QueryDecoder, build_heads, dvs_view_sizes, head_inputs, square_view
from idvs.models.outputs import ModelOutput
from idvs.models.tokens import Tokenizer
from idvs.sensors.rig import DVS, RGB, load_rig
from idvs.sim.config import DT
from idvs_snn.aft import AsyncFusionTransformer, pose_features
from idvs_snn.backbone import SEWResNet, fold_batchnorm
from idvs_snn.config import SnnAftConfig
from idvs_snn.discretizer import discretize_batch

CONFIG_CLASS = SnnAftConfig


class SnnAft(nn.Module):
    """``forward(batch: Sample) -> ModelOutput``, like InterFuser (module docstring has the data path)."""

    def __init__(self, cfg: SnnAftConfig) -> None:
        super().__init__()
        self.cfg = cfg
        stored_us = load_collect_config().event_window_steps * round(DT * 1e6)
        if cfg.window_us > stored_us:
            raise ConfigError(f"snn_aft: window_us {cfg.window_us} exceeds the {stored_us} us of events stored per "
                              "frame (configs/data/collect.yaml event_window_steps)")
        widths = dict(stem_width=cfg.backbone_stem_width, channels=cfg.backbone_channels)
        self.rgb_backbone = Backbone(cfg.rgb_backbone, RGB_CHANNELS, cfg.rgb_stage, cfg.channels_last, **widths) \
            if cfg.rgb_views else None
        self.lidar_backbone = Backbone(cfg.lidar_backbone, LIDAR_CHANNELS, cfg.lidar_stage, cfg.channels_last,
                                       **widths) if cfg.lidar else None
        self.dvs_backbone = SEWResNet(cfg.dvs_backbone, DVS_CHANNELS, cfg.dvs_stage, cfg.neuron_config, **widths)
        self.slow_sources = tuple(s for s in cfg.sources if not s.startswith("dvs_"))
        self.dvs_sources = tuple(s for s in cfg.sources if s.startswith("dvs_"))
        channels = {m: b.out_channels for m, b in self.backbones().items()}
        self.tokenizer = Tokenizer(self.slow_sources, channels, cfg.embed_dim)
        rig = load_rig(cfg.rig)
        self.poses = self._poses(rig)
        self.aft = AsyncFusionTransformer(self.dvs_backbone.out_channels, cfg.embed_dim, cfg.heads, cfg.aft_layers,
                                          cfg.ffn_mult, cfg.dropout, self.poses, cfg.time_encoding, cfg.time_dim,
                                          cfg.window_us / 1e6)
        self.decoder = QueryDecoder(cfg.embed_dim, cfg.heads, cfg.dec_layers, cfg.ffn_mult, cfg.dropout,
                                    cfg.density_grid)
        self.heads = build_heads(cfg, rig)
        self.view_size = dvs_view_sizes(cfg, rig)
        self.rates: dict[str, float] = {}  # firing rate per SNN neuron of the last forward (per view group)
        self.init_log: list[str] = []

    def _poses(self, rig) -> dict[str, torch.Tensor]:
        """Source -> pose features of the sensor that feeds it (the focus view: the focus camera, or the
        front camera whose crop it is)."""
        cams = {**{f"rgb_{r}": s for r, s in camera_roles(rig, RGB).items()},
                **{f"dvs_{r}": s for r, s in camera_roles(rig, DVS).items()}}
        cams["rgb_focus"] = focus_camera(rig) or cams["rgb_front"]
        lidar = next(s for s in rig.sensors if s.id == "lidar")
        cams["lidar"] = lidar
        return {k: pose_features(s.x, s.y, s.z, getattr(s, "yaw", 0.0)) for k, s in cams.items()
                if k in self.cfg.sources}

    def backbones(self) -> dict[str, Backbone]:
        """The frame (ANN) backbones, as InterFuser's ``backbones()`` (``fuse_for_inference`` folds these)."""
        out = {"rgb": self.rgb_backbone, "lidar": self.lidar_backbone}
        return {k: v for k, v in out.items() if v is not None}

    def spike_fed_layers(self) -> list[str]:
        """Weight layers whose input is spikes (idvs.models.energy counts their synaptic ops as ACs): every
        SEW-ResNet convolution after the first (which sees the real-valued bins) and the AFT's event projection."""
        first = f"dvs_backbone.body.{self.dvs_backbone.first_conv.removesuffix('.weight')}"
        convs = [f"dvs_backbone.{n}" for n, m in self.dvs_backbone.named_modules() if isinstance(m, nn.Conv2d)]
        return [n for n in convs if n != first] + ["aft.event_proj"]

    def fuse_inference_extra(self) -> None:
        """Called by ``idvs.models.interfuser.fuse_for_inference`` on its eval copy: fold the SNN's BatchNorms."""
        fold_batchnorm(self.dvs_backbone)

    # ------------------------------------------------------------------ events
    def prepare_batch(self, batch: Sample) -> Sample:
        """Bin the raw events: ``dvs_bins`` view -> (B, T, 2, H, W) in [0, 1]; ``events`` dropped."""
        if batch.dvs_bins is not None:
            return batch
        if batch.events is None or batch.time_us is None:
            raise ConfigError("snn_aft: the batch has no raw events / frame times (load the data with_events; a "
                              "driving agent passes its event window and the step's time)")
        bins = {}
        for src in self.dvs_sources:
            view = src.removeprefix("dvs_")
            h, w = (int(n) for n in getattr(batch, src).shape[-2:])
            counts, _ = discretize_batch(batch.events[view], batch.time_us, h, w, self.cfg.bin_spec)
            m = self.cfg.bin_clip
            bins[view] = counts.clamp_(0, m).div_(m).transpose(0, 1).contiguous()  # (B, T, 2, H, W)
        return replace(batch, dvs_bins=bins, events=None)

    def spike_maps(self, batch: Sample) -> dict[str, torch.Tensor]:
        """DVS source -> SEW-ResNet spike maps (T, B, C, h, w); same-size views go through as one batch."""
        groups: dict[tuple[int, ...], list[str]] = {}
        inputs = {}
        for src in self.dvs_sources:
            x = batch.dvs_bins[src.removeprefix("dvs_")].transpose(0, 1)  # (T, B, 2, H, W)
            if src in self.view_size:
                t, b = x.shape[:2]
                x = square_view(x.flatten(0, 1), self.view_size[src]).unflatten(0, (t, b))
            inputs[src] = x
            groups.setdefault(tuple(x.shape[2:]), []).append(src)
        out, self.rates, rate_terms = {}, {}, []
        for names in groups.values():
            x = torch.cat([inputs[s] for s in names], dim=1) if len(names) > 1 else inputs[names[0]]
            f = self.dvs_backbone(x.float())
            b = inputs[names[0]].shape[1]
            out.update(zip(names, f.split(b, dim=1), strict=True))
            tag = "+".join(s.removeprefix("dvs_") for s in names)
            self.rates.update({f"{tag}/{k}": v for k, v in self.dvs_backbone.rates.items()})
            rate_terms += self.dvs_backbone.rate_loss_terms
        self._rate_terms = rate_terms
        return {s: out[s] for s in self.dvs_sources}

    # ------------------------------------------------------------------ forward
    def _slow(self, batch: Sample) -> tuple[torch.Tensor, torch.Tensor]:
        feats = {}
        for m, backbone in self.backbones().items():
            for s in self.slow_sources:
                if s.split("_", 1)[0] == m:
                    feats[s] = backbone(getattr(batch, s).float())
        tokens, layout = self.tokenizer(feats)
        enc = self.aft.slow_encoding([(s.name, s.n_spatial + 1) for s in layout.sources], tokens)
        return tokens, enc

    def _decode(self, memory: torch.Tensor, batch: Sample) -> ModelOutput:
        hs, _ = self.decoder(memory)
        g = self.decoder.groups
        return self.heads(hs[:, g["density"]], hs[:, g["traffic"].start], hs[:, g["waypoints"]], batch.speed,
                          batch.target_point, batch.command, **head_inputs(self.cfg, batch))

    def forward(self, batch: Sample, return_attention: bool = False) -> ModelOutput:
        if return_attention:
            raise ConfigError("snn_aft: attention diagnostics are not implemented for the AFT")
        batch = self.prepare_batch(batch)
        slow, enc = self._slow(batch)
        spikes = self.spike_maps(batch)
        dt = self.cfg.bin_spec.bin_end_s().to(slow.device)
        out = self._decode(self.aft(slow, enc, spikes, dt), batch)
        if self.cfg.rate_reg_weight > 0 and self._rate_terms:
            out.aux_losses = {"rate": self.cfg.rate_reg_weight * torch.stack(self._rate_terms).mean()}
        return out

    def forward_bins(self, batch: Sample) -> list[ModelOutput]:
        """Outputs after every event bin: entry k uses the frame's slow tokens (computed once, the cache the
        agent would hold between frames) and the event tokens of bins 0 .. k only."""
        batch = self.prepare_batch(batch)
        slow, enc = self._slow(batch)
        spikes = self.spike_maps(batch)
        dt = self.cfg.bin_spec.bin_end_s().to(slow.device)
        return [self._decode(self.aft(slow, enc, spikes, dt, upto=k + 1), batch) for k in range(self.cfg.bins)]

    def slow_tokens(self, batch: Sample) -> tuple[torch.Tensor, torch.Tensor]:
        """The frame's RGB / LiDAR tokens and their source encoding: what an agent caches between frames."""
        return self._slow(batch)

    def forward_cached(self, slow: tuple[torch.Tensor, torch.Tensor], frame: Sample, events: Sample) -> ModelOutput:
        """The output at ``events.time_us`` between two frames: the last frame's cached tokens
        (``slow_tokens(frame)``; the heads take that frame's speed, target and command) fused with the event
        bins of the window ending at ``events.time_us`` (its raw events, binned here). The event tokens keep
        their bin times relative to the window's end, as in training; the cached tokens stay at dt = 0 although
        they are up to one frame older (the staleness an asynchronous agent has)."""
        spikes = self.spike_maps(self.prepare_batch(events))
        dt = self.cfg.bin_spec.bin_end_s().to(slow[0].device)
        return self._decode(self.aft(slow[0], slow[1], spikes, dt), frame)

    # ------------------------------------------------------------------ init
    def init_from_state(self, state_dict: dict[str, torch.Tensor]) -> CheckpointInit:
        """``--init-from`` (the trainer's init_fn): every tensor whose key and shape match; the SEW-ResNet's
        from the ANN DVS backbone only with ``snn_init: ann``."""
        if self.cfg.snn_init == "scratch":
            state_dict = {k: v for k, v in state_dict.items() if not k.startswith("dvs_backbone.")}
        if self.cfg.aft_init == "encoder" and not any(k.startswith("aft.layers.") for k in state_dict):
            enc = {"aft.layers." + k.removeprefix("encoder.layers."): v for k, v in state_dict.items()
                   if k.startswith("encoder.layers.")}
            state_dict = {k: v for k, v in state_dict.items() if not k.startswith("encoder.layers.")} | enc
        report = init_from_checkpoint(self, state_dict, transfer_dvs=False)
        if self.cfg.aft_init == "encoder":
            # the source encoding's pose and time projections start at zero (unless loaded), so the fusion layers
            # first see the frame tokens exactly as the ANN encoder did; both still learn (their inputs are not 0)
            with torch.no_grad():
                for name in ("pose", "time"):
                    lin = getattr(self.aft.source, name)
                    if f"aft.source.{name}.weight" not in report.loaded:
                        lin.weight.zero_()
                        lin.bias.zero_()
        n_snn = sum(k.startswith("dvs_backbone.") for k in report.loaded)
        n_aft = sum(k.startswith("aft.layers.") for k in report.loaded)
        self.init_log.append(f"init_from: {report.summary()}; SEW-ResNet tensors from the ANN DVS backbone: {n_snn}; "
                             f"AFT layer tensors: {n_aft}")
        return report


def build_model(cfg: SnnAftConfig) -> SnnAft:
    return SnnAft(cfg)

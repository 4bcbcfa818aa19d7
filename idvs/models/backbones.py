"""Per-modality CNN backbones (§3.7 Modality-Specific Backbones) and the cross-modal transfer init.

- RGB: one timm ResNet shared by every RGB view (front, left, right, focus), 3 input channels.
- LiDAR: a timm ResNet on the 2-channel BEV histogram (below / above ground).
- DVS: a SEPARATE timm ResNet on the 2-channel (OFF, ON) event frames, initialised from the RGB backbone
  (§3.7 / §4.2 "Cross-Modal Transfer Initialization") or from scratch (``ModelConfig.dvs_init``).

Cross-modal transfer (``adapt_first_conv``): every tensor is copied from the RGB backbone except the first
convolution's kernel W (O, 3, k, k), which becomes W' (O, 2, k, k) with

    W'[:, c] = (3 / 2) * mean_{c' in RGB} W[:, c']        for both event channels c in {OFF, ON}

so that an input carrying the same signal x on all channels gives the same pre-activation:
sum_c W'[:, c] x = 3 mean(W) x = sum_c' W[:, c'] x (timm's ``adapt_input_conv`` keeps the magnitude the same
way, but repeats the R and G kernels instead of averaging).

timm is always called with ``pretrained=False``: weights come only from local files (``load_pretrained``,
``init_from_checkpoint``), never from the network.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import timm
import torch
from safetensors.torch import load_file
from torch import nn

from idvs.configio import ConfigError
from idvs.models.config import resolve_local_file

if TYPE_CHECKING:
    from idvs.models.interfuser import InterFuser

RGB_CHANNELS = 3
LIDAR_CHANNELS = 2  # BEV histogram below / above split_z (idvs.data.dataset)
DVS_CHANNELS = 2  # event frame (OFF, ON) (idvs.data.dataset)


class Backbone(nn.Module):
    """A timm ``features_only`` CNN returning one feature level: (B, C_in, H, W) -> (B, C, h, w).

    ``body`` holds the timm model, so ``body.*`` state-dict keys equal timm's own (loadable from timm files).
    """

    def __init__(self, name: str, in_chans: int, stage: int, channels_last: bool = True,
                 stem_width: int | None = None, channels: tuple[int, ...] | None = None) -> None:
        """`stem_width` / `channels`: timm ResNet width overrides (None: the named model's own)."""
        super().__init__()
        widths: dict[str, object] = {}
        if stem_width is not None:
            widths["stem_width"] = stem_width
        if channels is not None:
            widths["channels"] = tuple(channels)
        try:
            self.body = timm.create_model(name, pretrained=False, features_only=True, out_indices=(stage,),
                                          in_chans=in_chans, **widths)
        except (RuntimeError, ValueError, IndexError, AssertionError, TypeError) as e:
            raise ConfigError(f"backbone '{name}': cannot build feature level {stage} with {in_chans} "
                              f"input channels ({e})") from None
        self.name, self.in_chans, self.stage = name, in_chans, stage
        self.stem_width, self.channels = stem_width, None if channels is None else tuple(channels)
        self.out_channels = int(self.body.feature_info.channels()[-1])
        self.reduction = int(self.body.feature_info.reduction()[-1])  # nominal stride [px]
        self.channels_last = channels_last
        self.first_conv = first_conv_key(self.body, in_chans)  # e.g. "conv1.0.weight"

    def grid(self, hw: tuple[int, int]) -> tuple[int, int]:
        """(h, w) of the feature map for an (H, W) input (shape-only, cached per architecture and size)."""
        return feature_grid(self.name, self.in_chans, self.stage, self.stem_width, self.channels,
                            (int(hw[0]), int(hw[1])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.channels_last:  # NHWC activations: faster oneDNN convolutions on CPU (weights stay NCHW)
            x = x.contiguous(memory_format=torch.channels_last)
        return self.body(x)[-1]  # (B, C, h, w)


@functools.lru_cache(maxsize=512)
def feature_grid(name: str, in_chans: int, stage: int, stem_width: int | None, channels: tuple[int, ...] | None,
                 hw: tuple[int, int]) -> tuple[int, int]:
    """Feature-map size of a backbone for an (H, W) input, by a forward on the meta device (shapes only,
    no weights or compute): the real sizes, whatever the architecture's padding and rounding."""
    with torch.device("meta"):
        probe = Backbone(name, in_chans, stage, channels_last=False, stem_width=stem_width, channels=channels)
    y = probe.eval()(torch.empty(1, in_chans, *hw, device="meta"))
    return int(y.shape[-2]), int(y.shape[-1])


def first_conv_key(body: nn.Module, in_chans: int) -> str:
    """State-dict key of the kernel that sees the input image: timm's ``pretrained_cfg['first_conv']``,
    else the first 4-D weight with `in_chans` input channels."""
    sd = body.state_dict()
    name = (getattr(body, "pretrained_cfg", None) or {}).get("first_conv")
    if name and f"{name}.weight" in sd and sd[f"{name}.weight"].shape[1] == in_chans:
        return f"{name}.weight"
    for k, v in sd.items():
        if k.endswith("weight") and v.ndim == 4 and v.shape[1] == in_chans:
            return k
    raise ConfigError(f"backbone {type(body).__name__}: no first convolution with {in_chans} input channels")


def adapt_first_conv(weight: torch.Tensor, in_chans: int) -> torch.Tensor:
    """RGB kernel (O, 3, k, k) -> (O, in_chans, k, k): W'[:, c] = (3 / in_chans) * mean over RGB of W."""
    mean = weight.mean(dim=1, keepdim=True)  # (O, 1, k, k)
    return (mean * (weight.shape[1] / in_chans)).expand(-1, in_chans, -1, -1).clone()


def transfer_rgb_to_dvs(rgb_state: Mapping[str, torch.Tensor], dvs: Backbone) -> list[str]:
    """Set `dvs` from an RGB backbone's state dict (keys as ``Backbone.state_dict()``); returns the keys set.

    The first conv is adapted by ``adapt_first_conv``; every other tensor (deeper convs, BatchNorm weights
    and running statistics) is copied unchanged.
    """
    own = dvs.state_dict()
    first = f"body.{dvs.first_conv}"
    new: dict[str, torch.Tensor] = {}
    for k, v in own.items():
        if k not in rgb_state:
            raise ValueError(f"RGB -> DVS transfer: the RGB backbone has no tensor '{k}' (different architecture?)")
        src = rgb_state[k]
        if k == first:
            src = adapt_first_conv(src, dvs.in_chans)
        if src.shape != v.shape:
            raise ValueError(f"RGB -> DVS transfer: '{k}' has shape {tuple(src.shape)}, the DVS backbone "
                             f"{tuple(v.shape)}")
        new[k] = src.to(dtype=v.dtype)
    dvs.load_state_dict(new, strict=True)
    return list(new)


def load_pretrained(backbone: Backbone, path: str) -> list[str]:
    """Load a LOCAL safetensors state dict with timm's keys (classifier keys ignored) into `backbone`.

    Every tensor the backbone has must be in the file with the same shape (else ConfigError); returns the
    keys loaded (``body.``-prefixed).
    """
    file = resolve_local_file(path)
    if file is None:
        raise ConfigError(f"pretrained: file not found: '{path}'")
    sd = load_file(str(file))  # local read only
    sd = {k.removeprefix("body."): v for k, v in sd.items()}
    own = backbone.body.state_dict()
    missing = [k for k in own if k not in sd]
    if missing:
        raise ConfigError(f"pretrained: {file} lacks {len(missing)} of {len(own)} '{backbone.name}' tensors, "
                          f"e.g. '{missing[0]}'")
    bad = [k for k in own if sd[k].shape != own[k].shape]
    if bad:
        raise ConfigError(f"pretrained: {file}: '{bad[0]}' has shape {tuple(sd[bad[0]].shape)}, "
                          f"'{backbone.name}' needs {tuple(own[bad[0]].shape)}")
    backbone.body.load_state_dict({k: sd[k] for k in own}, strict=True)
    return [f"body.{k}" for k in own]


@dataclass(frozen=True)
class CheckpointInit:
    """What ``init_from_checkpoint`` did, by model state-dict key."""

    loaded: tuple[str, ...]  # copied from the checkpoint (same key, same shape)
    transferred: tuple[str, ...]  # dvs_backbone.* set from the RGB backbone (cross-modal transfer)
    skipped: tuple[str, ...]  # checkpoint keys not used (absent from the model, or another shape)
    missing: tuple[str, ...]  # model keys neither loaded nor transferred (they keep their initialisation)

    def summary(self) -> str:
        return (f"loaded {len(self.loaded)}, transferred RGB->DVS {len(self.transferred)}, "
                f"skipped {len(self.skipped)}, left at init {len(self.missing)}")


def init_from_checkpoint(model: InterFuser, state_dict: Mapping[str, torch.Tensor],
                         transfer_dvs: bool | None = None) -> CheckpointInit:
    """Load every tensor of `state_dict` whose key and shape match `model`, then optionally re-initialise
    the DVS backbone from the (now loaded) RGB backbone — the two-stage recipe: train ``interfuser``, then
    initialise ``interfuser_dvs`` from its checkpoint.

    `transfer_dvs`: None = transfer when the model has a DVS backbone, ``cfg.dvs_init == "rgb"`` and the
    checkpoint holds no ``dvs_backbone.*`` tensors; True / False force it on / off.
    """
    own = model.state_dict()
    use = {k: v for k, v in state_dict.items() if k in own and tuple(v.shape) == tuple(own[k].shape)}
    skipped = tuple(k for k in state_dict if k not in use)
    model.load_state_dict(use, strict=False)
    dvs, rgb = model.dvs_backbone, model.rgb_backbone
    if transfer_dvs is None:
        transfer_dvs = (dvs is not None and model.cfg.dvs_init == "rgb"
                        and not any(k.startswith("dvs_backbone.") for k in use))
    transferred: tuple[str, ...] = ()
    if transfer_dvs:
        if dvs is None or rgb is None:
            raise ValueError("init_from_checkpoint: transfer_dvs needs both an RGB and a DVS backbone")
        transferred = tuple(f"dvs_backbone.{k}" for k in transfer_rgb_to_dvs(rgb.state_dict(), dvs))
    loaded = tuple(k for k in use if k not in set(transferred))
    done = set(loaded) | set(transferred)
    return CheckpointInit(loaded=loaded, transferred=transferred, skipped=skipped,
                          missing=tuple(k for k in own if k not in done))

"""A tiny stand-in for the idvs.models API (config loader, model Sample -> ModelOutput, loss, init)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from idvs.configio import from_dict, read_yaml
from idvs.data.dataset import Sample
from idvs.data.density import DENSITY_CHANNELS, DENSITY_R, DensityChannel
from idvs.models.outputs import ModelOutput


@dataclass(frozen=True)
class StandInModelConfig:
    hidden: int = 16
    dropout: float = 0.2


@dataclass(frozen=True)
class StandInLossConfig:
    wp: float = 0.2
    traffic: float = 0.5
    cls: float = 0.1


@dataclass(frozen=True)
class StandInConfig:
    model: StandInModelConfig = field(default_factory=StandInModelConfig)
    loss: StandInLossConfig = field(default_factory=StandInLossConfig)


def load_standin_config(name_or_path: str | Path) -> StandInConfig:
    """A YAML with model / loss sections (what the trainer saves), else the defaults for any name."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return from_dict(StandInConfig, read_yaml(p), where=str(p))
    return StandInConfig()


class StandInModel(nn.Module):
    """Pooled sensor statistics + measurements -> an MLP -> every ModelOutput head."""

    def __init__(self, cfg: StandInModelConfig) -> None:
        super().__init__()
        n_in = 4 * 3 + 3 * 2 + 2 * 16 + 1 + 2 + 7
        h = cfg.hidden
        self.enc = nn.Sequential(nn.Linear(n_in, h), nn.ReLU(), nn.Dropout(cfg.dropout), nn.LayerNorm(h))
        self.wp = nn.Linear(h, 20)
        self.cls = nn.Linear(h, 6)
        self.density = nn.Linear(h, DENSITY_R * DENSITY_R * DENSITY_CHANNELS)
        self.register_buffer("calls", torch.zeros((), dtype=torch.int64))

    def forward(self, b: Sample) -> ModelOutput:
        feats = [getattr(b, k).mean((2, 3)) for k in ("rgb_front", "rgb_left", "rgb_right", "rgb_focus",
                                                      "dvs_front", "dvs_left", "dvs_right")]
        feats.append(F.adaptive_avg_pool2d(b.lidar, 4).flatten(1))
        cmd = F.one_hot(b.command.clamp(0, 6), 7).float()
        x = torch.cat([*feats, b.speed[:, None], b.target_point, cmd], 1)
        z = self.enc(x)
        c = self.cls(z)
        d = self.density(z).view(-1, DENSITY_R, DENSITY_R, DENSITY_CHANNELS)
        return ModelOutput(waypoints=self.wp(z).view(-1, 10, 2), traffic_light=c[:, :4], stop_sign=c[:, 4],
                           junction=c[:, 5], density_logit=d[..., 0], density_meta=d[..., 1:])


def build_standin(cfg: StandInModelConfig) -> StandInModel:
    return StandInModel(cfg)


def standin_loss(out: ModelOutput, b: Sample, cfg: StandInLossConfig) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Batch means: L1 waypoints, CE light, BCE stop / junction / density prob, L1 density meta on objects."""
    wp = F.l1_loss(out.waypoints, b.waypoints)
    tl = F.cross_entropy(out.traffic_light, b.traffic_light.argmax(-1))
    cls = F.binary_cross_entropy_with_logits(out.stop_sign, b.stop_sign) \
        + F.binary_cross_entropy_with_logits(out.junction, b.junction)
    prob = b.density[..., DensityChannel.PROB]
    dens = F.binary_cross_entropy_with_logits(out.density_logit, prob)
    meta = (F.l1_loss(out.density_meta, b.density[..., 1:], reduction="none").mean(-1) * prob).mean()
    total = cfg.wp * wp + cfg.traffic * (dens + meta) + cfg.cls * (tl + cls)
    return total, {"wp": wp, "traffic_light": tl, "cls": cls, "density": dens, "meta": meta}


def standin_init(model: nn.Module, state_dict: dict[str, torch.Tensor]) -> dict:
    """Copy every matching tensor (a stand-in for init_from_checkpoint's RGB -> DVS transfer)."""
    own = model.state_dict()
    hit = [k for k, v in state_dict.items() if k in own and own[k].shape == v.shape]
    model.load_state_dict({k: state_dict[k] for k in hit}, strict=False)
    return {"copied": len(hit)}


STANDIN = {"model_factory": build_standin, "loss_fn": standin_loss, "config_loader": load_standin_config,
           "init_fn": standin_init}


def random_batch(n: int, seed: int = 0, side: int = 16) -> Sample:
    """A synthetic collated batch with tiny images (for gradient / augmentation tests)."""
    g = torch.Generator().manual_seed(seed)

    def r(*shape: int) -> torch.Tensor:
        return torch.rand(shape, generator=g)

    density = torch.zeros(n, DENSITY_R, DENSITY_R, DENSITY_CHANNELS)
    density[:, 5, 12, :] = torch.tensor([1.0, 0.2, -0.1, 0.3, 4.5, 1.8, 3.0])
    tl = torch.zeros(n, 4)
    tl[torch.arange(n), torch.arange(n) % 4] = 1
    return Sample(rgb_front=r(n, 3, side, side), rgb_left=r(n, 3, side, side), rgb_right=r(n, 3, side, side),
                  rgb_focus=r(n, 3, side, side), dvs_front=r(n, 2, side, side + 4), dvs_left=r(n, 2, side, side),
                  dvs_right=r(n, 2, side, side), lidar=r(n, 2, side, side), speed=r(n) * 5,
                  command=torch.arange(n) % 6 + 1, target_point=r(n, 2) * 10,
                  lighting=torch.arange(n) % 5, noise_active=torch.zeros(n, dtype=torch.bool),
                  waypoints=r(n, 10, 2) * 10, traffic_light=tl, stop_sign=(r(n) > 0.5).float(),
                  junction=(r(n) > 0.5).float(), density=density, index=torch.arange(n))


def take(b: Sample, idx: list[int] | torch.Tensor) -> Sample:
    """The frames `idx` of a collated batch (events dropped)."""
    idx = torch.as_tensor(idx, dtype=torch.long)
    kw = {k: v[idx] for k, v in vars(b).items() if isinstance(v, torch.Tensor)}
    return Sample(**kw, events=None)

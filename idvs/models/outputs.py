"""What every driving model returns: raw head outputs for a batch (the contract between models, losses,
the trainer, open-loop validation and the closed-loop agent).

Decoding to the controller's `idvs.control.perception.Perception` happens in exactly one place,
`idvs.models.decode.to_perception`. Ego frame (docs/coordinates.md): x forward, y left [m].
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch


@dataclass
class ModelOutput:
    """Raw (un-activated) head outputs for a batch of B frames."""

    waypoints: torch.Tensor  # (B, N_WAYPOINTS, 2) float [m] ego frame, positions at t = 0.5 ... 5.0 s
    traffic_light: torch.Tensor  # (B, 4) logits over idvs.control.perception.TrafficLight (red, yellow, green, none)
    stop_sign: torch.Tensor  # (B,) logit: a stop sign applies to the ego now
    junction: torch.Tensor  # (B,) logit: the ego is in / entering a junction
    density_logit: torch.Tensor  # (B, R, R) logit of DensityChannel.PROB (idvs.data.density layout)
    density_meta: torch.Tensor  # (B, R, R, 6) DensityChannel.OFFSET_X ... SPEED, in label units (m, rad, m/s)
    attention: dict[str, torch.Tensor] | None = None  # optional diagnostics, e.g. per-sensor-group attention
    # extra loss terms the model itself contributes, already weighted (e.g. idvs_snn's firing-rate regulariser):
    # ``idvs.models.losses.compute_losses`` adds each to the total and logs it under its name
    aux_losses: dict[str, torch.Tensor] | None = None

    def detach(self) -> ModelOutput:
        kw = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, torch.Tensor):
                v = v.detach()
            elif isinstance(v, dict):
                v = {k: t.detach() for k, t in v.items()}
            kw[f.name] = v
        return ModelOutput(**kw)

    @property
    def batch_size(self) -> int:
        return int(self.waypoints.shape[0])

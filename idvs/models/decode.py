"""Raw model outputs -> the controller's `Perception`: the ONE place where models meet the controller.

    waypoints      w                                    (L, 2) float32 [m], ego frame, as predicted
    traffic_light  softmax(z_light)                     (4,) float32, red / yellow / green / none
    stop_sign      sigmoid(z_stop),  junction sigmoid(z_junction)
    density        [sigmoid(z_prob), meta_1..6]          (R, R, 7) float32, DensityChannel order; meta in label
                                                        units (offsets may be negative), unchanged
"""

from __future__ import annotations

import numpy as np
import torch

from idvs.control.perception import Perception
from idvs.data.density import DENSITY_CHANNELS, DensityChannel
from idvs.models.outputs import ModelOutput


def _activated(out: ModelOutput) -> tuple[np.ndarray, ...]:
    """Batched activations as float32 numpy: waypoints, light probs, stop, junction, density (B, R, R, 7)."""
    with torch.no_grad():
        logit, meta = out.density_logit.float(), out.density_meta.float()
        density = logit.new_empty((*logit.shape, DENSITY_CHANNELS))  # (B, R, R, 7)
        density[..., DensityChannel.PROB] = torch.sigmoid(logit)
        density[..., DensityChannel.OFFSET_X:] = meta  # OFFSET_X ... SPEED, ModelOutput.density_meta order
        arrays = (out.waypoints.float(), torch.softmax(out.traffic_light.float(), dim=-1),
                  torch.sigmoid(out.stop_sign.float()), torch.sigmoid(out.junction.float()), density)
        return tuple(a.detach().cpu().numpy().astype(np.float32, copy=False) for a in arrays)


def _perception(wp: np.ndarray, light: np.ndarray, stop: np.ndarray, junction: np.ndarray, density: np.ndarray,
                ) -> Perception:
    return Perception(waypoints=np.ascontiguousarray(wp), traffic_light=np.ascontiguousarray(light),
                      stop_sign=float(stop), junction=float(junction), density=np.ascontiguousarray(density))


def to_perception(out: ModelOutput, i: int) -> Perception:
    """Frame `i` of a batch of raw outputs as a validated `Perception` (module docstring)."""
    n = out.batch_size
    if not -n <= i < n:
        raise IndexError(f"frame {i} out of range for a batch of {n}")
    return _perception(*(a[i] for a in _activated(out)))


def to_perceptions(out: ModelOutput) -> list[Perception]:
    """Every frame of a batch (activations computed once for the whole batch)."""
    arrays = _activated(out)
    return [_perception(*(a[i] for a in arrays)) for i in range(out.batch_size)]

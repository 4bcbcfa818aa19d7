"""The perception boundary: what every model (and the ground-truth oracle) hands the safety controller.

Ego frame (docs/coordinates.md): x forward, y left [m], origin at the ego's centre on the ground, headings
counter-clockwise from +x [rad].

Object density map layout, ``density[i, j, c]`` with R = ``DENSITY_R`` = 20 and 1 m cells
(InterFuser's "traffic meta", §3.6 of the paper):

- row ``i`` indexes x (forward): row 0 is the NEAREST row, cell centre ``x = (i + 0.5) * CELL`` so the map
  covers ``x in [0, R)``;
- column ``j`` indexes y (lateral): column 0 is the RIGHTMOST column (most negative y), cell centre
  ``y = (j + 0.5) * CELL - R / 2`` so the map covers ``y in [-R/2, R/2)``.

Both indices therefore increase with their metric coordinate. To draw the map as a bird's-eye view with
forward up and left on the left, use ``imshow(np.fliplr(density[..., 0]), origin="lower")``.

Channels (``DensityChannel``): 0 existence probability, 1 offset x [m] and 2 offset y [m] of the object's
centre from the cell centre (may be negative), 3 heading relative to the ego [rad], 4 box length [m],
5 box width [m], 6 speed [m/s] (magnitude, along the heading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from idvs.data import labels
from idvs.data.density import (  # the map layout lives with the labels (imports flow data -> control)
    CELL,
    DENSITY_CHANNELS,
    DENSITY_R,
    OBJ_HEADING,
    OBJ_LENGTH,
    OBJ_PROB,
    OBJ_SPEED,
    OBJ_WIDTH,
    OBJ_X,
    OBJ_Y,
    DensityChannel,
    cell_center,
    cell_index,
    in_map,
    objects_to_density,
)
from idvs.data.labels import N_WAYPOINTS  # L, predicted waypoints per frame (InterFuser, §3.6)
from idvs.sim import signals

__all__ = ["CELL", "DENSITY_CHANNELS", "DENSITY_R", "N_WAYPOINTS", "OBJ_HEADING", "OBJ_LENGTH", "OBJ_PROB",
           "OBJ_SPEED", "OBJ_WIDTH", "OBJ_X", "OBJ_Y", "DensityChannel", "Perception", "TrafficLight",
           "cell_center", "cell_index", "density_to_objects", "in_map", "objects_to_density"]



class TrafficLight(IntEnum):
    """Index into ``Perception.traffic_light``: the sim's signal state codes, then the label's "none"."""

    RED = signals.RED
    YELLOW = signals.YELLOW
    GREEN = signals.GREEN
    NONE = labels.NONE


def _check_array(name: str, a: object, shape: tuple[int, ...], dtype: type) -> np.ndarray:
    if not isinstance(a, np.ndarray):
        raise ValueError(f"Perception.{name} must be a numpy array, got {type(a).__name__}")
    if a.shape != shape:
        raise ValueError(f"Perception.{name} must have shape {shape}, got {a.shape}")
    if a.dtype != dtype:
        raise ValueError(f"Perception.{name} must have dtype {np.dtype(dtype)}, got {a.dtype}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Perception.{name} contains non-finite values")
    out = a.copy()
    out.flags.writeable = False
    return out


def _check_prob(name: str, p: np.ndarray | float) -> None:
    p = np.asarray(p)
    if np.any(p < 0.0) or np.any(p > 1.0):
        raise ValueError(
            f"Perception.{name} must be probabilities in [0, 1], got min {p.min()} max {p.max()}"
        )


@dataclass(frozen=True)
class Perception:
    """One frame of model output, ego frame (see module docstring), consumed by ``HybridController``.

    Label semantics the oracle must follow: ``traffic_light`` is the state of the light that governs the
    ego's lane *before* its stop line ("none" once past it or when no light applies); ``junction`` is the
    probability that the ego is close to a junction (in its approach zone or inside it) and gates red-light
    stops (§3.7); ``stop_sign`` is the probability that a stop sign governs the ego's lane ahead.
    Arrays are copied and made read-only on construction.
    """

    waypoints: np.ndarray  # (L=10, 2) float32 [m], ego frame, future ego positions, nearest first
    traffic_light: np.ndarray  # (4,) float32 probabilities: red, yellow, green, none (TrafficLight)
    stop_sign: float  # probability that a stop sign affects the ego
    junction: float  # probability that the ego is close to (approaching or in) a junction
    density: np.ndarray  # (R=20, R=20, 7) float32, DensityChannel; row 0 nearest, column 0 rightmost

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "waypoints", _check_array("waypoints", self.waypoints, (N_WAYPOINTS, 2), np.float32)
        )
        object.__setattr__(
            self, "traffic_light", _check_array("traffic_light", self.traffic_light, (4,), np.float32)
        )
        density_shape = (DENSITY_R, DENSITY_R, DENSITY_CHANNELS)
        object.__setattr__(self, "density", _check_array("density", self.density, density_shape, np.float32))
        _check_prob("traffic_light", self.traffic_light)
        _check_prob("density[..., PROB]", self.density[..., DensityChannel.PROB])
        for name in ("stop_sign", "junction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating) or not math.isfinite(v):
                raise ValueError(f"Perception.{name} must be a finite number, got {v!r}")
            _check_prob(name, float(v))
            object.__setattr__(self, name, float(v))

    @property
    def p_red_or_yellow(self) -> float:
        """P(red) + P(yellow): the probability that the light in force tells the ego to stop (§3.7)."""
        return float(self.traffic_light[TrafficLight.RED] + self.traffic_light[TrafficLight.YELLOW])

    @staticmethod
    def empty() -> Perception:
        """A perception with no objects, no light, no sign, no junction and waypoints 1 m apart ahead."""
        wp = np.stack([np.arange(1, N_WAYPOINTS + 1, dtype=np.float32), np.zeros(N_WAYPOINTS, np.float32)], 1)
        tl = np.array([0, 0, 0, 1], np.float32)
        density = np.zeros((DENSITY_R, DENSITY_R, DENSITY_CHANNELS), np.float32)
        return Perception(waypoints=wp, traffic_light=tl, stop_sign=0.0, junction=0.0, density=density)


_NB_DI = np.array([0, 0, 0, 1, 1, 2, 2, 2])  # padded-index offsets of the 8 neighbours, row-major order
_NB_DJ = np.array([0, 1, 2, 0, 2, 0, 1, 2])


def density_to_objects(density: np.ndarray, threshold: float) -> np.ndarray:
    """Objects in a density map: cells whose existence prob is > threshold and a local 3x3 maximum.

    As InterFuser's peak finder (``heatmap == maxpool3x3(heatmap)``), ties are kept: every cell of a plateau
    is a peak. Sharp labels (the oracle: prob 1 in each object's cell) therefore keep objects standing in
    neighbouring cells, and a blurred model output (unequal neighbours) still gives one peak.
    Object centre = cell centre + offset (channels 1, 2); length, width and
    speed are clipped at 0.

    Returns (N, 7) float64 [x, y, heading, length, width, speed, prob] in the ego frame (OBJ_* columns),
    ordered by row-major cell index.
    """
    if density.shape != (DENSITY_R, DENSITY_R, DENSITY_CHANNELS):
        raise ValueError(
            f"density must have shape {(DENSITY_R, DENSITY_R, DENSITY_CHANNELS)}, got {density.shape}"
        )
    p = density[..., DensityChannel.PROB]
    i, j = np.nonzero(p > threshold)  # candidates, row-major
    if len(i) == 0:
        return np.zeros((0, 7))
    pad = np.full((DENSITY_R + 2, DENSITY_R + 2), -np.inf, dtype=np.float32)
    pad[1:-1, 1:-1] = p
    pc = p[i, j][:, None]  # (N, 1)
    nb = pad[i[:, None] + _NB_DI, j[:, None] + _NB_DJ]  # (N, 8)
    peak = np.all(pc >= nb, axis=1)
    i, j = i[peak], j[peak]
    cells = density[i, j].astype(np.float64)  # (N, 7)
    cx, cy = cell_center(i, j)
    out = np.empty((len(i), 7))
    out[:, OBJ_X] = cx + cells[:, DensityChannel.OFFSET_X]
    out[:, OBJ_Y] = cy + cells[:, DensityChannel.OFFSET_Y]
    out[:, OBJ_HEADING] = cells[:, DensityChannel.HEADING]
    out[:, OBJ_LENGTH] = np.maximum(cells[:, DensityChannel.LENGTH], 0.0)
    out[:, OBJ_WIDTH] = np.maximum(cells[:, DensityChannel.WIDTH], 0.0)
    out[:, OBJ_SPEED] = np.maximum(cells[:, DensityChannel.SPEED], 0.0)
    out[:, OBJ_PROB] = cells[:, DensityChannel.PROB]
    return out

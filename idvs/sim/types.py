"""Typed boundaries between the world and everything that talks to it.

Frames (docs/coordinates.md): world = x east, y north, z up [m], yaw counter-clockwise from +x [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Control:
    """Actuator command of one 20 Hz step, CARLA's VehicleControl convention.

    steer: [-1, 1], +1 = full right (clockwise seen from above), -1 = full left.
    throttle: [0, 1]; brake: [0, 1]. Braking stops the car, never reverses it.
    """

    steer: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0

    def __post_init__(self) -> None:
        for name, lo in (("steer", -1.0), ("throttle", 0.0), ("brake", 0.0)):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"Control.{name} must be a finite number, got {v!r}")
            if not lo <= v <= 1.0:
                raise ValueError(f"Control.{name} must lie in [{lo}, 1], got {v}")


@dataclass(frozen=True)
class EgoState:
    """The ego's kinematic state, world frame."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad], CCW from +x
    speed: float  # [m/s], >= 0
    steer_angle: float  # [rad] front-wheel angle, CCW positive (left)
    t: float  # [s] simulation time


class RoadOption:
    """Navigation commands, CARLA's `RoadOption` numbering (ints so they cross process boundaries)."""

    VOID = -1
    LEFT = 1
    RIGHT = 2
    STRAIGHT = 3
    LANEFOLLOW = 4
    CHANGELANELEFT = 5
    CHANGELANERIGHT = 6

    NAMES = {-1: "VOID", 1: "LEFT", 2: "RIGHT", 3: "STRAIGHT", 4: "LANEFOLLOW", 5: "CHANGELANELEFT",
             6: "CHANGELANERIGHT"}

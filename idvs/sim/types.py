"""Typed boundaries between the world and everything that talks to it.

Frames (docs/coordinates.md): world = x east, y north, z up [m], yaw counter-clockwise from +x [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum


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


# ------------------------------------------------------------------------------ ground-truth row layouts
# `GroundTruth` (idvs/sim/world.py) carries actors, lights and signs as float arrays, one row each; these
# name their columns (index rows with them, never with a bare number), as DensityChannel does for the
# density map.


class VehicleCol(IntEnum):
    """Columns of `GroundTruth.vehicles` (n, 9): NPCs, parked cars and static scenario objects."""

    ID = 0
    X = 1  # [m] centre, world frame
    Y = 2
    YAW = 3  # [rad]
    LENGTH = 4  # [m]
    WIDTH = 5  # [m]
    SPEED = 6  # [m/s]
    STATIC = 7  # 1 = parked / scenario object, 0 = moving traffic
    HEIGHT = 8  # [m]


class PedestrianCol(IntEnum):
    """Columns of `GroundTruth.pedestrians` (m, 7)."""

    ID = 0
    X = 1  # [m]
    Y = 2
    YAW = 3  # [rad]
    SPEED = 4  # [m/s]
    PHASE = 5  # gait phase [cycles], in [0, 1)
    MODE = 6  # idvs.sim.pedestrians mode code


class LightCol(IntEnum):
    """Columns of `GroundTruth.lights` (k, 10): one row per signalised junction arm."""

    X0 = 0  # [m] stop line, first end
    Y0 = 1
    X1 = 2  # [m] stop line, second end
    Y1 = 3
    STATE = 4  # idvs.sim.signals RED / YELLOW / GREEN
    JUNCTION = 5  # junction id
    ARM = 6  # arm direction (index into idvs.sim.geometry.DIRS)
    HEAD_X = 7  # [m] signal head position
    HEAD_Y = 8
    HEAD_Z = 9


class SignCol(IntEnum):
    """Columns of `GroundTruth.stop_signs` (j, 9): one row per stop-controlled junction arm."""

    X0 = 0  # [m] stop line, first end
    Y0 = 1
    X1 = 2
    Y1 = 3
    JUNCTION = 4
    ARM = 5
    SIGN_X = 6  # [m] sign position
    SIGN_Y = 7
    SIGN_Z = 8


XY = slice(1, 3)  # the (x, y) columns of vehicle and pedestrian rows: VehicleCol / PedestrianCol X, Y
STOP_LINE = slice(0, 4)  # x0, y0, x1, y1 of light and sign rows
LINE_A = slice(0, 2)  # (x0, y0): the stop line's first end, light and sign rows
LINE_B = slice(2, 4)  # (x1, y1): its second end


class ActorId:
    """Id ranges of ground-truth actors (ids are unique within each array; vehicles share one space)."""

    PEDESTRIAN_FIRST = 1  # pedestrians, numbered from here (their own array)
    NPC_FIRST = 1000  # moving traffic
    PARKED_FIRST = 50000  # parked cars of the town layout
    DOUBLE_PARKED_FIRST = 90000  # scenario B: the double-parked car to overtake
    TRUCK_FIRST = 91000  # scenario C: the truck a pedestrian steps out from behind

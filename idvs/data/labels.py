"""Training labels from ground truth — the one function behind both the dataset and the oracle.

`make_labels(gt, world_waypoints, context)` gives, in the ego frame:
- waypoints (L=10, 2): the expert's planned future positions at 0.5 s steps (its path and speed profile),
- traffic_light (4,) one-hot red/yellow/green/none: the signal governing the ego's approach while the ego
  is within LIGHT_RANGE_M before its stop line ("none" once past it or when no signal applies),
- stop_sign: 1 while the ego's front is within STOP_SIGN_RANGE_M before a stop-sign line it approaches,
- junction: 1 while the ego is within JUNCTION_RANGE_M before a junction's stop line or inside a junction,
- density (R, R, 7): every vehicle and pedestrian whose centre lies in the R x R m grid ahead
  (InterFuser's object density map; idvs.control.perception documents the layout).
The oracle (idvs.control.oracle) wraps exactly these arrays into a `Perception`.

Stored beside them (not read by the oracle): light_ahead, the state of the next signal on the route however far
(NONE when the next junction is not signalised), and light_dist_m, the ego centre's distance to its stop line.
From these a training set may derive another light target than the 6 m one: `braking_light_label` (the light
affects a car once it must brake for it; ``train.light_label: braking``) or `range_light_label` (the light's
state within a fixed distance of its line, by default the junction head's JUNCTION_RANGE_M; ``train.light_label:
range``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from idvs.configio import require
from idvs.data.density import DENSITY_R
from idvs.sim.geometry import wrap_angle
from idvs.sim.routes import Route
from idvs.sim.town import Town
from idvs.sim.types import LightCol, PedestrianCol, VehicleCol

LIGHT_STATES = ("red", "yellow", "green", "none")  # the one-hot order of `traffic_light` (Perception's too)

N_WAYPOINTS = 10  # L (InterFuser)
WAYPOINT_DT = 0.5  # [s] between waypoints (2 Hz, InterFuser)
LIGHT_RANGE_M = 6.0  # [m] ego centre to the stop line: the light "affects" the ego (CARLA trigger volume analogue)
STOP_SIGN_RANGE_M = 8.0  # [m] front bumper to the stop line
JUNCTION_RANGE_M = 25.0  # [m] ego centre to the next stop line / junction entry
NO_LIGHT_DIST_M = float("inf")  # light_dist_m when no signalised junction is next on the route
NONE = 3  # traffic-light class 'none': no signalised approach ahead (0..2 = idvs.sim.signals RED, YELLOW, GREEN)


@dataclass(frozen=True)
class Labels:
    waypoints: np.ndarray  # (L, 2) float32 [m] ego frame
    traffic_light: np.ndarray  # (4,) float32 one-hot red, yellow, green, none
    stop_sign: float
    junction: float
    density: np.ndarray  # (R, R, 7) float32
    light_ahead: int = NONE  # RED/YELLOW/GREEN of the next signal on the route at any distance, NONE otherwise
    light_dist_m: float = NO_LIGHT_DIST_M  # [m] ego centre to that signal's stop line


@dataclass(frozen=True)
class RouteContext:
    """Where the ego is relative to the route's junctions (from the route and its progress)."""

    dist_to_line: float  # [m] ego centre to the next junction entry along the route (inf if none)
    next_kind: str  # kind of that junction ("signal" | "stop" | "roundabout" | "")
    next_light: int  # RED/YELLOW/GREEN for a signalised approach, NONE otherwise
    in_junction: bool


def route_context(town: Town, route: Route, progress_m: float, gt_lights: np.ndarray, in_junction: bool,
                  ) -> RouteContext:
    for jp in route.junctions:
        if jp.s_entry >= progress_m - 0.5:
            light = NONE
            if jp.kind == "signal":
                mine = (gt_lights[:, LightCol.JUNCTION] == jp.junction) & (gt_lights[:, LightCol.ARM] == jp.arm_in)
                rows = gt_lights[mine]
                if len(rows):
                    light = int(rows[0, LightCol.STATE])
            return RouteContext(jp.s_entry - progress_m, jp.kind, light, in_junction)
        if jp.s_entry <= progress_m <= jp.s_exit:
            in_junction = True
    return RouteContext(np.inf, "", NONE, in_junction)


def objects_in_grid(gt, ego_x: float, ego_y: float, ego_yaw: float, R: int = DENSITY_R) -> np.ndarray:
    """Vehicles + pedestrians as (N, 7) ego-frame [x, y, heading, length, width, speed, prob=1] inside the map."""
    rows = []
    c, s = np.cos(ego_yaw), np.sin(ego_yaw)
    for arr, is_ped in ((gt.vehicles, False), (gt.pedestrians, True)):
        if len(arr) == 0:
            continue
        dx, dy = arr[:, VehicleCol.X] - ego_x, arr[:, VehicleCol.Y] - ego_y  # PedestrianCol X, Y are the same
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ok = (lx >= 0) & (lx < R) & (ly >= -R / 2) & (ly < R / 2)
        if not ok.any():
            continue
        a = arr[ok]
        head = wrap_angle(a[:, VehicleCol.YAW] - ego_yaw)  # PedestrianCol.YAW is the same column
        if is_ped:
            length = width = np.full(len(a), 0.8)
            speed = a[:, PedestrianCol.SPEED]
        else:
            length, width, speed = a[:, VehicleCol.LENGTH], a[:, VehicleCol.WIDTH], a[:, VehicleCol.SPEED]
        rows.append(np.stack([lx[ok], ly[ok], head, length, width, speed, np.ones(len(a))], axis=1))
    return np.concatenate(rows) if rows else np.zeros((0, 7))


def make_labels(gt, waypoints_world: np.ndarray, ctx: RouteContext) -> Labels:
    from idvs.data.density import objects_to_density

    e = gt.ego
    c, s = np.cos(e.yaw), np.sin(e.yaw)
    d = waypoints_world - np.array([e.x, e.y])
    wp = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1).astype(np.float32)
    tl = np.zeros(4, np.float32)
    light = ctx.next_light if (ctx.next_kind == "signal" and ctx.dist_to_line <= LIGHT_RANGE_M) else NONE
    tl[light] = 1.0
    front_to_line = ctx.dist_to_line - gt.ego_size[0] / 2
    stop = float(ctx.next_kind == "stop" and -0.5 <= front_to_line <= STOP_SIGN_RANGE_M)
    junction = float(ctx.in_junction or (ctx.next_kind != "" and ctx.dist_to_line <= JUNCTION_RANGE_M))
    density = objects_to_density(objects_in_grid(gt, e.x, e.y, e.yaw))
    signal = ctx.next_kind == "signal"
    return Labels(wp, tl, stop, junction, density, int(ctx.next_light) if signal else NONE,
                  float(ctx.dist_to_line) if signal else NO_LIGHT_DIST_M)


def braking_light_label(light_ahead: np.ndarray, light_dist_m: np.ndarray, speed: np.ndarray,
                        brake_decel: float) -> np.ndarray:
    """(..., 4) one-hot traffic-light target over the braking distance: the next signal's state while the ego centre
    is within LIGHT_RANGE_M + v^2 / (2 a) of its stop line (the 6 m zone plus the distance a car at speed v needs
    to stop at deceleration a), 'none' beyond it or without a signal. Standing (v = 0) it is the 6 m label; at
    8.3 m/s and a = 2.5 m/s^2 (configs/control/expert.yaml a_dec) it reaches 19.8 m. Ours: the 6 m zone alone
    shows a red light only to a car that has already stopped (the expert's approach ends inside it)."""
    require(brake_decel > 0.0, f"braking_light_label: brake_decel must be > 0, got {brake_decel}")
    return _light_within(light_ahead, light_dist_m, LIGHT_RANGE_M + np.square(np.asarray(speed, np.float64))
                         / (2.0 * brake_decel))


def range_light_label(light_ahead: np.ndarray, light_dist_m: np.ndarray,
                      range_m: float = JUNCTION_RANGE_M) -> np.ndarray:
    """(..., 4) one-hot traffic-light target: the next signal's state while the ego centre is within `range_m` of its
    stop line, whatever the speed, 'none' beyond it or without a signal. At the default JUNCTION_RANGE_M (25 m) the
    light is seen over the same stretch as the junction head's label, the one the controller's red-light rule
    requires with it (idvs.control.safety). Ours: the expert slows for a red from the 45 m of its junction rules, so
    at the speeds it drives the braking distance (`braking_light_label`) seldom reaches it -- of 37 390 frames of
    data/breadth + data/approach, 59 show a moving car a red light under that target and 931 under this one."""
    require(range_m >= LIGHT_RANGE_M, f"range_light_label: range_m must be >= {LIGHT_RANGE_M} m, got {range_m}")
    return _light_within(light_ahead, light_dist_m, range_m)


def derived_light_label(label: str, light_ahead: np.ndarray, light_dist_m: np.ndarray, speed: np.ndarray,
                        brake_decel: float, range_m: float) -> np.ndarray:
    """(..., 4) the traffic-light target ``label`` computes from the stored next signal: "braking"
    (`braking_light_label` at `brake_decel`) or "range" (`range_light_label` within `range_m`); the "line" target
    is the stored label itself (idvs.train.config.TrainConfig.light_label)."""
    if label == "braking":
        return braking_light_label(light_ahead, light_dist_m, speed, brake_decel)
    if label == "range":
        return range_light_label(light_ahead, light_dist_m, range_m)
    raise ValueError(f"derived_light_label: label must be 'braking' or 'range', got {label!r}")


def _light_within(light_ahead: np.ndarray, light_dist_m: np.ndarray, reach_m) -> np.ndarray:
    """(..., 4) one-hot: the stored next signal's state where its line is within `reach_m` (scalar or per frame),
    'none' elsewhere."""
    ahead = np.asarray(light_ahead, np.int64)
    on = (ahead != NONE) & (np.asarray(light_dist_m, np.float64) <= reach_m)
    return np.eye(len(LIGHT_STATES), dtype=np.float32)[np.where(on, ahead, NONE)]

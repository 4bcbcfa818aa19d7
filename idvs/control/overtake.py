"""Overtaking a standing obstacle from perception (ours; for learned agents, ``overtake.enabled`` in
configs/control/learned.yaml): the expert's scenario-B manoeuvre (``idvs.control.expert_planner``: shift into
the oncoming lane along smoothstep ramps once it is clear) with tracks, the sparse plan and the ego's GNSS +
compass in place of the privileged ground truth.

Frame: the plan's reference line at the ego (``RouteOffset``: the ego is ``cross_track`` left of it, heading
``heading_error`` from its tangent); a point's along / lateral coordinates (a, l) on it are
``a = x cos psi - y sin psi``, ``l = x sin psi + y cos psi + e`` for ego-frame (x, y), psi = heading error,
e = cross-track (``idvs.control.planner.to_reference``, the tangent line route keeping uses too).

    wait      the ego stands (< stop_speed) behind a standing track (speed < standing_speed) on the reference
              (|l| < lane_m, 0 < a < max_gap_m), no red / yellow light predicted, the plan usable (straight,
              lane-follow), no junction node of the plan within junction_clear_m past the obstacle (the plan,
              not the model's junction flag: a learned one says "junction" behind a parked car, P 0.67 on
              town_long route 0), and no second track slower than queue_speed within queue_gap_m beyond it
              (a queue is waited in, not overtaken; with queue_resets_wait a queue seen starts the wait over)
    commit    after wait_s of that, once the oncoming band (l in (1.5, 6) m) is clear: no track in it before
              the manoeuvre's end + 5 m, and none approaching that reaches the end before the ego
              (t_need = a_end / speed + margin_s), as the expert's _oncoming_clear
    drive     waypoints along the reference shifted left by offset(a) = O h(min(up, down)), h(u) = u^2 (3 - 2u),
              up = (a - a_start) / R, down = (a_end - a) / R, a_start = a_obs - L/2 - R - 3, a_end = a_obs +
              L/2 + R + 3 (the expert's profile), spaced speed x 0.5 s (the model's waypoint interval); the
              collision check and traffic rules still run on them
    done      when the ego has passed a_end (or the obstacle track is lost for lost_s before commit)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from idvs.control.config import OvertakeConfig
from idvs.control.planner import RouteOffset, from_reference, to_reference, world_to_ego
from idvs.control.tracker import TrackSet
from idvs.data.labels import WAYPOINT_DT  # the model's waypoint interval: the override path's spacing
from idvs.sim.types import EgoState

ONCOMING_BAND = (1.5, 6.0)  # [m] lateral band of the oncoming lane, left of the reference (the expert's)


def offset_profile(a: np.ndarray, a_start: float, a_end: float, cfg: OvertakeConfig) -> np.ndarray:
    """O h(min(up, down)) of the module docstring, [m] left of the reference."""
    up = np.clip((a - a_start) / cfg.ramp_m, 0.0, 1.0)
    down = np.clip((a_end - a) / cfg.ramp_m, 0.0, 1.0)
    u = np.minimum(up, down)
    return cfg.offset_m * u * u * (3.0 - 2.0 * u)


@dataclass
class _State:
    phase: str  # "wait" | "drive"
    obstacle_xy: np.ndarray  # (2,) world
    half_length: float
    since: float  # [s] ego time the wait began
    seen: float  # [s] ego time the obstacle was last seen


class Overtaker:
    """The manoeuvre's state across steps; ``step`` returns override waypoints (ego frame) or None."""

    def __init__(self, cfg: OvertakeConfig) -> None:
        self.cfg = cfg
        self.state: _State | None = None

    def reset(self) -> None:
        self.state = None

    @property
    def phase(self) -> str:
        return "" if self.state is None else self.state.phase

    def _obstacle(self, tracks: TrackSet, ego: EgoState, route: RouteOffset,
                  ) -> tuple[np.ndarray, float] | str | None:
        """(world xy, half length) of the nearest standing track on the reference ahead, else None; "queue"
        when another track slower than queue_speed is within queue_gap_m beyond it."""
        cfg = self.cfg
        if len(tracks) == 0:
            return None
        xy = world_to_ego(tracks.xy, ego.x, ego.y, ego.yaw)
        a, l = to_reference(xy, route)
        speed = np.hypot(tracks.v[:, 0], tracks.v[:, 1])
        on = (speed < cfg.standing_speed) & (a > 0) & (a < cfg.max_gap_m) & (np.abs(l) < cfg.lane_m)
        if not on.any():
            return None
        k = int(np.flatnonzero(on)[np.argmin(a[on])])
        half = float(tracks.length[k]) / 2
        beyond = (speed < cfg.queue_speed) & (np.abs(l) < cfg.lane_m) & (a > a[k]) \
            & (a - a[k] < half + cfg.queue_gap_m + 2.5)
        if beyond.any():
            return "queue"
        return tracks.xy[k].copy(), half

    def _oncoming_clear(self, tracks: TrackSet, ego: EgoState, route: RouteOffset, a_end: float) -> bool:
        if len(tracks) == 0:
            return True
        xy, v, _ = tracks.to_ego(ego.x, ego.y, ego.yaw)
        a, l = to_reference(xy, route)
        va, _ = to_reference(v, RouteOffset(0.0, route.heading_error, True))  # velocity: rotation only
        band = (l > ONCOMING_BAND[0]) & (l < ONCOMING_BAND[1]) & (a > -5.0)
        t_need = a_end / self.cfg.speed + self.cfg.margin_s
        for k in np.flatnonzero(band):
            if a[k] < a_end + 5.0:
                return False
            closing = -va[k]  # [m/s] towards the ego along the reference
            if closing > 0 and (a[k] - a_end) / max(closing, 0.5) < t_need:
                return False
        return True

    def _span(self, obstacle_xy: np.ndarray, half: float, ego: EgoState, route: RouteOffset,
              ) -> tuple[float, float, float]:
        """(a_start, a_obs, a_end): the manoeuvre around an obstacle at world `obstacle_xy` (module docstring)."""
        a_obs = float(to_reference(world_to_ego(obstacle_xy[None], ego.x, ego.y, ego.yaw), route)[0][0])
        reach = half + self.cfg.ramp_m + 3.0
        return a_obs - reach, a_obs, a_obs + reach

    def step(self, tracks: TrackSet, ego: EgoState, route: RouteOffset | None, p_red_or_yellow: float,
             junction_ahead_m: float) -> np.ndarray | None:
        """Override waypoints (L, 2) ego frame while driving the manoeuvre, else None (module docstring).
        `junction_ahead_m`: plan distance from the ego to the next junction node (inf: none)."""
        cfg = self.cfg
        if not cfg.enabled or route is None:
            self.state = None
            return None
        st = self.state
        if st is not None and st.phase == "drive":
            a_start, _, a_end = self._span(st.obstacle_xy, st.half_length, ego, route)
            if a_end <= 0.0:
                self.state = None
                return None
            return self._waypoints(route, a_start, a_end)
        ok = route.usable and ego.speed < cfg.stop_speed and p_red_or_yellow < 0.5
        found = self._obstacle(tracks, ego, route) if ok else None
        if isinstance(found, str):  # a queue
            if cfg.queue_resets_wait:
                self.state = None
                return None
            found = None
        span = None
        if found is not None:
            span = self._span(*found, ego, route)
            if junction_ahead_m < span[1] + found[1] + cfg.junction_clear_m:
                found = None
        if found is None:
            if st is not None and ego.t - st.seen > cfg.lost_s:
                self.state = None
            return None
        xy, half = found
        if st is None or float(np.hypot(*(st.obstacle_xy - xy))) > 2.0:
            self.state = st = _State("wait", xy, half, ego.t, ego.t)
            return None
        st.seen, st.obstacle_xy, st.half_length = ego.t, xy, half
        if ego.t - st.since < cfg.wait_s:
            return None
        a_start, _, a_end = span
        if not self._oncoming_clear(tracks, ego, route, a_end):
            return None
        st.phase = "drive"
        return self._waypoints(route, a_start, a_end)

    def _waypoints(self, route: RouteOffset, a_start: float, a_end: float, n: int = 10) -> np.ndarray:
        a = np.arange(1, n + 1) * self.cfg.speed * WAYPOINT_DT
        return from_reference(a, offset_profile(a, a_start, a_end, self.cfg), route)


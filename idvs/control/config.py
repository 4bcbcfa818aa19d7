"""Typed configuration of the hybrid safety controller; defaults mirror ``configs/control/default.yaml``.

Paper constants carry their source: §3.4 (path planning and tracking), §3.7 (heuristic safety policy),
App. B (desired speed optimisation). Constants marked "InterFuser" come from InterFuser's
``team_code/interfuser_config.py`` / ``interfuser_controller.py``; "ours" are choices of this
reimplementation where paper and InterFuser are silent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from idvs.configio import (
    CONFIG_DIR,
    ConfigError,
    from_dict,
    load,
    named_config,
    read_extends,
    require,
    to_dict,
)
from idvs.sim.config import JunctionRules

V_MAX = 6.5  # [m/s] global speed limit (23 km/h), App. B: the controller's and the expert's

DEFAULT_CONFIG_PATH = CONFIG_DIR / "control" / "default.yaml"
LEARNED_CONFIG_PATH = CONFIG_DIR / "control" / "learned.yaml"  # the learned agents' overrides of the defaults


@dataclass(frozen=True)
class PlannerConfig:
    """RoutePlanner annulus: target = furthest route waypoint with d_min <= ||w - p|| <= d_max."""

    d_min: float = 4.0  # [m] §3.4
    d_max: float = 50.0  # [m] §3.4

    def __post_init__(self) -> None:
        require(0.0 <= self.d_min < self.d_max, "planner: need 0 <= d_min < d_max")


@dataclass(frozen=True)
class TrackerConfig:
    """Heuristic tracker (§3.4): world-frame tracks [x, y, vx, vy], nearest-neighbour matching."""

    detect_threshold: float = (
        0.3  # density existence prob for a detection (ours; InterFuser 0.04 on its head)
    )
    alpha_scale: float = 0.4  # alpha = 0.4 * confidence in v_smooth = a v_meas + (1 - a) v_prev, §3.4
    match_gate: float = 3.0  # [m] max distance predicted track -> detection for a match (ours)
    max_misses: int = 5  # consecutive unmatched frames before a track is deleted, 0.25 s at 20 Hz (ours)
    # v_meas from the detection's speed + heading | the last step's displacement | the displacement over the
    # last velocity_window_s (tracker.py)
    velocity_source: Literal["detection", "finite_difference", "window"] = "detection"
    velocity_window_s: float = 0.5  # [s] "window" only (ours)
    # a track faster than this [m/s] takes its box heading from its velocity, not the detection (None: never;
    # ours, for learned maps whose heading channel is off by 0.5-1.4 rad on oncoming cars, issue 13)
    heading_from_velocity_above: float | None = None
    nominal_dt: float = 0.05  # [s] step used when the clock gives none (20 Hz control loop, §3.7)

    def __post_init__(self) -> None:
        require(self.velocity_source in ("detection", "finite_difference", "window"),
                f"tracker: velocity_source: detection, finite_difference or window, got {self.velocity_source!r}")
        require(self.velocity_window_s > 0, "tracker: velocity_window_s must be > 0")
        require(self.heading_from_velocity_above is None or self.heading_from_velocity_above > 0,
                "tracker: heading_from_velocity_above must be > 0 or null")
        require(0.0 <= self.alpha_scale <= 1.0, "tracker: alpha_scale must lie in [0, 1]")
        require(self.match_gate > 0 and self.max_misses >= 0 and self.nominal_dt > 0,
                "tracker: need match_gate > 0, max_misses >= 0, nominal_dt > 0")


@dataclass(frozen=True)
class PIDConfig:
    """u = Kp e + Ki mean(last n errors) + Kd (e_k - e_{k-1}) (InterFuser's PIDController)."""

    kp: float
    ki: float
    kd: float
    n: int  # integral window length [steps]

    def __post_init__(self) -> None:
        require(self.n >= 1, "pid: window n must be >= 1")


@dataclass(frozen=True)
class LateralConfig:
    """Steering from the heading error to the aim point (wp0 + wp1) / 2 (InterFuser)."""

    min_speed: float = 0.01  # [m/s] below this the heading error is zeroed (InterFuser)
    aim_min_distance: float = 0.5  # [m] nearer aim points are replaced by the fallback below (ours)
    # what a too-near aim point is replaced by: the route target ("target"), or the furthest predicted
    # waypoint beyond aim_min_distance and else straight ahead ("far_waypoint") -- a crawling learned agent's
    # aim points hover at 0.5 m and a target 40 m away round the next corner pulls it off its lane (ours)
    aim_fallback: Literal["target", "far_waypoint"] = "target"
    # Route keeping (ours, off by default): blend the waypoint heading error with a Stanley law towards the
    # sparse plan's reference curve (arcs through the plan points; GNSS + compass against the plan,
    # idvs.control.planner.RouteLine) where the command is LANEFOLLOW / STRAIGHT and no plan node turns by more
    # than route_bend_max, weight w = max of the ramps of |cross-track| and |heading error| between their dead
    # band and full values: theta = (1 - w) theta_wp + w theta_route, theta_route = kappa l / 2 - psi -
    # atan(k e / (v + v_soft)) (l: the aim point's distance). Off while the model's waypoint 2.5 s ahead
    # leaves the reference by more than route_intent_m and a standing track is in the lane ahead (an
    # overtake it means); without such an obstacle a waypoint leaving the lane is a drift, and is corrected.
    route_keeping: bool = False
    route_deadband_m: float = 0.3      # [m] |cross-track| below which the waypoints steer alone
    route_full_m: float = 0.8          # [m] |cross-track| where the route law has full weight
    route_deadband_rad: float = 0.05   # [rad] (~3 deg) same for the heading error
    route_full_rad: float = 0.15       # [rad] (~9 deg)
    route_gain: float = 1.0            # Stanley k [1/s]
    route_soft_speed: float = 1.0      # [m/s] Stanley softening speed
    route_intent_m: float = 2.0        # [m] waypoint 2.5 s ahead this far off the line: the model's intent
    route_bend_max: float = 0.6        # [rad] a plan node turning more is no reference (10 m points: R < 17 m)
    route_lane_change_m: float = 40.0  # [m] no reference this close to a lane-change point of the plan
    # [m] ... but once past the point (the ego's plan segment beyond it), only this close (ours; None: the
    # symmetric radius above). town_short route 3: 25-40 m past a CHANGELANERIGHT point, with no reference,
    # the learned waypoints took the car 9.3 m off the plan in 3 s, over the kerb onto the grass (issue 13)
    route_lane_change_after_m: float | None = None
    # ... and none through junction turns (plan commands LEFT / RIGHT, their bends) unless route_turns: the
    # arcs through the plan's points follow the true connector to 0.17-0.20 m median, 0.96 m at worst, on the
    # 43 turns of town_long (measured, issue 13), while the learned waypoints cut turns by metres
    route_turns: bool = False
    # ... and round a roundabout the route goes straight across (plan command STRAIGHT, ring nodes bending 0.6-0.7
    # rad between 10 m plan points) unless route_roundabouts: with no reference there the learned waypoints drove
    # straight over the island (session 21's town_long routes 8 and 9: 4 layout and 1 vehicle collision at
    # x 305-335, y 317-322, the roundabout at (320, 320)) (ours)
    route_roundabouts: bool = False
    route_overtake_range_m: float = 30.0  # [m] a standing track this far ahead in the lane allows an overtake
    route_overtake_lane_m: float = 1.5    # [m] ... within this of the reference
    route_overtake_speed: float = 1.0     # [m/s] ... moving slower than this
    # [m] ... and no junction node of the plan this close ahead (RouteOffset.junction_ahead_m; 0 inside a junction):
    # nearer, waypoints leaving the reference are a bend the model missed, not an overtake -- no overtake starts
    # at a junction entry (overtake.junction_clear_m says the same for the perception overtake). 0 = the gate
    # applies everywhere (the default). Seed 7001 (session 27, ControllerDebug.route_gate): the route's lane bent
    # left 6 m over 25 m into a roundabout's entry where cars queued; the learned waypoints stayed straight, the
    # intent gate read that as an overtake and dropped the route law 0.9-1.5 m off the lane, and the ego hit the kerb
    route_intent_junction_m: float = 0.0
    # [m] beyond this |cross-track| the plan is no lane-keeping reference: the ego is off its lane (a junction
    # turn the waypoints missed) and a full-weight pull back sweeps across kerbs and pavements (inf: no cap)
    route_max_m: float = math.inf
    # The plan's path when the waypoints' is blocked (ours, off by default; needs route_keeping): when the
    # collision check along the waypoints finds an obstacle (App. B speed below v_max) and the same check along
    # the plan's reference curve (the tangent-line arc of RouteOffset, from the ego) is no emergency and clears
    # at least plan_path_gain_m more (d_safe), the plan's path is the one checked and steered (full route
    # weight) this step. Measured, issue 13: town_short route 1 stood 169 s at a kerbside parked car 7 m
    # ahead whose box (tracked to 0.1 m of the truth) clipped the swept corridor of waypoints drifting 0.2-0.5
    # m right, while the lane centre passed it with room; a standing car on the plan blocks both paths, so an
    # overtake (idvs.control.overtake) stays the only way round it.
    plan_path: bool = False
    plan_path_gain_m: float = 0.5  # [m] d_safe the plan's path must add over the waypoints' (hysteresis)

    def __post_init__(self) -> None:
        require(self.aim_fallback in ("target", "far_waypoint"), "lateral: aim_fallback must be target or "
                "far_waypoint")
        require(self.plan_path_gain_m >= 0, "lateral: plan_path_gain_m must be >= 0")
        require(0 <= self.route_deadband_m < self.route_full_m and 0 <= self.route_deadband_rad < self.route_full_rad,
                "lateral: route dead bands must lie below their full values")
        require(self.route_gain > 0 and self.route_soft_speed > 0 and self.route_intent_m > 0
                and self.route_bend_max > 0 and self.route_lane_change_m >= 0 and self.route_overtake_range_m > 0
                and self.route_overtake_lane_m > 0 and self.route_overtake_speed > 0
                and self.route_intent_junction_m >= 0 and self.route_max_m > self.route_full_m
                and (self.route_lane_change_after_m is None or self.route_lane_change_after_m >= 0),
                "lateral: route gain, soft speed, intent, bend and overtake settings must be > 0, lane-change "
                "distances and route_intent_junction_m >= 0, route_max_m > route_full_m")


@dataclass(frozen=True)
class LongitudinalConfig:
    """Desired speed from waypoints and curvature, then the speed PID and brake rule (InterFuser)."""

    waypoint_dt: float = 0.5  # [s] time between predicted waypoints (2 Hz, TransFuser/InterFuser labels)
    max_lateral_accel: float = 2.5  # [m/s^2] curvature limit v <= sqrt(a / kappa) (ours)
    curvature_chord: float = 2.0  # [m] spacing of the path points used for the Menger curvature (ours)
    brake_speed: float = 0.1  # [m/s] brake when desired speed is below this (InterFuser's brake_speed)
    brake_ratio: float = 1.1  # brake when speed > 1.1 * desired speed (InterFuser)
    max_throttle: float = 0.75  # upper limit on throttle (InterFuser)
    clip_delta: float = 0.35  # [m/s] speed error fed to the PID is clipped to [0, 0.35] (InterFuser)


@dataclass(frozen=True)
class TrafficRuleConfig:
    """Traffic-light state machine and stop-sign handling (§3.7)."""

    light_threshold: float = 0.7  # P(red) + P(yellow) > 0.7 counts as a red light, §3.7
    junction_threshold: float = 0.5  # red lights are enforced only when P(junction) > this (ours, §3.7 fig.)
    stopped_speed: float = 0.1  # [m/s] the ego counts as stopped below this (CARLA's stop test uses 0.1)
    forced_crossover_steps: int = 1000  # 50 s at 20 Hz stopped at a red light, §3.7
    forced_crossover_max_steps: int = 200  # 10 s at 20 Hz; crossover also ends when P(junction) drops (ours)
    forced_crossover_speed: float = (
        2.0  # [m/s] desired-speed floor while crossing (ours; InterFuser: throttle)
    )
    # consecutive steps without a red seen that reset the stopped-at-red count (1: any such step, §3.7); a
    # learned classifier's single-frame dips below light_threshold otherwise restart the 50 s count (ours)
    red_release_steps: int = 1
    stop_sign_threshold: float = 0.6  # P(stop sign) above this triggers a stop (InterFuser's 0.6)
    stop_sign_release: float = 0.3  # the sign is re-armed only after P(stop sign) falls below this (ours)
    stop_sign_hold_steps: int = 20  # 1 s at 20 Hz fully stopped before proceeding (ours)
    # Junction traffic as evidence (ours; 0 = off, the default and the expert's). A track "crosses" when it is
    # in the box scene_ahead_m ahead x +-scene_lateral_m of the ego, moving faster than scene_min_speed more
    # across the ego's heading than along it; it moves "with the light" when it drives along the ego's axis
    # there (oncoming left of the ego's centre line, or ahead in the ego's lane).
    cross_clear_steps: int = 0  # a forced crossover or stop-sign release waits for this many steps with no
    #                             crossing track (crossing traffic has the green, or the right of way)
    green_evidence_steps: int = 0  # a red hold ends after this many consecutive steps with a track moving
    #                                with the light and none crossing (the ego's phase is green) ...
    green_after_steps: int = 100  # ... once the ego has stood this long at the red: a car that entered on the
    #                               yellow moves with the light while the ego's phase turns red
    # A red hold's release (ours; defaults: none beyond §3.7). Once the red-light rule holds the ego standing, the
    # hold lasts until P(red) + P(yellow) <= red_hold_release (None: light_threshold, §3.7's one threshold) and,
    # with red_hold_clear, until cross_clear_steps steps saw no track crossing the path ahead (crossing traffic
    # has the green): a learned light head whose P(red) sinks below 0.7 at a red the ego stands at is not the
    # end of the red (measured, issue 13 session 20: 7 of 17 town_long red lights).
    red_hold_release: float | None = None
    red_hold_clear: bool = False
    scene_ahead_m: float = 25.0  # [m]
    scene_lateral_m: float = 12.0  # [m]
    scene_min_speed: float = 3.0  # [m/s] above the tracker's window-velocity noise (~1 m/s)
    # The forced crossover's own gate (ours; None: as the stop-sign release, cross_clear_steps and
    # scene_min_speed): that many steps with no track crossing faster than crossover_min_speed. The ego's green
    # comes ~4.5 s (the other group's yellow + all-red) after its crossers stop; a 2 s gap also opens inside
    # their green (docs/results/crossover_gate).
    crossover_clear_steps: int | None = None
    crossover_min_speed: float | None = None  # [m/s]
    # ... for at most this many steps past forced_crossover_steps, then the stop-sign gate again (None: for ever). At
    # a stop-sign junction the head believes red the priority road's traffic never leaves the 8 s gap: town_long
    # route 9 (session 22) stood 176 s there (blocked) with crossers every 1-5 s.
    crossover_gate_max_steps: int | None = None
    # The lit lamp read in the focus view (ours; 0 = off, the default): a red hold ends after this many consecutive
    # steps in which idvs.control.lamp_check saw a lit green lamp and no lit red or yellow one (lamp_check.enabled)
    # -- once the ego has stood lamp_green_after_steps at the red -- and a crossover starts as after the forced one.
    lamp_green_steps: int = 0
    lamp_green_after_steps: int = 20
    # ... and only once this hold has seen a lit red lamp in the view (lamp_check.red_lit_margin): the ego's own
    # head resolved, its red turning green. Town_short route 3 with the lamp arm (session 23) read a lit green
    # (G - R 112, red peak 65) at a red, standing in a queue 23 m before the line: by place and timing another
    # head's green lamp (RenderConfig.lamp_face_only), the ego's own head 40 m away under a pixel.
    lamp_red_first: bool = False
    # A lit red (or yellow) lamp holds a car that stands -- slower than lamp_red_hold_speed -- near a junction, and
    # ends a crossover there (forced or lamp-started), for at most lamp_red_hold_max_steps in a row (then the lamp
    # is ignored until it stops reading red: a stuck reading cannot block a route). It never brakes a moving car.
    # Town_long route 0 (session 25, the camera-source arm): a lamp release at the green was held back by the
    # collision check behind a car, the light turned yellow and red, the car stood 5 m before the line with the lamp
    # reading a lit red (159-163) for 1.5 s, and the crossover took it over at red.
    lamp_red_hold: bool = False
    lamp_red_hold_speed: float = 1.0  # [m/s]
    lamp_red_hold_max_steps: int = 600  # 30 s at 20 Hz: longer than any red of the town (20 s)
    # A lamp-started crossover ends while the ego can still stop before the line once the lamp has read no lit green
    # for lamp_abort_steps consecutive steps (0 = off, the default): the ego's front more than lamp_abort_min_m
    # before the line and more than v^2 / (2 lamp_abort_decel) -- the line: the plan's next junction node
    # (RouteOffset.junction_ahead_m; the sparse plan keeps every command change, and a junction's connector lanes
    # start at its stop lines) less half of collision.ego_length. The red-light rule then holds the ego until the
    # lamp has read green for lamp_green_steps again (a lamp release may follow) or the forced crossover comes. A
    # yellow lamp reads as no colour, a lit red one as red_lit: not green either way. Measured causes (session 25,
    # the render's lamp, learned_lamp_camera.yaml): town_short routes 2 and 5 released late in a green 7.3 m before
    # the line, crept at the crossover's 1.2-2 m/s into the yellow and crossed at red; town_long route 8 released
    # 11.3 m before it and the light went yellow 6.7 m before it; route 0 was held back by a car after its release
    # and stood 5 m before the line reading a lit red.
    lamp_abort_steps: int = 0
    lamp_abort_decel: float = 4.0  # [m/s^2] the braking the stop may take (the flight recorder's stop test: 4.0)
    lamp_abort_min_m: float = 2.0  # [m] closer than this the crossover goes on (the lamp leaves the window)
    # The desired-speed floor while a lamp-started crossover lasts (None: forced_crossover_speed): the lamp read a
    # green, so the ego need not creep over the line at the forced crossover's 2 m/s.
    lamp_crossover_speed: float | None = None  # [m/s]

    def __post_init__(self) -> None:
        require(self.stop_sign_release < self.stop_sign_threshold, "traffic: need release < threshold")
        require(self.lamp_red_hold_speed > 0 and self.lamp_red_hold_max_steps >= 1,
                "traffic: need lamp_red_hold_speed > 0 and lamp_red_hold_max_steps >= 1")
        require(self.lamp_green_steps >= 0 and self.lamp_green_after_steps >= 0,
                "traffic: need lamp_green_steps, lamp_green_after_steps >= 0")
        require(self.lamp_abort_steps >= 0 and self.lamp_abort_decel > 0 and self.lamp_abort_min_m >= 0
                and (self.lamp_crossover_speed is None or self.lamp_crossover_speed > 0),
                "traffic: need lamp_abort_steps >= 0, lamp_abort_decel > 0, lamp_abort_min_m >= 0 and "
                "lamp_crossover_speed > 0 (or null)")
        require(self.cross_clear_steps >= 0 and self.green_evidence_steps >= 0 and self.green_after_steps >= 0
                and self.scene_ahead_m > 0
                and self.scene_lateral_m > 0 and self.scene_min_speed > 0,
                "traffic: need cross_clear_steps, green_evidence_steps, green_after_steps >= 0 and scene_* > 0")
        require(self.red_hold_release is None or 0.0 <= self.red_hold_release <= self.light_threshold,
                "traffic: red_hold_release must lie in [0, light_threshold]")
        require((self.crossover_clear_steps is None or self.crossover_clear_steps >= 0)
                and (self.crossover_min_speed is None or self.crossover_min_speed > 0)
                and (self.crossover_gate_max_steps is None or self.crossover_gate_max_steps >= 0),
                "traffic: crossover_clear_steps and crossover_gate_max_steps must be >= 0 and crossover_min_speed > 0 "
                "(or null)")
        require(self.forced_crossover_steps >= 1 and self.stop_sign_hold_steps >= 1 and self.red_release_steps >= 1,
                "traffic: need forced_crossover_steps, stop_sign_hold_steps and red_release_steps >= 1")


@dataclass(frozen=True)
class CollisionConfig:
    """Model-based collision avoidance (§3.7, App. B) and its occupancy grid (ego frame)."""

    horizons: tuple[float, ...] = (0.0, 0.5, 0.75, 1.0, 1.5, 2.0)  # [s] prediction times, §3.7
    buffer: float = 2.0  # [m] d_t = max(0, dist - buffer), App. B (§3.7's text says 2.5 m)
    emergency_min_distance: float = 3.0  # [m] emergency brake when d_0 < max(3.0, v), App. B
    v_max: float = V_MAX  # [m/s] global speed limit, App. B
    damping_speed: float = 2.5  # [m/s] the max(0, v - 2.5) damping term, App. B
    grid_resolution: float = 0.25  # [m] occupancy cell size (ours)
    grid_x_min: float = -5.0  # [m] grid covers x in [x_min, x_max) (ours)
    grid_x_max: float = 35.0  # [m]
    grid_y_half: float = 20.0  # [m] grid covers y in [-y_half, y_half) (ours)
    path_length: float = 30.0  # [m] planned path checked, waypoints extended straight beyond the last (ours)
    path_step: float = 0.25  # [m] arc-length step of the path samples (ours)
    ego_length: float = 5.0  # [m] ego footprint (highway-env Vehicle.LENGTH)
    ego_width: float = 2.0  # [m] ego footprint (highway-env Vehicle.WIDTH)
    lateral_margin: float = 0.3  # [m] added on each side of the ego's width when sweeping the path (ours)
    lateral_samples: int = 5  # points across the swept corridor per path sample (ours)

    def __post_init__(self) -> None:
        h = self.horizons
        require(list(h) == sorted(h) and len(set(h)) == len(h), "collision: horizons must be increasing")
        for needed in (0.0, 0.5, 1.0):
            require(needed in h, f"collision: horizons must contain {needed} s (App. B uses d_0, d_0.5, d_1.0)")
        require(self.grid_x_min < 0.0 < self.grid_x_max and self.grid_y_half > 0 and self.grid_resolution > 0,
                "collision: need grid_x_min < 0 < grid_x_max, grid_y_half > 0, grid_resolution > 0")
        require(self.path_length > 0 and self.path_step > 0 and self.lateral_samples >= 2,
                "collision: need path_length > 0, path_step > 0, lateral_samples >= 2")
        require(self.path_step <= self.grid_resolution, "collision: path_step must not exceed grid_resolution")

    @property
    def grid_shape(self) -> tuple[int, int]:
        """(H, W) of one occupancy slice: rows along x, columns along y."""
        r = self.grid_resolution
        return (round((self.grid_x_max - self.grid_x_min) / r), round(2 * self.grid_y_half / r))


@dataclass(frozen=True)
class LampCheckConfig:
    """The signal lamp read by its colour in the focus view (idvs.control.lamp_check; ours, off by default).

    A lit lamp is a peak of one colour-opponent channel of the view (uint8 levels): red R - max(G, B) (a yellow
    lamp, (1.0, 0.55, 0.0), is one too), green G - R. ``green_lit`` = the green peak >= ``green_margin``, the red
    peak <= ``red_margin`` and the green peak >= the red one + ``lead_margin``. At noon the ego's own head shows its
    unlit red lens at ~57 (R - max(G, B): the lens's reflectance), its lit red ~162 and its lit green ~91-95 from
    3.5 m before the line (tests/control/test_lamp_check.py renders one). Measured on every standing frame within
    25 m of a line of the DAgger and the expert's approach collections (issue 13, session 23;
    docs/results/focus_light/README.md): with 90 / 80 / 30 it fired at 0 of 1 231 red / yellow frames at noon, 0 of
    1 091 at dusk, 0 of 541 and 6 of 429 in glare, 0 of 497 and 9 of 480 at night -- likely a lit green lamp of
    another head seen edge-on (the renderer's lamp boxes emit from every face; not checked frame by frame) -- and
    at 21-33 % of the green frames at noon (a car near the line; further back the lamp is under a pixel), 85-99 %
    at night, 0-3 % at dusk and in glare.
    """

    enabled: bool = False
    # (row0, row1, col0, col1) of the 64 px / 36 deg focus view where a signal head seen from 1-16 m behind its
    # line falls: elevation 4.1-8.0 deg, 5.0-16.7 deg right of the lane (paper_repro/focus_geometry.py), lamps
    # +-0.33 m about the head's centre -- rows 16-27, columns 41-62 at focal 98.5 px -- plus margins for the car's yaw
    window: tuple[int, int, int, int] = (8, 32, 32, 64)
    green_margin: int = 90  # [uint8 levels] G - R of a lit green lamp (above sunlit foliage, ~80-88 at noon)
    red_margin: int = 80    # [uint8 levels] the most R - max(G, B) in the window with it (an unlit red lens: ~57)
    lead_margin: int = 30   # [uint8 levels] the green peak over the red one
    red_lit_margin: int = 120  # [uint8 levels] a red peak this high is a lit red lamp (the ego's own head 3.5 m
    #                            before the line: ~162; an unlit lens ~57; a head 40 m away, under a pixel: ~63)
    # Which image the check reads: "view", the 64 px focus view the model sees, or "camera", the focus camera's own
    # render (96 px on tiny_focus; the view is it area-resized, which averages a 1-2 px lamp into its surround).
    # The window is in view pixels (a grid of view_px); an image of another side gets it scaled (96 / 64).
    source: str = "view"
    view_px: int = 64
    # Dusk: a lit lamp clips to white under the unlit lenses' colour (idvs.control.lamp_check, white_green): a
    # saturated pixel below an unlit yellow and an unlit red lens reads as a lit green. At dusk in the focus
    # camera's render (town_long, 5 m before a line) the lit green lamp is (255, 255, 255) under an unlit yellow
    # lens (96, 76, 25) and an unlit red one (95, 33, 30).
    white_lamp: bool = False
    white_level: int = 240  # [uint8] min(R, G, B) of a saturated lamp
    lens_margin: int = 35   # [uint8 levels] an unlit lens: red R - max(G, B) ~62, yellow min(R, G) - B ~51
    lens_max: int = 200     # [uint8] an unlit lens is no brighter than this in its brightest channel
    # ... and where a lamp clips to white the colour read is vetoed (the ego's own lit red, white, no longer vetoes
    # another head's green). Measured, session 25 (docs/results/lamp_reach): it removes no false release the colour
    # read makes at night or in glare (there are none in the render) and every green read at night with them: off.
    white_veto: bool = False
    # The lighting the camera's own exposure names (ours; None = off, the default): with the camera's exposure X
    # (t g [s x gain], SensorSuite's EXPOSURE_KEY) in [dusk_exposure_min, dusk_exposure_max) the scene is at dusk,
    # where a lit lamp clips to white and the colour read is blind (0 % recall) but not mute (false releases at 1-2
    # of 25 town_long lines 3.5 m back: another head's green): the check reads only the clipped lamp under its
    # unlit lenses (white_green, whatever white_lamp says); outside the band only the colour (at night every lamp
    # clips, and the white read fired at 10-37 % of the reds). Measured at town_long's signal lines 5 m back
    # (session 26, 3.5-5 m back; docs/results/lamp_reach): noon 0.96-1.58e-4, glare 1.1-4.4e-4, dusk 0.61-1.8e-3,
    # night 0.34-0.80.
    dusk_exposure_min: float | None = None  # [s x gain]
    dusk_exposure_max: float = 0.03         # [s x gain]
    # A lamp seen from the side is not one facing the ego (ours; 0 = off, the default): a lamp is a 0.26 m square
    # face on a 0.04 m deep box that emits from every face (idvs.sensors.render.signal_boxes), so another street's
    # head seen edge-on shows its lit lamp as a sliver up to 6.5x taller than wide, the ego's own head a square.
    # With side_on_px > 0 a connected blob of red (R - max(G, B) >= red_margin) or green (G - R >= green_margin)
    # pixels whose bounding box is at least side_on_px taller than wide counts in neither peak. Measured (session
    # 27, town_short route 3, junction 9, paper_repro.moment): standing 7.2 m before the line at a green, the cross
    # street's head 3 x 1 px lit red beside the ego's own green lamp 1 x 1 px -- the red vetoed the green for the
    # whole green, and the forced crossover came at the yellow.
    side_on_px: int = 0

    def __post_init__(self) -> None:
        w = self.window
        require(len(w) == 4 and 0 <= w[0] < w[1] and 0 <= w[2] < w[3],
                "lamp_check: window (row0, row1, col0, col1) must be non-empty, all >= 0")
        require(self.source in ("view", "camera"), f"lamp_check: source must be 'view' or 'camera', got "
                                                   f"{self.source!r}")
        require(self.view_px >= 1 and w[1] <= self.view_px and w[3] <= self.view_px,
                f"lamp_check: window {tuple(w)} must lie inside the {self.view_px} px view (view_px)")
        require(0 < self.green_margin <= 255 and -255 <= self.red_margin <= 255 and -255 <= self.lead_margin <= 255
                and 0 < self.red_lit_margin <= 255,
                "lamp_check: need 0 < green_margin, red_lit_margin <= 255 and |red_margin|, |lead_margin| <= 255")
        require(self.dusk_exposure_min is None or 0 < self.dusk_exposure_min < self.dusk_exposure_max,
                "lamp_check: need 0 < dusk_exposure_min < dusk_exposure_max (or dusk_exposure_min null)")
        require(self.side_on_px >= 0, f"lamp_check: side_on_px must be >= 0, got {self.side_on_px}")


@dataclass(frozen=True)
class LidarCheckConfig:
    """LiDAR evidence for the density map's boxes (idvs.control.lidar_check; all ours, off by default)."""

    enabled: bool = False
    range_m: float = 20.0          # [m] detections nearer than this are checked (the density map's depth)
    min_points: int = 3            # obstacle returns a box needs to be kept
    margin_m: float = 0.3          # [m] box grown by this on each side for the evidence count
    z_min: float = 0.3             # [m] returns above the ground from here ...
    z_max: float = 2.5             # [m] ... to here are obstacle returns
    refit_heading: bool = True     # L-shape heading refit of vehicle boxes
    vehicle_min_length: float = 2.5  # [m] boxes at least this long are vehicles (a pedestrian box is 0.8 m)
    refit_radius_m: float = 3.0    # [m] returns this close to the box centre are fitted
    refit_min_points: int = 10
    angle_step_deg: float = 5.0    # [deg]
    # the L-shape criterion (idvs.control.lidar_check): "closeness" (Zhang et al. IV 2017) or "area" (the
    # minimum-area rectangle, which takes a long vehicle's clipped corner along its hypotenuse)
    fit: Literal["closeness", "area"] = "closeness"
    closeness_d0_m: float = 0.01   # [m] Zhang et al.'s d0: nearer than this to an edge counts as on it
    elongation: float = 1.5        # the longer rectangle side is the length axis when this much longer
    # free-space trim (idvs.control.lidar_check, step 3): a box side facing the ego with no return between it
    # and the nearest return inside the box moves back to that return, by at most trim_max_m
    trim_free_space: bool = False
    trim_max_m: float = 0.6        # [m]
    # unexplained returns (idvs.control.lidar_check, step 4; 0 = off): obstacle returns within this range of the
    # ego's centre that no kept box (grown by margin_m) explains are binned into unexplained_cell_m cells; a cell
    # with unexplained_min_points returns is a standing obstacle for the collision check (not a track)
    unexplained_range_m: float = 0.0  # [m]
    unexplained_cell_m: float = 0.5   # [m]
    unexplained_min_points: int = 3
    # free-space carving (idvs.control.lidar_check, step 5; vehicles only): box parts the LiDAR sees through to a
    # farther return at the same bearing are peeled off; sensor_* is the LiDAR mount in the ego frame (every rig of
    # configs/sensors/ has it at x 1.3, y 0, z 2.5 m)
    carve_free_space: bool = False
    carve_cell_m: float = 0.25       # [m] footprint sampling
    carve_azimuth_deg: float = 1.0   # [deg] bearing bins (the tiny rig's LiDAR: 0.7 deg between rays)
    carve_margin_m: float = 0.3      # [m] the nearest return must lie this far beyond a cell to free it
    # [m] cells nearer the sensor than this are not observed: the lowest channel (-30 deg from 2.5 m) is at 1.2 m
    # above the ground 2.25 m out, over a car's roof nearer
    carve_min_range_m: float = 2.5
    carve_slice_frac: float = 0.5    # a slice is peeled when this share of its observable cells is free
    sensor_x_m: float = 1.3          # [m] the LiDAR mount, ego frame
    sensor_y_m: float = 0.0          # [m]

    def __post_init__(self) -> None:
        require(self.carve_cell_m > 0 and self.carve_azimuth_deg > 0 and self.carve_margin_m >= 0
                and self.carve_min_range_m >= 0 and 0 < self.carve_slice_frac <= 1,
                "lidar_check: need carve_cell_m > 0, carve_azimuth_deg > 0, carve_margin_m >= 0, "
                "carve_min_range_m >= 0, 0 < carve_slice_frac <= 1")
        require(self.trim_max_m >= 0, "lidar_check: need trim_max_m >= 0")
        require(self.unexplained_range_m >= 0 and self.unexplained_cell_m > 0 and self.unexplained_min_points >= 1,
                "lidar_check: need unexplained_range_m >= 0, unexplained_cell_m > 0, unexplained_min_points >= 1")
        require(self.range_m > 0 and self.min_points >= 1 and self.margin_m >= 0 and self.z_min < self.z_max,
                "lidar_check: need range_m > 0, min_points >= 1, margin_m >= 0, z_min < z_max")
        require(self.refit_radius_m > 0 and self.refit_min_points >= 3 and 0 < self.angle_step_deg < 90
                and self.elongation >= 1 and self.closeness_d0_m > 0, "lidar_check: need refit_radius_m > 0, "
                "refit_min_points >= 3, 0 < angle_step_deg < 90, elongation >= 1, closeness_d0_m > 0")


@dataclass(frozen=True)
class OvertakeConfig:
    """Overtaking a standing obstacle from perception (``idvs.control.overtake`` has the rules; ours)."""

    enabled: bool = False
    wait_s: float = 5.0  # [s] standing behind the obstacle before an overtake is considered
    stop_speed: float = 0.5  # [m/s] the ego counts as standing below this
    standing_speed: float = 0.5  # [m/s] a track counts as standing below this
    max_gap_m: float = 15.0  # [m] obstacle centre at most this far ahead of the ego centre
    lane_m: float = 1.2  # [m] obstacle within this of the reference (the expert's 1.2 m)
    queue_gap_m: float = 10.0  # [m] a second standing track this close beyond the obstacle = a queue
    junction_clear_m: float = 25.0  # [m] no junction node of the plan this close past the obstacle
    offset_m: float = 3.5  # [m] lateral shift (configs/control/expert.yaml overtake_offset_m)
    ramp_m: float = 11.0  # [m] each ramp (expert overtake_ramp_m)
    speed: float = 4.5  # [m/s] speed during the manoeuvre (expert overtake_speed)
    margin_s: float = 3.0  # [s] extra time the oncoming lane must stay clear (expert overtake_margin_s)
    lost_s: float = 2.0  # [s] obstacle track unseen this long while waiting: start over
    # a track within queue_gap_m beyond the obstacle slower than this makes a queue (the default: standing_speed's
    # 0.5 m/s); town_long route 6 (session 24): the second car of a standing queue read 0.65 m/s in one frame, the
    # wait saw no queue there and the overtake started into an oncoming car
    queue_speed: float = 0.5  # [m/s]
    queue_resets_wait: bool = False  # a queue seen while waiting starts the wait over (else it only skips a frame)

    def __post_init__(self) -> None:
        for name in ("wait_s", "stop_speed", "standing_speed", "max_gap_m", "lane_m", "queue_gap_m",
                     "offset_m", "ramp_m", "speed", "lost_s", "queue_speed"):
            require(getattr(self, name) > 0, f"overtake.{name}: must be > 0")
        require(self.margin_s >= 0 and self.junction_clear_m >= 0, "overtake: margin_s, junction_clear_m >= 0")


@dataclass(frozen=True)
class ControllerConfig:
    """Everything ``HybridController`` needs."""

    planner: PlannerConfig = field(default_factory=PlannerConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    turn_pid: PIDConfig = field(
        default_factory=lambda: PIDConfig(kp=1.25, ki=0.75, kd=0.3, n=40)
    )  # InterFuser
    speed_pid: PIDConfig = field(
        default_factory=lambda: PIDConfig(kp=5.0, ki=0.5, kd=1.0, n=40)
    )  # InterFuser
    lateral: LateralConfig = field(default_factory=LateralConfig)
    longitudinal: LongitudinalConfig = field(default_factory=LongitudinalConfig)
    traffic: TrafficRuleConfig = field(default_factory=TrafficRuleConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    lidar_check: LidarCheckConfig = field(default_factory=LidarCheckConfig)
    lamp_check: LampCheckConfig = field(default_factory=LampCheckConfig)
    overtake: OvertakeConfig = field(default_factory=OvertakeConfig)


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Plain dict (tuples as lists) for saving the resolved config as YAML."""
    return to_dict(cfg)


def controller_config_from_dict(data: dict[str, Any], source: str = "<dict>") -> ControllerConfig:
    """Build a ControllerConfig from a (possibly partial) nested mapping; missing keys keep defaults.

    A partial sub-mapping (e.g. only ``turn_pid.kp``) is merged over that section's defaults. Errors are
    ``idvs.configio.ConfigError`` (a ValueError) naming the source and the dotted field.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    defaults = config_to_dict(ControllerConfig())
    unknown = sorted(set(data) - set(defaults))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {unknown}; allowed: {sorted(defaults)}")
    merged = {k: ({**defaults[k], **v} if isinstance(v, dict) and isinstance(defaults[k], dict) else v)
              for k, v in data.items()}
    return from_dict(ControllerConfig, {**defaults, **merged}, source)


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Load the controller config from YAML (default ``configs/control/default.yaml``).

    Raises ConfigError (a ValueError) naming the file and the dotted field on an unknown key or a wrong type.
    """
    p = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    data, _ = read_extends(p, lambda name: named_config(name, CONFIG_DIR / "control", "controller config"))
    return controller_config_from_dict(data or {}, source=str(p))


# ------------------------------------------------------------------------------------------ the expert
EXPERT_CONFIG_PATH = CONFIG_DIR / "control" / "expert.yaml"


@dataclass(frozen=True)
class ExpertConfig:
    """The privileged expert's planner (idvs.control.expert_planner); defaults mirror
    ``configs/control/expert.yaml``. All values "ours" (tuned on the town suites)."""

    a_lat: float = 2.0  # [m/s2] curvature speed limit v = sqrt(a_lat / kappa)
    a_dec: float = 2.5  # [m/s2] comfortable deceleration for stop points
    a_acc: float = 2.0  # [m/s2] acceleration used to integrate the waypoints
    horizon_m: int = 60  # [m] path length planned (1 m spacing)
    stop_margin_m: float = 1.0  # front bumper to the stop line when holding
    obstacle_gap_m: float = 3.0  # bumper gap to a stopped obstacle
    overtake_offset_m: float = 3.5  # lateral shift into the oncoming lane (one lane width)
    overtake_ramp_m: float = 11.0  # length of each lateral ramp
    overtake_speed: float = 4.5  # [m/s] assumed mean speed during the manoeuvre
    overtake_margin_s: float = 3.0  # [s] extra time the oncoming lane must stay clear
    rules: JunctionRules = field(default_factory=lambda: EXPERT_RULES)

    def __post_init__(self) -> None:
        require(self.a_lat > 0 and self.a_dec > 0 and self.a_acc > 0, "expert: accelerations must be > 0")
        require(self.horizon_m >= 2, "expert: horizon_m must be >= 2")
        require(self.overtake_ramp_m > 0 and self.overtake_speed > 0, "expert: overtake ramp and speed must be > 0")


# The expert's junction-rule values: it measures the room to stop and the full-stop distance from its front
# bumper less stop_margin_m (the NPCs from their centre), and leaves larger gaps than the NPCs.
EXPERT_RULES = JunctionRules(lookahead_m=45.0, comfort_dec=3.5, yellow_margin_m=0.5, left_gap_base_m=14.0,
                             left_gap_per_mps=5.5, priority_base_m=12.0, priority_per_mps=5.0, full_stop_m=2.5,
                             full_stop_speed=0.05)


def load_expert_config(path: str | Path | None = None) -> ExpertConfig:
    """The expert's config from YAML (default ``configs/control/expert.yaml``); errors are ConfigError."""
    return load(ExpertConfig, Path(path) if path is not None else EXPERT_CONFIG_PATH)

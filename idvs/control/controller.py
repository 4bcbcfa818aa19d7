"""The hybrid controller (§3.5, §3.7, App. B): PID proposal from the waypoints, then the safety override.

Per step: detections -> tracker -> lateral PID on the heading error to the aim point -> nominal speed from
waypoint spacing and curvature -> collision check (App. B speed, emergency brake) and traffic rules ->
longitudinal PID -> the safety layer overrides the PID's output, never the other way round.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from idvs.control.config import ControllerConfig, LateralConfig
from idvs.control.lamp_check import LampReading, read_lamp
from idvs.control.lidar_check import LidarCheckReport, check_detections, unexplained_obstacles
from idvs.control.overtake import Overtaker
from idvs.control.perception import (
    OBJ_HEADING,
    OBJ_LENGTH,
    OBJ_PROB,
    OBJ_WIDTH,
    OBJ_X,
    OBJ_Y,
    Perception,
    density_to_objects,
)
from idvs.control.pid import PIDController
from idvs.control.planner import Command, RouteOffset, ego_to_world, from_reference, to_reference, world_to_ego
from idvs.control.safety import (
    CollisionResult,
    PlannedPath,
    SafetyRule,
    TrafficDecision,
    TrafficRules,
    collision_check,
    junction_scene,
)
from idvs.control.tracker import Tracker, TrackSet
from idvs.sim.types import Control, EgoState

INTENT_WAYPOINT = 4  # waypoint index whose distance from the plan line is the model's intent (2.5 s at 2 Hz)


def heading_error(aim_xy: np.ndarray) -> float:
    """theta_e = atan2(y, x) of the ego-frame aim point [rad], CCW positive (left)."""
    x, y = aim_xy.tolist()
    return math.atan2(y, x)


def steer_error(theta_e: float) -> float:
    """PID input in CARLA's steer sign (+ = right), InterFuser's normalisation: e = -deg(theta_e) / 90."""
    return -math.degrees(theta_e) / 90.0


def stanley_heading(route: RouteOffset, speed: float, lat: LateralConfig, aim_distance: float = 0.0) -> float:
    """Heading to steer by towards the plan's reference curve (Stanley with a curvature feed-forward):
    theta = kappa l / 2 - psi - atan(k e / (v + v_soft)) [rad], where kappa l / 2 is the angle, from the
    tangent, of the point an arc length l = `aim_distance` ahead on the reference (0 on a straight)."""
    return (route.curvature * aim_distance / 2.0 - route.heading_error
            - math.atan(lat.route_gain * route.cross_track / (speed + lat.route_soft_speed)))


def plan_waypoints(route: RouteOffset, length: float, step: float = 1.0) -> np.ndarray:
    """(K, 2) ego-frame points every `step` m of arc length on the plan's reference ahead of the ego: the arc
    of curvature ``route.curvature`` tangent to the reference at the ego's foot point (``from_reference``),
    up to `length` or a quarter turn, whichever is shorter (``planned_path`` extends it straight)."""
    k = route.curvature
    s_max = length if abs(k) < 1e-6 else min(length, 0.5 * math.pi / abs(k))
    s = np.arange(step, s_max + 1e-9, step) if s_max >= step else np.array([s_max])
    if abs(k) < 1e-6:
        a, l = s, np.zeros_like(s)
    else:
        a, l = np.sin(k * s) / k, (1.0 - np.cos(k * s)) / k
    return from_reference(a, l, route)


def _ramp(x: float, lo: float, hi: float) -> float:
    return min(1.0, max(0.0, (x - lo) / (hi - lo)))


def _off_reference(route: RouteOffset, xy: np.ndarray) -> np.ndarray:
    """Lateral offset [m] from the reference of ego-frame points (K, 2), by the tangent line at the ego."""
    return to_reference(xy, route)[1]


def lane_obstacle_ahead(lat: LateralConfig, route: RouteOffset | None, tracks: TrackSet, ego: EgoState) -> bool:
    """Whether a standing track (speed < ``route_overtake_speed``) lies on the reference within
    ``route_overtake_range_m`` ahead (|offset| < ``route_overtake_lane_m``): something the waypoints may steer
    around."""
    if route is None or len(tracks) == 0:
        return False
    xy = world_to_ego(tracks.xy, ego.x, ego.y, ego.yaw)
    standing = np.hypot(tracks.v[:, 0], tracks.v[:, 1]) < lat.route_overtake_speed
    on = (xy[:, 0] > 0) & (xy[:, 0] < lat.route_overtake_range_m) \
        & (np.abs(_off_reference(route, xy)) < lat.route_overtake_lane_m)
    return bool(np.any(standing & on))


def route_keeping_weight(lat: LateralConfig, route: RouteOffset | None, waypoints: np.ndarray,
                         obstacle_ahead: bool = True) -> float:
    """Weight in [0, 1] of the route law (``LateralConfig``): 0 without a usable reference, beyond
    ``route_max_m`` off it, or while an obstacle stands in the lane ahead (``lane_obstacle_ahead``) and the
    waypoint 2.5 s ahead leaves the reference by more than ``route_intent_m`` (``route.probe_cross_track`` when
    measured, else that waypoint against the tangent line at the ego): an overtake the model means -- unless a
    junction node of the plan is nearer than ``route_intent_junction_m``; else the larger of the cross-track and
    heading-error ramps."""
    return route_keeping_gate(lat, route, waypoints, obstacle_ahead)[0]


def route_keeping_gate(lat: LateralConfig, route: RouteOffset | None, waypoints: np.ndarray,
                       obstacle_ahead: bool = True) -> tuple[float, str]:
    """``route_keeping_weight`` and what set it: "no_reference" (none, or not usable there), "cap" (beyond
    ``route_max_m``), "intent" (the overtake the model means), "ramp" (the cross-track / heading ramps)."""
    if route is None or not route.usable:
        return 0.0, "no_reference"
    if abs(route.cross_track) > lat.route_max_m:
        return 0.0, "cap"
    off = route.probe_cross_track
    if off is None:
        off = float(_off_reference(route, waypoints[min(INTENT_WAYPOINT, len(waypoints) - 1)][None])[0])
    if obstacle_ahead and abs(off) > lat.route_intent_m and route.junction_ahead_m >= lat.route_intent_junction_m:
        return 0.0, "intent"
    return max(_ramp(abs(route.cross_track), lat.route_deadband_m, lat.route_full_m),
               _ramp(abs(route.heading_error), lat.route_deadband_rad, lat.route_full_rad)), "ramp"


def waypoint_speed(waypoints: np.ndarray, dt: float) -> float:
    """Nominal speed from the waypoint spacing, v = ||w_1 - w_0|| / dt (TransFuser/InterFuser, dt = 0.5 s)."""
    return math.hypot(*(waypoints[1] - waypoints[0])) / dt


def curvature_speed(path: PlannedPath, span: float, chord: float, max_lateral_accel: float) -> float:
    """Curvature speed limit v_curve = sqrt(a_lat / kappa_max) (inf on a straight path).

    kappa is the heading change per metre between path tangents ``chord`` metres apart,
    kappa = |atan2(t_i x t_j, t_i . t_j)| / chord, maximised over the first ``span`` metres (at least
    two chords) of the path.
    """
    step = float(path.s[1] - path.s[0])
    stride = max(1, round(chord / step))
    n = int(max(span, 2 * chord) / step) + 1
    idx = np.arange(0, min(n, len(path.s)), stride)  # samples chord apart
    if len(idx) < 2:
        return math.inf
    pc = path.pieces
    tz = pc.direction[np.searchsorted(pc.stop, idx, side="right")]  # their unit tangents, complex
    r = tz[1:] * tz[:-1].conj()  # (t_i . t_j) + i (t_i x t_j)
    kappa = float(np.abs(np.arctan2(r.imag, r.real)).max()) / (stride * step)
    return math.sqrt(max_lateral_accel / kappa) if kappa > 1e-9 else math.inf


def with_standing(tracks: TrackSet, boxes: np.ndarray, ego: EgoState) -> TrackSet:
    """`tracks` plus ego-frame boxes (OBJ_* columns) as standing tracks (ids -1, -2, ...): what the collision
    checks see."""
    if len(boxes) == 0:
        return tracks
    n = len(boxes)
    xy = ego_to_world(boxes[:, [OBJ_X, OBJ_Y]], ego.x, ego.y, ego.yaw)
    return TrackSet(np.concatenate([tracks.ids, -1 - np.arange(n)]), np.concatenate([tracks.xy, xy]),
                    np.concatenate([tracks.v, np.zeros((n, 2))]),
                    np.concatenate([tracks.heading, ego.yaw + boxes[:, OBJ_HEADING]]),
                    np.concatenate([tracks.length, boxes[:, OBJ_LENGTH]]),
                    np.concatenate([tracks.width, boxes[:, OBJ_WIDTH]]),
                    np.concatenate([tracks.confidence, boxes[:, OBJ_PROB]]),
                    np.concatenate([tracks.misses, np.zeros(n, np.int64)]))


@dataclass(frozen=True)
class ControllerDebug:
    """What a visualiser needs from one step. Ego frame unless noted.

    ``occupancy`` (the (T, H, W) grid of the predicted boxes) is rasterised only when first read: the
    collision check itself is analytic (``idvs.control.safety.corridor_clearance``).
    """

    overtake: str  # the perception overtake's phase: "" (none), "wait", "drive" (idvs.control.overtake)
    route_weight: float  # weight of the route-keeping law in the steering heading (0: waypoints alone)
    lidar_check: LidarCheckReport | None  # what the LiDAR check did to the detections (None: not run)
    target_ego: np.ndarray  # (2,) [m] route target given to step()
    command: Command
    aim_ego: np.ndarray  # (2,) [m] aim point the steering PID tracked
    heading_error: float  # [rad] CCW positive (left)
    v_waypoints: float  # [m/s] nominal speed from waypoint spacing
    v_curve: float  # [m/s] curvature limit (inf on a straight path)
    v_safe: float  # [m/s] App. B desired speed (0 under emergency brake)
    desired_speed: float  # [m/s] what the speed PID tracked
    horizons: tuple[float, ...]  # [s]
    dist: np.ndarray  # (T,) [m] raw bumper-to-obstacle distances along the path
    d: np.ndarray  # (T,) [m] d_t = max(0, dist - buffer)
    d_safe: float  # [m] min_t d_t
    rule: SafetyRule  # the rule that set the longitudinal command
    traffic: TrafficDecision
    tracks: TrackSet  # world frame
    n_detections: int
    grid_extent: tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max) [m]
    grid_resolution: float  # [m]
    pid_throttle: float  # the PID's proposal before the override
    pid_brake: bool
    collision: CollisionResult  # the collision check's intermediate results (boxes, path, lazy grid)
    path_source: str = "waypoints"  # the path checked and steered: "waypoints" or "plan" (lateral.plan_path)
    unexplained: int = 0  # standing obstacles from LiDAR returns no box explains (lidar_check.unexplained_range_m)
    lamp: LampReading | None = None  # the focus view's lamp colours (lamp_check; None: not run)
    route_gate: str = "off"  # what set route_weight (route_keeping_gate; "off": no route keeping or an overtake,
    #                          "plan_path": the plan's path steered, full weight)
    junction_ahead_m: float = math.inf  # [m] the plan's next junction node (RouteOffset; inf: none, no route)

    @property
    def occupancy(self) -> np.ndarray:
        """(T, H, W) bool, see idvs.control.safety for the cell convention; rasterised on first access."""
        return self.collision.grid

    @property
    def path_xy(self) -> np.ndarray:
        """(M, 2) [m] swept planned path samples."""
        return self.collision.path.xy

    @property
    def grid_shape(self) -> tuple[int, ...]:
        return (len(self.horizons), *self.collision.config.grid_shape)


class HybridController:
    """Waypoints + traffic state + density map -> Control (steer +1 = right, CARLA convention)."""

    def __init__(self, config: ControllerConfig, eager_occupancy: bool = False) -> None:
        """``eager_occupancy``: rasterise ``ControllerDebug.occupancy`` inside ``step`` (otherwise on
        first access; the grid is for debugging and visualisation only)."""
        self.config = config
        self.eager_occupancy = eager_occupancy
        t, s = config.turn_pid, config.speed_pid
        self.turn_pid = PIDController(t.kp, t.ki, t.kd, t.n)
        self.speed_pid = PIDController(s.kp, s.ki, s.kd, s.n)
        self.tracker = Tracker(config.tracker)
        self.rules = TrafficRules(config.traffic)
        self.overtaker = Overtaker(config.overtake)

    def reset(self) -> None:
        """Back to the freshly constructed state (start of a route)."""
        self.turn_pid.reset()
        self.speed_pid.reset()
        self.tracker.reset()
        self.rules.reset()
        self.overtaker.reset()

    def step(
        self,
        perception: Perception,
        ego: EgoState,
        route_target_ego_xy: np.ndarray | tuple[float, float],
        command: Command | int,
        route: RouteOffset | None = None,
        lidar: np.ndarray | None = None,
        focus: np.ndarray | None = None,
        focus_exposure: float | None = None,
    ) -> tuple[Control, ControllerDebug]:
        """One 20 Hz control step. ``route``: the ego against the sparse plan (``RouteLine.offset``), used
        only with ``lateral.route_keeping``; ``lidar``: the sweep's (N, >=3) ego-frame points, used only with
        ``lidar_check.enabled`` (idvs.control.lidar_check); ``focus``: the (H, W, 3) uint8 focus view, used only
        with ``lamp_check.enabled`` (idvs.control.lamp_check), ``focus_exposure`` its camera's exposure [s x gain]
        (``lamp_check.dusk_exposure_min``; None: unknown)."""
        cfg = self.config
        if not isinstance(perception, Perception):
            raise ValueError(f"perception must be a Perception, got {type(perception).__name__}")
        if not isinstance(ego, EgoState):
            raise ValueError(f"ego must be an EgoState, got {type(ego).__name__}")
        speed = ego.speed
        if not (
            math.isfinite(ego.x) and math.isfinite(ego.y) and math.isfinite(ego.yaw)
            and math.isfinite(speed) and math.isfinite(ego.t) and speed >= 0
        ):
            raise ValueError(f"ego state must be finite with speed >= 0, got {ego}")
        target = np.asarray(route_target_ego_xy, dtype=np.float64)
        if target.shape != (2,):
            raise ValueError(f"route_target_ego_xy must be a finite (2,) point, got {route_target_ego_xy!r}")
        tx, ty = target.tolist()
        if not (math.isfinite(tx) and math.isfinite(ty)):
            raise ValueError(f"route_target_ego_xy must be a finite (2,) point, got {route_target_ego_xy!r}")
        try:
            command = Command(int(command))
        except ValueError as e:
            raise ValueError(f"command must be a Command (1..6), got {command!r}") from e
        speed = float(speed)

        detections = density_to_objects(perception.density, cfg.tracker.detect_threshold)
        lidar_report = None
        unexplained = np.zeros((0, 7))
        if cfg.lidar_check.enabled and lidar is not None:
            detections, lidar_report = check_detections(detections, lidar, cfg.lidar_check)
            unexplained = unexplained_obstacles(detections, lidar, cfg.lidar_check)
        tracks = self.tracker.update(detections, ego.x, ego.y, ego.yaw, ego.t)
        checked = with_standing(tracks, unexplained, ego)  # what the collision checks sweep

        # Lateral: InterFuser's aim point between the first two waypoints (an overtake's path replaces them).
        wp = perception.waypoints.astype(np.float64)  # (L, 2)
        overtake = None
        if cfg.overtake.enabled:
            overtake = self.overtaker.step(tracks, ego, route, perception.p_red_or_yellow,
                                           math.inf if route is None else route.junction_ahead_m)
            if overtake is not None:
                wp = overtake
        (x0, y0), (x1, y1) = wp[:2].tolist()
        ax, ay = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        lat = cfg.lateral
        if math.hypot(ax, ay) < lat.aim_min_distance:
            if lat.aim_fallback == "target":
                if math.hypot(tx, ty) > 0:
                    ax, ay = tx, ty
            else:
                far = np.flatnonzero(np.hypot(wp[:, 0], wp[:, 1]) >= lat.aim_min_distance)
                ax, ay = wp[far[-1]].tolist() if len(far) else (1.0, 0.0)
        theta = math.atan2(ay, ax)  # heading_error
        route_w, route_gate = route_keeping_gate(lat, route, wp, lane_obstacle_ahead(lat, route, tracks, ego)) \
            if lat.route_keeping and overtake is None else (0.0, "off")

        # Safety: collision check (App. B) along the waypoints -- or the plan's path where it is clear and theirs
        # is not (lateral.plan_path) -- and traffic rules (§3.7).
        col: CollisionResult = collision_check(checked, ego.x, ego.y, ego.yaw, speed, wp, cfg.collision)
        path_source = "waypoints"
        if (lat.plan_path and lat.route_keeping and overtake is None and route is not None and route.usable
                and abs(route.cross_track) <= lat.route_max_m and col.v_cmd < cfg.collision.v_max):
            col_plan = collision_check(checked, ego.x, ego.y, ego.yaw, speed,
                                       plan_waypoints(route, cfg.collision.path_length), cfg.collision)
            if not col_plan.emergency and col_plan.d_safe >= col.d_safe + lat.plan_path_gain_m:
                col, path_source, route_w, route_gate = col_plan, "plan", 1.0, "plan_path"
        if route_w > 0.0:
            theta = (1.0 - route_w) * theta + route_w * stanley_heading(route, speed, lat, math.hypot(ax, ay))
        e_steer = steer_error(theta) if speed >= cfg.lateral.min_speed else 0.0
        steer = min(1.0, max(-1.0, self.turn_pid.step(e_steer)))
        if self.eager_occupancy:
            _ = col.grid
        tr = cfg.traffic
        scene = junction_scene(tracks, ego.x, ego.y, ego.yaw, tr) \
            if tr.cross_clear_steps > 0 or tr.green_evidence_steps > 0 or (tr.crossover_clear_steps or 0) > 0 else None
        lamp = read_lamp(focus, cfg.lamp_check, focus_exposure) if cfg.lamp_check.enabled and focus is not None \
            else None
        traffic = self.rules.step(
            perception.p_red_or_yellow, perception.junction, perception.stop_sign, speed, scene,
            lamp_green=lamp is not None and lamp.green_lit, lamp_red=lamp is not None and lamp.red_lit,
            line_m=math.inf if route is None else route.junction_ahead_m - cfg.collision.ego_length / 2.0,
        )

        # Longitudinal proposal.
        lon = cfg.longitudinal
        v_wp = math.hypot(x1 - x0, y1 - y0) / lon.waypoint_dt  # waypoint_speed
        v_curve = curvature_speed(
            col.path, col.path.waypoint_length, lon.curvature_chord, lon.max_lateral_accel
        )
        if traffic.rule is SafetyRule.FORCED_CROSSOVER:  # clear the junction even if the waypoints stall
            floor = tr.lamp_crossover_speed if traffic.lamp_crossing and tr.lamp_crossover_speed is not None \
                else tr.forced_crossover_speed
            v_wp = max(v_wp, floor)
        v_nominal = min(v_wp, v_curve, cfg.collision.v_max)
        if overtake is not None:
            v_nominal = min(v_nominal, cfg.overtake.speed)
        force_brake = col.emergency or traffic.stop
        desired = 0.0 if force_brake else min(v_nominal, col.v_cmd)

        delta = min(lon.clip_delta, max(0.0, desired - speed))
        pid_throttle = min(lon.max_throttle, max(0.0, self.speed_pid.step(delta)))
        pid_brake = desired < lon.brake_speed or speed > lon.brake_ratio * desired
        throttle = 0.0 if pid_brake else pid_throttle
        brake = 1.0 if pid_brake else 0.0
        if force_brake:  # the safety layer overrides the PID
            throttle, brake = 0.0, 1.0

        if col.emergency:
            rule = SafetyRule.EMERGENCY_BRAKE
        elif traffic.stop:
            rule = traffic.rule
        elif col.v_cmd < v_nominal:
            rule = SafetyRule.COLLISION_SLOWDOWN
        else:
            rule = traffic.rule  # FORCED_CROSSOVER or NONE

        c = cfg.collision
        debug = ControllerDebug(
            overtake=self.overtaker.phase,
            route_weight=route_w,
            lidar_check=lidar_report,
            target_ego=target,
            command=command,
            aim_ego=np.array([ax, ay]),
            heading_error=theta,
            v_waypoints=v_wp,
            v_curve=v_curve,
            v_safe=col.v_cmd,
            desired_speed=desired,
            horizons=c.horizons,
            dist=col.dist,
            d=col.d,
            d_safe=col.d_safe,
            rule=rule,
            traffic=traffic,
            tracks=tracks,
            n_detections=len(detections),
            grid_extent=(c.grid_x_min, c.grid_x_max, -c.grid_y_half, c.grid_y_half),
            grid_resolution=c.grid_resolution,
            pid_throttle=pid_throttle,
            pid_brake=bool(pid_brake),
            collision=col,
            path_source=path_source,
            route_gate=route_gate,
            junction_ahead_m=math.inf if route is None else float(route.junction_ahead_m),
            unexplained=len(unexplained),
            lamp=lamp,
        )
        return Control(steer=steer, throttle=throttle, brake=brake), debug

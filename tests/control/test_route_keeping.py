"""Route keeping and the near-aim fallback (LateralConfig, ours): the ego measured against the sparse plan's
polyline (RouteLine), the Stanley blend's weight and heading by hand, and a learned-style drift that the
waypoints alone never correct but the blend does."""

import math
from dataclasses import replace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import ControllerConfig, LateralConfig, controller_config_from_dict
from idvs.control.controller import (
    HybridController,
    lane_obstacle_ahead,
    route_keeping_gate,
    route_keeping_weight,
    stanley_heading,
)
from idvs.control.perception import Perception, objects_to_density
from idvs.control.planner import Command, RouteLine, RouteOffset, node_curvatures
from idvs.control.tracker import TrackSet
from idvs.sim.types import EgoState, RoadOption

LF, LCL = int(RoadOption.LANEFOLLOW), int(RoadOption.CHANGELANELEFT)


def _straight_plan(n=8, spacing=10.0):
    pts = np.stack([np.arange(n) * spacing, np.zeros(n)], 1)
    return pts, np.full(n, LF)


def _perception(wp):
    return Perception(np.asarray(wp, np.float32), np.array([0, 0, 0, 1], np.float32), 0.0, 0.0,
                      objects_to_density(np.zeros((0, 7))))


def test_route_line_cross_track_and_heading_by_hand():
    line = RouteLine(*_straight_plan())
    off = line.offset(15.0, 1.2, math.radians(6.0))  # 1.2 m left of the x axis, pointing 6 deg left
    assert off.cross_track == pytest.approx(1.2) and off.heading_error == pytest.approx(math.radians(6.0))
    assert off.usable and line.segment == 1
    right = line.offset(25.0, -0.5, -0.1)
    assert right.cross_track == pytest.approx(-0.5) and right.heading_error == pytest.approx(-0.1)
    assert line.segment == 2


def test_route_line_rotated_plan():
    yaw = math.radians(30.0)
    u = np.array([math.cos(yaw), math.sin(yaw)])
    pts = np.arange(5)[:, None] * 10.0 * u
    line = RouteLine(pts, np.full(5, LF))
    left = np.array([-u[1], u[0]])
    p = 12.0 * u + 0.7 * left
    off = line.offset(p[0], p[1], yaw - 0.05)
    assert off.cross_track == pytest.approx(0.7) and off.heading_error == pytest.approx(-0.05)


def test_route_line_not_usable_at_bends_turns_and_lane_changes():
    pts = np.array([[0, 0], [10, 0], [20, 0], [27, 7], [27, 17]], float)  # a corner after 20 m
    line = RouteLine(pts, np.full(5, LF))
    assert line.offset(5.0, 0.0, 0.0).usable
    bend = line.offset(18.0, 0.0, 0.0)
    assert not bend.usable and bend.reason == "plan bends"
    turn = RouteLine(*_straight_plan())
    cmds = np.full(8, int(RoadOption.LEFT))
    assert RouteLine(turn._p, cmds).offset(5.0, 0.0, 0.0).reason == "command LEFT"
    pts, cmds = _straight_plan()
    cmds[5] = LCL  # a lane-change point 50 m ahead
    lc = RouteLine(pts, cmds, lane_change_m=40.0)
    assert lc.offset(5.0, 0.0, 0.0).usable  # 45 m away
    assert lc.offset(15.0, 0.0, 0.0).reason == "lane change near"


def test_route_line_with_turns_keeps_a_reference_through_junction_turns():
    """``turns=True``: a junction turn (commands LEFT / RIGHT at the corner) is a reference, its bends
    included; a corner the plan takes under LANEFOLLOW, a lane change and VOID still are not."""
    pts = np.array([[0, 0], [10, 0], [20, 0], [27, 7], [27, 17], [27, 27]], float)
    cmds = np.array([LF, LF, int(RoadOption.LEFT), int(RoadOption.LEFT), LF, LF])
    assert RouteLine(pts, cmds).offset(18.0, 0.0, 0.0).reason == "plan bends"
    line = RouteLine(pts, cmds, turns=True)
    for x, y in ((5.0, 0.0), (18.0, 0.0), (24.0, 3.5), (27.0, 12.0)):
        off = line.offset(x, y, math.atan2(7.0, 7.0) if 20 < x < 27 else (0.0 if x < 20 else math.pi / 2))
        assert off.usable, (x, y, off.reason)
    corner = RouteLine(pts, np.full(6, LF), turns=True)  # the same bend without a turn command
    assert corner.offset(18.0, 0.0, 0.0).reason == "plan bends"
    pts2, cmds2 = _straight_plan()
    cmds2[:] = LCL
    assert RouteLine(pts2, cmds2, turns=True).offset(5.0, 0.0, 0.0).reason == "command CHANGELANELEFT"


def test_route_line_with_straight_bends_keeps_a_reference_round_a_roundabout():
    """``straight_bends=True``: a STRAIGHT junction pass whose plan nodes bend (a roundabout's ring, 10 m points on
    a 16 m radius: 0.63 rad each) is a reference; without it (or with ``turns`` alone) the bends are not, and a
    LANEFOLLOW corner never is."""
    R, n = 16.0, 6
    phi = np.arange(n) * 10.0 / R
    pts = np.concatenate([[[-20.0, 0.0], [-10.0, 0.0]], np.stack([R * np.sin(phi), R - R * np.cos(phi)], 1)[:]])
    pts = pts[np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6]]
    cmds = np.full(len(pts), int(RoadOption.STRAIGHT))
    cmds[:2] = LF
    probe = (R * math.sin(2.5 * 10 / R), R - R * math.cos(2.5 * 10 / R), 2.5 * 10 / R)  # on the ring, tangent heading
    assert RouteLine(pts, cmds, turns=True).offset(*probe).reason == "plan bends"
    ring = RouteLine(pts, cmds, turns=True, straight_bends=True).offset(*probe)
    assert ring.usable and ring.cross_track == pytest.approx(0.0, abs=0.05)
    assert ring.curvature == pytest.approx(1.0 / R, rel=0.05)
    assert RouteLine(pts, np.full(len(pts), LF), straight_bends=True).offset(*probe).reason == "plan bends"


def test_route_line_arc_reference_on_a_bend():
    """Plan points every 10 m on a 30 m radius left bend: the reference is the arc, not the chords (which
    cut inside by the sagitta 10^2 / (8 * 30) = 0.42 m); the tangent and curvature are the circle's."""
    R, n = 30.0, 8
    phi = np.arange(n) * 10.0 / R  # arc angle of each point (centre at (0, R), start at the origin heading +x)
    pts = np.stack([R * np.sin(phi), R - R * np.cos(phi)], 1)
    line = RouteLine(pts, np.full(n, LF))
    mid = 2.5 * 10.0 / R  # half-way between plan points 2 and 3, on the arc
    on_arc = np.array([R * math.sin(mid), R - R * math.cos(mid)])
    off = line.offset(*on_arc, mid)
    (ux, uy), (rx, ry) = (pts[3] - pts[2]) / np.linalg.norm(pts[3] - pts[2]), on_arc - pts[2]
    assert ux * ry - uy * rx == pytest.approx(-R * (1 - math.cos(5.0 / R)), abs=1e-6)  # the chord is 0.42 m left
    assert off.cross_track == pytest.approx(0.0, abs=1e-3) and off.heading_error == pytest.approx(0.0, abs=1e-3)
    assert off.curvature == pytest.approx(1.0 / R, rel=1e-3) and off.usable
    inside = on_arc + 0.5 * np.array([-math.sin(mid), math.cos(mid)])  # 0.5 m towards the centre = left
    assert line.offset(*inside, mid + 0.1).cross_track == pytest.approx(0.5, abs=1e-3)
    assert line.offset(*inside, mid + 0.1).heading_error == pytest.approx(0.1, abs=1e-3)
    # the probe: a point 10 m further along the arc, given in the ego frame, lies on the reference
    ahead = np.array([R * math.sin(mid + 10.0 / R), R - R * math.cos(mid + 10.0 / R)]) - on_arc
    c, s = math.cos(mid), math.sin(mid)
    probe = np.array([c * ahead[0] + s * ahead[1], -s * ahead[0] + c * ahead[1]])
    assert line.offset(*on_arc, mid, probe).probe_cross_track == pytest.approx(0.0, abs=1e-3)
    # on the arc with zero error the route law steers the chord angle of the aim point: kappa l / 2
    lat = LateralConfig()
    assert stanley_heading(off, 5.0, lat, aim_distance=4.0) == pytest.approx(4.0 / (2 * R), abs=1e-4)


def test_node_curvatures_by_hand():
    pts = np.array([[0, 0], [10, 0], [20, 0], [30, 10]], float)
    k = node_curvatures(pts)
    # the circle through (10,0), (20,0), (30,10): 2 * (10*10 - 0*10) / (10 * sqrt(200) * sqrt(500))
    assert k[0] == 0 and k[1] == 0 and k[3] == 0
    assert k[2] == pytest.approx(200.0 / (10.0 * math.sqrt(200.0) * math.sqrt(500.0)))
    assert node_curvatures(pts * [1, -1])[2] == pytest.approx(-k[2])  # mirrored: a right turn


def test_route_line_tracks_forward_only():
    # the route comes back 1 m beside its start: the ego at the start is matched to the start, not the return
    pts = np.array([[0, 0], [10, 0], [20, 0], [20, 10], [10, 10], [10, 1], [0, 1]], float)
    line = RouteLine(pts, np.full(len(pts), LF))
    assert line.offset(5.0, 0.4, 0.0).cross_track == pytest.approx(0.4)
    assert line.segment == 0


def test_route_line_bad_input():
    with pytest.raises(ValueError, match="finite"):
        RouteLine(np.zeros((1, 2)), [LF])
    with pytest.raises(ValueError, match="commands"):
        RouteLine(np.zeros((3, 2)) + np.arange(3)[:, None], [LF])


def test_weight_and_stanley_by_hand():
    lat = replace(LateralConfig(), route_keeping=True)
    wp = np.stack([np.arange(1, 11) * 2.0, np.zeros(10)], 1)
    centred = RouteOffset(0.1, 0.01, True)
    assert route_keeping_weight(lat, centred, wp) == 0.0  # inside both dead bands
    half = RouteOffset(0.55, 0.0, True)  # (0.55 - 0.3) / (0.8 - 0.3)
    assert route_keeping_weight(lat, half, wp) == pytest.approx(0.5)
    yawed = RouteOffset(0.0, 0.10, True)  # (0.10 - 0.05) / (0.15 - 0.05)
    assert route_keeping_weight(lat, yawed, wp) == pytest.approx(0.5)
    assert route_keeping_weight(lat, RouteOffset(1.0, 0.0, False, "plan bends"), wp) == 0.0
    assert route_keeping_weight(lat, None, wp) == 0.0
    overtake = np.stack([np.arange(1, 11) * 2.0, np.linspace(0.5, 3.5, 10)], 1)  # wp[4] 1.83 m left + 0.55
    assert route_keeping_weight(lat, half, overtake) == 0.0
    assert route_keeping_weight(lat, half, overtake, obstacle_ahead=False) == pytest.approx(0.5)  # a drift
    capped = replace(lat, route_max_m=2.0)  # 11 m off after a missed junction turn: no pull back across kerbs
    assert route_keeping_weight(capped, RouteOffset(-11.0, 0.3, True), wp) == 0.0
    assert route_keeping_weight(capped, RouteOffset(-1.0, 0.0, True), wp) == 1.0
    # a measured probe (the waypoint against the curved reference) replaces the tangent-line estimate
    on_bend = RouteOffset(0.55, 0.0, True, probe_cross_track=0.3)
    assert route_keeping_weight(lat, on_bend, overtake) == pytest.approx(0.5)
    assert route_keeping_weight(lat, replace(on_bend, probe_cross_track=-2.5), wp) == 0.0
    # what set the weight (route_keeping_gate; ControllerDebug.route_gate, paper_repro.moment)
    assert route_keeping_gate(lat, None, wp)[1] == "no_reference"
    assert route_keeping_gate(lat, RouteOffset(1.0, 0.0, False, "plan bends"), wp)[1] == "no_reference"
    assert route_keeping_gate(capped, RouteOffset(-11.0, 0.3, True), wp) == (0.0, "cap")
    assert route_keeping_gate(lat, half, overtake) == (0.0, "intent")
    assert route_keeping_gate(lat, half, wp) == (pytest.approx(0.5), "ramp")
    # no overtake the model means this close before a junction node: the waypoints missed a bend (seed 7001)
    near_junction = replace(lat, route_intent_junction_m=30.0)
    assert route_keeping_gate(near_junction, replace(half, junction_ahead_m=29.0), overtake) == (
        pytest.approx(0.5), "ramp")
    assert route_keeping_gate(near_junction, replace(half, junction_ahead_m=0.0), overtake)[1] == "ramp"  # inside
    assert route_keeping_gate(near_junction, replace(half, junction_ahead_m=31.0), overtake) == (0.0, "intent")
    assert route_keeping_gate(near_junction, half, overtake) == (0.0, "intent")  # no junction ahead (inf)
    # theta = -psi - atan(k e / (v + v_soft)) = -0.1 - atan(1.0 / 5.0)
    assert stanley_heading(RouteOffset(1.0, 0.1, True), 4.0, lat) == pytest.approx(-0.1 - math.atan(0.2))


def _drift(route_keeping: bool) -> float:
    """Kinematic ego on a straight plan whose 'model' waypoints always lean 0.1 m left per 3 m (a biased
    learned model): the final cross-track error after 20 s at 4 m/s."""
    cfg = controller_config_from_dict({"lateral": {"route_keeping": route_keeping}})
    ctrl = HybridController(cfg)
    line = RouteLine(*_straight_plan(n=12))
    x, y, yaw, v, L, dt = 0.0, 0.0, 0.0, 4.0, 2.5, 0.05
    s = np.arange(1, 11) * 2.0
    wp = np.stack([s, 0.1 * s / 3.0], 1)
    for k in range(400):
        ego = EgoState(x=x, y=y, yaw=yaw, speed=v, steer_angle=0.0, t=k * dt)
        off = line.offset(x, y, yaw) if route_keeping else None
        c, _ = ctrl.step(_perception(wp), ego, (40.0, 0.0), Command.LANEFOLLOW, off)
        delta = -c.steer * math.radians(30.0)  # CARLA steer + = right
        yaw += v / L * math.tan(delta) * dt
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
    return y


def test_route_keeping_bounds_a_biased_model_drift():
    free, kept = _drift(False), _drift(True)
    assert free > 3.0  # the waypoints alone walk the car off its lane
    assert abs(kept) < 0.8  # the blend holds it near the ramp's full-authority band


def test_far_waypoint_fallback_replaces_a_too_near_aim():
    crawl = np.stack([np.linspace(0.05, 3.0, 10), np.linspace(0.0, 0.3, 10)], 1)  # aim (wp0+wp1)/2 < 0.5 m
    target = (40.0, 14.0)  # round the next corner
    for fallback, want in (("target", target), ("far_waypoint", tuple(crawl[-1]))):
        cfg = controller_config_from_dict({"lateral": {"aim_fallback": fallback}})
        _, dbg = HybridController(cfg).step(_perception(crawl), EgoState(0, 0, 0, 0.5, 0, 0), target,
                                            Command.LANEFOLLOW)
        assert tuple(dbg.aim_ego) == pytest.approx(want, abs=1e-5)
    standing = np.zeros((10, 2))
    cfg = controller_config_from_dict({"lateral": {"aim_fallback": "far_waypoint"}})
    _, dbg = HybridController(cfg).step(_perception(standing), EgoState(0, 0, 0, 0.0, 0, 0), target,
                                        Command.LANEFOLLOW)
    assert tuple(dbg.aim_ego) == (1.0, 0.0) and dbg.heading_error == 0.0


def test_bad_lateral_config():
    with pytest.raises(ConfigError, match="aim_fallback"):
        controller_config_from_dict({"lateral": {"aim_fallback": "nowhere"}})
    with pytest.raises(ConfigError, match="dead bands"):
        controller_config_from_dict({"lateral": {"route_deadband_m": 1.0, "route_full_m": 0.5}})
    assert ControllerConfig().lateral.route_keeping is False  # the expert's default


def test_lane_obstacle_ahead_only_for_standing_tracks_in_the_lane():
    lat = LateralConfig()
    ego = EgoState(x=100.0, y=50.0, yaw=math.pi / 2, speed=5.0, steer_angle=0.0, t=0.0)  # heading +y
    route = RouteOffset(0.0, 0.0, True)

    def tracks(xy, v):
        n = len(xy)
        return TrackSet(np.arange(n), np.asarray(xy, float).reshape(n, 2), np.asarray(v, float).reshape(n, 2),
                        np.zeros(n), np.full(n, 4.5), np.full(n, 1.8), np.ones(n), np.zeros(n, np.int64))

    assert lane_obstacle_ahead(lat, route, tracks([[100.0, 70.0]], [[0.0, 0.2]]), ego)  # parked 20 m ahead
    assert not lane_obstacle_ahead(lat, route, tracks([[100.0, 70.0]], [[0.0, 6.0]]), ego)  # moving
    assert not lane_obstacle_ahead(lat, route, tracks([[96.5, 70.0]], [[0.0, 0.0]]), ego)  # oncoming lane, 3.5 m
    assert not lane_obstacle_ahead(lat, route, tracks([[100.0, 40.0]], [[0.0, 0.0]]), ego)  # behind
    assert not lane_obstacle_ahead(lat, route, tracks([[100.0, 90.0]], [[0.0, 0.0]]), ego)  # 40 m: beyond range
    # the ego 1 m right of the reference: a car 1 m left of the ego is on the reference
    assert lane_obstacle_ahead(lat, RouteOffset(-1.0, 0.0, True), tracks([[99.0, 70.0]], [[0.0, 0.0]]), ego)
    assert not lane_obstacle_ahead(lat, None, tracks([[100.0, 70.0]], [[0.0, 0.0]]), ego)


def test_junction_ahead_along_the_plan_by_hand():
    """Plan points every 10 m on y = 0; the junction (LEFT) starts at the node x = 40: from x = 12 it is 28 m
    ahead, inside it 0, past the junction's last segment none (inf)."""
    pts = np.stack([np.arange(0.0, 80.0, 10.0), np.zeros(8)], 1)
    cmds = [RoadOption.LANEFOLLOW] * 4 + [RoadOption.LEFT] * 2 + [RoadOption.LANEFOLLOW] * 2
    line = RouteLine(pts, cmds)
    assert line.offset(12.0, 0.3, 0.0).junction_ahead_m == pytest.approx(28.0)
    assert line.offset(45.0, 0.0, 0.0).junction_ahead_m == 0.0
    assert line.offset(65.0, 0.0, 0.0).junction_ahead_m == math.inf


# ------------------------------------------------------------------------------- lateral.plan_path (ours)
def test_plan_waypoints_follow_the_reference_arc_by_hand():
    from idvs.control.controller import plan_waypoints

    straight = plan_waypoints(RouteOffset(cross_track=0.4, heading_error=0.0, usable=True), 5.0)
    assert np.allclose(straight, [[s, -0.4] for s in (1, 2, 3, 4, 5)])  # the ego 0.4 m left of the line
    k = 0.1  # R = 10 m left turn, the ego on it heading along it: a quarter circle, every 1 m of arc
    arc = plan_waypoints(RouteOffset(cross_track=0.0, heading_error=0.0, usable=True, curvature=k), 30.0)
    assert len(arc) == 15  # s <= pi / 2 / k = 15.7 m
    assert np.allclose(np.hypot(arc[:, 0], arc[:, 1] - 10.0), 10.0)  # on the circle centred 10 m left
    assert arc[-1] == pytest.approx([10 * math.sin(1.5), 10 * (1 - math.cos(1.5))])


def _squeeze(plan_path: bool, blocker_y: float = -2.3):
    """Standing ego, straight plan, a parked car 7.3 m ahead at `blocker_y` (the town_short route 1 case:
    kerbside, its box 0.4 m inside the corridor of waypoints drifting right, clear of the lane centre's)."""
    cfg = ControllerConfig()
    cfg = replace(cfg, lateral=replace(cfg.lateral, route_keeping=True, plan_path=plan_path))
    car = np.array([[7.3, blocker_y, 0.0, 4.5, 1.9, 0.0, 0.95]])
    s = np.arange(1, 11) * 1.0
    wp = np.stack([s, -0.06 * s], 1)  # 0.3 m right at 5 m
    perc = Perception(wp.astype(np.float32), np.array([0, 0, 0, 1], np.float32), 0.0, 0.0, objects_to_density(car))
    route = RouteOffset(cross_track=-0.1, heading_error=0.0, usable=True)
    ctrl = HybridController(cfg)
    for k in range(3):
        control, dbg = ctrl.step(perc, EgoState(0.0, 0.0, 0.0, 0.0, 0.0, 0.05 * k), (20.0, 0.0), Command.LANEFOLLOW,
                                 route)
    return control, dbg


def test_a_blocked_waypoint_path_gives_way_to_the_clear_plan():
    from idvs.control.safety import SafetyRule

    stuck, d0 = _squeeze(plan_path=False)
    assert d0.rule is SafetyRule.EMERGENCY_BRAKE and stuck.brake == 1.0 and d0.path_source == "waypoints"
    go, d1 = _squeeze(plan_path=True)
    assert d1.path_source == "plan" and d1.route_weight == 1.0
    assert d1.rule is not SafetyRule.EMERGENCY_BRAKE and d1.d_safe >= d0.d_safe + 0.5
    assert go.throttle > 0.0 and go.brake == 0.0
    assert np.allclose(d1.path_xy[5:40, 1], 0.1)  # past the first plan point (1 m): the lane centre, 0.1 m left


def test_a_car_on_the_plan_blocks_both_paths():
    from idvs.control.safety import SafetyRule

    _, d = _squeeze(plan_path=True, blocker_y=-0.1)  # standing in the lane: an overtake's job, not a squeeze
    assert d.rule is SafetyRule.EMERGENCY_BRAKE and d.path_source == "waypoints"


def test_plan_path_gain_must_not_be_negative():
    with pytest.raises(ConfigError, match="plan_path_gain_m"):
        controller_config_from_dict({"lateral": {"plan_path_gain_m": -1.0}})


def test_lane_change_exclusion_can_end_sooner_past_the_point():
    """route_lane_change_after_m (ours): no reference within lane_change_m *before* a lane-change point, but once
    the ego's segment is past it only within lane_change_after_m; None keeps the symmetric radius."""
    pts, cmds = _straight_plan(n=12)
    cmds[5] = LCL  # the lane-change point at x = 50 m
    sym = RouteLine(pts, cmds, lane_change_m=40.0)
    asym = RouteLine(pts, cmds, lane_change_m=40.0, lane_change_after_m=10.0)
    for x, want_sym, want_asym in ((5.0, True, True), (15.0, False, False), (45.0, False, False),
                                   (58.0, False, False), (65.0, False, True), (85.0, False, True), (95.0, True, True)):
        a, b = sym.offset(x, 0.0, 0.0), asym.offset(x, 0.0, 0.0)  # walked forward in order: segments tracked
        assert (a.usable, b.usable) == (want_sym, want_asym), (x, a.reason, b.reason)
    with pytest.raises(ValueError, match="lane_change_after_m"):
        RouteLine(pts, cmds, lane_change_after_m=-1.0)
    with pytest.raises(ConfigError):
        controller_config_from_dict({"lateral": {"route_lane_change_after_m": -1.0}})

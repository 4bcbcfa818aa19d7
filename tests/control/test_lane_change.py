"""The expert chooses its own lane-change moment: it waits for a gap in the target lane."""

from types import SimpleNamespace

import numpy as np

from idvs.control import lane_change
from idvs.eval.infractions import RouteMonitor
from idvs.sim.lanemap import LANE_CHANGE_LEN
from idvs.sim.routes import interpolate_route
from idvs.sim.types import EgoState
from idvs.sim.world import World

from .test_expert import _empty, _expert


def _route_with_change(suites, town, lanemap):
    spec = next(s for s in suites["town_short"]
                if lane_change.find_lane_changes(interpolate_route(town, lanemap, s), town))
    route = interpolate_route(town, lanemap, spec)
    return spec, route, lane_change.find_lane_changes(route, town)[0]


def _dist_to_lane(lane, xy):
    return float(np.min(np.hypot(lane.pts[:, 0] - xy[0], lane.pts[:, 1] - xy[1])))


def test_lane_change_window(suites, town, lanemap):
    _, route, lc = _route_with_change(suites, town, lanemap)
    src, dst = town.lanes[lc.src], town.lanes[lc.dst]
    assert lc.dst in (src.left, src.right)
    assert lc.s_latest - lc.s_route > 20.0  # room to postpone the change
    # before the decision the path stays on the source lane as far as it goes
    s_path = np.arange(lc.s_route - 5.0, lc.s_latest, 1.0)
    base = np.stack([np.interp(s_path, route.s, route.points[:, 0]), np.interp(s_path, route.s, route.points[:, 1])], 1)
    path = lane_change.reshape_path(lc, town, s_path, base)
    assert max(_dist_to_lane(src, p) for p in path) < 0.3
    # committed, it stays on the source lane until the chosen start, then is on the target lane
    lc.s_start, lc.committed = lc.s_route + 15.0, True
    s_path = np.arange(lc.s_route - 5.0, lc.s_start + LANE_CHANGE_LEN + 10.0, 1.0)
    base = np.stack([np.interp(s_path, route.s, route.points[:, 0]), np.interp(s_path, route.s, route.points[:, 1])], 1)
    path = lane_change.reshape_path(lc, town, s_path, base)
    before = s_path < lc.s_start
    assert max(_dist_to_lane(src, p) for p in path[before]) < 0.3
    after = s_path > lc.s_start + LANE_CHANGE_LEN + 1.0
    assert max(_dist_to_lane(dst, p) for p in path[after]) < 0.3


def _gt_with(ego_xy, yaw, speed, rows):
    e = EgoState(x=ego_xy[0], y=ego_xy[1], yaw=yaw, speed=speed, steer_angle=0.0, t=0.0)
    return SimpleNamespace(ego=e, ego_size=(4.9, 2.1), vehicles=np.array(rows, float).reshape(-1, 9))


def test_target_lane_gap_grows_with_closing_speed(suites, town, lanemap):
    _, route, lc = _route_with_change(suites, town, lanemap)
    dst = town.lanes[lc.dst]
    k = int(np.searchsorted(dst.s, lc.s_lane + 10.0))
    ego = dst.pts[k] + 3.5 * np.array([np.sin(dst.heading_u[k]), -np.cos(dst.heading_u[k])])  # beside the lane
    yaw = float(dst.heading_u[k])

    def car(ds, v):
        j = int(np.searchsorted(dst.s, dst.s[k] + ds))
        return [1, *dst.pts[j], yaw, 4.6, 1.9, v, 0, 1.5]

    assert lane_change.target_lane_clear(lc, town, _gt_with(ego, yaw, 5.0, []))
    assert not lane_change.target_lane_clear(lc, town, _gt_with(ego, yaw, 5.0, [car(0.0, 5.0)]))  # alongside
    assert lane_change.target_lane_clear(lc, town, _gt_with(ego, yaw, 5.0, [car(-16.0, 5.0)]))  # far enough back
    # the same car closing at 4 m/s needs 10 m more: busy
    assert not lane_change.target_lane_clear(lc, town, _gt_with(ego, yaw, 5.0, [car(-16.0, 9.0)]))
    # a car in the ego's own lane does not block the change
    assert lane_change.target_lane_clear(lc, town, _gt_with(ego, yaw, 5.0, [[1, *ego, yaw, 4.6, 1.9, 5.0, 0, 1.5]]))


def test_waits_for_a_car_alongside_then_changes(suites, town, lanemap):
    spec, route, lc = _route_with_change(suites, town, lanemap)
    w = World(spec)
    _empty(w)
    w.place_ego(lc.s_route - 20.0, speed=4.0)
    # an NPC in the target lane right beside the ego, a little faster
    dst = town.lanes[lc.dst]
    s_beside = lc.s_lane - 20.0
    npc = w.traffic.add_npc(lc.dst, s_beside + 2.0, 4.5, list(dst.successors[:1]))
    npc.v_factor = 4.5 / dst.speed_limit  # it keeps driving alongside
    a, ss = _expert(w)
    mon = RouteMonitor(w)
    started_with_gap = None
    for _ in range(500):
        w.step(a.run_step(ss.read(), w.t))
        mon.update()
        ego = np.array([w.ego.position[0], w.ego.position[1]])
        if started_with_gap is None and _dist_to_lane(town.lanes[lc.src], ego) > 0.5:
            started_with_gap = float(np.hypot(npc.x - ego[0], npc.y - ego[1]))
        if _dist_to_lane(dst, ego) < 0.3:
            break
    assert not [i.type for i in mon.infractions if i.type.startswith("collision")]
    assert started_with_gap is not None and started_with_gap > 8.0  # it did not start beside the NPC
    assert _dist_to_lane(dst, w.ego.position) < 0.3  # and it did change lanes
    assert lc.s_route < w.progress_m < lc.s_latest + LANE_CHANGE_LEN

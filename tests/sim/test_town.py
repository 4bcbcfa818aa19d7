"""The town has what issue 2 asks for, and its lane graph is sound."""

import numpy as np

from idvs.sim.geometry import wrap_angle
from idvs.sim.town import CONTROL_SIGNAL, CONTROL_STOP


def test_junction_inventory(town):
    kinds = [j.kind for j in town.junctions]
    four_way_signals = [j for j in town.junctions if j.kind == "signal" and len(j.arms) == 4]
    assert len(four_way_signals) >= 4
    assert kinds.count("stop") >= 1 and kinds.count("roundabout") == 1 and kinds.count("corner") == 4
    for j in four_way_signals:
        assert all(a.control == CONTROL_SIGNAL and a.light_head is not None for a in j.arms.values())
        assert {a.group for a in j.arms.values()} == {0, 1}
        assert all(a.crosswalk is not None for a in j.arms.values())
    for j in town.junctions:
        if j.kind == "stop":
            stops = [a for a in j.arms.values() if a.control == CONTROL_STOP]
            assert len(stops) == 1 and stops[0].stop_sign is not None and stops[0].stop_line.shape == (2, 2)


def test_roads(town):
    assert any(e.n_lanes >= 2 for e in town.edges), "a multi-lane arterial"
    assert sum(e.n_lanes == 1 for e in town.edges) > 10, "two-way single-lane roads"
    assert all(len(e.fwd) == len(e.bwd) == e.n_lanes for e in town.edges), "every road is two-way"
    assert town.tunnels and all(town.edges[t["edge"]].tunnel is not None for t in town.tunnels)
    curved = [ln for ln in town.lanes if ln.kind in ("corner", "ring")]
    assert curved and max(abs(np.ptp(np.unwrap(ln.heading))) for ln in curved) > 1.2
    assert len(town.parked) > 50 and len(town.buildings) > 20 and len(town.sidewalk_loops) == 12


def test_lane_graph_strongly_connected(town):
    n = len(town.lanes)
    for start in (0, n // 2, n - 1):
        seen, stack = {start}, [start]
        while stack:
            for nx in town.lanes[stack.pop()].successors:
                if nx not in seen:
                    seen.add(nx)
                    stack.append(nx)
        assert len(seen) == n


def test_lanes_join_continuously(town):
    for ln in town.lanes:
        for nx in ln.successors:
            assert np.linalg.norm(town.lanes[nx].pts[0] - ln.pts[-1]) < 0.75
            dh = float(wrap_angle(town.lanes[nx].heading[0] - ln.heading[-1]))
            assert abs(dh) < 0.35, (ln.key, town.lanes[nx].key)


def test_raster_layers(town):
    r = town.raster
    ln = next(ln for ln in town.lanes if ln.kind == "road")
    mid = ln.point_at(ln.length / 2)
    assert r.lookup(r.drivable, mid)[0] == 1 and r.lookup(r.sidewalk, mid)[0] == 0
    b = town.buildings[0]
    assert r.lookup(r.obstacle, b[:2])[0] == 1 and r.lookup(r.drivable, b[:2])[0] == 0
    j = next(j for j in town.junctions if j.kind == "signal")
    assert r.lookup(r.junction, j.center)[0] == j.id


def test_left_turn_waiting_points_clear_the_oncoming_paths(town):
    """A car waiting at an unprotected left turn's waiting point leaves LEFT_WAIT_CLEAR_M between its body
    and a car on any straight / right path of the opposite arm (Euclidean distance point -> rectangle)."""
    from idvs.sim.town import LEFT_WAIT_CAR, LEFT_WAIT_CLEAR_M, LEFT_WAIT_FRAC
    from idvs.sim.types import RoadOption
    length, width = LEFT_WAIT_CAR
    n = 0
    for jn in town.junctions:
        if jn.kind != "signal":
            continue
        for ci in jn.connectors:
            c = town.lanes[ci]
            if c.turn != RoadOption.LEFT:
                continue
            n += 1
            assert 2.0 < c.wait_s <= LEFT_WAIT_FRAC * c.length + 1e-9  # it does enter the junction
            s_c = c.wait_s - length / 2
            h0 = float(c.heading[0])
            xy = c.point_at(s_c) if s_c >= 0 else c.pts[0] + s_c * np.array([np.cos(h0), np.sin(h0)])
            h = float(np.interp(max(s_c, 0.0), c.s, c.heading_u))
            opp = [town.lanes[o].pts for o in jn.connectors if town.lanes[o].arm_in == (c.arm_in + 2) % 4
                   and town.lanes[o].turn != RoadOption.LEFT]
            if not opp:
                continue  # T junction: nothing comes from the opposite side
            P = np.concatenate(opp)
            d = P - xy
            lx = np.abs(np.cos(h) * d[:, 0] + np.sin(h) * d[:, 1]) - length / 2
            ly = np.abs(-np.sin(h) * d[:, 0] + np.cos(h) * d[:, 1]) - width / 2
            dist = np.hypot(np.clip(lx, 0, None), np.clip(ly, 0, None))
            assert dist.min() > width / 2 + LEFT_WAIT_CLEAR_M
            # a quarter metre further in and it would not be clear (the point is the furthest one), unless capped
            if c.wait_s < LEFT_WAIT_FRAC * c.length - 0.25:
                assert dist.min() < width / 2 + LEFT_WAIT_CLEAR_M + 0.6
    assert n > 0


def test_town_config_checks_its_invariants_at_every_load():
    import pytest

    from idvs.configio import ConfigError, from_dict
    from idvs.sim.config import WorldConfig

    with pytest.raises(ConfigError, match=r"town\.nx: must be >= 2"):
        from_dict(WorldConfig, {"town": {"nx": 0}}, "w.yaml")
    with pytest.raises(ConfigError, match=r"town\.roundabout: must be a grid node"):
        from_dict(WorldConfig, {"town": {"nx": 2, "ny": 2, "arterial_row": 0, "stop_nodes": [], "roundabout": [5, 5]}},
                  "w.yaml")

"""RoutePlanner target selection (§3.4) and frame transforms."""

import numpy as np
import pytest

from idvs.control.config import PlannerConfig
from idvs.control.planner import Command, RoutePlanner, ego_to_world, world_to_ego

CFG = PlannerConfig(d_min=4.0, d_max=50.0)


def _line(xs, cmds=None):
    route = np.stack([np.asarray(xs, float), np.zeros(len(xs))], axis=1)
    cmds = cmds if cmds is not None else [Command.LANEFOLLOW] * len(xs)
    return RoutePlanner(route, cmds, CFG)


def test_furthest_in_annulus_inclusive_d_max():
    rp = _line(np.arange(0, 101, 1.0))
    w, _ = rp.target((0.0, 0.0))
    np.testing.assert_allclose(w, [50.0, 0.0])  # exactly d_max is allowed
    w, _ = rp.target((10.0, 0.0))
    np.testing.assert_allclose(w, [60.0, 0.0])
    assert rp.start_index == 60  # everything before the target was popped


def test_d_min_inclusive_and_reached_popped():
    rp = _line([2.0, 4.0, 60.0])
    w, _ = rp.target((0.0, 0.0))
    np.testing.assert_allclose(w, [4.0, 0.0])  # 2 m is reached (popped); 4 m = d_min is in the annulus
    assert rp.remaining == 2


def test_none_in_annulus_sparse_route_gives_next_waypoint():
    rp = _line([0.0, 100.0, 200.0], [Command.LANEFOLLOW, Command.LEFT, Command.RIGHT])
    w, cmd = rp.target((0.0, 0.0))
    np.testing.assert_allclose(w, [100.0, 0.0])  # beyond d_max, but the next remaining one
    assert cmd is Command.LEFT


def test_end_of_route_keeps_last_waypoint():
    rp = _line(np.arange(0, 11, 1.0))
    w, _ = rp.target((0.0, 0.0))
    np.testing.assert_allclose(w, [10.0, 0.0])
    w, _ = rp.target((9.0, 0.0))  # the only one left is within d_min: still returned
    np.testing.assert_allclose(w, [10.0, 0.0])
    assert rp.remaining == 1


def test_command_follows_target():
    cmds = [Command.LANEFOLLOW] * 5 + [Command.LEFT] + [Command.STRAIGHT] * 5
    rp = _line(np.arange(0, 110, 10.0), cmds)
    w, cmd = rp.target((0.0, 0.0))  # 50 m -> index 5
    np.testing.assert_allclose(w, [50.0, 0.0])
    assert cmd is Command.LEFT


def test_loop_back_not_picked_early():
    # out 30 m and back: the contiguous window ends at the first point beyond d_max
    xs = [0, 10, 20, 30, 60, 30, 20]
    rp = _line(xs)
    w, _ = rp.target((0.0, 0.0))
    np.testing.assert_allclose(w, [30.0, 0.0])
    assert rp.start_index == 3


def test_bad_route_raises():
    with pytest.raises(ValueError, match="shape"):
        RoutePlanner(np.zeros((3, 3)), [4, 4, 4], CFG)
    with pytest.raises(ValueError, match="commands"):
        RoutePlanner(np.zeros((3, 2)), [4, 4], CFG)
    with pytest.raises(ValueError, match="not a Command"):
        RoutePlanner(np.zeros((2, 2)), [4, 9], CFG)
    with pytest.raises(ValueError, match="non-finite"):
        RoutePlanner(np.array([[0.0, np.nan]]), [4], CFG)


def test_world_ego_round_trip():
    # ego at (10, 5) facing north: a point 2 m north is 2 m ahead, a point 3 m west is 3 m to the left
    p = world_to_ego(np.array([[10.0, 7.0], [7.0, 5.0]]), 10.0, 5.0, np.pi / 2)
    np.testing.assert_allclose(p, [[2.0, 0.0], [0.0, 3.0]], atol=1e-12)
    pts = np.random.default_rng(0).normal(size=(20, 2)) * 30
    back = ego_to_world(world_to_ego(pts, 3.0, -4.0, 0.7), 3.0, -4.0, 0.7)
    np.testing.assert_allclose(back, pts, atol=1e-9)

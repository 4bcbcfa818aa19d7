"""Tracker (§3.4): alpha from confidence, matching, smoothing, ageing."""

import numpy as np
import pytest

from idvs.control.config import TrackerConfig
from idvs.control.tracker import Tracker, greedy_match, smooth_velocity, smoothing_alpha


def _det(x, y, heading=0.0, speed=0.0, prob=1.0, length=4.0, width=2.0):
    return [x, y, heading, length, width, speed, prob]


def test_alpha_is_0p4_times_confidence():
    np.testing.assert_allclose(smoothing_alpha([0.0, 0.5, 1.0]), [0.0, 0.2, 0.4])
    v = smooth_velocity(np.array([[4.0, 0.0]]), np.array([[2.0, 0.0]]), np.array([0.2]))
    np.testing.assert_allclose(v, [[2.4, 0.0]])  # 0.2 * 4 + 0.8 * 2


def test_greedy_match_nearest_first_and_gate():
    cost = np.array([[1.0, 0.5], [0.4, 5.0]])
    ti, di = greedy_match(cost, gate=3.0)
    assert sorted(zip(ti.tolist(), di.tolist(), strict=True)) == [(0, 1), (1, 0)]
    ti, di = greedy_match(np.array([[4.0]]), gate=3.0)
    assert len(ti) == 0


def test_world_frame_and_smoothing_by_hand():
    tk = Tracker(TrackerConfig())
    # ego at (10, 5) facing north; object 2 m ahead moving along the ego's heading at 4 m/s
    tr = tk.update(np.array([_det(2.0, 0.0, 0.0, 4.0, 1.0)]), 10.0, 5.0, np.pi / 2, 0.0)
    np.testing.assert_allclose(tr.xy, [[10.0, 7.0]], atol=1e-12)
    np.testing.assert_allclose(tr.v, [[0.0, 4.0]], atol=1e-12)  # new track: v = v_meas
    # 0.05 s later: predicted at (10, 7.2); detection there at 2 m/s with prob 0.5 -> alpha 0.2
    tr = tk.update(np.array([_det(2.2, 0.0, 0.0, 2.0, 0.5)]), 10.0, 5.0, np.pi / 2, 0.05)
    assert len(tr) == 1 and tr.ids.tolist() == [0]
    np.testing.assert_allclose(tr.v, [[0.0, 0.2 * 2.0 + 0.8 * 4.0]], atol=1e-12)
    np.testing.assert_allclose(tr.state, [[10.0, 7.2, 0.0, 3.6]], atol=1e-12)


def test_ids_follow_positions_not_list_order():
    tk = Tracker(TrackerConfig())
    tk.update(np.array([_det(5.0, 5.0), _det(15.0, -5.0)]), 0.0, 0.0, 0.0, 0.0)
    tr = tk.update(np.array([_det(15.2, -5.0), _det(5.1, 5.0)]), 0.0, 0.0, 0.0, 0.05)
    by_id = dict(zip(tr.ids.tolist(), tr.xy[:, 0].tolist(), strict=True))
    assert by_id == {0: pytest.approx(5.1), 1: pytest.approx(15.2)}


def test_gate_starts_new_track_and_ageing_deletes():
    cfg = TrackerConfig(match_gate=3.0, max_misses=2)
    tk = Tracker(cfg)
    tk.update(np.array([_det(5.0, 0.0)]), 0.0, 0.0, 0.0, 0.0)
    tr = tk.update(np.array([_det(10.0, 0.0)]), 0.0, 0.0, 0.0, 0.05)  # 5 m away: new track
    assert tr.ids.tolist() == [0, 1] and tr.misses.tolist() == [1, 0]
    for k in range(2):
        tr = tk.update(np.zeros((0, 7)), 0.0, 0.0, 0.0, 0.1 + 0.05 * k)
    assert tr.ids.tolist() == [1]  # track 0 missed 3 > 2 frames
    tr = tk.update(np.zeros((0, 7)), 0.0, 0.0, 0.0, 0.3)
    assert len(tr) == 0
    tk.reset()
    assert len(tk.tracks) == 0


def test_finite_difference_velocity():
    tk = Tracker(TrackerConfig(velocity_source="finite_difference"))
    tr = tk.update(np.array([_det(5.0, 0.0, speed=9.0)]), 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(tr.v, [[0.0, 0.0]])
    tr = tk.update(np.array([_det(5.1, 0.0, speed=9.0, prob=1.0)]), 0.0, 0.0, 0.0, 0.05)
    np.testing.assert_allclose(tr.v, [[0.4 * 2.0, 0.0]], atol=1e-9)  # v_meas = 0.1 / 0.05 = 2 m/s

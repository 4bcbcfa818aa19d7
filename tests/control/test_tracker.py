"""Tracker (§3.4): alpha from confidence, matching, smoothing, ageing."""

import math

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


def test_window_velocity_follows_motion_and_damps_position_noise():
    # noise-free 4 m/s along x at 20 Hz: 0 until the history spans half the 0.5 s window, then -> 4 m/s
    tk = Tracker(TrackerConfig(velocity_source="window", velocity_window_s=0.5))
    for k in range(21):
        tr = tk.update(np.array([_det(5.0 + 0.2 * k, 0.0, speed=0.0, prob=1.0)]), 0.0, 0.0, 0.0, 0.05 * k)
        if k == 4:
            np.testing.assert_allclose(tr.v, [[0.0, 0.0]])  # 0.2 s of history < 0.25 s
    np.testing.assert_allclose(tr.v, [[4.0, 0.0]], atol=0.01)
    # a parked car whose detected centre jitters by 0.2 m: the window's speed is far below the one-step one
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.2, (60, 2))
    speeds = {}
    for src in ("window", "finite_difference"):
        tk = Tracker(TrackerConfig(velocity_source=src, velocity_window_s=0.5))
        s = []
        for k in range(60):
            tr = tk.update(np.array([_det(8.0 + noise[k, 0], noise[k, 1], prob=1.0)]), 0.0, 0.0, 0.0, 0.05 * k)
            s.append(float(np.hypot(*tr.v[0])))
        speeds[src] = np.mean(s[20:])
    assert speeds["window"] < 0.25 * speeds["finite_difference"]
    assert speeds["window"] < 1.0


def test_heading_from_velocity_for_moving_tracks():
    # an oncoming car driving -x at 6 m/s whose detected heading is 1 rad off: its box turns to pi once fast
    cfg = TrackerConfig(velocity_source="window", velocity_window_s=0.5, heading_from_velocity_above=2.0)
    tk = Tracker(cfg)
    for k in range(30):
        tr = tk.update(np.array([_det(20.0 - 0.3 * k, 3.0, heading=math.pi - 1.0, prob=1.0)]), 0.0, 0.0, 0.0,
                       0.05 * k)
    assert abs(abs(tr.heading[0]) - math.pi) < 1e-6
    # a parked one (no motion) keeps the detection's heading
    tk = Tracker(cfg)
    for k in range(30):
        tr = tk.update(np.array([_det(10.0, 3.0, heading=2.5, prob=1.0)]), 0.0, 0.0, 0.0, 0.05 * k)
    assert tr.heading[0] == pytest.approx(2.5)

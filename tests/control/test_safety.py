"""Safety policy (§3.7, App. B): equations by hand, traffic state machine, occupancy and path sweep."""

import math

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import CollisionConfig, TrafficRuleConfig
from idvs.control.safety import (
    JunctionScene,
    SafetyRule,
    TrafficRules,
    appendix_b_speed,
    buffered_distance,
    emergency_brake,
    fold_horizons,
    junction_scene,
    path_clearance,
    planned_path,
    rasterize_boxes,
)
from idvs.control.tracker import TrackSet

CC = CollisionConfig()


@pytest.mark.parametrize(
    "d05, d10, v, expected",
    [
        (10.0, 10.0, 0.0, 6.5),  # v_max binds
        (2.0, 3.0, 2.0, 5.0),  # 4*2-2 = 6, 2*3-1 = 5
        (2.0, 6.0, 4.0, 2.5),  # damping 1.5: 8-4-1.5 = 2.5, 12-2-1.5 = 8.5
        (5.0, 4.0, 6.0, 1.5),  # damping 3.5: 20-6-3.5 = 10.5, 8-3-3.5 = 1.5
        (0.5, 0.5, 3.0, 0.0),  # both negative -> max(0, .) clamp
        (0.0, 0.0, 0.0, 0.0),
    ],
)
def test_appendix_b_speed_by_hand(d05, d10, v, expected):
    assert appendix_b_speed(d05, d10, v, v_max=6.5) == pytest.approx(expected)


def test_emergency_brake_threshold():
    assert emergency_brake(2.99, 0.0) and not emergency_brake(3.0, 0.0)  # max(3.0, v) = 3 at low speed
    assert emergency_brake(5.0, 5.5) and not emergency_brake(5.5, 5.5)  # = v above 3 m/s


def test_buffer_and_fold():
    np.testing.assert_allclose(buffered_distance([1.5, 5.0]), [0.0, 3.0])
    d = np.array([10.0, 8.0, 9.0, 7.0, 3.0, 5.0])
    assert fold_horizons(d, CC.horizons) == (8.0, 3.0)  # min(d0, d0.5, d0.75); min over all


def _rules(**kw):
    return TrafficRules(TrafficRuleConfig(**kw))


def test_forced_crossover_after_exactly_1000_stopped_steps():
    r = _rules()
    for k in range(1000):
        dec = r.step(0.9, 0.9, 0.0, speed=0.0)
        assert dec.stop and dec.rule is SafetyRule.RED_LIGHT, k
    assert dec.red_stopped_steps == 1000
    dec = r.step(0.9, 0.9, 0.0, speed=0.0)  # step 1001
    assert not dec.stop and dec.rule is SafetyRule.FORCED_CROSSOVER
    dec = r.step(0.9, 0.9, 0.0, speed=2.0)
    assert not dec.stop and dec.rule is SafetyRule.FORCED_CROSSOVER
    dec = r.step(0.9, 0.1, 0.0, speed=3.0)  # left the junction zone: crossover over, red not enforced
    assert not dec.stop and dec.rule is SafetyRule.NONE and dec.crossover_steps_left == 0


def test_red_counter_counts_only_stopped_steps_and_resets_on_green():
    r = _rules()
    for _ in range(10):
        dec = r.step(0.9, 0.9, 0.0, speed=3.0)  # braking towards the line: not stopped
    assert dec.stop and dec.red_stopped_steps == 0
    for _ in range(5):
        dec = r.step(0.9, 0.9, 0.0, speed=0.0)
    assert dec.red_stopped_steps == 5
    dec = r.step(0.1, 0.9, 0.0, speed=0.0)  # green
    assert not dec.stop and dec.red_stopped_steps == 0


def test_red_release_steps_keeps_the_count_through_single_frame_dips():
    """A learned classifier at P(red) ~0.87 dips below 0.7 for a frame now and then (measured, issue 13):
    with red_release_steps = 20 the count survives up to 19 such steps and the crossover still comes."""
    r = _rules(red_release_steps=20)
    for _ in range(400):
        r.step(0.9, 0.9, 0.0, speed=0.0)
    for _ in range(19):
        dec = r.step(0.5, 0.9, 0.0, speed=0.0)  # not seen: no stop, the count kept
    assert not dec.stop and dec.red_stopped_steps == 400
    for _ in range(600):
        dec = r.step(0.9, 0.9, 0.0, speed=0.0)
    assert dec.stop and dec.red_stopped_steps == 1000
    assert r.step(0.9, 0.9, 0.0, speed=0.0).rule is SafetyRule.FORCED_CROSSOVER
    r = _rules(red_release_steps=20)
    for _ in range(400):
        r.step(0.9, 0.9, 0.0, speed=0.0)
    for _ in range(20):
        dec = r.step(0.1, 0.9, 0.0, speed=0.0)  # green for 1 s: released
    assert dec.red_stopped_steps == 0
    with pytest.raises(ConfigError):
        TrafficRuleConfig(red_release_steps=0)


def test_red_light_only_near_junction_and_above_0p7():
    assert not _rules().step(0.9, 0.2, 0.0, 0.0).stop  # far from a junction
    assert not _rules().step(0.7, 0.9, 0.0, 0.0).stop  # P > 0.7 strictly
    assert _rules().step(0.71, 0.9, 0.0, 0.0).stop


def test_stop_sign_full_stop_then_proceed_no_retrigger():
    r = _rules(stop_sign_hold_steps=20)
    for _ in range(5):  # approaching: stop demanded while moving
        assert r.step(0.0, 0.0, 0.9, speed=2.0).rule is SafetyRule.STOP_SIGN
    for _ in range(20):  # 20 stopped steps held
        assert r.step(0.0, 0.0, 0.9, speed=0.0).stop
    dec = r.step(0.0, 0.0, 0.9, speed=0.0)
    assert not dec.stop and dec.stop_sign_state == "cleared"
    for _ in range(50):  # the same sign still visible: not re-triggered
        assert not r.step(0.0, 0.0, 0.9, speed=3.0).stop
    r.step(0.0, 0.0, 0.1, speed=3.0)  # sign gone -> re-armed
    assert r.step(0.0, 0.0, 0.9, speed=3.0).stop


def _brute_force_grid(centers, h, length, width, cfg):
    H, W = cfg.grid_shape
    res = cfg.grid_resolution
    X = cfg.grid_x_min + (np.arange(H) + 0.5) * res
    Y = -cfg.grid_y_half + (np.arange(W) + 0.5) * res
    ref = np.zeros((centers.shape[0], H, W), bool)
    for t in range(centers.shape[0]):
        for m in range(centers.shape[1]):
            dx, dy = X[:, None] - centers[t, m, 0], Y[None] - centers[t, m, 1]
            u = dx * np.cos(h[m]) + dy * np.sin(h[m])
            w = -dx * np.sin(h[m]) + dy * np.cos(h[m])
            ref[t] |= (np.abs(u) <= length[m] / 2 + res / 2 + 1e-9) & (
                np.abs(w) <= width[m] / 2 + res / 2 + 1e-9
            )
    return ref


def test_scanline_raster_equals_point_in_box():
    rng = np.random.default_rng(1)
    T, M = 3, 30
    centers = np.stack([rng.uniform(-8, 38, (T, M)), rng.uniform(-22, 22, (T, M))], -1)
    h = rng.uniform(-np.pi, np.pi, M)
    h[:4] = [0.0, np.pi / 2, np.pi, -np.pi / 2]  # axis-aligned special cases
    length, width = rng.uniform(0.3, 7, M), rng.uniform(0.3, 3, M)
    grid = rasterize_boxes(centers, h, length, width, CC)
    np.testing.assert_array_equal(grid, _brute_force_grid(centers, h, length, width, CC))


def _static_box_clearance(x, y, speed, horizons=CC.horizons):
    centers = np.array([[[x, y]]] * len(horizons), float)
    grid = rasterize_boxes(centers, np.zeros(1), np.array([4.0]), np.array([2.0]), CC)
    wp = np.stack([np.arange(1, 11) * 2.0, np.zeros(10)], 1)
    return path_clearance(grid, planned_path(wp, CC.path_length, CC.path_step), horizons, speed, CC)


def test_path_clearance_static_box_by_hand():
    # box rear at 15 - 2 = 13 m, ego front at 2.5 m (+ v t): dist = 10.5 - v t, within one cell
    dist = _static_box_clearance(15.0, 0.0, speed=4.0)
    np.testing.assert_allclose(dist, 10.5 - 4.0 * np.asarray(CC.horizons), atol=0.3)
    dist = _static_box_clearance(15.0, 0.0, speed=0.0)
    np.testing.assert_allclose(dist, 10.5, atol=0.3)


def test_path_clearance_off_path_and_passed():
    free = CC.path_length - CC.ego_length / 2
    np.testing.assert_allclose(_static_box_clearance(15.0, 4.0, 0.0), free)  # 4 m to the left: clear
    d = _static_box_clearance(3.0, 0.0, 0.0)  # overlapping the ego's front: 0
    assert d[0] == 0.0


def test_planned_path_extends_and_degenerate():
    p = planned_path(np.zeros((10, 2)), 30.0, 0.25)  # stopped: straight ahead
    np.testing.assert_allclose(p.xy[-1], [30.0, 0.0])
    np.testing.assert_allclose(p.tangent, np.tile([1.0, 0.0], (len(p.s), 1)))
    wp = np.stack([np.zeros(10), np.arange(1, 11, dtype=float)], 1)  # heading left
    p = planned_path(wp, 30.0, 0.25)
    assert p.waypoint_length == pytest.approx(10.0)
    np.testing.assert_allclose(p.xy[-1], [0.0, 30.0], atol=1e-9)


def _tracks(rows):
    """TrackSet from (x, y, vx, vy) rows, world frame."""
    a = np.asarray(rows, dtype=float).reshape(-1, 4)
    n = len(a)
    return TrackSet(np.arange(n), a[:, :2].copy(), a[:, 2:].copy(), np.arctan2(a[:, 3], a[:, 2]), np.full(n, 4.5),
                    np.full(n, 2.0), np.ones(n), np.zeros(n, np.int64))


def test_junction_scene_classifies_movers_by_hand():
    cfg = TrafficRuleConfig()
    ego = (100.0, 50.0, math.pi / 2)  # heading +y: ego-frame x = world y - 50, ego-frame y = 100 - world x
    cases = {
        "crossing left to right": ([[95.0, 62.0, 6.0, 0.0]], (True, False)),
        "oncoming, left of the centre line": ([[98.0, 70.0, 0.0, -7.0]], (False, True)),
        "ahead in the lane, driving away": ([[100.3, 66.0, 0.0, 5.0]], (False, True)),
        "same direction, next lane right": ([[103.5, 66.0, 0.0, 5.0]], (False, False)),
        "oncoming, but right of the centre line": ([[103.5, 66.0, 0.0, -5.0]], (False, False)),
        "standing in the junction": ([[95.0, 62.0, 0.5, 0.0]], (False, False)),
        "behind the ego": ([[95.0, 45.0, 6.0, 0.0]], (False, False)),
        "beyond the box": ([[95.0, 80.0, 6.0, 0.0]], (False, False)),
    }
    for name, (rows, want) in cases.items():
        s = junction_scene(_tracks(rows), *ego, cfg)
        assert (s.crossing, s.with_light) == want, name
    assert junction_scene(TrackSet.empty(), *ego, cfg) == JunctionScene()


def test_cross_traffic_holds_a_forced_crossover_and_a_stop_sign_release():
    r = _rules(forced_crossover_steps=10, cross_clear_steps=5)
    cross = JunctionScene(crossing=True)
    for _ in range(20):  # stood past the timeout while cross traffic flows: still held
        dec = r.step(0.9, 0.9, 0.0, 0.0, cross)
        assert dec.rule is SafetyRule.RED_LIGHT
    for k in range(5):  # 5 clear steps needed: the 5th step after the last crosser releases
        dec = r.step(0.9, 0.9, 0.0, 0.0, JunctionScene())
        assert (dec.rule is SafetyRule.FORCED_CROSSOVER) == (k == 4), k
    s = _rules(stop_sign_hold_steps=3, cross_clear_steps=4)
    for _ in range(10):
        assert s.step(0.0, 0.9, 0.9, 0.0, cross).rule is SafetyRule.STOP_SIGN
    rules = [s.step(0.0, 0.9, 0.9, 0.0, JunctionScene()).rule for _ in range(5)]
    assert rules == [SafetyRule.STOP_SIGN] * 3 + [SafetyRule.NONE] * 2


def test_the_forced_crossover_has_its_own_gate_over_slower_crossers():
    """crossover_clear_steps / crossover_min_speed: a forced crossover waits for that many steps with no track
    crossing faster than crossover_min_speed, while the stop-sign release keeps cross_clear_steps / scene_min_speed;
    unset, both use the stop-sign gate (the test above)."""
    cfg = TrafficRuleConfig(crossover_min_speed=1.5)
    ego = (100.0, 50.0, math.pi / 2)  # heading +y
    slow = junction_scene(_tracks([[95.0, 62.0, 2.0, 0.0]]), *ego, cfg)  # 2 m/s across, 12 m ahead
    assert not slow.crossing and slow.crossing_crossover  # below scene_min_speed 3, above 1.5
    assert junction_scene(_tracks([[95.0, 62.0, 2.0, 0.0]]), *ego, TrafficRuleConfig()).crossing_crossover is None
    r = _rules(forced_crossover_steps=10, cross_clear_steps=2, crossover_clear_steps=6, crossover_min_speed=1.5)
    for _ in range(20):  # past the timeout, a slow crosser in the junction: held
        dec = r.step(0.9, 0.9, 0.0, 0.0, slow)
        assert dec.rule is SafetyRule.RED_LIGHT and dec.crossover_clear_steps == 0
    out = [r.step(0.9, 0.9, 0.0, 0.0, JunctionScene(crossing_crossover=False)).rule for _ in range(6)]
    assert out == [SafetyRule.RED_LIGHT] * 5 + [SafetyRule.FORCED_CROSSOVER]  # the 6th clear step, not the 2nd
    s = _rules(stop_sign_hold_steps=3, cross_clear_steps=2, crossover_clear_steps=6, crossover_min_speed=1.5)
    rules = [s.step(0.0, 0.9, 0.9, 0.0, sc).rule for sc in [slow] * 3 + [JunctionScene()] * 3]
    assert rules == [SafetyRule.STOP_SIGN] * 3 + [SafetyRule.NONE] * 3  # the sign's gate ignores the slow crosser
    capped = _rules(forced_crossover_steps=10, cross_clear_steps=2, crossover_clear_steps=6, crossover_min_speed=1.5,
                    crossover_gate_max_steps=5)
    busy = [slow, slow, JunctionScene(crossing_crossover=True)]  # crossers every 3 steps, slow ones only
    out = [capped.step(0.9, 0.9, 0.0, 0.0, busy[k % 3]).rule for k in range(30)]
    k = out.index(SafetyRule.FORCED_CROSSOVER)  # never 6 clear steps: the 2-step gate takes over after 10 + 5
    assert 15 <= k <= 17 and set(out[:k]) == {SafetyRule.RED_LIGHT}
    with pytest.raises(ConfigError, match="crossover_gate_max_steps"):
        TrafficRuleConfig(crossover_gate_max_steps=-1)
    with pytest.raises(ConfigError, match="crossover_min_speed"):
        TrafficRuleConfig(crossover_min_speed=0.0)
    with pytest.raises(ConfigError, match="crossover_clear_steps"):
        TrafficRuleConfig(crossover_clear_steps=-1)


def test_traffic_moving_with_the_light_ends_a_red_hold():
    r = _rules(green_evidence_steps=3, green_after_steps=10)
    green = JunctionScene(with_light=True)
    for _ in range(10):  # the first 10 stood steps: a car that entered on the yellow proves nothing
        assert r.step(0.9, 0.9, 0.0, 0.0, green).rule is SafetyRule.RED_LIGHT
    assert r.step(0.9, 0.9, 0.0, 0.0, green).rule is SafetyRule.FORCED_CROSSOVER  # 13 steps of evidence
    r = _rules(green_evidence_steps=3, green_after_steps=0)
    seq = [green, green, JunctionScene(crossing=True, with_light=True), green, green, green]
    out = [r.step(0.9, 0.9, 0.0, 0.0, s).rule for s in seq]
    assert out == [SafetyRule.RED_LIGHT] * 5 + [SafetyRule.FORCED_CROSSOVER]  # a crosser restarts the count
    off = _rules()  # the defaults (the expert's): evidence ignored
    for _ in range(50):
        assert off.step(0.9, 0.9, 0.0, 0.0, green).rule is SafetyRule.RED_LIGHT
    with pytest.raises(ConfigError, match="green_after_steps"):
        TrafficRuleConfig(green_after_steps=-1)


def test_a_red_hold_ends_below_red_hold_release_and_after_cross_traffic():
    """Stood at a red (P 0.9), the head's P(red) sinks to 0.5: §3.7's one threshold releases at once, a hold
    with red_hold_release 0.4 goes on until P <= 0.4; with red_hold_clear also until cross_clear_steps steps
    saw no crossing track. A car that never stood (braking at 3 m/s) is not held by the hysteresis."""
    plain = _rules()
    plain.step(0.9, 0.9, 0.0, 0.0)
    assert plain.step(0.5, 0.9, 0.0, 0.0).rule is SafetyRule.NONE
    r = _rules(red_hold_release=0.4)
    r.step(0.9, 0.9, 0.0, 0.0)
    for _ in range(30):
        dec = r.step(0.5, 0.9, 0.0, 0.0)
        assert dec.stop and dec.rule is SafetyRule.RED_LIGHT
    assert dec.red_stopped_steps == 31  # held steps count towards the Forced Crossover
    assert r.step(0.4, 0.9, 0.0, 0.0).rule is SafetyRule.NONE
    assert r.step(0.5, 0.9, 0.0, 0.0).rule is SafetyRule.NONE  # released: 0.5 is no red (< 0.7)
    moving = _rules(red_hold_release=0.4)
    moving.step(0.9, 0.9, 0.0, 3.0)
    assert moving.step(0.5, 0.9, 0.0, 2.5).rule is SafetyRule.NONE
    c = _rules(red_hold_clear=True, cross_clear_steps=3)
    cross = JunctionScene(crossing=True)
    c.step(0.9, 0.9, 0.0, 0.0, cross)
    rules = [c.step(0.1, 0.9, 0.0, 0.0, s).rule for s in (cross, cross, JunctionScene(), JunctionScene(),
                                                           JunctionScene(), JunctionScene())]
    assert rules == [SafetyRule.RED_LIGHT] * 4 + [SafetyRule.NONE] * 2  # the 3rd clear step releases
    assert not _rules(red_hold_clear=True, cross_clear_steps=3).step(0.1, 0.9, 0.0, 0.0, cross).stop  # never held
    far = _rules(red_hold_release=0.4)
    far.step(0.9, 0.9, 0.0, 0.0)
    assert far.step(0.5, 0.2, 0.0, 0.0).rule is SafetyRule.NONE  # out of the junction zone: no hold
    with pytest.raises(ConfigError, match="red_hold_release"):
        TrafficRuleConfig(red_hold_release=0.8)

"""The perception overtake (idvs.control.overtake): reference-frame transforms and the ramp profile by hand; the
state machine waits, commits only with a clear oncoming lane, never overtakes a queue, a red light or near a
junction, and ends once past."""

from __future__ import annotations

import math

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import OvertakeConfig
from idvs.control.overtake import Overtaker, offset_profile
from idvs.control.planner import RouteOffset, from_reference, to_reference
from idvs.control.tracker import TrackSet
from idvs.sim.types import EgoState

CFG = OvertakeConfig(enabled=True)
STRAIGHT = RouteOffset(cross_track=0.0, heading_error=0.0, usable=True)


def tracks(*rows: tuple[float, float, float, float]) -> TrackSet:
    """(x, y, vx, vy) world rows of 4.7 x 1.95 m cars."""
    a = np.array(rows, dtype=np.float64).reshape(-1, 4)
    n = len(a)
    return TrackSet(ids=np.arange(n), xy=a[:, :2], v=a[:, 2:], heading=np.zeros(n), length=np.full(n, 4.7),
                    width=np.full(n, 1.95), confidence=np.ones(n), misses=np.zeros(n, dtype=np.int64))


def ego(t: float, x: float = 0.0, speed: float = 0.0) -> EgoState:
    return EgoState(x=x, y=0.0, yaw=0.0, speed=speed, steer_angle=0.0, t=t)


def test_reference_transforms_by_hand():
    r = RouteOffset(cross_track=0.5, heading_error=math.radians(90), usable=True)  # ego 0.5 m left, facing left
    a, l = to_reference(np.array([[2.0, 0.0]]), r)  # 2 m ahead of the ego = 2 m left of it on the reference
    assert a[0] == pytest.approx(0.0, abs=1e-12) and l[0] == pytest.approx(2.5)
    xy = from_reference(np.array([3.0, -1.0]), np.array([1.0, 0.0]), r)
    a2, l2 = to_reference(xy, r)
    np.testing.assert_allclose([a2, l2], [[3.0, -1.0], [1.0, 0.0]], atol=1e-12)


def test_offset_profile_by_hand():
    a = np.array([-1.0, 0.0, 5.5, 11.0, 20.0, 31.0, 36.5, 42.0, 50.0])
    p = offset_profile(a, 0.0, 42.0, CFG)  # ramps of 11 m: up 0..11, down 31..42
    np.testing.assert_allclose(p, [0.0, 0.0, 1.75, 3.5, 3.5, 3.5, 1.75, 0.0, 0.0])  # h(0.5) = 0.5


def test_waits_then_overtakes_a_parked_car_on_a_clear_road():
    ot = Overtaker(CFG)
    parked = tracks((10.0, 0.2, 0.0, 0.0))
    for k in range(100):  # 5 s at 20 Hz
        assert ot.step(parked, ego(0.05 * k), STRAIGHT, 0.0, math.inf) is None
    wp = ot.step(parked, ego(5.0), STRAIGHT, 0.0, math.inf)
    assert ot.phase == "drive" and wp.shape == (10, 2)
    np.testing.assert_allclose(wp[:, 0], np.arange(1, 11) * 2.25)  # 4.5 m/s x 0.5 s apart
    assert wp[:, 1].max() == pytest.approx(3.5) and np.all(wp[:, 1] >= 0)  # to the left, one lane
    # ... beside the car (x 7.65 .. 12.35) the path is a full lane over
    beside = (wp[:, 0] > 7.65 - 2.5) & (wp[:, 0] < 12.35 + 2.5)
    assert np.all(wp[beside, 1] > 2.4)
    # past the manoeuvre's end (10 + 2.35 + 11 + 3 = 26.35 m) it is over
    assert ot.step(parked, ego(30.0, x=27.0, speed=4.5), STRAIGHT, 0.0, math.inf) is None and ot.phase == ""


def test_waits_for_oncoming_traffic():
    ot = Overtaker(CFG)
    t = tracks((10.0, 0.0, 0.0, 0.0), (60.0, 3.5, -8.0, 0.0))  # an oncoming car at 8 m/s, 60 m out
    for k in range(120):
        assert ot.step(t, ego(0.05 * k), STRAIGHT, 0.0, math.inf) is None
    assert ot.phase == "wait"
    gone = tracks((10.0, 0.0, 0.0, 0.0), (-20.0, 3.5, -8.0, 0.0))  # it has passed
    assert ot.step(gone, ego(6.1), STRAIGHT, 0.0, math.inf) is not None


@pytest.mark.parametrize("case", ["queue", "red", "junction", "moving_ego", "bend"])
def test_never_overtakes(case):
    ot = Overtaker(CFG)
    t = tracks((10.0, 0.0, 0.0, 0.0), (17.5, 0.0, 0.0, 0.0)) if case == "queue" else tracks((10.0, 0.0, 0.0, 0.0))
    red = 0.9 if case == "red" else 0.0
    junction = 30.0 if case == "junction" else math.inf  # obstacle 10 m + 2.35 + 25 m clearance > 30 m
    route = RouteOffset(0.0, 0.0, usable=False, reason="plan bends") if case == "bend" else STRAIGHT
    speed = 2.0 if case == "moving_ego" else 0.0
    for k in range(200):
        assert ot.step(t, ego(0.05 * k, speed=speed), route, red, junction) is None


def test_disabled_and_bad_config():
    ot = Overtaker(OvertakeConfig())
    assert ot.step(tracks((10.0, 0.0, 0.0, 0.0)), ego(100.0), STRAIGHT, 0.0, math.inf) is None
    with pytest.raises(ConfigError, match="wait_s"):
        OvertakeConfig(wait_s=0.0)


def test_a_queue_whose_second_car_flickers_moving():
    """Town_long route 6 (session 24): a standing queue (cars at 10 and 17.5 m) whose second car's track reads
    0.65 m/s now and then. By default a frame with the flicker finds a lone standing car and keeps the wait alive
    (the queue frames only skip), so after 5 s a flicker frame starts the overtake; with queue_speed 2.0 the
    flicker is still a queue, and with queue_resets_wait every queue seen starts the wait over."""
    queue = tracks((10.0, 0.0, 0.0, 0.0), (17.5, 0.0, 0.0, 0.0))
    flicker = tracks((10.0, 0.0, 0.0, 0.0), (17.5, 0.0, 0.65, 0.0))

    def drive(cfg):
        ot, out = Overtaker(cfg), []
        for k in range(140):  # 7 s, a flicker frame every 1 s
            out.append(ot.step(flicker if k % 20 == 0 else queue, ego(0.05 * k), STRAIGHT, 0.0, math.inf))
        return [w is not None for w in out], ot

    started, ot = drive(CFG)
    assert any(started) and started.index(True) == 100 and ot.phase == "drive"  # the failure: at the 5 s flicker
    started, ot = drive(OvertakeConfig(enabled=True, queue_speed=2.0))
    assert not any(started) and ot.phase == ""
    started, ot = drive(OvertakeConfig(enabled=True, queue_resets_wait=True))
    assert not any(started) and ot.phase in ("", "wait")
    # ... and a parked car with nothing beyond is still overtaken after its 5 s
    ot = Overtaker(OvertakeConfig(enabled=True, queue_speed=2.0, queue_resets_wait=True))
    parked = tracks((10.0, 0.2, 0.0, 0.0))
    for k in range(100):
        assert ot.step(parked, ego(0.05 * k), STRAIGHT, 0.0, math.inf) is None
    assert ot.step(parked, ego(5.0), STRAIGHT, 0.0, math.inf) is not None
    with pytest.raises(ConfigError, match="queue_speed"):
        OvertakeConfig(queue_speed=0.0)

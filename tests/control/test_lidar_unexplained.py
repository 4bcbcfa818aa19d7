"""LiDAR returns no box explains (idvs.control.lidar_check.unexplained_obstacles, step 4): town_long route 4's
pedestrian beside the car's front-right corner (session 21), whom the density map never held, seen by a real
LiDAR sweep; by hand; the controller brakes for her only with the option on; bad config."""

import math

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import CollisionConfig, LidarCheckConfig, controller_config_from_dict
from idvs.control.controller import HybridController, with_standing
from idvs.control.lidar_check import unexplained_obstacles
from idvs.control.perception import Perception, objects_to_density
from idvs.control.safety import SafetyRule, collision_check
from idvs.control.tracker import TrackSet
from idvs.sensors.render import make_boxes
from idvs.sim.types import EgoState
from tests.control.test_lidar_check import lidar_sweep

PED = (0.4, -1.6)  # ego frame [m]: beside the front-right corner, as on town_long route 4 (0.1-0.6 m, 1.5-1.7 m)


@pytest.fixture(scope="module")
def ped_sweep():
    """A default-rig LiDAR sweep of a 0.5 x 0.5 x 1.7 m pedestrian at PED."""
    return lidar_sweep(make_boxes(PED[0], PED[1], 0.0, 0.0, 0.5, 0.5, 1.7, 0.3))


def test_unexplained_returns_become_standing_obstacles(ped_sweep):
    cfg = LidarCheckConfig(unexplained_range_m=8.0)
    obs = unexplained_obstacles(np.zeros((0, 7)), ped_sweep, cfg)
    assert len(obs) >= 1
    assert np.all(np.hypot(obs[:, 0] - PED[0], obs[:, 1] - PED[1]) < 0.6)  # the cells lie on her
    explained = np.array([[PED[0], PED[1], 0.0, 0.8, 0.8, 0.0, 0.9]])  # a pedestrian box the model held
    assert len(unexplained_obstacles(explained, ped_sweep, cfg)) == 0
    assert len(unexplained_obstacles(np.zeros((0, 7)), ped_sweep, LidarCheckConfig())) == 0  # off by default
    assert len(unexplained_obstacles(np.zeros((0, 7)), None, cfg)) == 0
    assert len(unexplained_obstacles(np.zeros((0, 7)), ped_sweep, LidarCheckConfig(unexplained_range_m=1.0))) == 0
    # by hand: 3 returns in one 0.5 m cell, 2 in another (below min_points), one on the ground
    pts = np.array([[3.1, 0.1, 1.0], [3.2, 0.2, 1.2], [3.3, 0.1, 0.8], [5.1, 1.1, 1.0], [5.2, 1.2, 1.0],
                    [4.0, 0.0, 0.05]])
    obs = unexplained_obstacles(np.zeros((0, 7)), pts, cfg)
    np.testing.assert_allclose(obs[:, :2], [[3.2, 0.4 / 3]], atol=1e-9)
    assert obs[0, 3] == obs[0, 4] == 0.5


def test_controller_brakes_for_an_undetected_pedestrian_only_with_the_lidar_returns(ped_sweep):
    """One step of the car creeping at 2 m/s into a tight right turn (waypoints on a 5 m arc), the density map
    empty: with lidar_check.unexplained_range_m the returns on her are obstacles inside the corridor the collision
    check sweeps along the arc, and the controller brakes; without it nothing brakes -- the map never held her."""
    ego = EgoState(x=0.0, y=0.0, yaw=0.0, speed=2.0, steer_angle=0.0, t=0.0)
    s = np.arange(1, 11) * 1.0
    R = 5.0
    wp = np.stack([R * np.sin(s / R), -R * (1 - np.cos(s / R))], 1).astype(np.float32)
    per = Perception(wp, np.array([0, 0, 0, 1], np.float32), 0.0, 0.0, objects_to_density(np.zeros((0, 7))))

    def step(unexplained):
        cfg = controller_config_from_dict({"lidar_check": {"enabled": True, "unexplained_range_m": unexplained}})
        c = HybridController(cfg)
        for _ in range(5):  # let the steering PID build up to the turn
            control, debug = c.step(per, ego, (6.0, -4.0), 4, lidar=ped_sweep)
        return control, debug

    control, debug = step(8.0)
    assert debug.unexplained >= 1
    assert debug.rule is SafetyRule.EMERGENCY_BRAKE and control.brake == 1.0 and control.throttle == 0.0
    control, debug = step(0.0)
    assert debug.unexplained == 0 and control.brake == 0.0 and debug.rule is not SafetyRule.EMERGENCY_BRAKE
    assert control.steer > 0.1  # still turning right


def test_standing_boxes_join_the_tracks_in_the_world_frame():
    """with_standing: an ego-frame box 0.5 m square 1.6 m right of an ego at (10, 5) heading +y lies at (11.6, 5.4)
    world, standing; the corridor check of a path straight ahead then hits it beside the car."""
    ego = EgoState(x=10.0, y=5.0, yaw=math.pi / 2, speed=2.0, steer_angle=0.0, t=0.0)
    box = np.array([[PED[0], PED[1], 0.0, 0.5, 0.5, 0.0, 1.0]])
    ts = with_standing(TrackSet.empty(), box, ego)
    np.testing.assert_allclose(ts.xy, [[11.6, 5.4]], atol=1e-9)
    assert ts.ids.tolist() == [-1] and ts.v.tolist() == [[0.0, 0.0]] and ts.heading[0] == pytest.approx(math.pi / 2)
    assert len(with_standing(TrackSet.empty(), np.zeros((0, 7)), ego)) == 0
    wp = np.stack([np.arange(1, 11) * 1.0, np.zeros(10)], 1)  # ego frame, straight ahead
    assert collision_check(ts, ego.x, ego.y, ego.yaw, 2.0, wp, CollisionConfig()).emergency


def test_bad_unexplained_config():
    with pytest.raises(ConfigError, match="unexplained"):
        LidarCheckConfig(unexplained_cell_m=0.0)
    with pytest.raises(ConfigError, match="unexplained"):
        LidarCheckConfig(unexplained_range_m=-1.0)
    with pytest.raises(ConfigError, match="unexplained"):
        LidarCheckConfig(unexplained_min_points=0)

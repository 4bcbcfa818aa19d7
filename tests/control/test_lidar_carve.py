"""Free-space carving of the density map's boxes (idvs.control.lidar_check, step 5): by hand (which cells a
return frees, the bins beside it, the unobserved cells near the sensor, the peeling of slices), and against real
LiDAR sweeps: a real car's exact box is left alone, a box reaching 2 m past a car's rear towards the ego is peeled
back to it, and the box of town_long route 4 (session 24) -- on the tunnel wall ahead of a real car, its corner in
the ego's corridor -- is peeled off the road the LiDAR sees to the wall."""

from dataclasses import replace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import LidarCheckConfig, controller_config_from_dict
from idvs.control.lidar_check import (
    _peel,
    carve_free_space,
    check_detections,
    free_cells,
    nearest_per_bearing,
    obstacle_points,
)
from idvs.control.perception import OBJ_LENGTH, OBJ_WIDTH, OBJ_X, OBJ_Y
from idvs.sensors.render import make_boxes
from tests.control.test_lidar_check import CAR, _box, lidar_sweep

# the sweeps of tests.control.test_lidar_check put the sensor at the ego's origin
CFG = LidarCheckConfig(enabled=True, carve_free_space=True, sensor_x_m=0.0)


def test_free_cells_by_hand():
    """One return 10 m straight ahead (1 deg bins): a cell 9 m ahead is free (0.3 m margin), 9.8 m is not, 11 m
    (hidden behind it) is not, nor is 11 m at -0.5 deg (the bin beside); 11 m at 2.5 deg (two bins away: no return
    on that bearing, so nothing stands before it) is free; a cell 2 m from the sensor is unobserved."""
    ret = np.array([[10.0, 0.0]])

    def at(r, deg):
        return [r * np.cos(np.deg2rad(deg)), r * np.sin(np.deg2rad(deg))]

    cells = np.array([at(9.0, 0.0), at(9.8, 0.0), at(11.0, 0.0), at(11.0, -0.5), at(11.0, 2.5), at(2.0, 0.0)])
    free, obs = free_cells(cells, nearest_per_bearing(ret, CFG), CFG)
    np.testing.assert_array_equal(free, [True, False, False, False, True, False])
    np.testing.assert_array_equal(obs, [True, True, True, True, True, False])
    # no returns at all: every observed cell is free
    free, obs = free_cells(cells, nearest_per_bearing(np.zeros((0, 2)), CFG), CFG)
    np.testing.assert_array_equal(free, obs)


def test_peel_by_hand():
    f, o = np.array([[1, 1], [1, 0], [0, 0], [1, 1]], bool), np.ones((4, 2), bool)
    assert _peel(f, o, 0.5) == (2, 3)  # rows 0 and 1 (half free) go from the front, row 3 from the back
    assert _peel(f, o, 1.0) == (1, 3)
    lo, hi = _peel(np.ones((3, 2), bool), o[:3], 0.5)
    assert lo == hi  # all free: nothing left
    o2 = o.copy()
    o2[0] = False  # an unobserved slice is never peeled
    assert _peel(f, o2, 0.5) == (0, 3)


@pytest.fixture(scope="module")
def sweep():
    return lidar_sweep(make_boxes(CAR[0], CAR[1], 0.0, 0.0, 4.5, 1.8, 1.5, 0.3))


def test_a_real_cars_box_is_left_alone_and_a_long_one_peeled_back(sweep):
    exact = _box(*CAR)
    nearest = nearest_per_bearing(obstacle_points(sweep, CFG), CFG)
    np.testing.assert_array_equal(carve_free_space(exact, nearest, CFG), exact)
    # the same car with its box reaching 2 m further back, towards the ego: the rays cross that part to the
    # car's rear face at x = 7.75 m
    long = _box(CAR[0] - 1.0, CAR[1], length=6.5)
    kept, rep = check_detections(long[None], sweep, CFG)
    assert rep.carved == 1 and rep.dropped == 0
    rear = kept[0, OBJ_X] - kept[0, OBJ_LENGTH] / 2
    front = kept[0, OBJ_X] + kept[0, OBJ_LENGTH] / 2
    assert rear == pytest.approx(7.75, abs=0.3) and front == pytest.approx(12.25, abs=1e-9)
    assert kept[0, OBJ_WIDTH] == pytest.approx(1.8, abs=0.3)
    # off (the default), the box is untouched
    same, rep = check_detections(long[None], sweep, LidarCheckConfig(enabled=True))
    np.testing.assert_array_equal(same[0], long)
    assert rep.carved == 0


def test_the_box_on_the_tunnel_wall_is_peeled_off_the_road():
    """Town_long route 4 (session 24), ego frame: the tunnel wall's face 4.3 m right of the ego, a real car
    (4.9 x 1.8 m, front at x = -1.15) behind right against it, and the map's 6.3 x 2.3 m box at (1.4, -2.75) --
    ahead of the car, on the wall, kept by the check (the car's front and the wall's returns lie inside it
    grown by 0.3 m). Its left side reaches y = -1.6 ... the corridor's edge is 1.3 m off the ego's centre at the
    angle the car stood. Carved, nothing of it is left ahead of the car's front."""
    pts = lidar_sweep(make_boxes([0.0, -3.6], [-4.7, -2.8], 0.0, 0.0, [60.0, 4.9], [0.8, 1.8], [5.0, 1.5], 0.3))
    phantom = _box(1.4, -2.75, length=6.3, width=2.3)
    plain, rep = check_detections(phantom[None], pts, LidarCheckConfig(enabled=True))
    assert rep.dropped == 0  # the check alone keeps it
    kept, rep = check_detections(phantom[None], pts, CFG)
    assert rep.carved == 1 and len(kept) == 1
    # what is left is the sliver behind the car's front face (x -1.75 ... -1.15), to a cell (0.25 m)
    assert kept[0, OBJ_X] - kept[0, OBJ_LENGTH] / 2 == pytest.approx(-1.75, abs=1e-9)
    assert kept[0, OBJ_X] + kept[0, OBJ_LENGTH] / 2 <= -1.15 + 0.25
    # the real car's own box stays as it is (its far side is hidden behind its near one)
    real = _box(-3.6, -2.8, length=4.9, width=1.8)
    out = carve_free_space(real, nearest_per_bearing(obstacle_points(pts, CFG), CFG), CFG)
    assert out is not None and out[OBJ_LENGTH] >= 4.9 - 0.5 and abs(out[OBJ_Y] - real[OBJ_Y]) <= 0.3


def test_bad_carve_config():
    for bad in ({"carve_cell_m": 0.0}, {"carve_azimuth_deg": -1.0}, {"carve_slice_frac": 0.0},
                {"carve_slice_frac": 1.5}, {"carve_min_range_m": -1.0}):
        with pytest.raises(ConfigError, match="carve"):
            controller_config_from_dict({"lidar_check": bad})
    assert replace(CFG, carve_free_space=False) == LidarCheckConfig(enabled=True, sensor_x_m=0.0)


def test_the_sensor_mount_is_every_rigs_lidar():
    """carve's bearings are taken about ``sensor_x_m`` / ``sensor_y_m``: every rig's LiDAR sits there."""
    from pathlib import Path

    from idvs.configio import read_yaml

    cfg = LidarCheckConfig()
    rigs = sorted((Path(__file__).resolve().parents[2] / "configs" / "sensors").glob("rig_*.yaml"))
    assert rigs
    for rig in rigs:
        lidar = [s for s in read_yaml(rig)["sensors"] if s["type"] == "sensor.lidar.ray_cast"]
        assert [(s["x"], s["y"]) for s in lidar] == [(cfg.sensor_x_m, cfg.sensor_y_m)], rig.name

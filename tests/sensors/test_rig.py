"""Rig loading and SensorSuite readings on a real World for both rigs."""

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.rig import EXPOSURE_KEY, SensorSuite, load_rig
from idvs.sensors.spec import SensorSpec
from idvs.sim.benchmark import follow_route
from idvs.sim.routegen import load_suite
from idvs.sim.world import World


@pytest.mark.parametrize("name", ["paper", "tiny"])
def test_rig_matches_interfuser_poses(name):
    rig = load_rig(name)
    cams = {s.id: s for s in rig.sensors if s.type == "sensor.camera.rgb"}
    assert sorted(s.yaw for s in cams.values()) == [-60.0, 0.0, 60.0]
    for s in cams.values():
        assert (s.x, s.y, s.z, s.fov) == (1.3, 0.0, 2.3, 100.0)
    dvs = [s for s in rig.sensors if s.type == "sensor.camera.dvs"]
    assert len(dvs) == 3 and all(any((c.yaw, c.width, c.height) == (d.yaw, d.width, d.height)
                                     for c in cams.values()) for d in dvs)
    lidar = next(s for s in rig.sensors if s.type == "sensor.lidar.ray_cast")
    assert (lidar.x, lidar.z) == (1.3, 2.5) and rig.lidar.channels == 64
    if name == "paper":
        assert (cams["rgb"].width, cams["rgb"].height, rig.lidar.bev_size, rig.lidar.bev_px_per_m) == (800, 600, 224, 8)


@pytest.mark.parametrize("line, field", [
    ("fov: wide", "sensors[0].fov"),
    ("fov: 0.0", "sensors[0].fov"),
    ("fov: 100.0, colour: red", "colour"),
])
def test_bad_rig_yaml_names_the_field(tmp_path, line, field):
    p = tmp_path / "rig_bad.yaml"
    p.write_text("name: bad\nsensors:\n  - {type: sensor.camera.rgb, id: rgb, width: 64, height: 48, " + line + "}\n")
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_rig(p)


def test_bad_sensor_type_is_rejected(tmp_path):
    p = tmp_path / "rig_bad.yaml"
    p.write_text("name: bad\nsensors:\n  - {type: sensor.camera.depth, id: d, width: 64, height: 48, fov: 90}\n")
    with pytest.raises(ConfigError, match=r"sensors\[0\]\.type"):
        load_rig(p)


@pytest.fixture(scope="module")
def spec(town, lanemap):
    return load_suite(town, lanemap, "town_long")[0]


@pytest.mark.parametrize("name", ["tiny", "paper"])
def test_suite_readings_have_the_right_shapes(spec, name):
    rig = load_rig(name)
    world = World(spec)
    world.place_ego(200.0, 6.0)
    suite = SensorSuite.from_rig(rig, world)
    first = suite.read()
    world.step(follow_route(world))
    data = suite.read()
    t0, t1 = int(round((world.t - 0.05) * 1e6)), int(round(world.t * 1e6))
    for s in rig.sensors:
        frame, x = data[s.id]
        assert frame == world.steps
        if s.type == "sensor.camera.rgb":
            assert x.shape == (s.height, s.width, 3) and x.dtype == np.uint8
        elif s.type == "sensor.camera.dvs":
            assert x.dtype == EVENT_DTYPE and len(first[s.id][1]) == 0 and len(x) > 0
            assert x["t"].min() > t0 and x["t"].max() <= t1
            assert x["x"].max() < s.width and x["y"].max() < s.height
        elif s.type == "sensor.lidar.ray_cast":
            assert x.ndim == 2 and x.shape[1] == 4 and x.dtype == np.float32 and len(x) > 1000
    assert data["gps"][1].shape == (2,) and data["imu"][1].shape == (7,) and isinstance(data["speed"][1], float)
    exposure = data[EXPOSURE_KEY]
    assert exposure[0] == world.steps
    assert set(exposure[1]) == {s.id for s in rig.sensors if s.type == "sensor.camera.rgb"}
    assert all(lo <= e <= hi for e in exposure[1].values() for lo, hi in [suite.camera_cfg.model.exposure_limits])


def test_the_cameras_report_their_exposure_which_names_the_light(spec):
    """EXPOSURE_KEY: the tiny rig's front camera settles (2 s, tau 0.8 s) to a ~1e-4 exposure at noon, >= 5x that
    at dusk and >= 100x at night (a real camera's metadata; the lamp check's dusk band reads it)."""
    from dataclasses import replace

    from idvs.sim.routes import LightingSegment

    settled = {}
    for light in ("noon", "dusk", "night"):
        world = World(replace(spec, lighting=(LightingSegment(0.0, light),)))
        world.place_ego(200.0, 6.0)
        rig = load_rig("tiny")
        suite = SensorSuite.from_rig(replace(rig, sensors=[s for s in rig.sensors if s.id == "rgb"]), world)
        for _ in range(40):
            data = suite.read()
            world.step(follow_route(world))
        settled[light] = data[EXPOSURE_KEY][1]["rgb"]
        assert settled[light] == suite.exposure("rgb")
    assert settled["dusk"] > 5 * settled["noon"] and settled["night"] > 100 * settled["noon"]


def test_dvs_substeps_and_legacy_suite(spec):
    world = World(spec)
    world.place_ego(200.0, 6.0)
    rig = load_rig("tiny")
    suite = SensorSuite(list(rig.sensors), world, rig.lidar, dvs_substeps=2)
    suite.read()
    world.step(follow_route(world))
    ev = suite.read()["dvs"][1]
    assert np.all(np.diff(ev["t"][ev["t"] <= ev["t"].max()]) >= -50000)  # sub-step chunks, each sorted
    assert ev["t"].min() > int(round((world.t - 0.05) * 1e6))
    legacy = SensorSuite([SensorSpec("sensor.other.gnss", "gps"), SensorSpec("sensor.speedometer", "speed")], world)
    assert set(legacy.read()) == {"gps", "speed"}

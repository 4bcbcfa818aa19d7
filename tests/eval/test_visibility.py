"""The visibility measurement: CNR / saturation / DVS counts on hand-made frames, the condition rules on
hand-made lighting states, and one short closed-loop run through `idvs profile visibility`."""

import json

import numpy as np
import pytest

from idvs.cli import main
from idvs.eval.actors import ActorScene, id_buffer, owned_boxes
from idvs.eval.visibility import (
    CONDITIONS,
    CameraContext,
    TunnelExitClock,
    VisibilityConfig,
    camera_in_tunnel,
    condition_mask,
    condition_names,
    measure_objects,
    oncoming_headlights,
)
from idvs.sensors.camera import Intrinsics, camera_pose
from idvs.sensors.render import Boxes, make_boxes, pedestrian_boxes, vehicle_boxes
from idvs.sensors.spec import SensorSpec
from idvs.sim.lighting import LightingPreset, LightingState

CFG = VisibilityConfig()  # min_pixels 12, ring 3 px, CNR > 3, >= 5 events and >= 3x the ring's density


def _scene(h: int = 20, w: int = 20):
    """A 4 x 4 object at rows / cols 8..11; its ring (3 px) is rows / cols 5..14 minus the object: 84 px."""
    ids = np.full((h, w), -1)
    ids[8:12, 8:12] = 0
    ring = np.zeros((h, w), bool)
    ring[5:15, 5:15] = True
    ring[8:12, 8:12] = False
    return ids, ring


def _gray(y: np.ndarray) -> np.ndarray:
    return np.repeat(y.astype(np.uint8)[..., None], 3, axis=2)  # R = G = B: the Rec. 709 luminance is y


def test_cnr_divides_the_contrast_by_the_temporal_noise_not_the_texture():
    ids, ring = _scene()
    checker = (np.add.outer(np.arange(20), np.arange(20)) % 2).astype(float)
    y = np.full((20, 20), 200.0)  # outside the ring: must not count
    y[ring] = 50 + 10 * checker[ring]  # 42 px at 50, 42 at 60: mean 55 (texture, not noise)
    y[ids == 0] = 100 + 10 * checker[ids == 0]  # 8 at 100, 8 at 110: mean 105
    y2 = y.copy()  # the second read-out differs by +-4 on every pixel: (Y - Y')^2 / 2 = 8 LSB^2
    y2[::2] += 4
    y2[1::2] -= 4
    st = measure_objects(_gray(y), np.zeros((20, 20)), ids, CFG, _gray(y2))
    assert st.actor.tolist() == [0] and st.pixels.tolist() == [16] and st.ring_pixels.tolist() == [84]
    assert st.rect.tolist() == [[8, 12, 8, 12]]
    assert st.cnr[0] == pytest.approx(50 / np.sqrt(8 + 1 / 12))  # |105 - 55| / sigma_n
    assert st.rgb_visible[0] and st.saturated[0] == 0
    y2[:] = y + 40 * (2 * checker - 1)  # noise sigma 40 / sqrt(2) = 28 LSB buries the 50 LSB step
    st = measure_objects(_gray(y), np.zeros((20, 20)), ids, CFG, _gray(np.clip(y2, 0, 255)))
    assert st.cnr[0] < 3 and not st.rgb_visible[0]


def test_noise_free_frame_uses_the_quantisation_floor():
    ids, ring = _scene()
    y = np.full((20, 20), 50.0)
    y[ids == 0] = 51.0
    st = measure_objects(_gray(y), np.zeros((20, 20)), ids, CFG, _gray(y))
    assert st.cnr[0] == pytest.approx(1 / np.sqrt(1 / 12))  # 3.46: noise-free, floored at 1/12 LSB^2


def test_saturated_fraction_counts_any_channel_at_255():
    ids, _ = _scene()
    img = np.full((20, 20, 3), 80, np.uint8)
    img[8, 8] = (255, 10, 10)
    img[9, 9] = (10, 10, 255)
    img[2, 2] = (255, 255, 255)  # outside the object
    st = measure_objects(img, np.zeros((20, 20)), ids, CFG, img)
    assert st.saturated[0] == pytest.approx(2 / 16)


@pytest.mark.parametrize("obj_events, ring_events, visible", [
    (6, 8, True),  # 6 / 16 = 0.375 >= 3 x 8 / 84 = 0.286
    (6, 11, False),  # 0.375 < 3 x 11 / 84 = 0.393
    (4, 0, False),  # fewer than 5 events
    (5, 0, True),
])
def test_dvs_visible_needs_five_events_and_three_times_the_ring_density(obj_events, ring_events, visible):
    ids, ring = _scene()
    ev = np.zeros((20, 20), int)
    ev[np.nonzero(ids == 0)[0][:obj_events], np.nonzero(ids == 0)[1][:obj_events]] = 1
    rr, cc = np.nonzero(ring)
    ev[rr[:ring_events], cc[:ring_events]] = 1
    ev[0, 0] = 50  # outside the ring: must not count
    st = measure_objects(_gray(np.full((20, 20), 90)), ev, ids, CFG, _gray(np.full((20, 20), 90)))
    assert (st.events[0], st.ring_events[0], bool(st.dvs_visible[0])) == (obj_events, ring_events, visible)


def test_small_objects_are_left_out_and_rings_clip_at_the_border():
    ids = np.full((20, 20), -1)
    ids[0:4, 0:4] = 3  # 16 px in the corner: ring = 7 x 7 - 16 = 33 px
    ids[15:18, 15:18] = 5  # 9 px < min_pixels
    st = measure_objects(_gray(np.full((20, 20), 90)), np.zeros((20, 20)), ids, CFG, _gray(np.full((20, 20), 90)))
    assert st.actor.tolist() == [3] and st.ring_pixels.tolist() == [33]


# ------------------------------------------------------------------------------------------ conditions
def _lighting(base: str, elevation: float = 10.0, azimuth: float = 0.0, in_tunnel: bool = False,
              to_exit: float = np.inf, to_entry: float = np.inf) -> LightingState:
    p = LightingPreset(elevation, azimuth, 1.0, 0.5, base == "night", base != "noon")
    return LightingState("tunnel" if in_tunnel else base, base, p, in_tunnel, 0.008, to_exit, to_entry)


EAST = np.array([1.0, 0.0, 0.0])


def _ctx(lt, forward=EAST, in_tunnel=False, since=np.inf, oncoming=False) -> CameraContext:
    return CameraContext(lt, forward, in_tunnel, since, oncoming)


@pytest.mark.parametrize("elevation, glare", [(29.0, True), (31.0, False), (-5.0, False)])
def test_glare_is_the_sun_within_30_deg_of_the_axis_and_above_the_horizon(elevation, glare):
    names = condition_names(condition_mask(_ctx(_lighting("dusk", elevation, 0.0)), CFG))
    assert names == (("dusk", "glare") if glare else ("dusk",))


def test_glare_off_axis_and_the_glare_preset_is_no_time_of_day():
    assert condition_names(condition_mask(_ctx(_lighting("glare", 4.0, 0.0)), CFG)) == ("glare",)
    assert condition_names(condition_mask(_ctx(_lighting("glare", 4.0, 0.0), forward=-EAST), CFG)) == ()


def test_tunnel_exit_lasts_two_seconds_after_the_camera_leaves():
    clock = TunnelExitClock()
    assert clock.update(0.0, False) == np.inf  # never in a tunnel yet
    assert clock.update(0.05, True) == np.inf
    assert clock.update(0.10, False) == 0.0
    assert clock.update(0.10 + 1.9, False) == pytest.approx(1.9)
    assert clock.update(0.10 + 2.1, False) == pytest.approx(2.1)
    lt = _lighting("noon", 65.0)
    assert condition_names(condition_mask(_ctx(lt, since=1.9), CFG)) == ("noon", "tunnel_exit")
    assert condition_names(condition_mask(_ctx(lt, since=2.1), CFG)) == ("noon",)


def test_inside_a_tunnel_is_only_tunnel_and_the_camera_offset_counts():
    lt = _lighting("night", -20.0, in_tunnel=True, to_exit=1.0)
    assert not camera_in_tunnel(lt, 1.3) and camera_in_tunnel(lt, 0.5)  # the camera is 1.3 m ahead of the ego
    assert camera_in_tunnel(_lighting("noon", to_entry=1.0), 1.3)
    assert not camera_in_tunnel(_lighting("noon", to_entry=2.0), 1.3)
    assert condition_names(condition_mask(_ctx(lt, in_tunnel=True, oncoming=True), CFG)) == ("tunnel",)


def test_oncoming_headlights_only_count_at_night():
    assert condition_names(condition_mask(_ctx(_lighting("night", -20.0), oncoming=True), CFG)) == \
        ("night", "night_headlights")
    assert condition_names(condition_mask(_ctx(_lighting("dusk", 8.0, 180.0), oncoming=True), CFG)) == ("dusk",)
    assert len(CONDITIONS) == 7


@pytest.mark.parametrize("x, yaw, static, seen", [
    (20.0, np.pi, 0, True),  # 20 m ahead, driving towards the camera
    (20.0, 0.0, 0, False),  # driving away: its rear faces the camera
    (20.0, np.pi, 1, False),  # parked
    (60.0, np.pi, 0, False),  # beyond headlight_range_m
    (-20.0, 0.0, 0, False),  # behind the camera
])
def test_oncoming_headlights_geometry(x, yaw, static, seen):
    spec = SensorSpec("sensor.camera.rgb", "rgb", x=1.3, z=2.3, width=128, height=96, fov=100.0)
    o, R = camera_pose((0.0, 0.0, 0.0), spec)
    veh = np.array([[7, x, -3.5, yaw, 4.5, 1.8, 8.0, static, 1.5]])  # id x y yaw l w speed static h
    assert oncoming_headlights(veh, o, R, Intrinsics(128, 96, 100.0), CFG) is seen


# -------------------------------------------------------------------------------------------- id buffer
def test_owned_boxes_equals_one_build_per_row():
    veh = np.array([[1, 10.0, 2.0, 0.3, 4.5, 1.8, 5.0, 0, 1.5],  # id x y yaw l w speed static h
                    [2, 14.0, -3.0, 2.0, 9.0, 2.5, 0.0, 1, 3.2],  # a truck: no cabin box
                    [3, 30.0, 0.0, -1.0, 4.0, 1.7, 3.0, 0, 1.5]])
    peds = np.array([[5, 3.0, 1.0, 0.5, 1.2, 0.3, 0], [6, 3.4, 1.0, 2.5, 0.0, 0.0, 2]])  # id x y yaw v phase mode
    for build, rows in ((lambda r: vehicle_boxes(r, True, 6.0), veh), (pedestrian_boxes, peds)):
        boxes, owner = owned_boxes(build, rows, 1)
        for k in range(len(rows)):
            one = build(rows[k:k + 1]).centre
            mine = boxes.centre[owner == k]
            assert mine.shape == one.shape
            np.testing.assert_allclose(np.sort(mine, axis=0), np.sort(one, axis=0))


def test_id_buffer_keeps_only_the_unoccluded_pixels_of_each_actor():
    spec = SensorSpec("sensor.camera.rgb", "rgb", x=0.0, z=1.0, width=64, height=48, fov=90.0)
    o, R = camera_pose((0.0, 0.0, 0.0), spec)
    intr = Intrinsics(64, 48, 90.0)
    parts = [make_boxes(10.0, 0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 0.5),  # actor 0: 10 m ahead
             make_boxes(20.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.5),  # actor 1: behind it, smaller: hidden
             make_boxes(10.0, 6.0, 0.0, 0.0, 1.0, 2.0, 2.0, 0.5),  # occluder (a wall) ...
             make_boxes(20.0, 12.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.5)]  # ... hiding actor 2 behind it
    sc = ActorScene(Boxes.cat(parts), np.array([0, 1, -1, 2]), np.zeros(3, np.int64), np.arange(3),
                    np.array([[10.0, 0.0], [20.0, 0.0], [20.0, 12.0]]))
    ids = id_buffer(sc, o, R, intr, intr.rays(), 100.0)
    assert (ids == 0).sum() > 12 and (ids == 1).sum() == 0 and (ids == 2).sum() == 0
    assert set(np.unique(ids)) == {-1, 0}


# ------------------------------------------------------------------------------------------ end to end
def test_profile_visibility_writes_wellformed_json_and_figure(tmp_path, capsys):
    out, fig = tmp_path / "vis.json", tmp_path / "vis.png"
    assert main(["profile", "visibility", "--suite", "town_short", "--max-routes", "1", "--max-steps", "60",
                 "--every", "10", "--json", str(out), "--figure", str(fig)]) == 0
    assert "noon" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert set(doc["conditions"]) == set(CONDITIONS)
    for c in doc["conditions"].values():
        assert set(c) >= {"objects", "rgb_visible", "dvs_visible", "rgb_saturated"}
        for k in ("rgb_visible", "dvs_visible", "rgb_saturated"):
            assert c[k] is None if c["objects"] == 0 else 0.0 <= c[k] <= 1.0
    assert doc["conditions"]["noon"]["objects"] > 0  # town_short is all noon
    assert doc["suite"] == "town_short" and doc["every"] == 10 and doc["rig"] == "tiny"
    assert isinstance(doc["commit"], str) and isinstance(doc["sensor_config_hash"], str)
    assert doc["routes"][0]["steps"] == 60 and doc["routes"][0]["measured_steps"] == 5  # steps 10..50
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_guarded_ring_ignores_the_objects_own_edge_events():
    """A moving object fires just outside its silhouette too: the adjacent ring rejects it, the guarded one
    (from 4 px outside the rectangle, 3 px wide: 18 x 18 - 12 x 12 = 180 px here) does not."""
    ids, ring = _scene()
    ev = np.zeros((20, 20), int)
    ev[8:12, 8:10] = 1  # 8 events on the object: 0.5 per px
    ev[7, 6:14] = ev[12, 6:14] = 1  # 16 edge events in the adjacent ring: 3 x 16 / 84 = 0.57 > 0.5
    ev[0, 0] = 9  # outside both rings
    img = _gray(np.full((20, 20), 90))
    st = measure_objects(img, ev, ids, CFG, img)
    assert st.events[0] == 8 and st.ring_events[0] == 16
    assert not st.dvs_visible[0] and st.dvs_visible_guard[0]
    ev[1, 1:19] = 1  # 18 events in the guarded ring: 3 x 18 / 180 = 0.3 < 0.5, still visible
    ev[2:19, 1] = 1  # 17 more: 3 x 35 / 180 = 0.58 > 0.5, now the surround is as busy as the object
    assert not measure_objects(img, ev, ids, CFG, img).dvs_visible_guard[0]

"""The focus camera (rig_tiny_focus.yaml): a narrow-FOV render for InterFuser's focus view instead of a crop."""

import math
from dataclasses import asdict

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.data.shards import camera_roles, focus_camera
from idvs.sensors.render import LAMP_SIZE_M
from idvs.sensors.rig import RGB, load_rig, rig_path
from idvs.sensors.views import make_views
from idvs.train.augment import ViewGeometry
from paper_repro.focus_geometry import focus_focal_px, head_geometry, line_margins


def test_the_focus_camera_is_not_a_view_role_and_its_fov_is_the_views():
    rig = load_rig("tiny_focus")
    fc = focus_camera(rig)
    assert fc is not None and fc.id == "rgb_focus" and fc.type == RGB
    roles = camera_roles(rig, RGB)
    assert {r: s.id for r, s in roles.items()} == {"front": "rgb", "left": "rgb_left", "right": "rgb_right"}
    assert focus_camera(load_rig("tiny")) is None
    g = ViewGeometry.from_rig(asdict(rig))
    assert g.tan_half_fov["rgb_focus"] == pytest.approx(math.tan(math.radians(18.0)))
    tiny = ViewGeometry.from_rig(asdict(load_rig("tiny")))  # the crop: 32 of the 128 px front at 100 deg
    assert tiny.tan_half_fov["rgb_focus"] == pytest.approx(32 / 128 * math.tan(math.radians(50.0)))
    assert g.tan_half_fov["rgb_front"] == tiny.tan_half_fov["rgb_front"]


def test_a_focus_camera_that_is_not_an_rgb_camera_is_refused(tmp_path):
    text = rig_path("tiny_focus").read_text()
    for bad in ("focus_camera: nope", "focus_camera: dvs"):
        p = tmp_path / "rig_bad.yaml"
        p.write_text(text.replace("focus_camera: rgb_focus", bad))
        with pytest.raises(ConfigError, match="focus_camera"):
            load_rig(p)


def test_make_views_area_resizes_the_focus_render():
    front = np.zeros((96, 128, 3), np.uint8)
    side = np.zeros((72, 96, 3), np.uint8)
    focus = np.zeros((96, 96, 3), np.uint8)
    focus[45:48, 45:48, 0] = 240  # a 3 x 3 px red lamp
    v = make_views(front, side, side, 96, 64, 32, 64, focus)
    assert v["focus"].shape == (64, 64, 3)
    # area resampling keeps the lamp's energy (x (64 / 96)^2), all of it in the red channel
    assert float(v["focus"][..., 0].astype(float).sum()) == pytest.approx(9 * 240 * (64 / 96) ** 2, rel=0.02)
    assert v["focus"][..., 1:].max() == 0
    crop = make_views(front, side, side, 96, 64, 32, 64)  # without the render: the crop of the black front
    assert crop["focus"].max() == 0


def test_every_signal_head_at_the_line_is_in_the_focus_view_and_its_lamp_spans_a_rendered_pixel():
    g = head_geometry()
    at_line = g["back_m"] == 1.0
    worst = float(np.abs(g["azimuth_deg"][at_line]).max())
    f, _, half = focus_focal_px("tiny_focus")
    assert half >= worst and half >= float(g["elevation_deg"].max())
    assert LAMP_SIZE_M * f / float(g["dist_m"][at_line].max()) >= 1.0  # every lamp at the line spans >= 1 ray
    f_crop, _, _ = focus_focal_px("tiny")
    assert LAMP_SIZE_M * f_crop / float(g["dist_m"][at_line].min()) < 1.0  # the crop: < 1 ray even at the nearest


def test_the_focus_view_shows_the_lit_lamp_from_the_stop_line(suites):
    """A car 3.5 m (centre) before each signal line of the first town_short routes, at noon: the lit lamp's
    colour in the focus view at the lamp's projected pixel -- clear in the focus camera's view at every line,
    and clearer than in the crop of the front."""
    rigs = {name: load_rig(name) for name in ("tiny_focus", "tiny")}
    m = line_margins(suites["town_short"][:4], rigs)
    focus, crop = np.array(m["tiny_focus"]), np.array(m["tiny"])
    assert len(focus) >= 5 and not np.isnan(focus).any()
    assert focus.min() > 30.0, (focus, crop)  # uint8 levels; measured 59-159: the lit colour stands out at every line
    assert focus.mean() > crop.mean() + 30.0, (focus, crop)  # measured: 92.4 vs 34.2 (the crop: 2 lines of 5 over 30)


def test_every_shipped_checkpoint_matches_its_rig_and_the_crop_default_is_not_hashed():
    """A field added at a default that changes no output (views.focus_camera = "") leaves the sensor hash of
    data and checkpoints recorded before it alone; any other value is hashed."""
    import json
    from dataclasses import replace

    from idvs.configio import REPO_ROOT
    from idvs.sensors.provenance import sensor_hash

    for name in ("interfuser_tiny", "interfuser_dvs_tiny", "snn_aft_tiny"):
        rec = json.loads((REPO_ROOT / "checkpoints" / f"{name}.json").read_text())
        assert sensor_hash(rec["model_config"]["model"]["rig"]) == rec["sensor_hash"], name
    tiny = load_rig("tiny")
    assert sensor_hash(tiny) == "f91c92d5481398a9"  # the hash the tiny checkpoints of sessions 13-18 recorded
    assert sensor_hash(replace(tiny, views=replace(tiny.views, focus_camera="rgb"))) != sensor_hash(tiny)


def test_the_lamp_face_preset_is_a_sensor_change_and_the_default_is_not():
    """RenderConfig.lamp_face_only is left out of the sensor hash at its default (False: the shipped checkpoints'
    hashes hold, the test above), and the `lamp_face` camera preset that sets it gives a rig another hash."""
    from dataclasses import replace

    from idvs.sensors.camera import load_camera_config
    from idvs.sensors.provenance import sensor_hash

    assert not load_camera_config("realistic").render.lamp_face_only
    assert load_camera_config("lamp_face").render.lamp_face_only
    rig = load_rig("tiny_focus")
    assert sensor_hash(replace(rig, camera="lamp_face")) != sensor_hash(rig)

"""InterFuser(DVS) forward: output contract, token layout derived from the config, attention diagnostics."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from idvs.data.density import DENSITY_R
from idvs.data.labels import N_WAYPOINTS
from idvs.models.config import load_model_config
from idvs.models.inputs import input_shapes, random_batch, shapes_of
from idvs.models.interfuser import build_model, fuse_for_inference, square_view
from idvs.models.outputs import ModelOutput
from tests.models.conftest import MICRO_SHAPES, micro_config


def _check_output(out: ModelOutput, b: int) -> None:
    assert isinstance(out, ModelOutput)
    assert out.waypoints.shape == (b, N_WAYPOINTS, 2)
    assert out.traffic_light.shape == (b, 4)
    assert out.stop_sign.shape == (b,) and out.junction.shape == (b,)
    assert out.density_logit.shape == (b, DENSITY_R, DENSITY_R)
    assert out.density_meta.shape == (b, DENSITY_R, DENSITY_R, 6)
    for t in (out.waypoints, out.traffic_light, out.density_logit, out.density_meta):
        assert torch.isfinite(t).all()


@pytest.mark.parametrize("name", ["interfuser_tiny", "interfuser_dvs_tiny"])
def test_tiny_models_forward(name):
    cfg = load_model_config(name).model
    model = build_model(cfg)
    batch = random_batch(input_shapes(cfg.rig), 2)
    out = model(batch)
    _check_output(out, 2)
    assert out.attention is None  # off by default
    assert model.token_layout(shapes_of(batch)) == model.nominal_layout
    # 6x6 / 4x4 grids at stride 16 + one global token per view; the DVS frames mapped onto the view squares
    n = 125 if name == "interfuser_tiny" else 125 + 37 + 17 + 17
    assert model.nominal_layout.n_tokens == n


def test_dvs_geometry_sensor_vs_view():
    cfg = load_model_config("interfuser_dvs_tiny").model
    assert cfg.dvs_geometry == "view"
    grids = {s.name: s.grid for s in build_model(replace(cfg, dvs_geometry="sensor")).nominal_layout.sources}
    assert (grids["dvs_front"], grids["dvs_left"]) == ((6, 8), (5, 6))  # 96 x 128 and 72 x 96 frames
    grids = {s.name: s.grid for s in build_model(cfg).nominal_layout.sources}
    assert (grids["dvs_front"], grids["dvs_left"], grids["dvs_right"]) == ((6, 6), (4, 4), (4, 4))


def test_square_view_matches_hand_computed_maps():
    x = torch.arange(2 * 96 * 128, dtype=torch.float32).reshape(1, 2, 96, 128)
    assert torch.equal(square_view(x, 96), x[..., :, 16:112])  # 1:1: the centre square, exactly
    y = torch.arange(2 * 8 * 12, dtype=torch.float32).reshape(1, 2, 8, 12)
    half = square_view(y, 4)  # 8 x 12 -> 4 x 6 by 2 x 2 means, then columns 1..4
    blocks = y.reshape(1, 2, 4, 2, 6, 2).mean(dim=(3, 5))
    assert torch.allclose(half, blocks[..., 1:5])
    assert square_view(torch.ones(1, 2, 72, 96), 64).shape == (1, 2, 64, 64)
    assert torch.allclose(square_view(torch.ones(1, 2, 72, 96), 64), torch.ones(1, 2, 64, 64))  # density kept


@pytest.mark.parametrize("over", [
    {},
    {"dvs_views": ()},
    {"rgb_views": ("front",), "dvs_views": ("front",)},
    {"rgb_views": ("front", "focus"), "lidar": False},
    {"rgb_views": (), "lidar": True, "dvs_views": ("left", "right"), "dvs_init": "scratch"},
])
def test_token_count_follows_config(over):
    cfg = micro_config(**over)
    model = build_model(cfg)
    batch = random_batch(MICRO_SHAPES, 2)
    layout = model.token_layout(MICRO_SHAPES)
    assert layout.names == cfg.sources
    # stride 16 with ceil rounding: 48 -> 3, 32 -> 2, 64 -> 4, 36 -> 3
    expect = {"rgb_front": (3, 3), "rgb_left": (2, 2), "rgb_right": (2, 2), "rgb_focus": (2, 2), "lidar": (3, 3),
              "dvs_front": (3, 4), "dvs_left": (3, 3), "dvs_right": (3, 3)}
    assert {s.name: s.grid for s in layout.sources} == {s: expect[s] for s in cfg.sources}
    assert layout.n_tokens == sum(expect[s][0] * expect[s][1] + 1 for s in cfg.sources)
    seen = model.tokenizer(model.feature_maps(batch))
    assert seen[0].shape == (2, layout.n_tokens, cfg.embed_dim) and seen[1] == layout
    _check_output(model(batch), 2)


def test_any_dvs_size():
    model = build_model(micro_config())
    for dvs in [(2, 48, 48), (2, 17, 23)]:  # view-sized and odd sizes
        shapes = {**MICRO_SHAPES, "dvs_front": dvs}
        batch = random_batch(shapes, 1)
        _check_output(model(batch), 1)
        h, w = dvs[1:]
        assert model.token_layout(shapes)["dvs_front"].grid == (-(-h // 16), -(-w // 16))


def test_attention_diagnostics():
    cfg = micro_config()
    model = build_model(cfg).eval()
    batch = random_batch(MICRO_SHAPES, 2)
    with torch.no_grad():
        plain = model(batch)
        out = model(batch, return_attention=True)
    torch.testing.assert_close(out.waypoints, plain.waypoints)
    torch.testing.assert_close(out.density_logit, plain.density_logit)
    att = out.attention
    n = model.token_layout(MICRO_SHAPES).n_tokens
    for key in ("encoder", "decoder/density", "decoder/traffic", "decoder/waypoints"):
        assert att[key].shape == (2, n)
        total = sum(att[f"{key}/{s}"] for s in cfg.sources)
        torch.testing.assert_close(total, torch.ones(2))


def test_backward_reaches_every_parameter():
    model = build_model(micro_config())
    batch = random_batch(MICRO_SHAPES, 2)
    out = model(batch)
    (out.waypoints.sum() + out.traffic_light.sum() + out.stop_sign.sum() + out.junction.sum()
     + out.density_logit.sum() + out.density_meta.sum()).backward()
    dead = [k for k, p in model.named_parameters() if p.grad is None]
    assert not dead


def test_command_conditions_waypoints():
    model = build_model(micro_config()).eval()
    batch = random_batch(MICRO_SHAPES, 1)
    with torch.no_grad():
        a = model(batch).waypoints
        batch.command = batch.command % 6 + 1  # another RoadOption
        b = model(batch).waypoints
    assert not torch.allclose(a, b)


def test_fused_inference_matches():
    model = build_model(micro_config()).eval()
    batch = random_batch(MICRO_SHAPES, 2)
    with torch.no_grad():
        a, b = model(batch), fuse_for_inference(model)(batch)
    torch.testing.assert_close(a.waypoints, b.waypoints, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(a.density_meta, b.density_meta, atol=1e-4, rtol=1e-4)

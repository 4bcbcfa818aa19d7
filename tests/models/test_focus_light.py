"""The focus-view light path (``light_focus``, heads.FocusLightHead): it starts as the query head alone, it is
trained by the light loss, and it sees a small lit blob wherever it is in the view."""

from __future__ import annotations

import pytest
import torch

from idvs.configio import ConfigError
from idvs.models.heads import FocusLightHead
from idvs.models.inputs import random_batch
from idvs.models.interfuser import build_model
from tests.models.conftest import MICRO_SHAPES, micro_config


def test_the_path_starts_as_the_query_head_alone():
    """With its output layer at zero the light logits equal those of the same weights without the path; every
    other tensor loads unchanged into the model with it."""
    torch.manual_seed(0)
    plain = build_model(micro_config()).eval()
    with_path = build_model(micro_config(light_focus=8)).eval()
    missing = with_path.load_state_dict(plain.state_dict(), strict=False).missing_keys
    assert missing and all(k.startswith("heads.focus_light.") for k in missing)
    batch = random_batch(MICRO_SHAPES, 2)
    with torch.no_grad():
        a, b = plain(batch), with_path(batch)
    assert torch.equal(a.traffic_light, b.traffic_light) and torch.equal(a.waypoints, b.waypoints)


def test_the_light_loss_trains_the_path():
    model = build_model(micro_config(light_focus=8))
    batch = random_batch(MICRO_SHAPES, 2)
    torch.nn.functional.cross_entropy(model(batch).traffic_light, torch.tensor([0, 2])).backward()
    head = model.heads.focus_light
    assert head.out.weight.grad.abs().sum() > 0 and head.out.bias.grad.abs().sum() > 0
    # the body gets its gradient once the output layer is off zero (the first optimiser step)
    torch.nn.init.normal_(head.out.weight)
    model.zero_grad()
    torch.nn.functional.cross_entropy(model(batch).traffic_light, torch.tensor([0, 2])).backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in head.body.parameters())


def test_a_lit_blob_reads_the_same_anywhere_in_the_view():
    """Convolutions and a global max: a 2 x 2 red blob moved by an even number of pixels (the 2 x 2 pool's grid),
    away from the borders, gives the same logits, and a red blob differs from a green one."""
    torch.manual_seed(1)
    head = FocusLightHead(3, 8).eval()
    torch.nn.init.normal_(head.out.weight)

    def view(y: int, x: int, rgb: tuple[float, float, float]) -> torch.Tensor:
        img = torch.full((1, 3, 64, 64), -1.0)
        img[0, :, y:y + 2, x:x + 2] = torch.tensor(rgb)[:, None, None]
        return img

    red = (2.0, -1.0, -1.0)
    with torch.no_grad():
        a, b = head(view(10, 12, red)), head(view(40, 50, red))
        g = head(view(10, 12, (-1.0, 2.0, -1.0)))
    assert torch.allclose(a, b, atol=1e-6)
    assert not torch.allclose(a, g, atol=1e-3)


def test_bad_configs_are_refused():
    with pytest.raises(ConfigError, match="light_focus: needs the focus view"):
        micro_config(light_focus=8, rgb_views=("front", "left", "right"))
    with pytest.raises(ConfigError, match="light_focus: need >= 0"):
        micro_config(light_focus=-1)


def test_without_the_query_the_path_decides_alone():
    """light_query: false -- the light logits are exactly the focus path's; the query's light layer is gone (a
    checkpoint with it loads, that layer skipped)."""
    torch.manual_seed(2)
    model = build_model(micro_config(light_focus=8, light_query=False)).eval()
    assert model.heads.light is None
    torch.nn.init.normal_(model.heads.focus_light.out.weight)
    batch = random_batch(MICRO_SHAPES, 2)
    with torch.no_grad():
        assert torch.equal(model(batch).traffic_light, model.heads.focus_light(batch.rgb_focus))
    with pytest.raises(ConfigError, match="light_query: false needs the focus light path"):
        micro_config(light_query=False)


def _blob(y: int, x: int, rgb: tuple[float, float, float], size: int = 64, level: float = -1.0) -> torch.Tensor:
    img = torch.full((1, 3, size, size), level)
    img[0, :, y:y + 2, x:x + 2] = torch.tensor(rgb)[:, None, None]
    return img


def test_a_windowed_path_sees_only_its_window():
    """light_focus_window (row0, row1, col0, col1): a red blob outside the window reads as no blob at all, one
    inside it does not -- a tail light low in the view is not a lamp; the same blob moved inside the window reads
    the same (the window is the view the convolutions and the max see)."""
    torch.manual_seed(3)
    head = FocusLightHead(3, 8, window=(8, 32, 32, 64)).eval()
    torch.nn.init.normal_(head.out.weight)
    red = (2.0, -1.0, -1.0)
    with torch.no_grad():
        blank = head(torch.full((1, 3, 64, 64), -1.0))
        low, left = head(_blob(48, 50, red)), head(_blob(16, 10, red))  # below row 32 / left of column 32
        a, b = head(_blob(16, 40, red)), head(_blob(20, 48, red))  # both away from the window's borders
    assert torch.equal(low, blank) and torch.equal(left, blank)
    assert not torch.allclose(a, blank, atol=1e-3)
    assert torch.allclose(a, b, atol=1e-6)
    with pytest.raises(ValueError, match="outside the"):
        head(torch.zeros(1, 3, 16, 16))


def test_the_mean_pool_reads_the_windows_look_beside_the_max():
    """pool max_mean: the output layer reads 4C features (max and mean of the 2C maps); the same blob on a
    brighter background gives other logits where max alone might not move, and "max" keeps 2C inputs."""
    torch.manual_seed(4)
    head = FocusLightHead(3, 8, window=(8, 32, 32, 64), pool="max_mean").eval()
    assert head.out.in_features == 32 and FocusLightHead(3, 8).out.in_features == 16
    torch.nn.init.normal_(head.out.weight)
    red = (2.0, -1.0, -1.0)
    with torch.no_grad():
        dark, bright = head(_blob(16, 40, red, level=-1.0)), head(_blob(16, 40, red, level=0.5))
    assert not torch.allclose(dark, bright, atol=1e-3)


def test_bad_windows_and_pools_are_refused():
    with pytest.raises(ConfigError, match="pool must be"):
        FocusLightHead(3, 8, pool="mean")
    with pytest.raises(ConfigError, match="must be non-empty"):
        FocusLightHead(3, 8, window=(10, 10, 0, 8))
    with pytest.raises(ConfigError, match="light_focus_window: needs the focus light path"):
        micro_config(light_focus_window=(8, 32, 32, 64))
    with pytest.raises(ConfigError, match="light_focus_window: \\(row0"):
        micro_config(light_focus=8, light_focus_window=(32, 8, 0, 64))


def test_a_windowed_model_runs_and_loads_the_unwindowed_body():
    """The model with window and mean pool builds, runs on the micro batch (32 px focus view: a window inside
    it), and takes every focus-path convolution of the plain path; only the wider output layer is new."""
    plain = build_model(micro_config(light_focus=8, light_query=False))
    win = build_model(micro_config(light_focus=8, light_query=False, light_focus_window=(0, 16, 8, 32),
                                   light_focus_pool="max_mean"))
    from idvs.models.backbones import init_from_checkpoint

    rep = init_from_checkpoint(win, plain.state_dict(), transfer_dvs=False)
    assert set(rep.skipped) == {"heads.focus_light.out.weight"}
    assert all(k in rep.loaded for k in plain.state_dict() if k.startswith("heads.focus_light.body."))
    batch = random_batch(MICRO_SHAPES, 2)
    assert win(batch).traffic_light.shape == (2, 4)


def test_the_opponent_channels_are_the_lamp_colours_of_the_de_normalised_view():
    """light_focus_opponent: channels 4 and 5 are R - max(G, B) and G - R of the view in [0, 1] -- a pure red pixel
    1 and -1, a pure green one -1 and 1, a grey one 0 and 0; the first three are the normalised view unchanged."""
    mean, std = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)
    head = FocusLightHead(3, 8, opponent=(mean, std))
    assert head.body[0].in_channels == 5
    raw = torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.5]]).T.reshape(1, 3, 1, 3)
    norm = (raw - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)
    x = head.inputs(norm)
    assert torch.equal(x[:, :3], norm)
    assert torch.allclose(x[0, 3, 0], torch.tensor([1.0, -1.0, 0.0]), atol=1e-6)
    assert torch.allclose(x[0, 4, 0], torch.tensor([-1.0, 1.0, 0.0]), atol=1e-6)
    with pytest.raises(ConfigError, match="opponent channels need an RGB view"):
        FocusLightHead(2, 8, opponent=(mean, std))
    with pytest.raises(ConfigError, match="light_focus_opponent: needs the focus light path"):
        micro_config(light_focus_opponent=True)
    model = build_model(micro_config(light_focus=8, light_query=False, light_focus_opponent=True))
    assert model.heads.focus_light.body[0].in_channels == 5
    assert model(random_batch(MICRO_SHAPES, 2)).traffic_light.shape == (2, 4)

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

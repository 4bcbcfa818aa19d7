"""The packed light vector of `render.shade`: LightParams fields and their LP_* slots agree."""

from dataclasses import fields
from types import SimpleNamespace

import numpy as np

from idvs.sensors import render
from idvs.sensors.camera import RenderConfig, light_params
from idvs.sensors.render import LP_SIZE, LightParams
from idvs.sim.lighting import LightingConfig, LightingState


def _width(value) -> int:
    return len(value) if isinstance(value, tuple) else 1


def _distinct_params() -> LightParams:
    """A LightParams whose packed slots would hold 0, 1, 2, ... in field order, all distinct."""
    counter = iter(range(1000))
    values = {}
    for f in fields(LightParams):
        n = 3 if "tuple" in str(f.type) else 1
        v = tuple(float(next(counter)) for _ in range(n))
        values[f.name] = v if n == 3 else v[0]
    return LightParams(**values)


def test_slots_partition_the_vector():
    lp = _distinct_params()
    taken = []
    for f in fields(LightParams):
        slot = getattr(render, f"LP_{f.name.upper()}")  # one LP_<FIELD> constant per field
        assert isinstance(slot, int)
        taken += range(slot, slot + _width(getattr(lp, f.name)))
    assert sorted(taken) == list(range(LP_SIZE))


def test_pack_puts_each_field_at_its_slot():
    lp = _distinct_params()
    v = lp.pack()
    assert v.shape == (LP_SIZE,) and v.dtype == np.float64
    for f in fields(LightParams):
        slot = getattr(render, f"LP_{f.name.upper()}")
        val = getattr(lp, f.name)
        np.testing.assert_array_equal(v[slot:slot + _width(val)], np.atleast_1d(val))


def test_light_params_follow_the_preset():
    presets = LightingConfig().presets
    cfg = RenderConfig()

    def params(preset: str, in_tunnel: bool = False) -> LightParams:
        st = LightingState(preset, preset, presets[preset], in_tunnel, 0.008, np.inf, np.inf)
        return light_params(SimpleNamespace(lighting=st, ego_pose=(0.0, 0.0, 0.0), ego_length=4.5), cfg)

    noon, night, tunnel = params("noon"), params("night"), params("noon", in_tunnel=True)
    assert noon.sun_irradiance == noon.sun_sky == presets["noon"].sun > 0
    assert noon.street_irradiance == noon.head_intensity == noon.window_radiance == 0.0
    assert night.sun_irradiance == night.sun_sky == 0.0  # the sun is below the horizon
    assert night.street_irradiance == cfg.street_light_irradiance and night.head_intensity > 0
    assert tunnel.head_intensity == cfg.headlight_irradiance  # low beams on in a tunnel by day
    np.testing.assert_allclose(np.linalg.norm(noon.sun_dir), 1.0)
    np.testing.assert_allclose(noon.head_pos, (2.25, 0.0, 0.7))

"""ModelOutput -> Perception: valid ranges and shapes, and the labels path reproduced by saturated logits."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from idvs.control.oracle import oracle_perception
from idvs.control.perception import Perception, density_to_objects
from idvs.data.density import DENSITY_R, DensityChannel, objects_to_density
from idvs.data.labels import N_WAYPOINTS, Labels
from idvs.models.decode import to_perception, to_perceptions
from idvs.models.outputs import ModelOutput

BIG = 30.0  # |logit| that saturates sigmoid / softmax in float32


def _random_output(b: int, scale: float = 3.0) -> ModelOutput:
    g = torch.Generator().manual_seed(0)
    return ModelOutput(waypoints=torch.randn(b, N_WAYPOINTS, 2, generator=g) * 5,
                       traffic_light=torch.randn(b, 4, generator=g) * scale, stop_sign=torch.randn(b, generator=g),
                       junction=torch.randn(b, generator=g) * 40,
                       density_logit=torch.randn(b, 20, 20, generator=g) * 40,
                       density_meta=torch.randn(b, 20, 20, 6, generator=g))


def test_valid_perception():
    out = _random_output(3)
    p = to_perception(out, 1)
    assert isinstance(p, Perception)
    assert p.waypoints.shape == (N_WAYPOINTS, 2) and p.waypoints.dtype == np.float32
    assert p.density.shape == (DENSITY_R, DENSITY_R, 7) and p.density.dtype == np.float32
    assert p.traffic_light.dtype == np.float32 and abs(float(p.traffic_light.sum()) - 1) < 1e-5
    prob = p.density[..., DensityChannel.PROB]
    assert prob.min() >= 0 and prob.max() <= 1
    np.testing.assert_allclose(prob, torch.sigmoid(out.density_logit[1]).numpy(), rtol=1e-6)
    np.testing.assert_array_equal(p.density[..., 1:], out.density_meta[1].numpy())  # meta unchanged
    np.testing.assert_array_equal(p.waypoints, out.waypoints[1].numpy())
    assert 0 <= p.stop_sign <= 1 and 0 <= p.junction <= 1
    assert to_perception(out, -1).stop_sign == to_perception(out, 2).stop_sign
    with pytest.raises(IndexError):
        to_perception(out, 3)


def test_batched_equals_single():
    out = _random_output(4)
    for i, p in enumerate(to_perceptions(out)):
        q = to_perception(out, i)
        np.testing.assert_array_equal(p.density, q.density)
        np.testing.assert_array_equal(p.traffic_light, q.traffic_light)


def _labels() -> Labels:
    obj = np.array([[5.3, -2.2, 0.4, 4.5, 1.9, 3.0, 1.0],  # x, y, heading, length, width, speed, prob
                    [12.8, 6.6, -1.2, 0.8, 0.8, 1.2, 1.0]])
    wp = np.stack([np.arange(1, 11) * 1.5, np.linspace(0, 0.9, 10)], 1).astype(np.float32)
    return Labels(waypoints=wp, traffic_light=np.array([0, 0, 1, 0], np.float32), stop_sign=1.0, junction=0.0,
                  density=objects_to_density(obj))


def _saturated_output(lab: Labels) -> ModelOutput:
    """Logits that are +BIG where the label is 1 and -BIG where it is 0, meta = the label's meta."""
    def logit(y):
        return torch.as_tensor(np.asarray(y, np.float32)) * 2 * BIG - BIG

    d = torch.from_numpy(lab.density)
    return ModelOutput(waypoints=torch.from_numpy(lab.waypoints)[None], traffic_light=logit(lab.traffic_light)[None],
                       stop_sign=logit([lab.stop_sign]), junction=logit([lab.junction]),
                       density_logit=logit(d[..., DensityChannel.PROB])[None], density_meta=d[None, ..., 1:])


def test_saturated_logits_reproduce_the_oracle():
    lab = _labels()
    p, o = to_perception(_saturated_output(lab), 0), oracle_perception(lab)
    np.testing.assert_allclose(p.waypoints, o.waypoints)
    np.testing.assert_allclose(p.traffic_light, o.traffic_light, atol=1e-6)
    np.testing.assert_allclose(p.density, o.density, atol=1e-6)
    assert p.stop_sign == pytest.approx(o.stop_sign, abs=1e-6) and p.junction == pytest.approx(o.junction, abs=1e-6)
    np.testing.assert_allclose(density_to_objects(p.density, 0.5), density_to_objects(o.density, 0.5), atol=1e-5)
    assert len(density_to_objects(p.density, 0.5)) == 2


def test_bev_density_path_reads_each_cell_at_its_own_bev_pixels():
    """A LiDAR point at a density cell's centre, rasterised by the sensor's own BEV code, lands in the BEV
    block that the BEV density path maps to that cell (and in no other cell's block)."""
    import torch

    from idvs.data.density import DENSITY_R, cell_center
    from idvs.models.heads import BevDensityHead
    from idvs.sensors.lidar import bev_histogram

    size, ppm, back = 96, 4.0, 0.0
    head = BevDensityHead(2, 4, size, ppm, back)
    k = 4
    for i, j in [(0, 0), (0, 19), (7, 3), (19, 19), (12, 10)]:
        x, y = cell_center(i, j)
        bev = bev_histogram(np.array([[x, y, 1.0]]), size, ppm, back_m=back)
        blocks = torch.from_numpy(bev).sum(0).reshape(size // k, k, size // k, k).sum((1, 3))  # (24, 24)
        cells = blocks[head.rows[:, None], head.cols[None, :]]  # (R, R): what each density cell reads
        assert cells.shape == (DENSITY_R, DENSITY_R)
        assert cells[i, j] > 0 and cells.sum() == cells[i, j], (i, j)
    # starts at zero: the model begins as the query head alone
    with torch.no_grad():
        logit, meta = head(torch.rand(2, 2, size, size))
    assert logit.shape == (2, DENSITY_R, DENSITY_R) and meta.shape == (2, DENSITY_R, DENSITY_R, 6)
    assert float(logit.abs().max()) == 0.0 and float(meta.abs().max()) == 0.0


def test_bev_density_path_refuses_a_misaligned_bev():
    from idvs.configio import ConfigError
    from idvs.models.heads import BevDensityHead

    with pytest.raises(ConfigError, match="whole number"):
        BevDensityHead(2, 4, 96, 3.5, 0.0)
    with pytest.raises(ConfigError, match="cell-aligned"):
        BevDensityHead(2, 4, 64, 4.0, 0.0)  # 16 m BEV: the 20 m map does not fit

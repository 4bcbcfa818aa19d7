"""Perception boundary: density cell <-> metric conventions, object extraction, validation."""

import numpy as np
import pytest

from idvs.control.perception import (
    DENSITY_R,
    DensityChannel,
    Perception,
    cell_center,
    cell_index,
    density_to_objects,
    objects_to_density,
)


def _density() -> np.ndarray:
    return np.zeros((DENSITY_R, DENSITY_R, 7), np.float32)


def test_cell_center_corners():
    assert cell_center(0, 0) == (0.5, -9.5)  # row 0 nearest, column 0 rightmost
    assert cell_center(DENSITY_R - 1, DENSITY_R - 1) == (19.5, 9.5)


def test_cell_round_trip_every_cell():
    i, j = np.meshgrid(np.arange(DENSITY_R), np.arange(DENSITY_R), indexing="ij")
    x, y = cell_center(i, j)
    i2, j2 = cell_index(x, y)
    np.testing.assert_array_equal(i2, i)
    np.testing.assert_array_equal(j2, j)
    # any point inside a cell maps back to it, including offsets up to +-0.49 m
    i3, j3 = cell_index(x - 0.49, y + 0.49)
    np.testing.assert_array_equal(i3, i)
    np.testing.assert_array_equal(j3, j)


def test_negative_offsets_round_trip():
    obj = np.array([[3.2, -4.7, 0.3, 4.5, 2.0, 3.0, 0.9]])
    d = objects_to_density(obj)
    i, j = cell_index(3.2, -4.7)
    assert (int(i), int(j)) == (3, 5)
    np.testing.assert_allclose(d[3, 5, DensityChannel.OFFSET_X], -0.3, atol=1e-6)
    np.testing.assert_allclose(d[3, 5, DensityChannel.OFFSET_Y], -0.2, atol=1e-6)
    out = density_to_objects(d, 0.5)
    np.testing.assert_allclose(out, obj, atol=1e-6)


def test_density_peaks_and_threshold():
    d = _density()
    d[5, 5, 0], d[5, 6, 0] = 0.8, 0.6  # one blurred object -> one peak
    d[10, 10, 0], d[10, 11, 0] = 0.7, 0.7  # plateau -> both kept (InterFuser: heatmap == maxpool(heatmap))
    d[15, 2, 0] = 0.2  # below threshold
    d[..., DensityChannel.LENGTH] = -1.0  # clipped at 0
    out = density_to_objects(d, 0.3)
    assert out.shape == (3, 7)
    np.testing.assert_allclose(out[:, :2], [[5.5, -4.5], [10.5, 0.5], [10.5, 1.5]])
    np.testing.assert_allclose(out[:, 6], [0.8, 0.7, 0.7], rtol=1e-6)
    assert np.all(out[:, 3] == 0.0)
    assert density_to_objects(_density(), 0.3).shape == (0, 7)


def test_perception_valid_and_read_only():
    p = Perception.empty()
    assert p.waypoints.shape == (10, 2) and not p.waypoints.flags.writeable
    assert p.p_red_or_yellow == 0.0


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("waypoints", np.zeros((9, 2), np.float32), "shape"),
        ("waypoints", np.zeros((10, 2), np.float64), "dtype"),
        ("waypoints", np.full((10, 2), np.nan, np.float32), "non-finite"),
        ("traffic_light", np.array([2, 0, 0, 0], np.float32), "probabilit"),
        ("density", np.zeros((20, 20, 6), np.float32), "shape"),
        ("stop_sign", 1.5, "probabilit"),
        ("junction", True, "finite number"),
        ("junction", float("inf"), "finite number"),
        ("waypoints", [[0.0, 0.0]] * 10, "numpy array"),
    ],
)
def test_perception_bad_inputs_raise(field, value, match):
    kw = dict(
        waypoints=np.zeros((10, 2), np.float32),
        traffic_light=np.array([0, 0, 0, 1], np.float32),
        stop_sign=0.0,
        junction=0.0,
        density=_density(),
    )
    kw[field] = value
    with pytest.raises(ValueError, match=match):
        Perception(**kw)


def test_density_prob_out_of_range_raises():
    d = _density()
    d[0, 0, 0] = 1.2
    with pytest.raises(ValueError, match="PROB"):
        Perception(np.zeros((10, 2), np.float32), np.array([0, 0, 0, 1], np.float32), 0.0, 0.0, d)

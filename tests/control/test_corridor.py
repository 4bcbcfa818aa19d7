"""The analytic path check (``corridor_clearance``) against brute force and the occupancy-grid check."""

import math

import numpy as np
import pytest

from idvs.control.config import CollisionConfig, ControllerConfig
from idvs.control.controller import HybridController
from idvs.control.perception import Perception, objects_to_density
from idvs.control.planner import Command
from idvs.control.safety import (
    PathPieces,
    PlannedPath,
    corridor_clearance,
    corridor_offsets,
    path_clearance,
    planned_path,
    predict_boxes,
    rasterize_boxes,
)
from idvs.sim.types import EgoState

CC = CollisionConfig()
RES = CC.grid_resolution
HALF = CC.ego_width / 2 + CC.lateral_margin


def _brute_force(centers, h, length, width, path, speed, grow, n_lat=81):
    """Dense corridor points (n_lat across every path sample) tested against the grown boxes."""
    lat = np.linspace(-HALF, HALF, n_lat)
    normal = np.stack([-path.tangent[:, 1], path.tangent[:, 0]], 1)
    pts = path.xy[:, None, :] + lat[None, :, None] * normal[:, None, :]  # (M, K, 2)
    out = []
    for t, tt in enumerate(CC.horizons):
        s_e = speed * tt
        hit = np.zeros(len(path.s), bool)
        for m in range(centers.shape[1]):
            d = pts - centers[t, m]
            u = d[..., 0] * np.cos(h[m]) + d[..., 1] * np.sin(h[m])
            w = -d[..., 0] * np.sin(h[m]) + d[..., 1] * np.cos(h[m])
            hit |= ((np.abs(u) <= length[m] / 2 + grow) & (np.abs(w) <= width[m] / 2 + grow)).any(1)
        hit &= path.s >= s_e - CC.ego_length / 2 - 1e-9
        front = s_e + CC.ego_length / 2
        out.append(max(0.0, path.s[hit.argmax()] - front) if hit.any() else max(0.0, path.s[-1] - front))
    return np.array(out)


def _scene(rng, n_obj=8):
    """A random path (curving up to ~60 deg over 25 m) and boxes near it, all inside the grid."""
    curv = rng.uniform(-0.04, 0.04)
    s = np.arange(1, 11) * rng.uniform(0.5, 2.5)
    ang = curv * s
    wp = np.stack([np.cumsum(np.cos(ang)) * s[0], np.cumsum(np.sin(ang)) * s[0]], 1)
    if rng.random() < 0.2:
        wp[3] = wp[2] + 0.001  # a dropped (< 1 cm) waypoint
    path = planned_path(wp, CC.path_length, CC.path_step)
    k = rng.integers(0, len(path.s), n_obj)
    off = rng.uniform(-4.0, 4.0, n_obj)
    normal = np.stack([-path.tangent[k, 1], path.tangent[k, 0]], 1)
    c0 = path.xy[k] + off[:, None] * normal
    v = rng.uniform(-4.0, 4.0, (n_obj, 2)) * (rng.random((n_obj, 1)) < 0.6)
    h = rng.uniform(-np.pi, np.pi, n_obj)
    h[: n_obj // 4] = rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2], n_obj // 4)  # axis-aligned cases
    length, width = rng.uniform(0.6, 5.5, n_obj), rng.uniform(0.6, 2.4, n_obj)
    t = np.asarray(CC.horizons)[:, None, None]
    centers = c0[None] + v[None] * t  # (T, N, 2)
    centers[..., 0] = np.clip(centers[..., 0], CC.grid_x_min + 4.0, CC.grid_x_max - 4.0)
    centers[..., 1] = np.clip(centers[..., 1], -CC.grid_y_half + 4.0, CC.grid_y_half - 4.0)
    return centers, h, length, width, path, rng.uniform(0.0, 7.0)


def test_corridor_clearance_matches_brute_force():
    """Exact segment-vs-box: brute force hits (sample points) are a subset of the analytic hits, which are
    a subset of the brute force hits on boxes grown by half the lateral point spacing; so
    dist_brute(g) >= dist(g) >= dist_brute(g + spacing / 2), and they agree almost always."""
    rng = np.random.default_rng(7)
    g, n_lat = RES / 2, 81
    spacing = 2 * HALF / (n_lat - 1)
    equal = 0
    for _ in range(40):
        centers, h, length, width, path, speed = _scene(rng)
        d = corridor_clearance(centers, h, length, width, path, CC.horizons, speed, CC)
        inner = _brute_force(centers, h, length, width, path, speed, g, n_lat)
        outer = _brute_force(centers, h, length, width, path, speed, g + spacing / 2 + 1e-9, n_lat)
        assert np.all(d <= inner + 1e-9) and np.all(d >= outer - 1e-9)
        equal += int(np.sum(np.abs(d - inner) < 1e-9))
    assert equal >= 0.95 * 40 * len(CC.horizons)


def test_corridor_clearance_agrees_with_grid_check_within_resolution():
    """The old occupancy-grid check (rasterise, then sweep the corridor points over the cells) sits
    between the analytic check on boxes grown / shrunk by the grid's quantisation (a point in a cell is
    within res/sqrt(2) of its centre; corridor points are at most one lateral spacing apart), and equals
    it to within one grid cell on almost every horizon of random scenes."""
    rng = np.random.default_rng(11)
    lat = corridor_offsets(CC)
    g_big = RES / 2 + RES / math.sqrt(2) + 1e-9
    g_small = RES / 2 - (lat[1] - lat[0]) / 2 - RES / math.sqrt(2) - 1e-9
    close = total = 0
    for _ in range(60):
        centers, h, length, width, path, speed = _scene(rng)
        grid = rasterize_boxes(centers, h, length, width, CC)
        old = path_clearance(grid, path, CC.horizons, speed, CC)
        new = corridor_clearance(centers, h, length, width, path, CC.horizons, speed, CC)
        big = corridor_clearance(centers, h, length, width, path, CC.horizons, speed, CC, grow=g_big)
        small = corridor_clearance(centers, h, length, width, path, CC.horizons, speed, CC, grow=g_small)
        assert np.all(big <= old + 1e-9) and np.all(old <= small + 1e-9)
        close += int(np.sum(np.abs(new - old) <= RES + 1e-9))
        total += len(old)
    assert close >= 0.95 * total


def test_polyline_pieces_equal_per_sample_pieces():
    rng = np.random.default_rng(3)
    for _ in range(20):
        centers, h, length, width, path, speed = _scene(rng)
        per_sample = PlannedPath(path.s, path.waypoint_length, PathPieces.from_samples(path.s, path.xy, path.tangent))
        np.testing.assert_allclose(per_sample.xy, path.xy, atol=1e-12)
        np.testing.assert_array_equal(
            corridor_clearance(centers, h, length, width, path, CC.horizons, speed, CC),
            corridor_clearance(centers, h, length, width, per_sample, CC.horizons, speed, CC),
        )


def _static(x, y, speed, heading=0.0):
    centers = np.array([[[x, y]]] * len(CC.horizons), float)
    wp = np.stack([np.arange(1, 11) * 2.0, np.zeros(10)], 1)
    path = planned_path(wp, CC.path_length, CC.path_step)
    return corridor_clearance(centers, np.array([heading]), np.array([4.0]), np.array([2.0]), path,
                              CC.horizons, speed, CC)


def test_corridor_clearance_static_box_by_hand():
    # box rear at 15 - 2 = 13 m (12.875 grown), first sample 13.0; ego front at 2.5 m + v t
    np.testing.assert_allclose(_static(15.0, 0.0, 4.0), 10.5 - 4.0 * np.asarray(CC.horizons), atol=1e-9)
    np.testing.assert_allclose(_static(15.0, 0.0, 0.0), 10.5, atol=1e-9)
    free = CC.path_length - CC.ego_length / 2
    np.testing.assert_allclose(_static(15.0, 4.0, 0.0), free)  # 4 m to the left: clear
    # lateral edge: box side at |y| - 1 - 0.125 against the corridor half-width 1.3
    assert _static(15.0, 2.42, 0.0)[0] == pytest.approx(10.5) and _static(15.0, 2.43, 0.0)[0] == free
    assert _static(3.0, 0.0, 0.0)[0] == 0.0  # overlapping the ego's front
    # rotated 90 deg: the box is 2 m long along the path, rear at 14 m (13.875 grown) -> 14.0
    assert _static(15.0, 0.0, 0.0, heading=np.pi / 2)[0] == pytest.approx(11.5)


def test_debug_occupancy_is_lazy_and_matches_raster():
    car = [10.0, 0.5, 0.3, 4.5, 2.0, 2.0, 0.9]
    s = np.arange(1, 11) * 2.0
    wp = np.stack([s, np.zeros(10)], 1).astype(np.float32)
    p = Perception(wp, np.array([0, 0, 0, 1], np.float32), 0.0, 0.0, objects_to_density(np.array([car])))
    ego = EgoState(x=3.0, y=-2.0, yaw=0.4, speed=3.0, steer_angle=0.0, t=0.0)
    ctrl = HybridController(ControllerConfig())
    _, dbg = ctrl.step(p, ego, (20.0, 0.0), Command.LANEFOLLOW)
    assert "grid" not in dbg.collision.__dict__  # not rasterised during step()
    assert dbg.grid_shape == (6, 160, 160)
    centers, h, length, width = predict_boxes(dbg.tracks, ego.x, ego.y, ego.yaw, CC.horizons)
    np.testing.assert_array_equal(dbg.occupancy, rasterize_boxes(centers, h, length, width, CC))
    assert dbg.occupancy.any() and dbg.occupancy is dbg.occupancy  # computed once
    eager = HybridController(ControllerConfig(), eager_occupancy=True)
    _, dbg2 = eager.step(p, ego, (20.0, 0.0), Command.LANEFOLLOW)
    assert "grid" in dbg2.collision.__dict__
    np.testing.assert_array_equal(dbg2.occupancy, dbg.occupancy)
    np.testing.assert_allclose(dbg.path_xy, planned_path(wp.astype(float), CC.path_length, CC.path_step).xy)


def test_planned_path_pieces_with_dropped_waypoint():
    wp = np.stack([np.arange(1, 11) * 2.0, np.zeros(10)], 1)
    wp[4] = wp[3] + (0.005, 0.0)  # dropped (< 1 cm from its predecessor); the next piece spans 8 -> 12 m
    p = planned_path(wp, CC.path_length, CC.path_step)
    np.testing.assert_allclose(p.xy, np.stack([p.s, np.zeros_like(p.s)], 1), atol=1e-12)
    np.testing.assert_allclose(np.abs(p.pieces.direction), 1.0)
    assert p.pieces.first[0] == 0 and p.pieces.stop[-1] == len(p.s)
    np.testing.assert_array_equal(p.pieces.first[1:], p.pieces.stop[:-1])

"""Small planar-geometry helpers shared by the town builder, the world and the evaluator."""

from __future__ import annotations

import numpy as np

# Arm directions of a junction, as unit vectors pointing from the centre outwards (world frame).
E, N, W, S = 0, 1, 2, 3
DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
DIR_NAMES = "ENWS"


def wrap_angle(a):
    """Wrap to [-pi, pi): a float, a numpy array or a torch tensor (floor modulo in each, autograd-safe)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def right_normal(t: np.ndarray) -> np.ndarray:
    """Unit normal pointing to the right of travel direction t (world frame is x east, y north)."""
    return np.array([t[1], -t[0]])


def hermite(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float, step: float = 1.0) -> np.ndarray:
    """Cubic Hermite curve from (p0, heading h0) to (p1, heading h1), sampled about every `step` m.

    Tangent magnitude 1.17 x chord reproduces a quarter circle to < 0.1 % of its radius.
    """
    chord = float(np.linalg.norm(p1 - p0))
    dh = abs(float(wrap_angle(h1 - h0)))
    k = chord * (1.0 + 0.17 * min(dh / (np.pi / 2), 1.5))
    m0 = k * np.array([np.cos(h0), np.sin(h0)])
    m1 = k * np.array([np.cos(h1), np.sin(h1)])
    n = max(int(np.ceil(chord * 1.3 / step)), 2) + 1
    u = np.linspace(0.0, 1.0, n)[:, None]
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1


def polyline_length(pts: np.ndarray) -> np.ndarray:
    """Cumulative arc length of an (n, 2) polyline, starting at 0."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample(pts: np.ndarray, ds: float) -> np.ndarray:
    """Resample an (n, 2) polyline every ds metres (keeps both ends)."""
    s = polyline_length(pts)
    n = max(int(np.ceil(s[-1] / ds)), 1) + 1
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])], axis=1)


def box_corners(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Corners of oriented boxes, (n, 4, 2), counter-clockwise from front-left... front-right."""
    x, y, yaw = np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(yaw)
    length, width = np.broadcast_to(length, x.shape), np.broadcast_to(width, x.shape)
    c, s = np.cos(yaw), np.sin(yaw)
    hl, hw = length / 2, width / 2
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)  # (4, 2) in (l, w) units
    lx = local[None, :, 0] * hl[:, None]
    ly = local[None, :, 1] * hw[:, None]
    wx = x[:, None] + c[:, None] * lx - s[:, None] * ly
    wy = y[:, None] + s[:, None] * lx + c[:, None] * ly
    return np.stack([wx, wy], axis=-1)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Separating-axis test between convex quads a (4, 2) and each of b (m, 4, 2) -> (m,) bool."""
    b = np.asarray(b)
    if b.size == 0:
        return np.zeros(0, dtype=bool)
    overlap = np.ones(len(b), dtype=bool)
    for poly_axes in (a[None], b):
        edges = np.roll(poly_axes, -1, axis=1) - poly_axes  # (k, 4, 2)
        axes = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)  # (k, 4, 2)
        axes = np.broadcast_to(axes, (len(b), 4, 2))
        pa = np.einsum("mkd,jd->mkj", axes, a)  # (m, 4 axes, 4 pts)
        pb = np.einsum("mkd,mjd->mkj", axes, b)
        sep = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
        overlap &= ~sep.any(-1)
    return overlap


def segments_cross(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> bool:
    """Whether segment p0-p1 properly crosses segment q0-q1."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q0, q1, p0), orient(q0, q1, p1)
    d3, d4 = orient(p0, p1, q0), orient(p0, p1, q1)
    return (d1 * d2 < 0) and (d3 * d4 < 0)

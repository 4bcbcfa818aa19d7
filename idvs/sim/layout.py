"""Rasterised static layout of the town: drivable surface, sidewalks, junction areas, obstacles.

A 0.25 m raster over the town answers point queries in O(1) for the evaluator (off-road, kerb, layout
collision), the pedestrians and, later, the sensors (road surface, LiDAR ground).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from idvs.sim.geometry import box_corners, right_normal

if TYPE_CHECKING:
    from idvs.sim.town import Town

RES = 0.25  # [m] per raster cell


class LayoutRaster:
    """Masks (uint8 / int16), row = y index from ymin upwards, col = x index from xmin."""

    def __init__(self, town: Town) -> None:
        self.xmin, self.ymin, xmax, ymax = town.extent
        self.w = int(np.ceil((xmax - self.xmin) / RES))
        self.h = int(np.ceil((ymax - self.ymin) / RES))
        c = town.cfg
        self.drivable = np.zeros((self.h, self.w), np.uint8)
        self.junction = np.full((self.h, self.w), -1, np.int16)
        self.crosswalk = np.zeros((self.h, self.w), np.uint8)
        self.obstacle = np.zeros((self.h, self.w), np.uint8)  # buildings, tunnel walls, islands
        self.parking = np.zeros((self.h, self.w), np.uint8)
        for ln in town.lanes:
            self._fill(self.drivable, _strip(ln.pts, ln.heading, -ln.width / 2 - 0.05, ln.width / 2 + 0.05))
        for e in town.edges:
            if not e.parking:
                continue
            for lanes in (e.fwd, e.bwd):
                ln = town.lanes[lanes[-1]]
                keep = (ln.s > 6.0) & (ln.s < ln.length - 6.0)
                poly = _strip(ln.pts[keep], ln.heading[keep], ln.width / 2, ln.width / 2 + c.parking_width_m)
                self._fill(self.drivable, poly)
                self._fill(self.parking, poly)
        for jn in town.junctions:
            if jn.kind == "corner":
                continue
            pts = []
            for a in jn.arms.values():
                lat = right_normal(-a.u)
                base = jn.center + a.u * a.r_stop
                pts += [base + lat * a.n_in * c.lane_width_m, base - lat * a.n_out * c.lane_width_m]
            hull = cv2.convexHull(np.array(pts, np.float32)).reshape(-1, 2)
            if jn.kind == "roundabout":
                r_out = c.roundabout_radius_m + (c.lane_width_m + 1.0) / 2
                self._fill_disc(self.drivable, jn.center, r_out + 0.2, 1)
                self._fill_disc(self.junction, jn.center, r_out + 0.2, jn.id)
                for li in jn.connectors:
                    ln = town.lanes[li]
                    self._fill(self.junction, _strip(ln.pts, ln.heading, -ln.width / 2, ln.width / 2), jn.id)
                island = c.roundabout_radius_m - (c.lane_width_m + 1.0) / 2
                self._fill_disc(self.drivable, jn.center, island, 0)
                self._fill_disc(self.obstacle, jn.center, island - 0.5, 1)
            else:
                self._fill(self.drivable, hull)
                self._fill(self.junction, hull, jn.id)
            for a in jn.arms.values():
                if a.crosswalk is not None:
                    self._fill(self.crosswalk, a.crosswalk)
        k = int(round(c.sidewalk_width_m / RES)) * 2 + 1
        dil = cv2.dilate(self.drivable, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
        self.sidewalk = ((dil > 0) & (self.drivable == 0)).astype(np.uint8)
        for t in town.tunnels:
            for wall in t["walls"]:
                self._fill(self.obstacle, box_corners(*wall[:5].reshape(5, 1))[0])
            # no sidewalks inside tunnels: the walls stand at the road edge
            self._fill(self.sidewalk, _expand(t["polygon"], 1.5), 0)
        for b in town.buildings:
            self._fill(self.obstacle, box_corners(*b[:5].reshape(5, 1))[0])

    # --------------------------------------------------------------------------------------- queries
    def to_px(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        col = np.clip(((xy[:, 0] - self.xmin) / RES).astype(np.int64), 0, self.w - 1)
        row = np.clip(((xy[:, 1] - self.ymin) / RES).astype(np.int64), 0, self.h - 1)
        return row, col

    def lookup(self, mask: np.ndarray, xy: np.ndarray) -> np.ndarray:
        r, c = self.to_px(xy)
        return mask[r, c]

    def box_clear(self, box: np.ndarray, margin: float) -> bool:
        """Whether an (x, y, yaw, l, w) box grown by `margin` touches no road, sidewalk or obstacle."""
        poly = box_corners(box[0], box[1], box[2], box[3] + 2 * margin, box[4] + 2 * margin)[0]
        r, c = self.to_px(poly)
        r0, r1, c0, c1 = r.min(), r.max() + 1, c.min(), c.max() + 1
        region = self.drivable[r0:r1, c0:c1] | self.sidewalk[r0:r1, c0:c1] | self.obstacle[r0:r1, c0:c1]
        return not region.any()

    # -------------------------------------------------------------------------------------- drawing
    def _fill(self, mask: np.ndarray, poly: np.ndarray, value: int = 1) -> None:
        if len(poly) < 3:
            return
        px = np.stack([(poly[:, 0] - self.xmin) / RES, (poly[:, 1] - self.ymin) / RES], axis=1)
        cv2.fillPoly(mask, [np.round(px * 16).astype(np.int32)], int(value), lineType=cv2.LINE_8, shift=4)

    def _fill_disc(self, mask: np.ndarray, c: np.ndarray, r: float, value: int) -> None:
        centre = (int(round((c[0] - self.xmin) / RES)), int(round((c[1] - self.ymin) / RES)))
        cv2.circle(mask, centre, int(round(r / RES)), int(value), thickness=-1)


def _strip(pts: np.ndarray, heading: np.ndarray, lat0: float, lat1: float) -> np.ndarray:
    """Polygon between lateral offsets lat0 and lat1 (positive = right) along a centre line."""
    if len(pts) < 2:
        return np.zeros((0, 2))
    rn = np.stack([np.sin(heading), -np.cos(heading)], axis=1)
    return np.concatenate([pts + rn * lat0, (pts + rn * lat1)[::-1]])


def _expand(poly: np.ndarray, d: float) -> np.ndarray:
    c = poly.mean(axis=0)
    v = poly - c
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return c + v * (n + d) / np.maximum(n, 1e-6)

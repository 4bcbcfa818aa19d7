"""Top-down pictures of the world (debugging, `idvs view`). Pure OpenCV, headless."""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from idvs.sim.geometry import box_corners
from idvs.sim.layout import RES
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.types import LINE_A, LINE_B, XY, LightCol, VehicleCol

if TYPE_CHECKING:
    from idvs.sim.town import Town

COLORS = {
    "ground": (70, 95, 60), "road": (90, 90, 90), "sidewalk": (170, 170, 160), "obstacle": (60, 60, 110),
    "crosswalk": (220, 220, 220), "parking": (110, 110, 110), "lane": (200, 200, 120),
    "parked": (120, 120, 200), "npc": (230, 160, 60), "ped": (60, 220, 240), "ego": (40, 40, 240),
    "route": (60, 200, 60), "red": (0, 0, 255), "yellow": (0, 220, 255), "green": (0, 200, 0),
    "stop": (0, 0, 200),
}


class TopDown:
    """Renders a window of the town at `px_per_m`; world y points up in the picture."""

    def __init__(self, town: Town, px_per_m: float = 2.0) -> None:
        self.town = town
        self.ppm = px_per_m
        r = town.raster
        base = np.zeros((r.h, r.w, 3), np.uint8)
        base[:] = COLORS["ground"]
        base[r.sidewalk > 0] = COLORS["sidewalk"]
        base[r.drivable > 0] = COLORS["road"]
        base[r.parking > 0] = COLORS["parking"]
        base[r.crosswalk > 0] = COLORS["crosswalk"]
        base[r.obstacle > 0] = COLORS["obstacle"]
        scale = px_per_m * RES
        self.base = cv2.resize(base, (int(r.w * scale), int(r.h * scale)), interpolation=cv2.INTER_AREA)
        self.base = self.base[::-1].copy()  # row 0 = top = max y
        self._draw_static(self.base)

    def px(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        r = self.town.raster
        u = (xy[:, 0] - r.xmin) * self.ppm
        v = self.base.shape[0] - (xy[:, 1] - r.ymin) * self.ppm
        return np.stack([u, v], axis=1)

    def _poly(self, img, pts, color, filled=True, thick=1):
        p = np.round(self.px(pts) * 4).astype(np.int32)
        if filled:
            cv2.fillPoly(img, [p], color, lineType=cv2.LINE_AA, shift=2)
        else:
            cv2.polylines(img, [p], False, color, thick, lineType=cv2.LINE_AA, shift=2)

    def _draw_static(self, img):
        t = self.town
        for ln in t.lanes:
            if ln.kind == "road":
                self._poly(img, ln.pts[::8], COLORS["lane"], filled=False)
        for p in t.parked:
            self._poly(img, box_corners(*p[:5].reshape(5, 1))[0], COLORS["parked"])

    def frame(self, gt=None, route: np.ndarray | None = None, center: np.ndarray | None = None,
              size_m: float | None = None) -> np.ndarray:
        """Draw dynamic state (a GroundTruth) over the static map, optionally cropped around `center`."""
        img = self.base.copy()
        if route is not None:
            self._poly(img, route[::4], COLORS["route"], filled=False, thick=2)
        if gt is not None:
            for jl in gt.lights:
                col = COLORS[{RED: "red", YELLOW: "yellow", GREEN: "green"}[int(jl[LightCol.STATE])]]
                a, b = self.px(jl[LINE_A].reshape(1, 2))[0], self.px(jl[LINE_B].reshape(1, 2))[0]
                cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), col, 2)
            for sl in gt.stop_signs:
                a, b = self.px(sl[LINE_A].reshape(1, 2))[0], self.px(sl[LINE_B].reshape(1, 2))[0]
                cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), COLORS["stop"], 2)
            v = gt.vehicles
            for row in v:
                col = COLORS["parked"] if row[VehicleCol.STATIC] > 0 else COLORS["npc"]
                self._poly(img, box_corners(*row[VehicleCol.X:VehicleCol.WIDTH + 1].reshape(5, 1))[0], col)
            for p in gt.pedestrians:
                c = np.round(self.px(p[XY].reshape(1, 2))[0]).astype(int)
                cv2.circle(img, tuple(c), max(2, int(self.ppm * 0.5)), COLORS["ped"], -1)
            e = gt.ego
            self._poly(img, box_corners(e.x, e.y, e.yaw, gt.ego_size[0], gt.ego_size[1])[0], COLORS["ego"])
        if center is not None and size_m is not None:
            c = self.px(np.asarray(center).reshape(1, 2))[0]
            half = int(size_m * self.ppm / 2)
            padded = cv2.copyMakeBorder(img, half, half, half, half, cv2.BORDER_CONSTANT, value=COLORS["ground"])
            u, v = int(c[0]) + half, int(c[1]) + half
            img = padded[v - half:v + half, u - half:u + half].copy()
        return img

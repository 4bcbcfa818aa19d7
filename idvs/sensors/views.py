"""InterFuser's image views from the raw RGB cameras: front / left / right squares and the front focus crop."""

from __future__ import annotations

import cv2
import numpy as np


def _square(img: np.ndarray, size: int) -> np.ndarray:
    """Resize so the shorter side is `size` (area filter), then centre-crop size x size."""
    h, w = img.shape[:2]
    k = size / min(h, w)
    nh, nw = max(size, round(h * k)), max(size, round(w * k))
    r = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR)
    y0, x0 = (nh - size) // 2, (nw - size) // 2
    return r[y0:y0 + size, x0:x0 + size]


def focus_view(front: np.ndarray, focus_crop: int, focus_size: int, focus_img: np.ndarray | None = None) -> np.ndarray:
    """InterFuser's focus view: a focus_crop x focus_crop centre crop of the *raw* front image resized to
    focus_size (InterFuser: 128 crop of the 800 x 600 front, no resize); or, given `focus_img` (the render of a
    narrow-FOV focus camera, ``RigConfig.views.focus_camera``), that image by the side views' recipe."""
    if focus_img is not None:
        return _square(focus_img, focus_size)
    h, w = front.shape[:2]
    y0, x0 = (h - focus_crop) // 2, (w - focus_crop) // 2
    focus = front[y0:y0 + focus_crop, x0:x0 + focus_crop]
    if focus_size != focus_crop:
        focus = cv2.resize(focus, (focus_size, focus_size), interpolation=cv2.INTER_LINEAR)
    return focus


def make_views(front: np.ndarray, left: np.ndarray, right: np.ndarray, front_size: int, side_size: int,
               focus_crop: int, focus_size: int, focus_img: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """InterFuser's four image views from the raw cameras: front / left / right: shorter side resized to the
    view size, centre square crop; focus: ``focus_view``."""
    return {"front": _square(front, front_size), "left": _square(left, side_size),
            "right": _square(right, side_size), "focus": focus_view(front, focus_crop, focus_size, focus_img)}

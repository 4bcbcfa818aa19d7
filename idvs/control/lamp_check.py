"""The signal lamp read by its colour in the focus view (ours; issue 13, session 23).

The learned light heads tell a standing red from a standing green poorly (AUC of P(R+Y) 0.48 for the shipped
file on the learner's held-out frames): "a car stands at a line" is red in most of the data, and a 1-2 px lamp is
little evidence against it. The pixels carry the lamp: its colour-opponent peak over the part of the focus view
where a signal head falls separates the two fully at noon and at night on those frames (AUC 1.00;
``python -m paper_repro.light_head --colour 8 32 32 64``); per frame, with LampCheckConfig's thresholds, it
calls a lit green at 21-33 % of standing green frames at noon and at no standing red one (its docstring).
This module reads it, the controller uses it only to END a red hold (``TrafficRuleConfig.lamp_green_steps``):
a lit green lamp and no lit red / yellow one, for a run of steps. It never starts a stop, so where it is blind
(dusk: the lamp clips to white; glare) the model decides.

    red   = max over the window of  R - max(G, B)     (uint8 levels; a lit red or yellow lamp)
    green = max over the window of  G - R             (a lit green lamp)
    green_lit = green >= green_margin  and  red <= red_margin  and  green >= red + lead_margin
    red_lit   = red >= red_lit_margin          (with traffic.lamp_red_first, a release needs one first)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from idvs.control.config import LampCheckConfig


@dataclass(frozen=True)
class LampReading:
    """One step's colour peaks in the window and the verdict."""

    red: int  # [uint8 levels] max of R - max(G, B)
    green: int  # [uint8 levels] max of G - R
    green_lit: bool
    red_lit: bool = False  # red >= red_lit_margin: a lit red (or bright yellow) lamp


def green_lit(red: float, green: float, cfg: LampCheckConfig) -> bool:
    """The verdict on a pair of colour peaks: a lit green lamp and no lit red / yellow one (module docstring)."""
    return green >= cfg.green_margin and red <= cfg.red_margin and green >= red + cfg.lead_margin


def window_px(cfg: LampCheckConfig, side: int) -> tuple[int, int, int, int]:
    """``cfg.window`` (view pixels, a grid of ``cfg.view_px``) on a square image of `side` px: scaled by
    side / view_px (the focus view is the focus camera's square area-resized, so the same part of the scene)."""
    if side == cfg.view_px:
        return tuple(cfg.window)
    k = side / cfg.view_px
    return tuple(int(round(w * k)) for w in cfg.window)


def camera_square(img: np.ndarray) -> np.ndarray:
    """The centre square of a camera render: what the focus view is made of (``idvs.sensors.views``)."""
    h, w = img.shape[:2]
    s = min(h, w)
    return img[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]


def read_lamp(focus: np.ndarray, cfg: LampCheckConfig) -> LampReading:
    """(S, S, 3) uint8 focus view -- or the focus camera's square render, ``cfg.source`` "camera" -> the lamp's
    colour peaks in ``cfg.window`` scaled to S (``window_px``; module docstring)."""
    img = np.asarray(focus)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"read_lamp: need an (H, W, 3) uint8 view, got {img.shape} {img.dtype}")
    if img.shape[0] != img.shape[1]:
        raise ValueError(f"read_lamp: need a square view (the focus view or camera_square of the render), got "
                         f"{img.shape[:2]}")
    r0, r1, c0, c1 = window_px(cfg, img.shape[0])
    w = img[r0:r1, c0:c1].astype(np.int16)
    red = int((w[..., 0] - np.maximum(w[..., 1], w[..., 2])).max())
    green = int((w[..., 1] - w[..., 0]).max())
    return LampReading(red, green, green_lit(red, green, cfg), red >= cfg.red_lit_margin)

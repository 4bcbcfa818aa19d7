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

With ``LampCheckConfig.side_on_px`` (session 27) a blob of either colour at least that many pixels taller than
wide counts in neither peak: another street's head seen edge-on (its lamp a 0.26 m square face on a 0.04 m deep box
that emits from every face), not the ego's own, which faces it.

At dusk (session 25) a lit lamp clips to white -- the camera exposes for the dim scene -- while the head's unlit
lenses keep their colour: a green lamp is a saturated white pixel BELOW an unlit yellow lens below an unlit red one
(the head stacks red / yellow / green top down, ``idvs.sensors.render.LAMP_DZ_M``). With
``LampCheckConfig.white_lamp`` that vertical signature also reads as a lit green (``LampReading.white_green``):

    white_green = some pixel with min(R, G, B) >= white_level that has, within +-1 column, an unlit yellow lens
                  (min(R, G) - B >= lens_margin, max(R, G) <= lens_max) 1-4 rows above and an unlit red one
                  (R - max(G, B) >= lens_margin, R <= lens_max) 2-6 rows above

A lit red (the top lens white) has no lens above it, a lit yellow (the middle one) no yellow lens above it.
And where lamps clip to white, the ego's own lit red is white too and no longer vetoes a green peak of another,
farther head: with ``LampCheckConfig.white_veto`` a window holding any saturated pixel calls no lit green by colour
(the white read still may). Measured (docs/results/lamp_reach): at night it vetoes every green with the reds.

Which read, by the camera's own exposure (session 26; ``LampCheckConfig.dusk_exposure_*``): a camera reports its
auto-exposure beside the image (``idvs.sensors.rig.EXPOSURE_KEY``), and it names the light: at town_long's lines
~1e-4 at noon and in glare, ~1e-3 at dusk, ~0.5 at night. Inside the dusk band only the white read counts (the
colour read is blind there, and its rare greens are another head's); outside it only the colour read (at night
every lamp clips to white, and the white read fires at the reds too).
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
    green_lit: bool  # the colour verdict (green_lit), or white_green
    red_lit: bool = False  # red >= red_lit_margin: a lit red (or bright yellow) lamp
    white_green: bool = False  # white_lamp: a saturated lamp in the green lens's place (module docstring)
    saturated: bool = False  # the window holds a pixel with min(R, G, B) >= white_level (a lamp clipped to white)
    dusk: bool = False  # the camera's exposure lies in the dusk band (dusk_exposure_*): the white read only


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


def read_lamp(focus: np.ndarray, cfg: LampCheckConfig, exposure: float | None = None) -> LampReading:
    """(S, S, 3) uint8 focus view -- or the focus camera's square render, ``cfg.source`` "camera" -> the lamp's
    colour peaks in ``cfg.window`` scaled to S (``window_px``; module docstring). ``exposure``: the camera's
    [s x gain]; with ``cfg.dusk_exposure_min`` it picks the read (``LampCheckConfig``: the white one in the dusk
    band, the colour one outside it)."""
    img = np.asarray(focus)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"read_lamp: need an (H, W, 3) uint8 view, got {img.shape} {img.dtype}")
    if img.shape[0] != img.shape[1]:
        raise ValueError(f"read_lamp: need a square view (the focus view or camera_square of the render), got "
                         f"{img.shape[:2]}")
    r0, r1, c0, c1 = window_px(cfg, img.shape[0])
    w = img[r0:r1, c0:c1].astype(np.int16)
    red_px, green_px = opponent_channels(w)
    if cfg.side_on_px:
        red_px = drop_side_on(red_px, cfg.red_margin, cfg.side_on_px)
        green_px = drop_side_on(green_px, cfg.green_margin, cfg.side_on_px)
    red, green = int(red_px.max()), int(green_px.max())
    sat = w.min(axis=-1) >= cfg.white_level
    banded = cfg.dusk_exposure_min is not None and exposure is not None  # the band picks the read
    dusk = banded and cfg.dusk_exposure_min <= exposure < cfg.dusk_exposure_max
    white = (dusk or (cfg.white_lamp and not banded)) and white_green(w, sat, cfg)
    colour = not dusk and green_lit(red, green, cfg) and not (cfg.white_veto and sat.any())
    return LampReading(red, green, colour or white, red >= cfg.red_lit_margin, white, bool(sat.any()), dusk)


def opponent_channels(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(h, w, 3) int RGB -> the per-pixel red R - max(G, B) and green G - R levels (the module docstring's peaks
    are their maxima over the window)."""
    return w[..., 0] - np.maximum(w[..., 1], w[..., 2]), w[..., 1] - w[..., 0]


def drop_side_on(px: np.ndarray, level: int, side_on_px: int) -> np.ndarray:
    """(h, w) colour-opponent levels -> the same with every 8-connected blob of pixels >= `level` whose bounding
    box is at least `side_on_px` taller than wide set to the floor -255 (a lamp seen from the side:
    LampCheckConfig.side_on_px)."""
    from scipy import ndimage

    lab, n = ndimage.label(px >= level, structure=np.ones((3, 3), bool))
    if n == 0:
        return px
    out = px.copy()
    for i, sl in enumerate(ndimage.find_objects(lab), start=1):
        if (sl[0].stop - sl[0].start) - (sl[1].stop - sl[1].start) >= side_on_px:
            out[sl][lab[sl] == i] = -255
    return out


def _above(mask: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """out[i, j] = mask has a True at rows i - hi .. i - lo, columns j - 1 .. j + 1 (inside the array)."""
    h, w = mask.shape
    pad = np.zeros((h + hi, w + 2), bool)
    pad[hi:, 1:-1] = mask
    out = np.zeros((h, w), bool)
    for a in range(lo, hi + 1):
        rows = pad[hi - a:hi - a + h]
        out |= rows[:, :-2] | rows[:, 1:-1] | rows[:, 2:]
    return out


def white_green(w: np.ndarray, sat: np.ndarray, cfg: LampCheckConfig) -> bool:
    """(h, w, 3) int window and its (h, w) saturated pixels -> one of them below an unlit yellow lens below an
    unlit red one (the module docstring's dusk read of a green lamp)."""
    r, g, b = w[..., 0], w[..., 1], w[..., 2]
    if not sat.any():
        return False
    red_lens = (r - np.maximum(g, b) >= cfg.lens_margin) & (r <= cfg.lens_max)
    yellow_lens = (np.minimum(r, g) - b >= cfg.lens_margin) & (np.maximum(r, g) <= cfg.lens_max)
    return bool((sat & _above(yellow_lens, 1, 4) & _above(red_lens, 2, 6)).any())

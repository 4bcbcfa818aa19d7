"""One dataset frame as a contact sheet (PNG): every view, DVS frames, LiDAR BEV, labels.

    idvs view sample DIR --index I --out FILE.png

Row 1: RGB front (expert waypoints in green, target point in magenta, projected onto the ground through
the front camera's pinhole model), left, right, focus. Row 2: DVS event frames (ON red, OFF blue), LiDAR
BEV (below split_z green, above white), object density map probability (forward up, left on the left,
waypoints drawn), and a text panel of measurements and labels.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from idvs.data import shards as sh
from idvs.data.dataset import DrivingDataset
from idvs.sensors.camera import Intrinsics, camera_pose, project
from idvs.sensors.rig import RGB, load_rig
from idvs.sim.types import RoadOption

TILE = 192  # [px] tile height
LIGHTS = ("red", "yellow", "green", "none")


def _tile(img: np.ndarray, h: int = TILE) -> np.ndarray:
    k = h / img.shape[0]
    return cv2.resize(img, (max(1, round(img.shape[1] * k)), h), interpolation=cv2.INTER_NEAREST)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    img = img.copy()
    cv2.putText(img, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 0), 1, cv2.LINE_AA)
    return img


def front_view_pixels(points_ego: np.ndarray, spec, view_size: int) -> np.ndarray:
    """(N, 2) ego-frame ground points -> (N, 2) pixel (u, v) in the front view; NaN behind the camera."""
    pts = np.concatenate([points_ego, np.zeros((len(points_ego), 1))], axis=1)
    o, R = camera_pose((0.0, 0.0, 0.0), spec)
    u, v, depth = project(pts, o, R, Intrinsics(spec.width, spec.height, spec.fov))
    h, w = spec.height, spec.width  # views.make_views: resize shorter side to view_size, centre crop
    k = view_size / min(h, w)
    nh, nw = max(view_size, round(h * k)), max(view_size, round(w * k))
    uv = np.stack([u * nw / w - (nw - view_size) // 2, v * nh / h - (nh - view_size) // 2], axis=1)
    uv[depth <= 0.1] = np.nan
    return uv


def _draw_points(img: np.ndarray, uv: np.ndarray, scale: float, color: tuple[int, int, int], r: int = 3) -> None:
    for u, v in uv:
        if np.isfinite(u) and np.isfinite(v):
            cv2.circle(img, (int(round(u * scale)), int(round(v * scale))), r, color, -1, cv2.LINE_AA)


def _events_rgb(frame: np.ndarray) -> np.ndarray:
    """(2, H, W) (OFF, ON) counts -> (H, W, 3) RGB: ON red, OFF blue."""
    m = max(1, int(np.percentile(frame[frame > 0], 99))) if frame.any() else 1
    off, on = (np.clip(frame[c].astype(np.float32) / m, 0, 1) * 255 for c in (0, 1))
    return np.stack([on, np.zeros_like(on), off], axis=-1).astype(np.uint8)


def _bev_rgb(bev: np.ndarray, max_per_cell: int) -> np.ndarray:
    lo, hi = (bev[c].astype(np.float32) / max_per_cell for c in (0, 1))
    return (np.stack([hi, np.maximum(lo, hi), hi], axis=-1) * 255).astype(np.uint8)


def _density_rgb(density: np.ndarray, waypoints: np.ndarray, size: int = TILE) -> np.ndarray:
    """Probability channel, forward up / left on the left (rows reversed, columns reversed), waypoints."""
    R = density.shape[0]
    p = (density[::-1, ::-1, 0] * 255).astype(np.uint8)
    img = cv2.applyColorMap(cv2.resize(p, (size, size), interpolation=cv2.INTER_NEAREST), cv2.COLORMAP_VIRIDIS)
    img = img[..., ::-1].copy()
    px = size / R  # 1 m cells
    uv = np.stack([(R / 2 - waypoints[:, 1]) * px, (R - waypoints[:, 0]) * px], axis=1)
    _draw_points(img, uv, 1.0, (0, 255, 0), 2)
    return img


def _text_panel(a: dict, h: int = TILE, w: int = 260) -> np.ndarray:
    img = np.zeros((h, w, 3), np.uint8)
    lines = [str(a["episode"])[:38], f"t {float(a['t']):.2f} s  step {int(a['step'])}",
             f"speed {float(a['speed']):.2f} m/s", f"command {RoadOption.NAMES.get(int(a['command']), '?')}",
             f"target ({a['target_point'][0]:.1f}, {a['target_point'][1]:.1f}) m",
             f"light {LIGHTS[int(np.argmax(a['traffic_light']))]}  stop {a['stop_sign']:.0f}  "
             f"junction {a['junction']:.0f}", f"lighting {sh.LIGHTING_NAMES[int(a['lighting'])]}",
             f"noise {'ON' if a['noise_active'] else 'off'}  steer exp {a['control_expert'][0]:+.2f} "
             f"exe {a['control_executed'][0]:+.2f}",
             f"objects {int((a['density'][..., 0] > 0).sum())} cells",
             f"events F/L/R {len(a['events_front'])}/{len(a['events_left'])}/{len(a['events_right'])}"]
    for i, s in enumerate(lines):
        cv2.putText(img, s, (6, 18 + 17 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (230, 230, 230), 1, cv2.LINE_AA)
    return img


def contact_sheet(root: str | Path, index: int) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of frame `index` of the dataset in `root`."""
    ds = DrivingDataset(root)
    a = ds.raw(index)
    rig = load_rig(ds.manifest["rig"]["name"])
    front_spec = sh.camera_roles(rig, RGB)["front"]
    front = _tile(a["rgb_front"])
    scale = TILE / a["rgb_front"].shape[0]
    _draw_points(front, front_view_pixels(a["waypoints"].astype(float), front_spec, rig.views.front), scale,
                 (0, 255, 0))
    _draw_points(front, front_view_pixels(a["target_point"][None].astype(float), front_spec, rig.views.front),
                 scale, (255, 0, 255), 5)
    row1 = [_label(front, "rgb front + waypoints")] + [_label(_tile(a[f"rgb_{v}"]), f"rgb {v}")
                                                        for v in ("left", "right", "focus")]
    mpc = int(ds.manifest["rig"]["lidar"]["bev_max_per_cell"])
    row2 = [_label(_tile(_events_rgb(a[f"evframe_{v}"])), f"dvs {v}") for v in sh.VIEWS]
    row2 += [_label(_tile(_bev_rgb(a["lidar_bev"], mpc)), "lidar bev"),
             _label(_density_rgb(a["density"], a["waypoints"]), "density p + wp"), _text_panel(a)]
    rows = [np.concatenate(r, axis=1) for r in (row1, row2)]
    w = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, w - r.shape[1]), (0, 0))) for r in rows]
    return np.concatenate(rows, axis=0)


def write_contact_sheet(root: str | Path, index: int, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), contact_sheet(root, index)[..., ::-1]):
        raise OSError(f"{out}: could not write image")
    return out

"""HDR events vs frames: the front RGB camera and its DVS at a tunnel exit and in low-sun glare.

    python -m paper_repro.hdr_exit --out results/hdr_exit.png [--rig tiny] [--frames 40]

Two clips on `adverse` routes, driven by the privileged route follower (idvs.sim.benchmark.follow_route):
  exit:  the ego starts 30 m before the end of a tunnel whose exit is in daylight (not night), facing away
         from the sun if any route allows, and drives out; frame 0 = the ego's centre has left the tunnel.
  glare: a `glare` route, the ego placed at the start of an east-bound stretch (low sun straight ahead).
Per frame (negative = before the transition, i.e. the tunnel approach) it prints: the share of saturated
front-RGB pixels (any channel = 255), the exposure X = time x gain [s], and the DVS events of that step inside the image
boxes of the lead vehicle (nearest vehicle ahead within 2 m of the ego's axis) and of all visible
pedestrians (their GT boxes projected with the camera model; -1 = none visible). The PNG strip shows
RGB frames over DVS event frames (ON red, OFF blue), one clip per pair of rows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from idvs.sensors.camera import Intrinsics, camera_pose, project
from idvs.sensors.event_frames import event_picture
from idvs.sensors.rig import SensorSuite, load_rig
from idvs.sim.benchmark import follow_route
from idvs.sim.config import load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import interpolate_route
from idvs.sim.town import build_town
from idvs.sim.world import World, lanemap_for


def _box_corners(x, y, yaw, length, width, height) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    pts = []
    for a in (-0.5, 0.5):
        for b in (-0.5, 0.5):
            for z in (0.0, height):
                pts.append([x + a * length * c - b * width * s, y + a * length * s + b * width * c, z])
    return np.array(pts)


def _events_in_box(ev: np.ndarray, corners: np.ndarray, o, R, intr: Intrinsics) -> int:
    u, v, d = project(corners, o, R, intr)
    if (d <= 0.5).any():
        return -1
    c0, c1 = int(max(np.floor(u.min()), 0)), int(min(np.ceil(u.max()), intr.width))
    r0, r1 = int(max(np.floor(v.min()), 0)), int(min(np.ceil(v.max()), intr.height))
    if c0 >= c1 or r0 >= r1:
        return -1
    return int(np.sum((ev["x"] >= c0) & (ev["x"] < c1) & (ev["y"] >= r0) & (ev["y"] < r1)))


def run_clip(world: World, rig, frames: int, start: float, transition_s: float | None) -> tuple[list, list]:
    """Drive; returns per-frame metric rows after the transition and (rgb, event image) pairs."""
    suite = SensorSuite.from_rig(rig, world)
    front = next(s for s in rig.sensors if s.type == "sensor.camera.rgb" and s.yaw == 0.0)
    dvs = next(s for s in rig.sensors if s.type == "sensor.camera.dvs" and s.yaw == 0.0)
    intr = Intrinsics(front.width, front.height, front.fov)
    world.place_ego(start, 6.0)
    suite.read()
    rows, pics, k, before = [], [], None, 0
    for _ in range(frames * 4 + 400):
        world.step(follow_route(world))
        data = suite.read()
        if k is None and (transition_s is None or world.progress_m >= transition_s):
            k = 0
            for j, r in enumerate(rows):  # renumber the approach frames relative to the transition
                rows[j] = (j - len(rows),) + r[1:]
            before = len(rows)
        img, ev = data[front.id][1], data[dvs.id][1]
        gt = world.ground_truth(80.0)
        o, R = camera_pose((gt.ego.x, gt.ego.y, gt.ego.yaw), front)
        sat = float(np.mean(img.max(-1) == 255))
        c, s = np.cos(gt.ego.yaw), np.sin(gt.ego.yaw)
        lead, best = -1, np.inf
        for v in gt.vehicles:
            dx, dy = v[1] - gt.ego.x, v[2] - gt.ego.y
            fx, ly = c * dx + s * dy, -s * dx + c * dy
            if 2.0 < fx < best and abs(ly) < 2.0:
                best, lead = fx, _events_in_box(ev, _box_corners(v[1], v[2], v[3], v[4], v[5], v[8]), o, R, intr)
        peds = [_events_in_box(ev, _box_corners(p[1], p[2], p[3], 0.5, 0.5, 1.75), o, R, intr) for p in gt.pedestrians]
        peds = [n for n in peds if n >= 0]
        rows.append((k if k is not None else len(rows), sat, suite.exposure(front.id),
                     len(ev), lead, sum(peds) if peds else -1))
        pics.append((img, event_picture(ev, dvs.height, dvs.width)))
        if k is not None:
            k += 1
            if k >= frames:
                break
    return rows, pics[max(0, before - 16):]


def strip(pics: list, every: int, n: int) -> np.ndarray:
    sel = pics[::every][:n]
    top = np.concatenate([p[0] for p in sel], 1)
    bot = np.concatenate([p[1] for p in sel], 1)
    return np.concatenate([top, bot], 0)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="PNG path for the RGB / DVS strip")
    ap.add_argument("--rig", default="tiny")
    ap.add_argument("--frames", type=int, default=40, help="frames after the transition")
    ap.add_argument("--approach-m", type=float, default=30.0, help="start this far before the tunnel exit")
    args = ap.parse_args(argv)
    rig = load_rig(args.rig)
    cfg = load_world_config()
    town = build_town(cfg.town)
    lm = lanemap_for(town)
    specs = load_suite(town, lm, "adverse")
    clips = []
    # tunnel exit into daylight, preferring an exit that faces away from the sun (glare is the other clip)
    best = None
    for sp in specs:
        r = interpolate_route(town, lm, sp)
        for a, b in r.tunnels:
            if b - a < 40 or r.preset_at(b + 1) == "night" or b > r.s[-1] - 60:
                continue
            i = int(np.searchsorted(r.s, b))
            d = r.points[i + 2] - r.points[i - 2]
            sun_az = np.deg2rad(World(sp, cfg).lighting_cfg.presets[r.preset_at(b + 1)].sun_azimuth_deg)
            facing = float(np.cos(np.arctan2(d[1], d[0]) - sun_az))
            if best is None or facing < best[0]:
                best = (facing, f"exit {sp.route_id} tunnel [{a:.0f}, {b:.0f}] m", sp, b - 30.0, b)
    if best is not None:
        clips.append(best[1:])
    # glare: east-bound stretch on a glare route, outside tunnels
    for sp in specs:
        r = interpolate_route(town, lm, sp)
        d = np.diff(r.points, axis=0)
        east = np.cos(np.arctan2(d[:, 1], d[:, 0])) > 0.98
        for i in range(20, len(east) - 200):
            s0 = r.s[i]
            if (r.preset_at(s0) == "glare" and east[i:i + 160].all()
                    and all(not (a - 10 <= s0 <= b + 60) for a, b in r.tunnels)):
                clips.append((f"glare {sp.route_id} east from {s0:.0f} m", sp, float(s0), None))
                break
        if len(clips) == 2:
            break
    rows_img = []
    for name, sp, start, trans in clips:
        world = World(sp, cfg)
        rows, pics = run_clip(world, rig, args.frames, start if trans is None else trans - args.approach_m, trans)
        print(f"== {name}: frame, saturated share, exposure, events (whole front DVS), lead-vehicle events, "
              f"pedestrian events")
        for k, sat, le, ne, lead, ped in rows:
            print(f"  {k:3d}  sat {sat:6.3f}  X {le:9.2e} s  ev {ne:6d}  lead {lead:6d}  peds {ped:6d}")
        if pics:
            rows_img.append(strip(pics, max(1, len(pics) // 8), 8))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    w = max(r.shape[1] for r in rows_img)
    img = np.concatenate([np.pad(r, ((0, 4), (0, w - r.shape[1]), (0, 0))) for r in rows_img], 0)
    cv2.imwrite(str(out), img[..., ::-1])
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""Can the focus view see a signal lamp? The geometry of every signal arm, and the lit lamp's colour, rendered.

    .venv/bin/python -m paper_repro.focus_geometry [--render SUITE ...] [--lighting PRESET ...] [--json OUT]

1. Geometry (no rendering): for every signal arm of the town (``build_town(WorldConfig().town)``) and every
   incoming lane, a camera at the rig's pose on the lane centre, 1 / 6 / 16 m behind the stop line (a car with
   its nose on the line, 5 m short, 15 m short): the distance to the signal head, its azimuth right of the
   lane and its elevation, and the size in px of the lamp (``idvs.sensors.render.LAMP_SIZE_M``) for
   the focus view of each rig, in RENDERED pixels (one ray per pixel: what the view is made of): the front
   camera's ``(W / 2) / tan(fov / 2)`` for a crop (its upsampling adds no samples), the focus camera's own
   otherwise. Below one rendered pixel the lamp is hit by a ray or missed, by chance.
2. ``--render SUITE ...``: rendered, per signal line of the suites' routes (a car whose centre is 3.5 m before
   the line, its lane centre, each ``--lighting`` preset): the colour margin of the lit lamp in the focus view
   (uint8 levels: red R - max(G, B), green G - R, yellow min(R, G) - B; the best of the 3 x 3 view pixels
   around the lamp centre's projection), per rig. > ~30: the lamp's colour stands out of the view; ~0: the
   view holds no lamp colour there. After 2 s standing (the auto-exposure settled), only the camera the view is
   made of rendering.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from idvs.data.shards import camera_roles, focus_camera
from idvs.sensors.camera import Intrinsics, camera_pose, project
from idvs.sensors.render import LAMP_DZ_M, LAMP_FACE_M, LAMP_SIZE_M
from idvs.sensors.rig import RGB, RigConfig, SensorSuite, load_rig
from idvs.sensors.spec import SensorSpec
from idvs.sensors.views import focus_view
from idvs.sim.config import WorldConfig, load_world_config
from idvs.sim.geometry import DIRS
from idvs.sim.routegen import load_suite
from idvs.sim.routes import LightingSegment
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.town import CONTROL_SIGNAL, build_town, right_normal
from idvs.sim.types import Control, LightCol
from idvs.sim.world import World, lanemap_for

BACKS_M = (1.0, 6.0, 16.0)  # [m] camera behind the stop line


def head_geometry(cam_z: float = 2.3) -> dict[str, np.ndarray]:
    """Distance [m], azimuth right of the lane [deg] and elevation [deg] of every signal head, per arm x lane x back."""
    wc = WorldConfig().town
    town = build_town(wc)
    rows = []
    for jn in town.junctions:
        for a in jn.arms.values():
            if a.control != CONTROL_SIGNAL:
                continue
            t_in = -a.u
            rn = right_normal(t_in)
            base = jn.center + a.u * a.r_stop
            for k in range(a.n_in):
                for back in BACKS_M:
                    cam = base + rn * (k + 0.5) * wc.lane_width_m - t_in * back
                    rel = a.light_head[:2] - cam
                    fwd, lat = float(rel @ t_in), float(rel @ rn)
                    d = math.hypot(fwd, lat)
                    rows.append((back, d, math.degrees(math.atan2(lat, fwd)),
                                 math.degrees(math.atan2(float(a.light_head[2]) - cam_z, d))))
    r = np.asarray(rows)
    return {"back_m": r[:, 0], "dist_m": r[:, 1], "azimuth_deg": r[:, 2], "elevation_deg": r[:, 3]}


def focus_focal_px(rig_name: str) -> tuple[float, float, float]:
    """(rendered focal length [px]: the samples per unit tangent the focus view is made of, the view's focal
    length [px] after its resize, its half field of view [deg])."""
    rig = load_rig(rig_name)
    v = rig.views
    fc: SensorSpec | None = focus_camera(rig)
    if fc is None:
        front = camera_roles(rig, RGB)["front"]
        f = (front.width / 2) / math.tan(math.radians(front.fov) / 2)
        fv = f * v.focus / v.focus_crop
    else:
        f = (fc.width / 2) / math.tan(math.radians(fc.fov) / 2)
        fv = f * v.focus / min(fc.width, fc.height)
    return f, fv, math.degrees(math.atan(v.focus / 2 / fv))


def colour_margin(px: np.ndarray, state: int) -> float:
    """How much the lit lamp's colour dominates a pixel: red R - max(G, B), green G - R, yellow min(R, G) - B."""
    r, g, b = (float(c) for c in px)
    return {RED: r - max(g, b), GREEN: g - r, YELLOW: min(r, g) - b}[state]


def lamp_view_px(rig: RigConfig, ego_pose: tuple[float, float, float], lamp: np.ndarray) -> tuple[float, float]:
    """(u, v) [px] of a world point in the rig's focus VIEW (after the crop / resize of make_views)."""
    fc = focus_camera(rig)
    cam = fc or camera_roles(rig, RGB)["front"]
    o, R = camera_pose(ego_pose, cam)
    u, v, _ = project(np.asarray(lamp, float)[None], o, R, Intrinsics(cam.width, cam.height, cam.fov))
    side = rig.views.focus_crop if fc is None else min(cam.width, cam.height)  # the centre square the view is of
    k = rig.views.focus / side
    return float((u[0] - (cam.width - side) / 2) * k), float((v[0] - (cam.height - side) / 2) * k)


def lit_lamp(light_row: np.ndarray) -> tuple[np.ndarray, int]:
    """World centre (3,) of the lit lamp of a ground-truth light row (``LightCol``) and its state."""
    u = DIRS[int(light_row[LightCol.ARM])]
    state = int(light_row[LightCol.STATE])
    hx, hy, hz = (float(light_row[c]) for c in (LightCol.HEAD_X, LightCol.HEAD_Y, LightCol.HEAD_Z))
    return np.array([hx + LAMP_FACE_M * u[0], hy + LAMP_FACE_M * u[1], hz + LAMP_DZ_M[state]]), state


def lamp_margin(rig: RigConfig, world: World, focus_view: np.ndarray, light_row: np.ndarray) -> float:
    """The best colour margin in the 3 x 3 view pixels around the lit lamp's projection (nan: outside the view)."""
    lamp, state = lit_lamp(light_row)
    e = world.ego
    u, v = lamp_view_px(rig, (float(e.position[0]), float(e.position[1]), float(e.heading)), lamp)
    i, j = int(v), int(u)
    if not (1 <= i < focus_view.shape[0] - 1 and 1 <= j < focus_view.shape[1] - 1):
        return float("nan")
    return max(colour_margin(focus_view[a, b], state) for a in range(i - 1, i + 2) for b in range(j - 1, j + 2))


def frames_at_line(world: World, jp, rig: RigConfig, before_m: float, seconds: float, every_s: float = 1.0,
                   settle_s: float = 2.0, raw: bool = False, with_exposure: bool = False) -> list[tuple]:
    """[(the true state "R" / "Y" / "G" of signal line `jp`'s light, the focus view)] every `every_s` over
    `seconds`, from `settle_s` on (the auto-exposure settles: tau 0.8 s), the ego standing `before_m` (centre)
    before the line, braked, while only the camera the focus view is made of renders and the signal cycles;
    `raw`: that camera's render instead of the view; `with_exposure`: (state, image, the camera's exposure [s x
    gain]) triples."""
    names = {RED: "R", YELLOW: "Y", GREEN: "G"}
    world.reset()
    world.place_ego(jp.s_entry - before_m)
    fc = focus_camera(rig)
    cam = fc or camera_roles(rig, RGB)["front"]
    suite = SensorSuite.from_rig(replace(rig, sensors=[cam], faults=[]), world)
    every, settle = max(1, int(round(every_s * 20))), int(round(settle_s * 20))
    out = []
    for k in range(int(round(seconds * 20))):
        img = suite.read()[cam.id][1]
        if k >= settle and (k - settle) % every == 0:
            lights = world.ground_truth().lights
            mine = (lights[:, LightCol.JUNCTION] == jp.junction) & (lights[:, LightCol.ARM] == jp.arm_in)
            row = (names.get(int(lights[mine][0, LightCol.STATE]), "?"), img if raw else
                   focus_view(img, rig.views.focus_crop, rig.views.focus, img if fc else None))
            out.append((*row, suite.exposure(cam.id)) if with_exposure else row)
        world.step(Control(brake=1.0))
    return out


def line_margins(specs: list, rigs: dict[str, RigConfig], before_m: float = 3.5,
                 settle_steps: int = 40) -> dict[str, list[float]]:
    """{rig: [margin per signal line]}: the ego placed `before_m` (centre) before each signal line of the routes,
    standing there `settle_steps` world steps (the auto-exposure settles: tau 0.8 s) while only the camera the
    focus view is made of renders; the margin of the last frame against the light's state then."""
    out: dict[str, list[float]] = {name: [] for name in rigs}
    for spec in specs:
        world = World(spec)
        for jp in world.route.junctions:
            if jp.kind != "signal" or jp.s_entry < before_m + 5.0:
                continue
            for name, rig in rigs.items():
                world.reset()
                world.place_ego(jp.s_entry - before_m)
                fc = focus_camera(rig)
                cam = fc or camera_roles(rig, RGB)["front"]
                suite = SensorSuite.from_rig(replace(rig, sensors=[cam], faults=[]), world)
                for _ in range(settle_steps):
                    suite.read()
                    world.step(Control(brake=1.0))
                img = suite.read()[cam.id][1]
                view = focus_view(img, rig.views.focus_crop, rig.views.focus, img if fc else None)
                gt = world.ground_truth()
                mine = (gt.lights[:, LightCol.JUNCTION] == jp.junction) & (gt.lights[:, LightCol.ARM] == jp.arm_in)
                out[name].append(lamp_margin(rig, world, view, gt.lights[mine][0]))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--render", nargs="*", default=[], help="route suites whose signal lines to render")
    ap.add_argument("--lighting", nargs="*", default=["noon"], help="lighting presets of the renders")
    ap.add_argument("--rigs", nargs="*", default=["tiny", "tiny_focus"], help="rigs for the lamp-size table")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args(argv)
    g = head_geometry()
    res: dict = {"geometry": {}, "rigs": {}, "render": {}}
    for back in BACKS_M:
        m = g["back_m"] == back
        res["geometry"][f"{back:.0f} m behind the line"] = {
            k: [round(float(np.min(v[m])), 1), round(float(np.median(v[m])), 1), round(float(np.max(v[m])), 1)]
            for k, v in g.items() if k != "back_m"}
    print(f"signal heads from a camera on each lane centre ({len(g['dist_m']) // len(BACKS_M)} arm x lane), "
          "min / median / max:")
    for k, v in res["geometry"].items():
        print(f"  {k}: " + ", ".join(f"{q} {a}" for q, a in v.items()))
    near = g["dist_m"][g["back_m"] == BACKS_M[0]]
    az_max = float(np.abs(g["azimuth_deg"]).max())
    for rig in args.rigs:
        f, fv, half = focus_focal_px(rig)
        lamp = [LAMP_SIZE_M * f / float(d) for d in (near.min(), np.median(near))]
        res["rigs"][rig] = {"rendered_focal_px": round(f, 1), "view_focal_px": round(fv, 1),
                            "half_fov_deg": round(half, 1), "covers_worst_azimuth": bool(half >= az_max),
                            "lamp_rendered_px_at_line": [round(x, 2) for x in lamp]}
        print(f"rig {rig}: focus view focal {fv:.1f} px from renders at {f:.1f} px, half fov {half:.1f} deg "
              f"(worst head azimuth {az_max:.1f}); the lamp at the line spans {lamp[0]:.2f} rendered px "
              f"(nearest {near.min():.1f} m), {lamp[1]:.2f} (median {np.median(near):.1f} m)")
    if args.render:
        town = build_town(load_world_config().town)
        lm = lanemap_for(town)
        rigs = {name: load_rig(name) for name in args.rigs}
        for suite in args.render:
            for light in args.lighting:
                specs = [replace(sp, lighting=(LightingSegment(0.0, light),)) for sp in load_suite(town, lm, suite)]
                m = {k: np.asarray(v) for k, v in line_margins(specs, rigs).items()}
                res["render"][f"{suite}/{light}"] = {k: {"lines": len(v), "median": round(float(np.nanmedian(v)), 1),
                                                       "share_over_30": round(float(np.mean(v > 30.0)), 3),
                                                       "margins": [round(float(x), 1) for x in v]}
                                                   for k, v in m.items()}
                print(f"{suite} / {light}: lit-lamp colour margin at the line, median (share > 30): " + ", ".join(
                    f"{k} {r['median']} ({r['share_over_30']:.0%} of {r['lines']})"
                    for k, r in res["render"][f"{suite}/{light}"].items()))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()

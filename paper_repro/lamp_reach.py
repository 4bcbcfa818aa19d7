"""Where does the lamp check see its lamp? Its verdicts for a car standing at every signal line of a suite.

    .venv/bin/python -m paper_repro.lamp_reach --suite town_long [--routes 0,1] [--before 3.5,7] [--every 1]
        [--rig tiny_focus] [--lighting noon] [--preset lamp_face] [--max-lines N] [--white-lamp] [--json OUT]
        [--frames DIR]

For every signal line of the suite's routes and every ``--before`` distance (the car's centre that far before
the line, on its lane centre, braked), the signal cycles for one full period while only the focus camera
renders (``focus_geometry.frames_at_line``); every ``--every`` s the lamp check (``idvs.control.lamp_check``)
reads

- ``view``: the 64 px focus view the model sees (the camera's 96 px render area-resized), with
  configs/control/learned_session24.yaml's margins (the learned controller's read in sessions 24-26),
- ``camera``: the camera's own render (``lamp_check.source: camera``), the window scaled to it (x 96 / 64), with
  configs/control/learned.yaml's margins (learned_lamp_camera.yaml's; adopted session 27); ``--check NAME=YAML``
  adds any other controller's check,

against the light's true state. Printed per distance: the share of green frames read as a lit green (recall)
and of red / yellow frames read as one (false releases), for both sources. The controller ends a red hold after
``traffic.lamp_green_steps`` consecutive lit-green steps, so a line whose green frames are all missed is a stand
through the green until the forced crossover. ``--frames DIR`` also writes each line's first green frame (view
and camera) as PNG, to look at.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from idvs.control.config import LEARNED_CONFIG_PATH, LampCheckConfig, load_controller_config
from idvs.control.lamp_check import camera_square, read_lamp
from idvs.data.shards import focus_camera
from idvs.sensors.rig import load_rig
from idvs.sensors.views import focus_view
from idvs.sim.config import load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import LightingSegment
from idvs.sim.signals import SignalTiming
from idvs.sim.town import build_town
from idvs.sim.world import World, lanemap_for
from paper_repro.focus_geometry import frames_at_line

Check = tuple[str, LampCheckConfig]  # (source "view" | "camera", the check's config)


def default_checks(white_lamp: bool = False) -> dict[str, Check]:
    """learned_session24.yaml's check on the view, learned.yaml's on the camera's render (= learned_lamp_camera.yaml's;
    ``white_lamp``: both with lamp_check.white_lamp on)."""
    out = {}
    view = LEARNED_CONFIG_PATH.parent / "learned_session24.yaml"
    for name, path in (("view", view), ("camera", LEARNED_CONFIG_PATH)):
        cfg = load_controller_config(path).lamp_check
        out[name] = (cfg.source, replace(cfg, white_lamp=True) if white_lamp else cfg)
    return out


def stand_readings(world: World, jp, rig, before_m: float, seconds: float, every_s: float,
                   checks: dict[str, Check], settle_s: float = 2.0) -> list[dict]:
    """One row per sampled frame of ``focus_geometry.frames_at_line`` (`seconds` after the `settle_s`): the
    light's true state, the camera's exposure and, per named check, (red peak, green peak, green_lit, red_lit) read
    from its source image (the view, or the camera's square render) at that exposure."""
    if focus_camera(rig) is None:
        raise ValueError(f"lamp_reach: rig {rig.name} has no focus camera")
    rows = []
    for state, img, exposure in frames_at_line(world, jp, rig, before_m, seconds + settle_s, every_s, settle_s,
                                               raw=True, with_exposure=True):
        view = focus_view(img, rig.views.focus_crop, rig.views.focus, img)
        sq = camera_square(img)
        row = {"state": state, "_img": (view, sq), "exposure": exposure}
        for name, (source, cfg) in checks.items():
            r = read_lamp(view if source == "view" else sq, cfg, exposure)
            row[name] = (r.red, r.green, r.green_lit, r.red_lit)
        rows.append(row)
    return rows


def summarise(rows: list[dict], names: tuple[str, ...] = ("view", "camera")) -> dict:
    out = {}
    for src in names:
        g = [r[src][2] for r in rows if r["state"] == "G"]
        ry = [r[src][2] for r in rows if r["state"] in ("R", "Y")]
        red = [r[src][3] for r in rows if r["state"] == "R"]
        red_at_g = [r[src][3] for r in rows if r["state"] == "G"]
        peak_g = [r[src][1] for r in rows if r["state"] == "G"]
        peak_ry = [r[src][1] for r in rows if r["state"] in ("R", "Y")]
        out[src] = {"green_frames": len(g), "green_recall": float(np.mean(g)) if g else float("nan"),
                    "red_frames": len(ry), "false_release": float(np.mean(ry)) if ry else float("nan"),
                    "green_peak_at_green_median": float(np.median(peak_g)) if g else float("nan"),
                    # red_lit (LampCheckConfig.red_lit_margin): at a red, and (false) at a green
                    "red_lit_at_red": float(np.mean(red)) if red else float("nan"),
                    "red_lit_at_green": float(np.mean(red_at_g)) if red_at_g else float("nan"),
                    # the green peak's range: its least at a green, its most at a red / yellow (the margin between)
                    "green_peak_at_green_min": float(min(peak_g)) if peak_g else float("nan"),
                    "green_peak_at_red_max": float(max(peak_ry)) if peak_ry else float("nan")}
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="town_long")
    ap.add_argument("--routes", default="", help="comma-separated route indices (default: all)")
    ap.add_argument("--before", default="3.5,7.0", help="comma-separated distances [m] of the car's centre before "
                                                        "the line")
    ap.add_argument("--every", type=float, default=1.0, help="seconds between sampled frames")
    ap.add_argument("--rig", default="tiny_focus")
    ap.add_argument("--lighting", default="noon", help="a lighting preset, or 'route': each route's own")
    ap.add_argument("--preset", help="the rig's camera preset instead of its own (e.g. lamp_face: a lamp emits from "
                                     "its face only; configs/sensors/camera_lamp_face.yaml)")
    ap.add_argument("--max-lines", type=int, default=0, help="stop after this many signal lines (0: all)")
    ap.add_argument("--white-lamp", action="store_true", help="the check with lamp_check.white_lamp on (the dusk read)")
    ap.add_argument("--check", action="append", default=[], metavar="NAME=CONTROLLER_YAML",
                    help="another check: a controller YAML's lamp_check (its source and margins); repeatable")
    ap.add_argument("--json")
    ap.add_argument("--frames", help="write each line's first green frame (view, camera) here as PNG")
    args = ap.parse_args(argv)
    checks = default_checks(args.white_lamp)
    for c in args.check:
        name, _, path = c.partition("=")
        if not name or not path:
            raise SystemExit(f"--check {c!r}: need NAME=CONTROLLER_YAML")
        cfg = load_controller_config(path).lamp_check
        checks[name] = (cfg.source, cfg)
    names = tuple(checks)
    wc = load_world_config()
    town = build_town(wc.town)
    period = SignalTiming(wc.town.signal).cycle
    specs = load_suite(town, lanemap_for(town), args.suite)
    if args.routes:
        specs = [specs[int(i)] for i in args.routes.split(",")]
    rig = load_rig(args.rig)
    if args.preset:
        rig = replace(rig, camera=args.preset)
    befores = [float(b) for b in args.before.split(",")]
    res: dict = {"suite": args.suite, "rig": args.rig, "preset": args.preset, "lighting": args.lighting,
                 "white_lamp": args.white_lamp, "checks": {k: [v[0], asdict(v[1])] for k, v in checks.items()},
                 "period_s": period, "lines": []}
    n_lines = 0
    for spec in specs:
        if args.lighting != "route":
            spec = replace(spec, lighting=(LightingSegment(0.0, args.lighting),))
        world = World(spec)
        for jp in world.route.junctions:
            if jp.kind != "signal" or jp.s_entry < max(befores) + 5.0 or (args.max_lines and n_lines >= args.max_lines):
                continue
            n_lines += 1
            for before in befores:
                rows = stand_readings(world, jp, rig, before, period, args.every, checks)
                s = summarise(rows, names)
                ex = [r["exposure"] for r in rows]
                line = {"route": spec.route_id, "junction": int(jp.junction), "arm": int(jp.arm_in),
                        "before_m": before, "exposure_min": float(min(ex)), "exposure_max": float(max(ex)), **s}
                res["lines"].append(line)
                print(f"{spec.route_id} junction {jp.junction:2d} arm {jp.arm_in} {before:4.1f} m "
                      f"(exposure {min(ex):.2g}-{max(ex):.2g}): " + "  ".join(
                    f"{k} recall {v['green_recall']:.2f} (G-R median {v['green_peak_at_green_median']:.0f}) "
                    f"false {v['false_release']:.2f}" for k, v in s.items()), flush=True)
                if args.frames:
                    import cv2
                    first = next((r for r in rows if r["state"] == "G"), None)
                    if first is not None:
                        d = Path(args.frames)
                        d.mkdir(parents=True, exist_ok=True)
                        stem = f"{spec.route_id}_j{jp.junction}_a{jp.arm_in}_{before:.1f}m"
                        for name, im in zip(("view", "camera"), first["_img"], strict=True):
                            cv2.imwrite(str(d / f"{stem}_{name}.png"), cv2.cvtColor(im, cv2.COLOR_RGB2BGR))
    for before in befores:
        ls = [x for x in res["lines"] if x["before_m"] == before]
        agg = {}
        for src in names:
            rec = np.asarray([x[src]["green_recall"] for x in ls], float)
            fr = np.asarray([x[src]["false_release"] for x in ls], float)
            agg[src] = {"lines": len(ls), "green_recall_mean": round(float(np.nanmean(rec)), 3),
                        "lines_never_green": int(np.sum(rec == 0.0)),
                        "false_release_mean": round(float(np.nanmean(fr)), 4),
                        "lines_with_false_release": int(np.sum(fr > 0.0)),
                        "green_peak_at_green_min": float(np.nanmin([x[src]["green_peak_at_green_min"] for x in ls])),
                        "green_peak_at_red_max": float(np.nanmax([x[src]["green_peak_at_red_max"] for x in ls])),
                        "red_lit_at_red_mean": round(float(np.nanmean([x[src]["red_lit_at_red"] for x in ls])), 3),
                        "red_lit_at_green_mean": round(float(np.nanmean([x[src]["red_lit_at_green"] for x in ls])), 4)}
        res.setdefault("summary", {})[f"{before:.1f}"] = agg
        print(f"{before:4.1f} m before the line, {len(ls)} lines: " + "; ".join(
            f"{k}: green read at {v['green_recall_mean']:.0%} of green frames, {v['lines_never_green']} lines never, "
            f"false release at {v['false_release_mean']:.2%} of red/yellow frames ({v['lines_with_false_release']} "
            f"lines), a lit red read at {v['red_lit_at_red_mean']:.0%} of red frames and "
            f"{v['red_lit_at_green_mean']:.2%} of green ones; green peak >= {v['green_peak_at_green_min']:.0f} at "
            f"greens, <= {v['green_peak_at_red_max']:.0f} at reds" for k, v in agg.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""The lamp check's verdicts at town_long signal lines, the realistic camera vs the `lamp_face` preset (issue 13,
session 23): the ego stands alone 3.5 m and 10 m before each of the first N signal lines of the suite's routes at
noon while the signal cycles 24 s, only the focus camera rendering; every second after 2 s the lamp reading
(idvs.control.lamp_check, LampCheckConfig defaults) against the truth.

    PYTHONPATH=. .venv/bin/python paper_repro/lamp_lines.py 14   # ~20 min, 2 busy cores; runs/lamp_lines.json
"""
from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from idvs.control.config import LampCheckConfig
from idvs.control.lamp_check import read_lamp
from idvs.sensors.rig import load_rig
from idvs.sim.config import load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import LightingSegment
from idvs.sim.town import build_town
from idvs.sim.world import World, lanemap_for
from paper_repro.focus_geometry import frames_at_line

BACKS_M = (3.5, 10.0)  # [m] the ego's centre before the line
PRESETS = ("realistic", "lamp_face")  # camera presets: every face of a lamp emits / its face only


def measure(max_lines: int = 14, seconds: float = 24.0) -> dict[str, dict[float, list[tuple]]]:
    """{preset: {before_m: [(truth, green peak, red peak, green_lit, red_lit) per second]}}."""
    town = build_town(load_world_config().town)
    cfg = LampCheckConfig()
    res: dict[str, dict[float, list[tuple]]] = {p: {b: [] for b in BACKS_M} for p in PRESETS}
    n = 0
    for spec in load_suite(town, lanemap_for(town), "town_long"):
        world = World(replace(spec, lighting=(LightingSegment(0.0, "noon"),)))
        for jp in world.route.junctions:
            if jp.kind != "signal" or jp.s_entry < 15.0 or n >= max_lines:
                continue
            n += 1
            for preset in PRESETS:
                rig = replace(load_rig("tiny_focus"), camera=preset)
                for back in BACKS_M:
                    for state, view in frames_at_line(world, jp, rig, back, seconds):
                        r = read_lamp(view, cfg)
                        res[preset][back].append((state, r.green, r.red, r.green_lit, r.red_lit))
        if n >= max_lines:
            break
    print("lines", n)
    return res


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    res = measure(int(argv[0]) if argv else 14)
    for preset, d in res.items():
        for back, rows in d.items():
            g = [x for x in rows if x[0] == "G"]
            ry = [x for x in rows if x[0] in "RY"]
            print(preset, back, f"green_lit | G {np.mean([x[3] for x in g]):.2f} ({len(g)})",
                  f"green_lit | R/Y {np.mean([x[3] for x in ry]):.3f} ({len(ry)})",
                  f"red_lit | R {np.mean([x[4] for x in ry if x[0] == 'R']):.2f}",
                  f"red_lit | G {np.mean([x[4] for x in g]):.3f}")
    Path("runs").mkdir(exist_ok=True)
    out = {p: {str(b): v for b, v in d.items()} for p, d in res.items()}
    Path("runs/lamp_lines.json").write_text(json.dumps(out, default=float))


if __name__ == "__main__":
    main()

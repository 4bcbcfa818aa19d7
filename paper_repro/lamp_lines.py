"""The lamp check's verdicts at town_long signal lines, the realistic camera vs the `lamp_face` preset (issue 13,
session 23): the ego stands alone 3.5 m and 10 m before each of the first N signal lines of the suite's routes at
noon while the signal cycles 24 s, only the focus camera rendering; every second after 2 s the lamp reading
(idvs.control.lamp_check, LampCheckConfig defaults) against the truth.

    PYTHONPATH=. .venv/bin/python paper_repro/lamp_lines.py 14   # ~20 min, 2 busy cores; runs/lamp_lines.json
"""
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from idvs.control.config import LampCheckConfig
from idvs.control.lamp_check import read_lamp
from idvs.data.shards import focus_camera
from idvs.sensors.rig import SensorSuite, load_rig
from idvs.sensors.views import focus_view
from idvs.sim.config import load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import LightingSegment
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.town import build_town
from idvs.sim.types import Control, LightCol
from idvs.sim.world import World, lanemap_for

max_lines, backs, seconds = int(sys.argv[1]) if len(sys.argv) > 1 else 14, (3.5, 10.0), 24.0
town = build_town(load_world_config().town)
cfg = LampCheckConfig()
names = {RED: "R", YELLOW: "Y", GREEN: "G"}
res = {p: {b: [] for b in backs} for p in ("realistic", "lamp_face")}
n = 0
for spec in load_suite(town, lanemap_for(town), "town_long"):
    world = World(replace(spec, lighting=(LightingSegment(0.0, "noon"),)))
    for jp in world.route.junctions:
        if jp.kind != "signal" or jp.s_entry < 15.0 or n >= max_lines:
            continue
        n += 1
        for preset in res:
            rig = replace(load_rig("tiny_focus"), camera=preset)
            cam = focus_camera(rig)
            for back in backs:
                world.reset()
                world.place_ego(jp.s_entry - back)
                sensors = SensorSuite.from_rig(replace(rig, sensors=[cam], faults=[]), world)
                for k in range(int(seconds * 20)):
                    img = sensors.read()[cam.id][1]
                    if k >= 40 and k % 20 == 0:
                        gt = world.ground_truth()
                        lc = gt.lights
                        mine = (lc[:, LightCol.JUNCTION] == jp.junction) & (lc[:, LightCol.ARM] == jp.arm_in)
                        st = names.get(int(gt.lights[mine][0, LightCol.STATE]), "?")
                        view = focus_view(img, rig.views.focus_crop, rig.views.focus, img)
                        r = read_lamp(view, cfg)
                        res[preset][back].append((st, r.green, r.red, r.green_lit, r.red_lit))
                    world.step(Control(brake=1.0))
    if n >= max_lines:
        break
print("lines", n)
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

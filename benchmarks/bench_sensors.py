"""Benchmark the sensor models on a real World: ms per step for scene assembly, cameras, DVS and LiDAR.

For each rig (`tiny`, `paper`) the ego drives a `town_long` route with the privileged route follower
from `--start-m`; per step it times (medians over `--steps` steps, after 3 warm-up steps):
  scene   building the box scene from the world state (shared by all sensors)
  rgb     render + camera model of every distinct camera (all of the rig's cameras together), split into
          render (ray cast + shade), flare (PSF) and exposure (auto-exposure, motion blur, sensor noise)
  dvs     log luminance + EventSimulator.step of every DVS (on the renders above), events/s
  lidar   one sweep
and, for `tiny` only, the whole step (World.step + SensorSuite.read) in steps/s.

    .venv/bin/python benchmarks/bench_sensors.py [--steps 50] [--rigs tiny paper] [--presets realistic ideal]
                                                 [--lighting night]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from idvs.sensors.camera import RGBCamera, load_camera_config, render
from idvs.sensors.dvs import EventSimulator, load_dvs_config
from idvs.sensors.lidar import Lidar
from idvs.sensors.render import assemble_scene
from idvs.sensors.rig import SensorSuite, load_rig
from idvs.sim.benchmark import follow_route
from idvs.sim.config import DT, load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import LightingSegment
from idvs.sim.town import build_town
from idvs.sim.world import World, lanemap_for


def bench_rig(name: str, spec, steps: int, start_m: float, preset: str = "realistic") -> str:
    rig = load_rig(name)
    ccfg, dcfg = load_camera_config(preset), load_dvs_config(preset)
    cams = {}
    for s in rig.sensors:  # one camera per distinct pose / size, as SensorSuite groups them
        if s.type in ("sensor.camera.rgb", "sensor.camera.dvs"):
            cams.setdefault((s.yaw, s.width, s.height), RGBCamera(s, ccfg))
    dvs = {k: EventSimulator.from_config(dcfg, c.spec.height, c.spec.width) for k, c in cams.items()}
    lidar = Lidar(next(s for s in rig.sensors if s.type == "sensor.lidar.ray_cast"), rig.lidar)
    rc = ccfg.render
    world = World(spec)
    world.place_ego(start_m, 6.0)
    t = {"world": [], "scene": [], "rgb": [], "dvs": [], "lidar": [], "render": [], "flare": [], "expose": []}
    n_ev, n_pts, blur_px = [], [], []
    for k in range(steps + 3):
        c0 = time.perf_counter()
        world.step(follow_route(world))
        c1 = time.perf_counter()
        gt = world.ground_truth(rig.scene_radius_m)
        scene = assemble_scene(world.town, gt, rc.lamp_radiance, rc.tunnel_lamp_radiance, rc.tunnel_lamp_spacing_m,
                               rig.scene_radius_m)
        c2 = time.perf_counter()
        # RGBCamera.render = ray cast + shade, then the flare; expose = auto-exposure + motion blur + sensor
        renders = {key: render(scene, *cam.pose(scene.ego_pose), cam.intr, rc, cam._rays, scene.ego_pose)
                   for key, cam in cams.items()}
        cf = time.perf_counter()
        for key, cam in cams.items():
            cam.flare.apply(renders[key].radiance)
        cb = time.perf_counter()
        rads = {key: r.radiance for key, r in renders.items()}
        for key, cam in cams.items():
            cam.expose(renders[key], DT)
        c3 = time.perf_counter()
        t["render"].append(cf - c2)
        t["flare"].append(cb - cf)
        t["expose"].append(c3 - cb)
        blur_px.append(float(np.mean([c.last_blur_px for c in cams.values()])))
        t_us = int(round(world.t * 1e6))
        ne = 0
        for key, cam in cams.items():
            log_l = cam.log_luminance(rads[key])
            if k == 0:
                dvs[key].reset(log_l, t_us)
            else:
                ne += len(dvs[key].step(log_l, t_us))
        c4 = time.perf_counter()
        pts = lidar.sweep(scene)
        c5 = time.perf_counter()
        if k >= 3:
            for name_, dt in zip(("world", "scene", "rgb", "dvs", "lidar"), (c1 - c0, c2 - c1, c3 - c2, c4 - c3,
                                                                          c5 - c4), strict=True):
                t[name_].append(dt)
        else:
            for name_ in ("render", "flare", "expose"):
                t[name_].pop()
            n_ev.append(ne)
            n_pts.append(len(pts))
    ms = {k: 1e3 * float(np.median(v)) for k, v in t.items()}
    px = sum(c.spec.width * c.spec.height for c in cams.values())
    lines = [f"rig {name} (sensors {preset}): {len(cams)} cameras ({px} px in all), LiDAR {rig.lidar.channels} x "
             f"{rig.lidar.azimuth_bins} rays; median over {steps} steps",
             f"  world step {ms['world']:7.2f} ms   scene {ms['scene']:6.2f} ms   rgb (all cameras) {ms['rgb']:7.2f} ms"
             f"   dvs (all) {ms['dvs']:6.2f} ms   lidar {ms['lidar']:6.2f} ms",
             f"  rgb = render {ms['render']:7.2f} ms + flare {ms['flare']:6.2f} ms + exposure / motion blur / sensor "
             f"{ms['expose']:6.2f} ms; mean motion over the exposure {np.mean(blur_px):.2f} px",
             f"  events/s (all DVS) {np.mean(n_ev) / DT:,.0f}   LiDAR points/sweep {np.mean(n_pts):,.0f}"]
    return "\n".join(lines)


def bench_suite(name: str, spec, steps: int, start_m: float, preset: str = "realistic") -> str:
    world = World(spec)
    world.place_ego(start_m, 6.0)
    suite = SensorSuite.from_rig(name, world, load_camera_config(preset), load_dvs_config(preset))
    suite.read()
    for _ in range(3):
        world.step(follow_route(world))
        suite.read()
    dts = []
    for _ in range(steps):
        c0 = time.perf_counter()
        world.step(follow_route(world))
        suite.read()
        dts.append(time.perf_counter() - c0)
    med = float(np.median(dts))
    return (f"rig {name} (sensors {preset}): whole step (World.step + SensorSuite.read) {1e3 * med:.2f} ms = "
            f"{1 / med:.1f} steps/s")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rigs", nargs="+", default=["tiny", "paper"])
    ap.add_argument("--route", type=int, default=0, help="index into the town_long suite")
    ap.add_argument("--start-m", type=float, default=200.0)
    ap.add_argument("--presets", nargs="+", default=["realistic"], help="sensor presets to time in one run (ideal)")
    ap.add_argument("--lighting", default=None, help="override the route's lighting with one preset (e.g. night)")
    args = ap.parse_args(argv)
    cfg = load_world_config()
    town = build_town(cfg.town)
    spec = load_suite(town, lanemap_for(town), "town_long")[args.route]
    if args.lighting:
        spec = replace(spec, lighting=(LightingSegment(0.0, args.lighting),))
    print(f"route {spec.route_id}, from {args.start_m:.0f} m, lighting {[s.preset for s in spec.lighting]}")
    for preset in args.presets:
        for name in args.rigs:
            print(bench_rig(name, spec, args.steps, args.start_m, preset))
        if "tiny" in args.rigs:
            print(bench_suite("tiny", spec, args.steps, args.start_m, preset))


if __name__ == "__main__":
    main()

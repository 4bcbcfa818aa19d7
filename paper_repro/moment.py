"""What a learned agent's collision check saw at a moment of a route: replay it and record the boxes, the LiDAR.

    python -m paper_repro.moment --suite town_long --route 4 --from 455 --to 480 --out runs/moment_r4 \
        [--seeds 7001,7002] [--agent interfuser_dvs] [--agent-config A.yaml] [--every 5] [--plot 468.5,471.5,476]

Drives the route as ``idvs eval`` does (the same world config, agent config, sensor seed) up to ``--to`` s of sim
time and, every ``--every`` steps from ``--from`` on, records (ego frame): the boxes the collision check swept (the
tracks after the LiDAR check, horizon 0), the LiDAR's obstacle returns within 25 x 12 m (z 0.3-2.5 m), the true
vehicles and pedestrians, the planned path, the rule and d_safe, the lamp check's reading and the image it read, the
route's lane centre and the route law's weight. Writes ``moment.npz``-style records to ``OUT/moment.npy`` (a list of
dicts), a text table ``OUT/moment.txt`` and, for the ``--plot`` times, a top-down figure ``OUT/moment.png`` (red:
the check's boxes; dashed black: the truth; blue: the ego and its path; green dots: the route's lane centre; dots:
the returns coloured by height) and ``OUT/lamp_<t>.png``: the image the lamp check read, x4, its window outlined,
the red peak's pixels (R - max(G, B) >= red_margin) marked magenta and the green peak's (G - R >= green_margin)
cyan. ``paper_repro.route_diagnosis`` says where a route went wrong from its record; this says what the controller
was looking at there (idvs view draws the same beliefs as a video, without the returns).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from idvs.configio import ConfigError
from idvs.control.config import LampCheckConfig
from idvs.control.lamp_check import opponent_channels, window_px
from idvs.control.planner import world_to_ego

NEAR = (25.0, 12.0)  # [m] |x|, |y| of the returns kept per record, ego frame


def record_moment(suite: str, route: int | str, t_from: float, t_to: float, agent_name: str = "interfuser_dvs",
                  agent_config: str | None = None, every: int = 5, progress: bool = True,
                  seeds: list[int] | None = None) -> list[dict]:
    """The records of ``t_from`` .. ``t_to`` (module docstring); ``seeds``: the suite on those seeds, as
    ``idvs eval --seeds`` drives it (one route per seed)."""
    from tqdm import tqdm

    from idvs.eval.infractions import RouteMonitor, load_criteria
    from idvs.eval.route_runner import sensor_suite, start_agent
    from idvs.eval.run import load_routes
    from idvs.sim.config import DT
    from idvs.sim.world import World

    if not 0 <= t_from <= t_to:
        raise ConfigError(f"moment: need 0 <= --from ({t_from}) <= --to ({t_to})")
    if every < 1:
        raise ConfigError(f"moment: --every must be >= 1, got {every}")
    cfg, _, specs = load_routes(suite, seeds, None)
    ids = [s.route_id for s in specs]
    if isinstance(route, str) and not route.isdigit():
        if route not in ids:
            raise ConfigError(f"moment: no route {route!r} in suite {suite} ({', '.join(ids)})")
        spec = specs[ids.index(route)]
    else:
        if not 0 <= int(route) < len(specs):
            raise ConfigError(f"moment: route index {route} out of range 0..{len(specs) - 1} for suite {suite}")
        spec = specs[int(route)]
    world = World(spec, cfg)
    agent = start_agent(world, agent_name, agent_config, None)
    if agent.privileged or not hasattr(agent, "last"):
        agent.destroy()
        raise ConfigError(f"moment: agent {agent_name!r} is not a learned agent (no collision-check record)")
    sensors = sensor_suite(agent, world, [], spec.seed)
    monitor = RouteMonitor(world, load_criteria())
    out: list[dict] = []
    bar = tqdm(total=int(round(t_to / DT)), unit="step", desc=f"moment {spec.route_id}", disable=not progress)
    try:
        while not monitor.done and world.t < t_to:
            readings = sensors.read()
            control = agent.run_step(readings, world.t)
            if world.t >= t_from and world.steps % every == 0:
                out.append(_snapshot(world, agent, readings))
            world.step(control)
            monitor.update()
            bar.update(1)
    finally:
        bar.close()
        agent.destroy()
    return out


def _snapshot(world, agent, readings) -> dict:
    d = agent.last.debug
    col = d.collision
    gt = world.ground_truth()
    ego = np.array([gt.ego.x, gt.ego.y, gt.ego.yaw, gt.ego.speed])
    pts = np.asarray(readings["lidar"][1])[:, :3]
    near = (np.abs(pts[:, 0]) < NEAR[0]) & (np.abs(pts[:, 1]) < NEAR[1]) & (pts[:, 2] > 0.3) & (pts[:, 2] < 2.5)
    veh = gt.vehicles
    peds = gt.pedestrians
    lamp_img = getattr(agent, "last_lamp_image", None)
    return {"t": float(world.t), "ego": ego, "rule": d.rule.name, "d_safe": float(d.d_safe),
            "lamp": d.lamp, "lamp_image": None if lamp_img is None else np.array(lamp_img, np.uint8),
            "lamp_cfg": agent.cfg.lamp_check,
            "boxes": np.concatenate([col.centers[0], col.heading[:, None], col.length[:, None], col.width[:, None]], 1),
            "path": np.asarray(col.path.xy), "returns": pts[near].astype(np.float32),
            # the route's lane-centre polyline (the truth the Leaderboard scores against), ego frame, within 30 m
            "route": _route_near(world.route.points, ego),
            "lidar_check": str(d.lidar_check), "path_source": d.path_source, "overtake": d.overtake,
            "route_weight": float(d.route_weight), "route_gate": d.route_gate,
            "junction_ahead_m": float(d.junction_ahead_m),
            # the tracker's tracks, ego frame: x, y, speed, length (the overtake reads their speed)
            "tracks": _tracks(d.tracks, ego),
            # the truth, ego frame: x, y, heading, length, width, speed
            "vehicles": np.concatenate([world_to_ego(veh[:, 1:3], *ego[:3]), (veh[:, 3:4] - ego[2]), veh[:, 4:6],
                                        veh[:, 6:7]], 1) if len(veh) else np.zeros((0, 6)),
            "pedestrians": world_to_ego(peds[:, 1:3], *ego[:3]) if len(peds) else np.zeros((0, 2))}


def _route_near(points: np.ndarray, ego: np.ndarray, radius: float = 30.0) -> np.ndarray:
    near = np.hypot(points[:, 0] - ego[0], points[:, 1] - ego[1]) < radius
    return world_to_ego(points[near], *ego[:3]) if near.any() else np.zeros((0, 2))


def _tracks(tracks, ego: np.ndarray) -> np.ndarray:
    if len(tracks) == 0:
        return np.zeros((0, 4))
    return np.concatenate([world_to_ego(tracks.xy, *ego[:3]), np.hypot(tracks.v[:, 0], tracks.v[:, 1])[:, None],
                           tracks.length[:, None]], 1)


def table(records: list[dict], radius: tuple[float, float] = (20.0, 8.0)) -> str:
    """Per record: the rule, d_safe, the check's boxes and the true vehicles near the ego (ego frame)."""
    lines = []
    for r in records:
        lines.append(f"t {r['t']:.2f}  ego ({r['ego'][0]:.1f}, {r['ego'][1]:.1f}) yaw {r['ego'][2]:.2f} v "
                     f"{r['ego'][3]:.1f}  {r['rule']}  d_safe {r['d_safe']:.1f}  overtake {r['overtake'] or '-'}  "
                     f"route weight {r.get('route_weight', float('nan')):.2f} ({r.get('route_gate', '?')}, junction "
                     f"{r.get('junction_ahead_m', float('nan')):.1f} m)  "
                     f"{r['lidar_check']}")
        for b in r["boxes"]:
            if abs(b[0]) < radius[0] and abs(b[1]) < radius[1]:
                lines.append(f"    box   ({b[0]:6.1f}, {b[1]:5.1f}) heading {b[2]:+.2f}  {b[3]:.1f} x {b[4]:.1f}")
        for k in r["tracks"]:
            if abs(k[0]) < radius[0] and abs(k[1]) < radius[1]:
                lines.append(f"    track ({k[0]:6.1f}, {k[1]:5.1f}) speed {k[2]:.2f}  length {k[3]:.1f}")
        for v in r["vehicles"]:
            if abs(v[0]) < radius[0] and abs(v[1]) < radius[1]:
                lines.append(f"    truth ({v[0]:6.1f}, {v[1]:5.1f}) heading {v[2]:+.2f}  {v[3]:.1f} x {v[4]:.1f}  "
                             f"v {v[5]:.1f}")
    return "\n".join(lines)


def plot(records: list[dict], times: list[float], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def rect(ax, x, y, h, length, width, **kw):
        c, s = np.cos(h), np.sin(h)
        q = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1], [1, 1]]) * [length / 2, width / 2]
        ax.plot(x + q[:, 0] * c - q[:, 1] * s, y + q[:, 0] * s + q[:, 1] * c, **kw)

    fig, axs = plt.subplots(1, len(times), figsize=(6 * len(times), 5), squeeze=False)
    sc = None
    for ax, t in zip(axs[0], times, strict=True):
        r = min(records, key=lambda rec: abs(rec["t"] - t))
        p = r["returns"]
        sc = ax.scatter(p[:, 0], p[:, 1], c=p[:, 2], s=2, cmap="viridis", vmin=0.3, vmax=2.5)
        for b in r["boxes"]:
            rect(ax, *b, color="r")
        for v in r["vehicles"]:
            rect(ax, *v[:5], color="k", ls="--")
        if len(r["pedestrians"]):
            ax.plot(r["pedestrians"][:, 0], r["pedestrians"][:, 1], "kx")
        rect(ax, 0.0, 0.0, 0.0, 4.8, 2.0, color="b")
        ax.plot(r["path"][:60, 0], r["path"][:60, 1], "b-", lw=0.8)
        if len(r.get("route", ())):
            ax.plot(r["route"][:, 0], r["route"][:, 1], "g.", ms=1.5)
        ax.set_xlim(-12, 22)
        ax.set_ylim(-12, 12)
        ax.set_aspect("equal")
        ax.set_title(f"t {r['t']:.1f} s  {r['rule']}  d_safe {r['d_safe']:.1f} m", fontsize=9)
    if sc is not None:
        fig.colorbar(sc, ax=axs[0].tolist(), label="return height z [m]")
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def lamp_png(rec: dict, cfg: LampCheckConfig, out: Path, scale: int = 4) -> Path | None:
    """The record's lamp image x `scale` (module docstring: window, red / green peak pixels); None without one."""
    from PIL import Image

    img = rec.get("lamp_image")
    if img is None:
        return None
    r0, r1, c0, c1 = window_px(cfg, img.shape[0])
    red = np.zeros(img.shape[:2], bool)
    green = np.zeros(img.shape[:2], bool)
    red_px, green_px = opponent_channels(img[r0:r1, c0:c1].astype(np.int16))
    red[r0:r1, c0:c1] = red_px >= cfg.red_margin
    green[r0:r1, c0:c1] = green_px >= cfg.green_margin
    big = np.repeat(np.repeat(img, scale, 0), scale, 1).copy()
    for mask, colour in ((red, (255, 0, 255)), (green, (0, 255, 255))):
        m = np.repeat(np.repeat(mask, scale, 0), scale, 1)
        edge = m & ~(np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1))
        big[edge] = colour
    R0, R1, C0, C1 = r0 * scale, r1 * scale - 1, c0 * scale, c1 * scale - 1
    big[[R0, R1], C0:C1 + 1] = (255, 255, 0)
    big[R0:R1 + 1, [C0, C1]] = (255, 255, 0)
    Image.fromarray(big).save(out)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", required=True)
    ap.add_argument("--route", required=True, help="route id or index within the suite")
    ap.add_argument("--from", dest="t_from", type=float, required=True, help="[s] sim time of the first record")
    ap.add_argument("--to", dest="t_to", type=float, required=True, help="[s] sim time to stop at")
    ap.add_argument("--seeds", default=None, help="comma-separated seeds, as `idvs eval --seeds`")
    ap.add_argument("--agent", default="interfuser_dvs")
    ap.add_argument("--agent-config", default=None)
    ap.add_argument("--every", type=int, default=5, help="record every k-th step")
    ap.add_argument("--plot", default=None, help="comma-separated sim times to draw (default: first, middle, last)")
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args(argv)
    try:
        seeds = [int(x) for x in args.seeds.split(",")] if args.seeds else None
        recs = record_moment(args.suite, args.route, args.t_from, args.t_to, args.agent, args.agent_config,
                             args.every, seeds=seeds)
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    np.save(args.out / "moment.npy", np.array(recs, dtype=object), allow_pickle=True)
    (args.out / "moment.txt").write_text(table(recs) + "\n")
    if recs:
        times = [float(t) for t in args.plot.split(",")] if args.plot else \
            [recs[0]["t"], recs[len(recs) // 2]["t"], recs[-1]["t"]]
        plot(recs, times, args.out / "moment.png")
        for t in times:
            r = min(recs, key=lambda rec: abs(rec["t"] - t))
            lamp_png(r, r["lamp_cfg"], args.out / f"lamp_{r['t']:.2f}.png")
    print(f"{len(recs)} records -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

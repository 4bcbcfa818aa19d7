"""`idvs view`: a top-down video / PNG strip of one closed-loop drive.

Drawn: the town, the route, every actor, the expert's planned path and waypoints, the controller's
tracked objects and occupancy check (cells occupied at t = 0 s and 1 s), and a text panel with the
control values, speed, the safety rule that fired and the planner's hold reasons.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from idvs.eval.infractions import RouteMonitor, load_criteria
from idvs.eval.route_runner import sensor_suite, start_agent
from idvs.sim.config import DT, WorldConfig
from idvs.sim.routes import RouteSpec
from idvs.sim.topdown import TopDown
from idvs.sim.world import World

VIEW_M = 70.0  # [m] side of the square crop around the ego
PX_PER_M = 7.0


def _ego_to_world(pts: np.ndarray, e) -> np.ndarray:
    c, s = np.cos(e.yaw), np.sin(e.yaw)
    return np.stack([e.x + c * pts[:, 0] - s * pts[:, 1], e.y + s * pts[:, 0] + c * pts[:, 1]], axis=1)


LIGHT_LETTERS = ("R", "Y", "G", "-")  # traffic_light one-hot order (idvs.data.labels.LIGHT_STATES)


def _draw_controller(img: np.ndarray, td: TopDown, e, last) -> None:
    """The controller's occupancy check (t = 0 s red, 1 s orange), its tracks and the route target."""
    occ = last.debug.occupancy  # (H, nx, ny) ego-frame grid per horizon
    x0, x1, y0, y1 = last.debug.grid_extent
    res = last.debug.grid_resolution
    for k, col in ((0, (0, 0, 255)), (3, (0, 140, 255))):
        if k < len(occ):
            ii, jj = np.nonzero(occ[k][::2, ::2])
            if len(ii):
                pts = np.stack([x0 + (ii * 2 + 0.5) * res, y0 + (jj * 2 + 0.5) * res], axis=1)
                for p in td.px(_ego_to_world(pts, e)).astype(int):
                    cv2.circle(img, tuple(p), 1, col, -1)
    for tr in last.debug.tracks.state:
        c = td.px(tr[:2].reshape(1, 2))[0].astype(int)
        cv2.circle(img, tuple(c), 6, (0, 255, 255), 1)
        tip = td.px((tr[:2] + tr[2:4]).reshape(1, 2))[0].astype(int)
        cv2.line(img, tuple(c), tuple(tip), (0, 255, 255), 1)
    t = td.px(np.asarray(last.target_world).reshape(1, 2))[0].astype(int)
    cv2.drawMarker(img, tuple(t), (0, 255, 0), cv2.MARKER_CROSS, 12, 2)


def _draw_beliefs(img: np.ndarray, td: TopDown, world: World, gt, last, threshold: float) -> list[str]:
    """A learned agent's perception over the truth: predicted waypoints (cyan), density-map objects (magenta
    boxes; true actors are drawn by the map), and the traffic-light / stop / junction beliefs against the
    labels of this moment. Returns the text lines."""
    from idvs.control.perception import density_to_objects
    from idvs.data.density import OBJ_HEADING, OBJ_LENGTH, OBJ_WIDTH, OBJ_X, OBJ_Y
    from idvs.data.labels import make_labels, route_context

    e = gt.ego
    p = last.perception
    for q in td.px(_ego_to_world(np.asarray(p.waypoints, np.float64), e)).astype(int):
        cv2.circle(img, tuple(q), 3, (255, 255, 0), -1)
    for o in density_to_objects(p.density, threshold):
        c, s = np.cos(o[OBJ_HEADING]), np.sin(o[OBJ_HEADING])
        hl, hw = max(o[OBJ_LENGTH], 0.5) / 2, max(o[OBJ_WIDTH], 0.5) / 2
        corners = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]]) @ np.array([[c, s], [-s, c]])
        td._poly(img, _ego_to_world(corners + (o[OBJ_X], o[OBJ_Y]), e), (255, 0, 255), filled=False, thick=2)
    in_junction = int(world.town.raster.lookup(world.town.raster.junction, np.array([e.x, e.y]))[0]) >= 0
    ctx = route_context(world.town, world.route, gt.route_progress_m, gt.lights, in_junction)
    truth = make_labels(gt, np.array([[e.x, e.y]]), ctx)
    probs = " ".join(f"{k} {v:.2f}" for k, v in zip(LIGHT_LETTERS, p.traffic_light, strict=True))
    ot = f"  overtake {last.debug.overtake}" if last.debug.overtake else ""
    return [f"rule {last.debug.rule.name}  desired {last.debug.desired_speed:.1f} m/s{ot}",
            f"model light {probs}  (truth {LIGHT_LETTERS[int(np.argmax(truth.traffic_light))]})",
            f"model stop {p.stop_sign:.2f} (truth {truth.stop_sign:.0f})  junction {p.junction:.2f} "
            f"(truth {truth.junction:.0f})"]


def render_frame(td: TopDown, world: World, agent, control, monitor: RouteMonitor) -> np.ndarray:
    gt = world.ground_truth()
    e = gt.ego
    img = td.frame(gt, world.route.points)
    last = getattr(agent, "last", None)
    lines = [f"t {world.t:6.1f} s  v {e.speed:4.1f} m/s  progress {monitor.completed_m:6.1f}/{world.route.length:.0f} m",  # noqa: E501
             f"steer {control.steer:+.2f}  throttle {control.throttle:.2f}  brake {control.brake:.2f}"]
    if last is not None:
        _draw_controller(img, td, e, last)
        if hasattr(last, "plan"):  # the expert: its privileged plan and labels
            td._poly(img, last.plan.path, (255, 0, 255), filled=False, thick=2)
            for p in td.px(last.plan.waypoints).astype(int):
                cv2.circle(img, tuple(p), 3, (255, 255, 255), -1)
            lines.append(f"rule {last.debug.rule.name}  desired {last.debug.desired_speed:.1f} m/s  "
                         f"light {LIGHT_LETTERS[int(np.argmax(last.labels.traffic_light))]}  "
                         f"stop {last.labels.stop_sign:.0f} junction {last.labels.junction:.0f}")
            lines.append("holds: " + (", ".join(f"{r} @{s:.0f}m" for s, r in last.plan.holds[:3]) or "-"))
        else:  # a learned agent: what the model believes, beside the truth
            lines += _draw_beliefs(img, td, world, gt, last, agent.cfg.tracker.detect_threshold)
    if monitor.infractions:
        lines.append("infractions: " + ", ".join(i.type for i in monitor.infractions[-4:]))
    c = td.px(np.array([[e.x, e.y]]))[0]
    half = int(VIEW_M * td.ppm / 2)
    pad = cv2.copyMakeBorder(img, half, half, half, half, cv2.BORDER_CONSTANT, value=(70, 95, 60))
    u, v = int(c[0]) + half, int(c[1]) + half
    crop = pad[v - half:v + half, u - half:u + half].copy()
    panel = np.zeros((22 * len(lines) + 8, crop.shape[1], 3), np.uint8)
    for k, text in enumerate(lines):
        cv2.putText(panel, text, (6, 18 + 22 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([crop, panel], axis=0)


def view_route(spec: RouteSpec, agent_name: str, out: Path, every: int = 4, max_steps: int | None = None,
               fps: int = 10, checkpoint: str | None = None, agent_config: str | None = None,
               world_config: WorldConfig | None = None) -> dict:
    """Drive `spec` as ``idvs eval`` does (same world config, agent config, sensor seed and criteria) and
    write every `every`-th frame to `out`."""
    world = World(spec, world_config)
    agent = start_agent(world, agent_name, agent_config, checkpoint)
    suite = sensor_suite(agent, world, [], spec.seed)
    monitor = RouteMonitor(world, load_criteria())
    td = TopDown(world.town, px_per_m=PX_PER_M)
    frames = []
    bar = tqdm(total=max_steps or int(monitor.timeout_s / DT), unit="step", desc="view")
    while not monitor.done and (max_steps is None or world.steps < max_steps):
        control = agent.run_step(suite.read(), world.t)
        world.step(control)
        monitor.update()
        bar.update(1)
        if world.steps % every == 0:
            frames.append(render_frame(td, world, agent, control, monitor))
    bar.close()
    agent.destroy()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".png":
        pick = frames[:: max(1, len(frames) // 8)][:8]
        rows = [np.concatenate(pick[i:i + 4], axis=1) for i in range(0, len(pick), 4)]
        w = max(r.shape[1] for r in rows)
        rows = [np.pad(r, ((0, 0), (0, w - r.shape[1]), (0, 0))) for r in rows]
        cv2.imwrite(str(out), np.concatenate(rows, axis=0))
    elif out.suffix == ".gif":
        from PIL import Image

        ims = [Image.fromarray(cv2.cvtColor(cv2.resize(f, None, fx=0.6, fy=0.6), cv2.COLOR_BGR2RGB)) for f in frames]
        ims[0].save(out, save_all=True, append_images=ims[1:], duration=int(1000 / fps), loop=0)
    else:
        h, w = frames[0].shape[:2]
        vw = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        for f in frames:
            vw.write(f)
        vw.release()
    return {"frames": len(frames), "status": monitor.end_reason or "stopped", "completed_m": monitor.completed_m,
            "infractions": [i.type for i in monitor.infractions], "out": str(out)}

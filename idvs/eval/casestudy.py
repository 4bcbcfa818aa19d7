"""Case studies A, B and C in the closed loop: a timeline and the paper's measures per scenario of a route.

The paper's "Qualitative Analysis" describes three scenarios (idvs.sim.scenarios); ``CaseWatch`` measures them
on every route that holds one, from the world's ground truth and the control the agent sent, and the route
record carries them (``RouteRecord.scenarios``). Per scenario:

A  unprotected left turn (the oncoming platoon released as the ego arrives):
   ``wait_s`` below 0.5 m/s between the trigger and the junction entry; ``gap_accepted_s``: at the step the
   ego's route progress passes the junction entry, the least time an oncoming car heading into the junction
   needs to reach the junction centre (distance / speed; None: no oncoming car approaching);
   ``oncoming_passed``: at that step, the oncoming cars within 40 m of the centre already past it (moving away:
   the ones the ego let go first);
   ``min_vehicle_m``: least ego-centre to car-centre distance while in the junction.
B  double-parked car: ``wait_s`` below 0.5 m/s within 30 m behind it; ``pull_out_gap_m``: the nearest
   oncoming car ahead when the ego first moves > 1 m left of its route line within 30 m before it (None: never
   pulled out, or no oncoming car); ``min_clearance_m``: least ego-centre to obstacle-centre distance minus
   the two half widths (a lateral clearance while passing); ``t_pass_s``: the ego passed it.
C  pedestrian behind the truck: the reaction watch's times (idvs.eval.reaction, merged by her uid) plus
   ``brake_onset_s`` (trigger -> first brake) and the timeline of the distance to her.

Key moments (``moments``: name -> sim time) mark the figure strip: A trigger / entry / exit, B trigger / pull-out
/ pass, C trigger / visible / brake / closest. Timeline rows every ``every`` steps from the trigger until the
scenario is over, at most ``max_rows`` (``FIELDS``: t, speed, throttle, brake, steer, hazard_m (A: route distance
to the junction entry, B: to the obstacle, C: to her), other_m (the nearest oncoming car, A and B), lateral_m
(signed offset from the route line, left +)). A scenario the ego never reached has no rows and None measures.

With ``scene_dir`` set (``idvs repro scenarios``) the watch also keeps, at each key moment's step, the top-down
view and the agent's front RGB / DVS readings (when its rig has them) and writes one strip per scenario,
``<scene_dir>/<route_id>__<kind><k>.png``, left to right in time ("closest" is re-taken each 0.25 m closer).

Approximate: distances are centre to centre (boxes for the clearance only); the oncoming test is a heading
within 60 deg of the reverse of the ego's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from idvs.eval.stops import STOP_SPEED_MPS as STOP_MPS  # [m/s] below it the ego is "waiting"
from idvs.sensors.event_frames import event_picture
from idvs.sim.scenarios import B_TRIGGER_M, DOUBLE_PARKED
from idvs.sim.types import Control
from idvs.sim.types import VehicleCol as V

FIELDS = ("t", "speed", "throttle", "brake", "steer", "hazard_m", "other_m", "lateral_m")
STRIP_H = 420  # [px] height of a strip's top-down view
ONCOMING_COS = -0.5  # heading dot product below this: oncoming (ours)


@dataclass
class _Case:
    kind: str
    index: int  # k-th scenario of the route
    s_start: float  # route distance where the window opens (trigger)
    s_end: float  # ... and closes
    data: dict
    metrics: dict = field(default_factory=dict)
    moments: dict = field(default_factory=dict)
    rows: list = field(default_factory=list)
    frames: dict = field(default_factory=dict)  # moment -> (t, top-down, rgb, dvs) when scenes are kept
    open: bool = False
    done: bool = False


def _r(v, nd=2):
    return None if v is None or not math.isfinite(float(v)) else round(float(v), nd)


class CaseWatch:
    """Measures every scenario of one route (module doc); ``update`` each step after ``run_step``."""

    def __init__(self, world, every: int = 4, max_rows: int = 600, scene_dir: str | Path | None = None,
                 hazards=None) -> None:
        self.w = world
        self.every, self.max_rows = every, max_rows
        self.scene_dir = Path(scene_dir) if scene_dir else None
        self.hazards = hazards  # idvs.eval.reaction.HazardWatch: scenario C's "visible" moment
        self._td = None
        self._step: tuple = (None, None, None)
        self.cases: list[_Case] = []
        for k, it in enumerate(world.scenarios.items):
            kind = it.spec.kind
            if kind == "A":
                jp = it.data["jp"]
                center = np.asarray(world.town.junctions[jp.junction].center, float)
                self.cases.append(_Case("A", k, it.trigger_s, jp.s_exit + 10.0, {"jp": jp, "center": center},
                                        metrics={"wait_s": 0.0, "gap_accepted_s": None, "oncoming_passed": None,
                                                 "min_vehicle_m": None}))
            elif kind == "B":
                s_obs = it.trigger_s + B_TRIGGER_M
                self.cases.append(_Case("B", k, it.trigger_s, s_obs + 20.0, {
                    "s_obs": s_obs, "xy": np.asarray(it.spec.at, float)},
                    metrics={"wait_s": 0.0, "pull_out_gap_m": None, "min_clearance_m": None, "t_pass_s": None}))
            elif kind == "C" and "ped_uid" in it.data:
                s_ped = float(it.data["s_ped"])
                self.cases.append(_Case("C", k, it.trigger_s, s_ped + 10.0, {"uid": int(it.data["ped_uid"]),
                                  "s_ped": s_ped}, metrics={"brake_onset_s": None}))

    # ------------------------------------------------------------------------------------------ per step
    def update(self, agent, control: Control, readings: dict | None = None) -> None:
        w = self.w
        s = float(w.progress_m)
        live = [c for c in self.cases if not c.done and s >= c.s_start]
        if not live:
            return
        gt = None
        self._step = (agent, control, readings)
        for c in live:
            if s > c.s_end:
                c.done = True
                continue
            if not c.open and s >= c.s_start:
                c.open = True
                self._moment(c, "trigger")
            if not c.open:
                continue
            gt = gt if gt is not None else w.ground_truth()
            hazard, other = getattr(self, f"_step_{c.kind}")(c, gt, control, s)
            if w.steps % self.every == 0 and len(c.rows) < self.max_rows:  # the measures go on past the cap
                c.rows.append([round(w.t, 2), _r(w.ego.speed), _r(control.throttle), _r(control.brake),
                               _r(control.steer, 3), _r(hazard, 1), _r(other, 1), _r(self._lateral(), 2)])

    def _lateral(self) -> float:
        w = self.w
        r = w.route
        i = int(w.route_index)
        j = min(i + 1, len(r.points) - 1)
        i = j - 1 if j == i else i
        t = r.points[j] - r.points[i]
        t = t / max(float(np.linalg.norm(t)), 1e-9)
        d = w.ego.position - r.points[i]
        return float(t[0] * d[1] - t[1] * d[0])

    def _oncoming(self, gt):
        """(xy, speed, heading unit) of the moving cars whose heading is within 60 deg of the ego's reverse."""
        v = gt.vehicles
        v = v[v[:, V.STATIC] < 0.5]
        e = self.w.ego
        fwd = np.array([math.cos(e.heading), math.sin(e.heading)])
        hd = np.stack([np.cos(v[:, V.YAW]), np.sin(v[:, V.YAW])], axis=1)
        keep = hd @ fwd < ONCOMING_COS
        return v[keep][:, [V.X, V.Y]], v[keep][:, V.SPEED], hd[keep]

    def _nearest_ahead(self, xy) -> float | None:
        e = self.w.ego
        fwd = np.array([math.cos(e.heading), math.sin(e.heading)])
        rel = xy - e.position
        ahead = rel @ fwd > 0
        return float(np.hypot(*rel[ahead].T).min()) if ahead.any() else None

    def _step_A(self, c: _Case, gt, control, s):
        w, m = self.w, c.metrics
        jp, center = c.data["jp"], c.data["center"]
        xy, speed, hd = self._oncoming(gt)
        to_center = center - xy
        approaching = np.einsum("ij,ij->i", hd, to_center) > 0
        if s < jp.s_entry:
            if w.ego.speed < STOP_MPS:
                m["wait_s"] = round(m["wait_s"] + 0.05, 2)
        elif "entry" not in c.moments:
            self._moment(c, "entry")
            dist = np.hypot(*to_center[approaching].T)
            eta = dist / np.maximum(speed[approaching], 0.1)
            m["gap_accepted_s"] = _r(eta.min()) if len(eta) else None
            m["oncoming_passed"] = int(np.sum(~approaching & (np.hypot(*to_center.T) < 40.0)))
        if jp.s_entry <= s <= jp.s_exit:
            allv = gt.vehicles[gt.vehicles[:, V.STATIC] < 0.5]
            if len(allv):
                d = float(np.hypot(allv[:, V.X] - w.ego.position[0], allv[:, V.Y] - w.ego.position[1]).min())
                m["min_vehicle_m"] = _r(d if m["min_vehicle_m"] is None else min(d, m["min_vehicle_m"]), 1)
        elif s > jp.s_exit and "exit" not in c.moments:
            self._moment(c, "exit")
        near = self._nearest_ahead(xy) if len(xy) else None
        return jp.s_entry - s, near

    def _step_B(self, c: _Case, gt, control, s):
        w, m = self.w, c.metrics
        s_obs, obs = c.data["s_obs"], c.data["xy"]
        xy, _, _ = self._oncoming(gt)
        near = self._nearest_ahead(xy) if len(xy) else None
        if s_obs - 30.0 <= s <= s_obs and w.ego.speed < STOP_MPS:
            m["wait_s"] = round(m["wait_s"] + 0.05, 2)
        if "pull_out" not in c.moments and s_obs - 30.0 <= s <= s_obs and self._lateral() > 1.0:
            self._moment(c, "pull_out")
            m["pull_out_gap_m"] = _r(near, 1)
        d = float(np.hypot(*(w.ego.position - obs)))
        if d < 8.0:
            clear = d - (w.ego.WIDTH + DOUBLE_PARKED[1]) / 2
            m["min_clearance_m"] = _r(clear if m["min_clearance_m"] is None else min(clear, m["min_clearance_m"]))
        if m["t_pass_s"] is None and s > s_obs + DOUBLE_PARKED[0] / 2 + 2.0:
            m["t_pass_s"] = round(w.t, 2)
            self._moment(c, "pass")
        return s_obs - s, near

    def _step_C(self, c: _Case, gt, control, s):
        w, m = self.w, c.metrics
        ped = next((p for p in w.peds.peds if p.uid == c.data["uid"]), None)
        d = None if ped is None else float(np.hypot(ped.x - w.ego.position[0], ped.y - w.ego.position[1]))
        if m["brake_onset_s"] is None and control.brake > 0:
            m["brake_onset_s"] = round(max(0.0, w.t - c.moments["trigger"]), 2)
            self._moment(c, "brake")
        if "visible" not in c.moments and self.hazards is not None:
            h = next((h for h, _ in self.hazards.items if h.ped_uid == c.data["uid"]), None)
            if h is not None and h.t_visible_s is not None:
                self._moment(c, "visible")
        if d is not None and d < c.data.get("closest", math.inf) - 0.25:  # a new frame per 0.25 m closer
            c.data["closest"] = d
            self._moment(c, "closest")
        return d, None

    def _moment(self, c: _Case, name: str) -> None:
        c.moments[name] = round(self.w.t, 2)
        if self.scene_dir is not None:
            c.frames[name] = self._frame(*self._step)

    # ------------------------------------------------------------------------------------------ scenes
    def _frame(self, agent, control, readings):
        import cv2

        from idvs.eval.view import PX_PER_M, TopDown, render_frame

        if self._td is None:
            self._td = TopDown(self.w.town, px_per_m=PX_PER_M)
        top = render_frame(self._td, self.w, agent, control, _NoMonitor(self.w))
        top = cv2.resize(top, (int(top.shape[1] * STRIP_H / top.shape[0]), STRIP_H), interpolation=cv2.INTER_AREA)
        rgb = dvs = None
        if readings and "rgb" in readings:
            rgb = np.asarray(readings["rgb"][1])[..., :3].copy()
            if "dvs" in readings:  # the rigs' front DVS has the front RGB's size
                dvs = event_picture(np.asarray(readings["dvs"][1]), *rgb.shape[:2])
        return (round(self.w.t, 2), top, rgb, dvs)

    def write_strips(self, route_id: str) -> list[Path]:
        """One PNG per scenario with kept frames: the frames nearest each key moment, left to right."""
        import cv2

        if self.scene_dir is None:
            return []
        self.scene_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        for c in self.cases:
            if not c.frames or not c.moments:
                continue
            cols = []
            for name, (t_f, top, rgb, dvs) in sorted(c.frames.items(), key=lambda kv: kv[1][0]):
                parts = [top]
                for img in (rgb, dvs):
                    if img is not None:
                        img = cv2.resize(img, (parts[0].shape[1], int(img.shape[0] * parts[0].shape[1]
                                                                      / img.shape[1])),
                                         interpolation=cv2.INTER_NEAREST)
                        parts.append(img)
                col = np.concatenate(parts, axis=0)
                cv2.putText(col, f"{name} t={t_f:.1f}s", (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 0), 1,
                            cv2.LINE_AA)
                cols.append(col)
            hmax = max(x.shape[0] for x in cols)
            cols = [np.pad(x, ((0, hmax - x.shape[0]), (0, 4), (0, 0))) for x in cols]
            p = self.scene_dir / f"{route_id}__{c.kind}{c.index}.png"
            cv2.imwrite(str(p), cv2.cvtColor(np.concatenate(cols, axis=1), cv2.COLOR_RGB2BGR))
            paths.append(p)
        return paths

    # ------------------------------------------------------------------------------------------ record
    def summary(self, reaction: list[dict] | None = None) -> list[dict]:
        by_uid = {r.get("ped_uid"): r for r in reaction or []}
        out = []
        for c in self.cases:
            m = dict(c.metrics)
            if c.kind == "C":
                r = by_uid.get(c.data["uid"], {})
                for k in ("t_visible_s", "t_detected_s", "t_brake_s", "reaction_s", "detection_s", "min_dist_m",
                          "dist_at_visible_m", "speed_at_visible_mps", "braking_at_visible"):
                    m[k] = r.get(k)
                if r.get("t_visible_s") is not None:
                    c.moments["visible"] = r["t_visible_s"]
            reached = bool(c.rows)
            out.append({"kind": c.kind, "index": c.index, "reached": reached,
                        "metrics": m if reached else {k: None for k in m}, "moments": dict(c.moments),
                        "timeline": {"fields": list(FIELDS), "rows": c.rows}})
        return out


class _NoMonitor:
    """render_frame's monitor argument for a strip frame (no infraction overlay, progress from the world)."""

    def __init__(self, world) -> None:
        self.completed_m = float(world.progress_m)
        self.infractions: list = []


__all__ = ["FIELDS", "CaseWatch"]

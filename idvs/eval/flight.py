"""The flight recorder: what the agent believed and did in the seconds before each infraction.

A route record says *that* the car ran a red light at t = 495.7 s; naming the cause (perception miss, a
forced crossover, a late stop, the light turning while the car was in the box) used to need a rerun of the
whole route under a diagnostic script. The route runner keeps the last ``seconds`` of a compact per-step
trace -- sampled every ``every`` steps -- and copies it into each new infraction's ``context`` when the
monitor registers it, so every results directory carries its own evidence.

Each trace row (``FIELDS``):

- ``t``, ``speed`` [s, m/s]; ``throttle``, ``brake``, ``steer``: the control that acted this step;
- ``rule``: the HybridController's SafetyRule value that set the longitudinal command; ``path``: the path it
  checked and steered (``waypoints`` / ``plan``); ``overtake``: the overtake phase;
- ``p_red``, ``p_junction``, ``p_stop``: the perception's P(red) + P(yellow), P(junction), P(stop sign);
- ``red_steps``, ``crossover_left``: the traffic-rule counters (TrafficDecision);
- ``d_safe`` [m]: the collision check's least buffered distance along the checked path;
- ``light``, ``light_m``: ground truth, the state (R / Y / G) of the nearest signal ahead that governs the ego's
  approach and the distance from the ego's front to its stop line [m] ("" / None: none within ``light_range``);
- ``cross_clear``: steps since a track last crossed the path ahead (the forced crossover's gate, TrafficDecision);
- ``lamp_g``, ``lamp_r``: the focus view's green and red lamp peaks (idvs.control.lamp_check; None: not run);
- ``lamp_lit``: the check's own verdict, 1 for a lit green (its source and margins, or the dusk white read), else 0
  (records before session 25 lack it).
- ``route_w``, ``route_gate``: the route law's weight in the steering heading and what set it
  (ControllerDebug.route_gate: no_reference / cap / intent / ramp / plan_path / off); ``junction_m`` [m]: the plan's
  next junction node ahead (RouteOffset.junction_ahead_m; None: none) (records before session 28 lack all three).

Agents without a controller debug (test fixtures) give rows of the control and the truth only (None
elsewhere). Values are rounded to keep a record small (a context is ~40 rows).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from idvs.control.config import LampCheckConfig, TrafficRuleConfig
from idvs.control.lamp_check import green_lit
from idvs.eval.infractions import drives_into
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.types import LINE_A, LINE_B, LightCol

FIELDS = ("t", "speed", "throttle", "brake", "steer", "rule", "path", "overtake", "p_red", "p_junction",
          "p_stop", "red_steps", "crossover_left", "d_safe", "light", "light_m", "cross_clear",
          "lamp_g", "lamp_r", "lamp_lit", "route_w", "route_gate", "junction_m")
_STATE = {RED: "R", YELLOW: "Y", GREEN: "G"}


@dataclass(frozen=True)
class FlightConfig:
    seconds: float = 10.0  # [s] how far back a context reaches (ours)
    every: int = 5  # sample every this many 20 Hz steps (0.25 s; ours)
    light_range: float = 60.0  # [m] the truth's governing light is looked for this far ahead (ours)


def governing_light(world, gt=None, light_range: float = 60.0) -> tuple[str, float | None]:
    """Ground truth: the state letter of the nearest signal ahead whose approach the ego drives along (the red-
    light criterion's own facing test) and the ego-front distance to its stop line; ("", None) if none."""
    e = world.ego
    gt = gt if gt is not None else world.ground_truth()
    fwd = np.array([math.cos(e.heading), math.sin(e.heading)])
    front = e.position + fwd * (e.LENGTH / 2)
    best, best_d = "", None
    for row in gt.lights:
        if not drives_into(world.town, int(row[LightCol.JUNCTION]), int(row[LightCol.ARM]), fwd):
            continue
        rel = 0.5 * (row[LINE_A] + row[LINE_B]) - front
        ahead, side = float(np.dot(rel, fwd)), float(fwd[0] * rel[1] - fwd[1] * rel[0])
        if ahead < -1.0 or ahead > light_range or abs(side) > 8.0:
            continue
        if best_d is None or ahead < best_d:
            best, best_d = _STATE.get(int(row[LightCol.STATE]), "?"), ahead
    return best, (None if best_d is None else round(best_d, 1))


def _r(v, nd: int = 2):
    if v is None:
        return None
    v = float(v)
    return round(v, nd) if math.isfinite(v) else None


class FlightRecorder:
    """Call ``update(agent, world, control)`` every step before ``world.step`` and ``attach(monitor)`` after
    ``monitor.update()``: new infractions get ``context = {"fields": FIELDS, "rows": [...]}``."""

    def __init__(self, cfg: FlightConfig | None = None) -> None:
        self.cfg = cfg or FlightConfig()
        self.rows: deque[list] = deque(maxlen=max(1, int(round(self.cfg.seconds * 20 / self.cfg.every))))
        self._seen = 0

    def update(self, agent, world, control) -> None:
        if world.steps % self.cfg.every:
            return
        f = getattr(agent, "controller_debug", None)
        d = f() if callable(f) else None
        g = getattr(agent, "last_perception", None)
        p = g() if callable(g) else None
        light, light_m = governing_light(world, light_range=self.cfg.light_range)
        tr = None if d is None else d.traffic
        row = [round(world.t, 2), _r(world.ego.speed), _r(control.throttle), _r(control.brake), _r(control.steer, 3),
               None if d is None else str(d.rule.value), None if d is None else d.path_source,
               None if d is None else d.overtake,
               None if p is None else _r(p.p_red_or_yellow), None if p is None else _r(p.junction),
               None if p is None else _r(p.stop_sign),
               None if tr is None else int(tr.red_stopped_steps), None if tr is None else int(tr.crossover_steps_left),
               None if d is None else _r(d.d_safe, 1), light, light_m,
               None if tr is None else int(tr.crossover_clear_steps),
               *((None, None, None) if d is None or d.lamp is None else
                 (d.lamp.green, d.lamp.red, int(d.lamp.green_lit))),
               *((None, None, None) if d is None else (_r(d.route_weight), d.route_gate, _r(d.junction_ahead_m, 1)))]
        self.rows.append(row)

    def attach(self, monitor) -> None:
        infs = monitor.infractions
        for k in range(self._seen, len(infs)):  # Infraction is frozen: replaced in the monitor's list
            infs[k] = replace(infs[k], context={"fields": list(FIELDS), "rows": [list(r) for r in self.rows]})
        self._seen = len(infs)


def rows_of(context: dict) -> list[dict]:
    """A context's rows as dicts (field -> value), oldest first."""
    return [dict(zip(context.get("fields", ()), r, strict=True)) for r in context.get("rows", ())]


def red_light_cause(context: dict, stop_decel: float = 4.0,
                    seen_above: float = TrafficRuleConfig.light_threshold, crossover_s: float = 10.0,
                    stopped_speed: float = TrafficRuleConfig.stopped_speed) -> str:
    """A first-pass verdict on one red-light infraction from its context (ours; the categories issue 13 asks
    the notes to name):

    - ``forced crossover``: the rules' Forced Crossover (or a green-evidence release, which starts one: tell
      them apart by ``red_steps`` before it against ``forced_crossover_steps``) was active within the last
      `crossover_s` seconds and the red-light rule did not hold the car again after it (the car had stood at a
      light it believed red and was released on to the actual red; town_long route 1, session 17: released 5 s
      before the line, stopped by the collision check in between, then over at 0.9 m/s with P(red) 0.1);
    - ``lamp release``: the same, but the crossover was started by the lamp check (the row before it read a lit
      green lamp: ``lamp_lit``; in records without it, ``lamp_g`` >= LampCheckConfig.green_margin, ``lamp_r`` <=
      red_margin, ``lamp_g`` - ``lamp_r`` >= lead_margin; traffic.lamp_green_steps) -- a green peak beside a
      brighter red one (both lit, at night) is a forced crossover, not the lamp's;
    - ``turned red at the line``: the truth was not red until < 1 s before the crossing, with the car too close
      to stop at ``stop_decel`` m/s^2 when it turned (v^2 / 2a > distance);
    - ``not seen``: red in truth for >= 1 s before the crossing, P(red)+P(yellow) never above `seen_above`
      (§3.7's 0.7) then;
    - ``seen, not enforced``: seen, but the rule never stopped the car (the junction gate P(junction), or a
      stop-sign / overtake / crossover rule owned the command);
    - ``released at red``: the red-light rule held the car standing (below ``stopped_speed``) at the red, then
      P(red)+P(yellow) fell to `seen_above` or below with the truth still red and the car drove over (the head lost
      the red it had seen; session 21: 7 of session 20's 17 town_long red lights, filed before as stopped late);
    - ``seen, stopped late``: the red-light rule was braking, the car could not stop before the line;
    - ``unknown``: no context (a record from before the recorder) or none of the above.
    """
    rows = rows_of(context)
    if not rows:
        return "unknown"
    t_end = rows[-1]["t"]
    crossed = [k for k, r in enumerate(rows) if r["rule"] == "forced_crossover" and t_end - r["t"] <= crossover_s]
    if crossed and not any(r["rule"] == "red_light" for r in rows[crossed[-1]:]):
        k0 = crossed[-1]
        while k0 > 0 and rows[k0 - 1]["rule"] == "forced_crossover":
            k0 -= 1
        before = rows[k0 - 1] if k0 > 0 else {}
        g, r, lit = before.get("lamp_g"), before.get("lamp_r"), before.get("lamp_lit")
        if lit is not None:  # the check's own verdict (session 25 on)
            if lit:
                return "lamp release"
        elif g is not None and r is not None and green_lit(r, g, LampCheckConfig()):
            return "lamp release"
        return "forced crossover"
    red = [r for r in rows if r["light"] == "R"]
    first_red = None
    for r in reversed(rows):  # start of the last unbroken red run
        if r["light"] != "R":
            break
        first_red = r
    if first_red is None or t_end - first_red["t"] < 1.0:
        v, dist = (first_red or rows[-1])["speed"] or 0.0, (first_red or rows[-1])["light_m"]
        if dist is None or v * v / (2 * stop_decel) > dist:
            return "turned red at the line"
    seen = [r for r in red if r["p_red"] is not None and r["p_red"] > seen_above]
    if not seen:
        return "not seen"
    if not any(r["rule"] == "red_light" for r in red):
        return "seen, not enforced"
    run = rows[rows.index(first_red):]
    held = [k for k, r in enumerate(run) if r["rule"] == "red_light" and (r["speed"] or 0.0) < stopped_speed]
    if held and any(r["rule"] != "red_light" and r["p_red"] is not None and r["p_red"] <= seen_above
                    for r in run[held[-1] + 1:]):
        return "released at red"
    return "seen, stopped late"


def explain(paths: list[str]) -> list[str]:
    """One line per infraction of the route records under `paths` (run dirs, routes/ dirs, route JSONs or a
    results.json): type, time, and for red lights the verdict and the trace's last row; then one line per
    stand-off (a stop of >= 30 s, with the object that stood on the planned path)."""
    import json
    from pathlib import Path

    from idvs.eval.stops import stand_off_text

    files: list[Path] = []
    for p in map(Path, paths):
        files += sorted((p / "routes").glob("*.json")) if (p / "routes").is_dir() else \
            sorted(p.glob("*.json")) if p.is_dir() else [p]
    lines = []
    for f in files:
        if not f.is_file():
            raise FileNotFoundError(f"{f}: not a run directory, routes/ folder, route JSON or results.json")
        d = json.loads(f.read_text())
        for rec in d.get("routes", [d]) if "routes" in d else [d]:
            for inf in rec.get("infractions", []):
                ctx = inf.get("context", {})
                rows = rows_of(ctx)
                why = red_light_cause(ctx) if inf["type"] == "red_light" else ""
                last = rows[-1] if rows else {}
                pmax = max((r["p_red"] for r in rows if r.get("p_red") is not None), default=None)
                lines.append(f"{rec['route_id']} {inf['type']:22s} t {inf['t']:7.1f}  {why:24s} "
                             + (f"v {last.get('speed')} rule {last.get('rule')} light {last.get('light')} "
                                f"{last.get('light_m')} m, max P(red) {pmax} over {len(rows)} rows" if rows else
                                "(no context)"))
            for so in rec.get("stand_offs", []):  # idvs.eval.stops (records since session 36)
                lines.append(f"{rec['route_id']} {'stand_off':22s} t {so['t_s']:7.1f}  {stand_off_text(so)}")
    return lines


def main(argv: list[str] | None = None) -> int:
    """``python -m idvs.eval.flight RUN [RUN ...]``: `explain`'s lines; a missing path is one stderr line, rc 2."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="one line per infraction of idvs eval route records: type, time and, "
                                             "for red lights, the flight recorder's verdict; one per stand-off")
    ap.add_argument("paths", nargs="+", help="run directories, routes/ folders, route JSONs or results.json files")
    args = ap.parse_args(argv)
    try:
        print("\n".join(explain(args.paths)))
    except FileNotFoundError as e:
        print(f"idvs.eval.flight: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # python -m idvs.eval.flight RUN_DIR...
    raise SystemExit(main())


__all__ = ["FIELDS", "FlightConfig", "FlightRecorder", "explain", "governing_light", "red_light_cause", "rows_of"]

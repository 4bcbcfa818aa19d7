"""Where the traffic rules let the car go, and where the lamp check took a crossover back: a route's crossover events.

A learned light head that believes red at a standing green leaves the red hold to the releases of
``idvs.control.safety.TrafficRules``: the forced crossover (after 25 s standing, or the junction-traffic gates) and
the lamp release (``traffic.lamp_green_steps``: the focus camera read a lit green lamp); a lamp-started crossover may
be ended before the line (``traffic.lamp_abort_*``). Which of them happened, and at which true light state, is what
says whether a release is right. The route runner books, every step, from the controller's ``TrafficDecision``:

- ``lamp``: a crossover started by the lamp (``lamp_crossing`` on a step whose previous one had no crossover);
- ``forced``: a crossover started otherwise (the forced crossover or the green-evidence release);
- ``abort``: a lamp-started crossover ended before the line (``lamp_aborted`` turned on);

each with the sim time, the true state of the light the ego drives towards (``idvs.eval.flight.governing_light``:
"R" / "Y" / "G", "" where none is within 60 m), its line's distance from the ego's front and the ego's speed. The
route record keeps the events (``RouteRecord.crossovers``);

    python -m idvs.eval.crossings RUN_DIR...

prints, per run, the counts per event and light state (a lamp release at "G" is right, at "R" / "Y" wrong; an abort
at "Y" / "R" saved a red light, at "G" cost a stop).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from idvs.eval.flight import governing_light

KINDS = ("lamp", "forced", "abort")
STATES = ("G", "Y", "R", "")


class CrossoverLedger:
    """Call ``update(agent, world)`` every step after ``agent.run_step``; ``events`` is the route's list."""

    def __init__(self) -> None:
        self.events: list[dict] = []
        self._crossing = False
        self._aborted = False

    def update(self, agent, world) -> None:
        f = getattr(agent, "controller_debug", None)
        d = f() if callable(f) else None
        tr = None if d is None else d.traffic
        if tr is None:
            return
        crossing = tr.crossover_steps_left > 0 or tr.lamp_crossing
        kind = None
        if crossing and not self._crossing:
            kind = "lamp" if tr.lamp_crossing else "forced"
        elif tr.lamp_aborted and not self._aborted:
            kind = "abort"
        self._crossing, self._aborted = crossing, tr.lamp_aborted
        if kind is not None:
            light, light_m = governing_light(world)
            self.events.append({"t": round(world.t, 2), "kind": kind, "light": light, "light_m": light_m,
                                "speed": round(float(world.ego.speed), 2)})


def counts(events: list[dict]) -> dict[str, dict[str, int]]:
    """{kind: {light state: n}} over `events` (every kind and state present, zeros included)."""
    c = Counter((e["kind"], e["light"]) for e in events)
    return {k: {s: c[(k, s)] for s in STATES} for k in KINDS}


def run_counts(run: Path) -> tuple[dict[str, dict[str, int]], int]:
    """(counts over every route record of a results directory, the number of records that carry events)."""
    events, n = [], 0
    for p in sorted((run / "routes").glob("*.json")):
        rec = json.loads(p.read_text())
        if "crossovers" in rec:
            n += 1
            events += rec["crossovers"]
    return counts(events), n


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    args = ap.parse_args(argv)
    for run in args.runs:
        if not (run / "routes").is_dir():
            raise SystemExit(f"{run}: no routes/ folder (not an idvs eval results directory)")
        c, n = run_counts(run)
        print(f"{run}: {n} route records with crossover events")
        for k in KINDS:
            print(f"  {k:6s} " + "  ".join(f"{s or 'none'}: {c[k][s]}" for s in STATES))


if __name__ == "__main__":
    main()

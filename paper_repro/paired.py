"""Two runs of the same routes, paired route by route: ``python -m paper_repro.paired A B [--md F]``.

A and B are ``idvs eval`` run directories, their ``results.json`` or committed records (docs/results/..., each
with its ``.manifest.json`` beside it). Routes pair by (route id, seed); for each pair the DS of both and B - A,
each run's status, red lights, collisions and seconds stood at red lights (the stop ledger), and the crossovers
(``idvs.eval.crossings``' events: lamp-started / forced, with the true light). Then the mean of B - A over the
pairs with its standard error (std / sqrt(n)) and how many routes went up, stayed, went down.

A pair is a paired draw only when both runs drove on the same CPU fingerprint (``idvs.eval.run_manifest.machine``:
the closed loop amplifies float round-off, so the same route on another CPU is another draw): the table says
when the fingerprints differ, and then only the means compare.
"""
from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

COLLISIONS = ("collision_pedestrian", "collision_vehicle", "collision_layout")


@dataclass(frozen=True)
class Run:
    """One run's route records (by (route id, seed)), its label and the CPU fingerprint that drove it."""

    label: str
    routes: dict[tuple[str, int], dict]
    machine: dict | None


def load_run(path: str | Path) -> Run:
    """A run directory, its results.json or a committed record (with its manifest beside it, if any)."""
    p = Path(path)
    if p.is_dir():
        res, man = p / "results.json", p / "run_manifest.json"
    else:
        res, man = p, p.with_suffix(".manifest.json") if p.name != "results.json" else p.parent / "run_manifest.json"
    if not res.is_file():
        raise SystemExit(f"paper_repro.paired: {path}: no results.json / record JSON there")
    routes = {(r["route_id"], int(r["seed"])): r for r in json.loads(res.read_text()).get("routes", [])}
    machine = json.loads(man.read_text()).get("provenance", {}).get("machine") if man.is_file() else None
    return Run(str(path), routes, machine)


def _counts(r: dict) -> dict:
    types = Counter(i["type"] for i in r.get("infractions", []))
    cross = Counter(f"{c['kind']} {c.get('light') or '-'}" for c in r.get("crossovers") or [])
    return {"red": types.get("red_light", 0), "coll": sum(types.get(k, 0) for k in COLLISIONS),
            "red_s": (r.get("stopped_s") or {}).get("red_light", 0.0), "cross": cross}


def paired(a: Run, b: Run) -> dict:
    """Per pair and in all: {"rows": [...], "n", "mean_diff", "se_diff", "up", "same", "down", "only_a", "only_b",
    "same_machine"} (DS differences B - A; "same" within 0.05 DS)."""
    keys = [k for k in a.routes if k in b.routes]
    rows = []
    for k in sorted(keys):
        ra, rb = a.routes[k], b.routes[k]
        ca, cb = _counts(ra), _counts(rb)
        rows.append({"route": k[0], "seed": k[1], "DS_a": ra["DS"], "DS_b": rb["DS"], "diff": rb["DS"] - ra["DS"],
                     "status_a": ra["status"], "status_b": rb["status"], "a": ca, "b": cb})
    d = [r["diff"] for r in rows]
    n = len(d)
    mean = sum(d) / n if n else float("nan")
    se = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1) / n) if n > 1 else float("nan")
    return {"rows": rows, "n": n, "mean_diff": mean, "se_diff": se, "up": sum(x > 0.05 for x in d),
            "same": sum(abs(x) <= 0.05 for x in d), "down": sum(x < -0.05 for x in d),
            "only_a": sorted(k[0] for k in a.routes if k not in b.routes),
            "only_b": sorted(k[0] for k in b.routes if k not in a.routes),
            "same_machine": a.machine is not None and a.machine == b.machine}


def _cross(c: Counter) -> str:
    return ", ".join(f"{v} {k}" for k, v in sorted(c.items())) or "-"


def markdown(a: Run, b: Run, p: dict) -> str:
    lines = [f"A: {a.label}", f"B: {b.label}", "",
             "| route | seed | DS A | DS B | B - A | status A / B | red lights A / B | collisions A / B "
             "| at red [s] A / B | crossovers A | crossovers B |", "|---|---:|---:|---:|---:|---|---|---|---|---|---|"]
    for r in p["rows"]:
        ca, cb = r["a"], r["b"]
        lines.append(f"| {r['route']} | {r['seed']} | {r['DS_a']:.1f} | {r['DS_b']:.1f} | {r['diff']:+.1f} | "
                     f"{r['status_a']} / {r['status_b']} | {ca['red']} / {cb['red']} | {ca['coll']} / {cb['coll']} | "
                     f"{ca['red_s']:.0f} / {cb['red_s']:.0f} | {_cross(ca['cross'])} | {_cross(cb['cross'])} |")
    sa = sum(r["DS_a"] for r in p["rows"]) / p["n"] if p["n"] else float("nan")
    sb = sum(r["DS_b"] for r in p["rows"]) / p["n"] if p["n"] else float("nan")
    lines += ["", f"{p['n']} pairs: DS A {sa:.2f}, B {sb:.2f}; B - A {p['mean_diff']:+.2f} (s.e. {p['se_diff']:.2f}); "
              f"{p['up']} up, {p['same']} the same, {p['down']} down."]
    if p["only_a"] or p["only_b"]:
        lines.append(f"Unpaired: only in A {p['only_a'] or '-'}, only in B {p['only_b'] or '-'}.")
    if not p["same_machine"]:
        lines.append(f"CPU fingerprints differ or are unknown (A {a.machine}, B {b.machine}): each route is another "
                     "draw on the other CPU, so only the means compare.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_repro.paired", description=__doc__.splitlines()[0])
    ap.add_argument("a", help="run A: an idvs eval --out directory, its results.json or a committed record")
    ap.add_argument("b", help="run B (the arm)")
    ap.add_argument("--md", help="also write the table to this file")
    args = ap.parse_args(argv)
    a, b = load_run(args.a), load_run(args.b)
    text = markdown(a, b, paired(a, b))
    print(text, end="")
    if args.md:
        Path(args.md).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

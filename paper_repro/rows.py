"""One markdown row per evaluation run (results.json): the Table 2 block with the std over its routes.

    python -m paper_repro.rows RUN [RUN ...] [--md OUT.md]      (RUN: an eval --out directory or a results JSON)

DS / RC / IS are means over the run's routes +- their sample std (for a ``--seeds`` run of one route per
seed: over seeds); infractions per km as the Leaderboard computes them; scenario C's visible -> brake median
(``idvs.eval.reaction``) where the run recorded it; the agent step p50 where the agent timed itself.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HEADER = ("| agent | suite | seeds | routes | DS | RC % | IS | ped /km | veh /km | layout /km | red /km | "
          "blocked / timed out / deviated | C: visible -> brake s | step p50 ms |")
HEADER_RULE = "|" + "---|" * (HEADER.count("|") - 1)


def _pm(mean: float, std: float | None, fmt: str = ".2f") -> str:
    return f"{mean:{fmt}}" + ("" if std is None else f" +- {std:{fmt}}")


def row(run: str | Path) -> str:
    """`run`: an ``idvs eval --out`` directory, or its results JSON (a committed record of docs/results/)."""
    path = Path(run)
    d = json.loads((path / "results.json" if path.is_dir() else path).read_text())
    m, s = d["meta"], d["suite"]
    k = s["per_km"]
    ends = [f["status"] for f in s["failed"]]
    n_end = "/".join(str(sum(x.endswith(w) for x in ends)) for w in ("blocked", "timed out", "deviated from the route"))
    c = s.get("scenario_c") or {}
    react = "-" if not c.get("n") or c.get("reaction_s_median") is None else \
        f"{c['reaction_s_median']:.2f} ({c['braked']}/{c['n']} braked)"
    step = (s.get("latency_ms") or {}).get("step")
    seeds = m.get("seeds_arg") or "suite"
    seeds = ",".join(map(str, seeds)) if isinstance(seeds, list) else seeds
    return (f"| {m['agent']} | {m['suite']} | {seeds} | {s['n_routes']} | {_pm(s['DS'], s['DS_std'])} | "
            f"{_pm(s['RC'], s['RC_std'], '.1f')} | {_pm(s['IS'], s['IS_std'], '.3f')} | "
            f"{k['collision_pedestrian']:.2f} | {k['collision_vehicle']:.2f} | {k['collision_layout']:.2f} | "
            f"{k['red_light']:.2f} | {n_end} | {react} | {'-' if step is None else format(step['p50'], '.1f')} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--md", default=None)
    a = p.parse_args()
    md = "\n".join([HEADER, HEADER_RULE, *(row(r) for r in a.runs)]) + "\n"
    if a.md:
        Path(a.md).write_text(md)
    print(md, end="")


if __name__ == "__main__":
    main()

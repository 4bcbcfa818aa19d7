"""Wall time of the same evaluation on the two backends: `idvs eval --workers N` (spawn processes) vs
`idvs eval --backend ray --workers N` (a local Ray of N CPUs), alternating, in one run.

    python benchmarks/eval_backends.py [--agent expert] [--suite town_short] [--workers 2] [--repeats 1]
                                       [--json docs/results/eval_backends.json]

Each repeat runs both backends into fresh directories (local first, then ray; the order alternates with the
repeats) and times the whole command (start-up included: Ray's is part of its cost). Reports per backend the
median wall [s] and ray / local; the two runs' route records must agree (same DS per route), else it fails.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(backend: str, agent: str, suite: str, workers: int, out: Path) -> float:
    cmd = [sys.executable, "-m", "idvs.cli", "eval", "--agent", agent, "--suite", suite, "--workers", str(workers),
           "--out", str(out), "--quiet"] + (["--backend", "ray"] if backend == "ray" else [])
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", default="expert")
    ap.add_argument("--suite", default="town_short")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    walls: dict[str, list[float]] = {"local": [], "ray": []}
    with tempfile.TemporaryDirectory(prefix="idvs-backends-") as tmp:
        for r in range(a.repeats):
            order = ("local", "ray") if r % 2 == 0 else ("ray", "local")
            ds = {}
            for b in order:
                out = Path(tmp) / f"{b}{r}"
                walls[b].append(run(b, a.agent, a.suite, a.workers, out))
                ds[b] = [(x["route_id"], round(x["DS"], 6))
                         for x in json.loads((out / "results.json").read_text())["routes"]]
                print(f"repeat {r}: {b} {walls[b][-1]:.1f} s", flush=True)
            if ds["local"] != ds["ray"]:
                raise SystemExit(f"the backends disagree: {ds}")
    med = {b: statistics.median(v) for b, v in walls.items()}
    res = {"agent": a.agent, "suite": a.suite, "workers": a.workers, "repeats": a.repeats, "wall_s": walls,
           "median_s": med, "ray_over_local": med["ray"] / med["local"]}
    print(json.dumps(res, indent=1))
    if a.json:
        a.json.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The paper's Table 1 (its leaderboard comparison) with our measured agents under it.

    idvs repro table1 [--agent expert,interfuser,interfuser_dvs,snn_aft] [--suite town_long]
                      [--seeds 7001,7002,7003] [--workers 2] [--out runs/repro/table1]
    idvs repro table1 --from docs/results/closed_loop/seeds7001-7003_expert.json [--from ...] --out DIR

The paper's seven published rows (``configs/eval/leaderboard.yaml`` ``paper_table1``: CARLA leaderboard
numbers, reference only) and one row per measured agent: DS, RC and IS as mean +- sample std over the run's
routes -- with the default ``--seeds`` each route is its own seed of the suite's recipe, so over >= 3 seeds
(a row over fewer is flagged). Each agent drives closed loop (``paper_repro.runs``: resumable under
``OUT/runs/``) or ``--from`` reads a recorded run. Writes ``OUT/table1.md``, ``table1.csv``, ``table1.json``
(every measured row with its provenance: commit, command, config hashes, checkpoint sha256, seeds).
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from idvs.configio import ConfigError
from idvs.eval.scoring import read_leaderboard_yaml
from paper_repro.runs import Column, column_from_results, default_drive_note, drive_columns

DEFAULT_AGENTS = ("expert", "interfuser", "interfuser_dvs", "snn_aft")
DEFAULT_SUITE = "town_long"
DEFAULT_SEEDS = (7001, 7002, 7003)  # seeds no model, controller setting or A/B test of ours was tuned on
MIN_SEEDS = 3


@dataclass(frozen=True)
class PaperRow:
    rank: int
    method: str
    DS: float | None
    RC: float | None
    IS: float | None


def load_paper_table1(path: str | Path | None = None) -> tuple[str, list[PaperRow]]:
    """(label, rows) of ``paper_table1`` in configs/eval/leaderboard.yaml (or `path`)."""
    d = read_leaderboard_yaml(path).get("paper_table1")
    if not isinstance(d, dict) or not isinstance(d.get("rows"), list):
        raise ConfigError("configs/eval/leaderboard.yaml: no paper_table1 rows")

    def num(x):
        return None if x is None else float(x)

    rows = [PaperRow(int(r["rank"]), str(r["method"]), num(r.get("DS")), num(r.get("RC")), num(r.get("IS")))
            for r in d["rows"]]
    return str(d.get("label", "paper: CARLA leaderboard")), rows


def _pm(x: float | None, s: float | None, fmt: str) -> str:
    if x is None:
        return "-"
    return f"{x:{fmt}}" + ("" if s is None else f" ± {s:{fmt}}")


def markdown(columns: Sequence[Column], paper_label: str, paper: Sequence[PaperRow]) -> str:
    head = "| Source | Method | Driving Score | Route Completion % | Infraction Score | routes (seeds) |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in paper:
        lines.append(f"| {paper_label} (rank {r.rank}) | {r.method} | {_pm(r.DS, None, '.2f')} | "
                     f"{_pm(r.RC, None, '.2f')} | {_pm(r.IS, None, '.2f')} | - |")
    for c in columns:
        flag = "" if c.n_routes >= MIN_SEEDS else f" (fewer than {MIN_SEEDS})"
        lines.append(f"| ours: {Path(c.suite).stem} | {c.agent} | {_pm(c.DS, c.DS_std, '.2f')} | "
                     f"{_pm(c.RC, c.RC_std, '.1f')} | {_pm(c.IS, c.IS_std, '.3f')} | "
                     f"{c.n_routes} ({', '.join(map(str, c.seeds))}){flag} |")
    notes = [f"- {paper_label}: the paper's Table 1 (CARLA's public leaderboard), reference only: another "
             "simulator and route set than ours.",
             "- ours: mean ± sample std over the run's routes, each route its own seed of the suite's recipe."]
    notes += [f"- {c.agent}: checkpoint {str(c.provenance.get('checkpoint') or 'none')[:12]}, commit "
              f"{c.provenance.get('commit', 'unknown')}, source {c.source}; {default_drive_note(c)}" for c in columns]
    return "\n".join(lines) + "\n\n" + "\n".join(notes) + "\n"


def csv_text(columns: Sequence[Column], paper_label: str, paper: Sequence[PaperRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["source", "method", "DS", "DS_std", "RC", "RC_std", "IS", "IS_std", "routes"])

    def f(x):
        return "" if x is None else f"{x:.6g}"

    for r in paper:
        w.writerow([paper_label, r.method, f(r.DS), "", f(r.RC), "", f(r.IS), "", ""])
    for c in columns:
        w.writerow([f"ours: {Path(c.suite).stem}", c.agent, f(c.DS), f(c.DS_std), f(c.RC), f(c.RC_std), f(c.IS),
                    f(c.IS_std), c.n_routes])
    return buf.getvalue()


def write_table1(columns: Sequence[Column], out_dir: str | Path, command: str | None = None) -> dict[str, Path]:
    from idvs.eval.results import atomic_write_json
    from idvs.eval.run_manifest import _git_commit
    from idvs.fsio import atomic_write_text

    if not columns:
        raise ConfigError("table1: no measured row (give --agent or --from)")
    label, paper = load_paper_table1()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "table1.md", "csv": out / "table1.csv", "json": out / "table1.json"}
    atomic_write_text(paths["md"], markdown(columns, label, paper))
    atomic_write_text(paths["csv"], csv_text(columns, label, paper))
    atomic_write_json(paths["json"], {
        "table": "table1", "paper": {"label": label, "rows": [asdict(r) for r in paper]},
        "ours": [asdict(c) for c in columns],
        "generated": {"commit": _git_commit(), "command": command, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    })
    return paths


def table1(agents: Sequence[str] = DEFAULT_AGENTS, suite: str | None = None,
           seeds: Sequence[int] | None = DEFAULT_SEEDS, workers: int = 1, out_dir: str | Path = "runs/repro/table1",
           sources: Sequence[str | Path] = (), max_routes: int | None = None, max_steps: int | None = None,
           progress: bool = True, command: str | None = None, say=print,
           records_dir: str | Path | None = None) -> dict[str, Path]:
    """Read `sources`, drive `agents` on the suite's `seeds`; write the tables (their paths). `records_dir`:
    committed run records restored and written (paper_repro.runs.drive_columns)."""
    columns = [column_from_results(s) for s in sources]  # a bad --from fails before anything drives
    columns += drive_columns(agents, suite or DEFAULT_SUITE, seeds, workers, out_dir, None, max_routes, max_steps,
                             progress, say, records=records_dir)
    paths = write_table1(columns, out_dir, command)
    say(paths["md"].read_text())
    return paths

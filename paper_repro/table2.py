"""The paper's Table 2 (its detailed Leaderboard results) for our agents, beside the paper's own numbers.

    idvs repro table2 [--agent interfuser_dvs[,interfuser,...]] [--suite town_long] [--seeds 7001,7002,7003]
                      [--quick] [--workers 2] [--out runs/repro/table2]
    idvs repro table2 --from docs/results/closed_loop/town_long_interfuser_dvs_tiny.json [--from ...] --out DIR

Each agent drives the suite closed loop (``idvs.eval.run``, resumable: the run lives in
``OUT/runs/<agent>_<suite>[_seeds..]`` and a rerun of the same command only tabulates), or ``--from`` reads
recorded runs (a results.json with its ``.manifest.json`` / ``run_manifest.json`` beside it) without
driving. ``--quick`` is ``--suite town_short``. Writes ``OUT/table2.md``, ``table2.csv`` and ``table2.json``:
the Table 2 rows (DS, RC, IS, then every infraction per km, the paper's order) with one column per run
labelled "ours: <suite> (<agent>)" and the paper's column labelled "paper: CARLA Town05 Long". DS / RC / IS
are means over the run's routes with the sample std (each route is its own seed: with ``--seeds`` the std is
over those seeds); per-km rates are the Leaderboard's (all infractions over all km, no std). Every column
records where it came from: the run's commit, command, agent-config / world-config / sensor hashes, the
checkpoint's sha256 and the seeds.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from idvs.configio import ConfigError
from idvs.eval.table import TABLE2_INFRACTION_ROWS, Table2Reference, load_paper_table2
from paper_repro.runs import Column, column_from_results, default_drive_note, drive_columns

QUICK_SUITE = "town_short"  # --quick: the short suite (Table 2 of the README's main job)
DEFAULT_SUITE = "town_long"  # the paper's Town05 Long analogue
DEFAULT_AGENT = "interfuser_dvs"


# ------------------------------------------------------------------------------------------------ the table
ROW_LABELS = ("Driving Score (DS)", "Route Completion (RC)", "Infraction Score (IS)",
              *(lab for lab, _ in TABLE2_INFRACTION_ROWS))


def _cells(DS, RC, IS, per_km, stds=(None, None, None)) -> list[str]:
    def pm(x: float, s: float | None, fmt: str, unit: str = "") -> str:
        return f"{x:{fmt}}" + ("" if s is None else f" ± {s:{fmt}}") + unit

    return [pm(DS, stds[0], ".2f"), pm(RC, stds[1], ".1f", " %"), pm(IS, stds[2], ".3f"),
            *(f"{per_km.get(k, 0.0):.3f} /km" for _, k in TABLE2_INFRACTION_ROWS)]


def markdown(columns: Sequence[Column], paper: Table2Reference) -> str:
    """Table 2 as markdown: Metric | every measured column | the paper's column."""
    cols = [_cells(c.DS, c.RC, c.IS, c.per_km, (c.DS_std, c.RC_std, c.IS_std)) for c in columns]
    cols.append(_cells(paper.DS, paper.RC, paper.IS, paper.per_km.as_dict()))
    header = ["Metric", *(c.label for c in columns), paper.label]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join([lab, *(c[i] for c in cols)]) + " |" for i, lab in enumerate(ROW_LABELS)]
    notes = [f"- {c.label}: {c.n_routes} routes (seeds {', '.join(map(str, c.seeds))}); ± is the sample std over "
             f"them; checkpoint {str(c.provenance.get('checkpoint') or 'none')[:12]}, commit "
             f"{c.provenance.get('commit', 'unknown')}; source {c.source}; {default_drive_note(c)}" for c in columns]
    notes.append(f"- {paper.label}: the paper's Table 2 (InterFuserDVS on CARLA's Town05 Long), reference only: "
                 "another simulator and route set than ours")
    return "\n".join(lines) + "\n\n" + "\n".join(notes) + "\n"


def csv_text(columns: Sequence[Column], paper: Table2Reference) -> str:
    """Long form: metric, column, value, std (blank where there is none), unit."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["metric", "column", "value", "std", "unit"])
    keys = [("DS", ""), ("RC", "%"), ("IS", "")]
    for label, vals, stds in [(c.label, c, (c.DS_std, c.RC_std, c.IS_std)) for c in columns] + [
            (paper.label, paper, (None, None, None))]:
        per_km = vals.per_km if isinstance(vals.per_km, dict) else vals.per_km.as_dict()
        for (k, unit), s in zip(keys, stds, strict=True):
            w.writerow([k, label, f"{getattr(vals, k):.6g}", "" if s is None else f"{s:.6g}", unit])
        for _, k in TABLE2_INFRACTION_ROWS:
            w.writerow([k, label, f"{per_km.get(k, 0.0):.6g}", "", "1/km"])
    return buf.getvalue()


def write_table2(columns: Sequence[Column], out_dir: str | Path, paper: Table2Reference | None = None,
                 command: str | None = None) -> dict[str, Path]:
    """Write table2.md / .csv / .json into `out_dir`; the paths written."""
    from idvs.eval.results import atomic_write_json
    from idvs.eval.run_manifest import _git_commit
    from idvs.fsio import atomic_write_text

    if not columns:
        raise ConfigError("table2: no measured column (give --agent or --from)")
    paper = paper or load_paper_table2()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "table2.md", "csv": out / "table2.csv", "json": out / "table2.json"}
    atomic_write_text(paths["md"], markdown(columns, paper))
    atomic_write_text(paths["csv"], csv_text(columns, paper))
    atomic_write_json(paths["json"], {
        "table": "table2",
        "rows": list(ROW_LABELS),
        "columns": [asdict(c) for c in columns],
        "paper": {"label": paper.label, "DS": paper.DS, "RC": paper.RC, "IS": paper.IS,
                  "per_km": paper.per_km.as_dict()},
        "generated": {"commit": _git_commit(), "command": command,
                      "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    })
    return paths


# ---------------------------------------------------------------------------------------------- the command
def table2(agents: Sequence[str] = (DEFAULT_AGENT,), suite: str | None = None, seeds: Sequence[int] | None = None,
           quick: bool = False, workers: int = 1, out_dir: str | Path = "runs/repro/table2",
           sources: Sequence[str | Path] = (), checkpoint: str | None = None, max_routes: int | None = None,
           max_steps: int | None = None, progress: bool = True, command: str | None = None,
           say=print, records_dir: str | Path | None = None) -> dict[str, Path]:
    """Drive each of `agents` on the suite (``--quick``: town_short) and / or read `sources`; write the tables.

    ``checkpoint`` applies to a single agent only (which weights it loads); with several agents each loads
    its shipped checkpoint."""
    if quick and suite not in (None, QUICK_SUITE):
        raise ConfigError(f"--quick runs {QUICK_SUITE}; it does not combine with --suite {suite}")
    suite = QUICK_SUITE if quick else (suite or DEFAULT_SUITE)
    columns = [column_from_results(s) for s in sources]  # a bad --from fails before anything drives
    columns += drive_columns(agents, suite, seeds, workers, out_dir, checkpoint, max_routes, max_steps, progress,
                             say, records=records_dir)
    paths = write_table2(columns, out_dir, command=command)
    say(paths["md"].read_text())
    return paths

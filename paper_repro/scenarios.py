"""Case studies A, B and C for every agent: ``idvs repro scenarios`` (the paper's "Qualitative Analysis", measured).

    idvs repro scenarios [--agent expert,interfuser,interfuser_dvs,snn_aft] [--suite town_short] [--seeds ...]
                         [--workers 2] [--out runs/repro/scenarios] [--from RUN ...] [--max-routes K]

Each agent drives the suite (default ``town_short``: route k holds scenario A, B, C in turn) closed loop with
figure strips on (``EvalRequest.scenes``), each run resumable under ``OUT/runs/<agent>_<suite>``; ``--from``
adds recorded runs (their records carry the measures; strips only if they were made with scenes). The measures
per scenario are ``idvs.eval.casestudy``'s (A: wait, gap accepted, oncoming cars let pass, least distance to a
car in the junction; B: wait behind the double-parked car, oncoming gap at the pull-out, lateral clearance,
time to pass; C: visible -> brake reaction, visible -> detected, trigger -> brake onset, least distance).

Writes ``scenarios.md`` (per kind: one row per agent, the median over that agent's routes of the kind, and the
strips), ``scenarios.csv`` (one row per agent x route x scenario, every measure), ``scenarios.json`` and
``timeline_<kind>.png`` (per route of the kind: speed and distance to the hazard over time, one line per agent,
brake onset marked).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

from idvs.configio import ConfigError
from paper_repro.runs import drive_columns, resolve_results

DEFAULT_AGENTS = ("expert", "interfuser", "interfuser_dvs", "snn_aft")
DEFAULT_SUITE = "town_short"
MEASURES = {  # kind -> (measure, label) in table order
    "A": [("wait_s", "wait [s]"), ("gap_accepted_s", "gap accepted [s]"), ("oncoming_passed", "oncoming let pass"),
          ("min_vehicle_m", "least dist. to a car [m]")],
    "B": [("wait_s", "wait behind [s]"), ("pull_out_gap_m", "oncoming gap at pull-out [m]"),
          ("min_clearance_m", "lateral clearance [m]"), ("pass_after_s", "trigger -> passed [s]")],
    "C": [("reaction_s", "visible -> brake [s]"), ("detection_s", "visible -> detected [s]"),
          ("brake_onset_s", "trigger -> brake [s]"), ("min_dist_m", "least dist. to her [m]")],
}
TITLES = {"A": "Scenario A: unprotected left turn", "B": "Scenario B: overtaking a double-parked car",
          "C": "Scenario C: pedestrian from behind a truck"}


def collect(results: Path) -> list[dict]:
    """One row per scenario of every route record of a run: agent, route, kind, reached, measures, strip path."""
    d = json.loads(results.read_text())
    agent = str(d.get("meta", {}).get("agent"))
    scenes = results.parent / "scenes"
    rows = []
    for rec in d.get("routes", []):
        for sc in rec.get("scenarios", []):
            m = dict(sc.get("metrics", {}))
            if sc["kind"] == "B" and m.get("t_pass_s") is not None and "trigger" in sc.get("moments", {}):
                m["pass_after_s"] = round(m["t_pass_s"] - sc["moments"]["trigger"], 2)
            strip = scenes / f"{rec['route_id']}__{sc['kind']}{sc['index']}.png"
            rows.append({"agent": agent, "route_id": rec["route_id"], "kind": sc["kind"], "index": sc["index"],
                         "reached": sc.get("reached", False), "status": rec.get("status"), "metrics": m,
                         "moments": sc.get("moments", {}), "timeline": sc.get("timeline", {}),
                         "strip": str(strip) if strip.exists() else None, "source": str(results)})
    return rows


def _median(xs: list[float]) -> float | None:
    xs = sorted(x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x)))
    if not xs:
        return None
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def markdown(rows: list[dict], out: Path) -> str:
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    lines = ["# Case studies A, B, C (idvs repro scenarios)", "",
             "Median over each agent's routes of the kind (n = routes that reached the scenario); "
             "per-route values in scenarios.csv.", ""]
    for kind in ("A", "B", "C"):
        mine = [r for r in rows if r["kind"] == kind]
        if not mine:
            continue
        lines += [f"## {TITLES[kind]}", "", "| agent | n | " + " | ".join(lab for _, lab in MEASURES[kind]) + " |",
                  "|---|---:|" + "---:|" * len(MEASURES[kind])]
        for a in agents:
            rs = [r for r in mine if r["agent"] == a and r["reached"]]
            cells = []
            for key, _ in MEASURES[kind]:
                v = _median([r["metrics"].get(key) for r in rs])
                cells.append("-" if v is None else (f"{v:.0f}" if key == "oncoming_passed" else f"{v:.2f}"))
            lines.append(f"| {a} | {len(rs)} | " + " | ".join(cells) + " |")
        lines += ["", f"![timeline {kind}](timeline_{kind}.png)", ""]
        strips = [r for r in mine if r["strip"]]
        if strips:
            lines += ["Figure strips (top-down view; the agent's front RGB and DVS where it has them) at the key "
                      "moments:", ""]
            for r in strips:
                lines.append(f"- {r['agent']} {r['route_id']}: [{Path(r['strip']).name}]"
                             f"({os.path.relpath(r['strip'], out)})")
            lines.append("")
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict]) -> str:
    keys = sorted({k for r in rows for k in r["metrics"]})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["agent", "route_id", "kind", "index", "reached", "status", *keys, "strip"])
    for r in rows:
        w.writerow([r["agent"], r["route_id"], r["kind"], r["index"], r["reached"], r["status"],
                    *[r["metrics"].get(k) for k in keys], r["strip"] or ""])
    return buf.getvalue()


def plot_timelines(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for kind in ("A", "B", "C"):
        mine = [r for r in rows if r["kind"] == kind and r["timeline"].get("rows")]
        routes = list(dict.fromkeys(r["route_id"] for r in mine))
        if not routes:
            continue
        fig, axes = plt.subplots(2, len(routes), figsize=(4.6 * len(routes), 5.4), dpi=100, squeeze=False,
                                 sharex="col")
        for j, rid in enumerate(routes):
            for r in (r for r in mine if r["route_id"] == rid):
                f = r["timeline"]["fields"]
                tl = [dict(zip(f, x, strict=True)) for x in r["timeline"]["rows"]]
                t0 = r["moments"].get("trigger", tl[0]["t"])
                t = [x["t"] - t0 for x in tl]
                (line,) = axes[0, j].plot(t, [x["speed"] for x in tl], label=r["agent"])
                axes[1, j].plot(t, [x["hazard_m"] for x in tl], color=line.get_color())
                if "brake" in r["moments"]:
                    axes[0, j].axvline(r["moments"]["brake"] - t0, color=line.get_color(), ls=":", lw=1)
            axes[0, j].set_title(f"{rid}", fontsize=9)
            axes[0, j].set_ylabel("speed [m/s]")
            axes[1, j].set_ylabel({"A": "to junction entry [m]", "B": "to the parked car [m]",
                                   "C": "to the pedestrian [m]"}[kind])
            axes[1, j].set_xlabel("time since the trigger [s]")
            for ax in axes[:, j]:
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(TITLES[kind] + " (dotted: brake onset)", fontsize=10)
        fig.tight_layout()
        p = out / f"timeline_{kind}.png"
        fig.savefig(p)
        plt.close(fig)
        paths.append(p)
    return paths


def scenarios(agents: Sequence[str] = DEFAULT_AGENTS, suite: str | None = None, seeds: Sequence[int] | None = None,
              workers: int = 2, out_dir: str | Path = "runs/repro/scenarios", sources: Sequence[str | Path] = (),
              max_routes: int | None = None, max_steps: int | None = None, progress: bool = True,
              command: str | None = None, say=print, records_dir: str | Path | None = None) -> dict[str, Path]:
    """Drive `agents` (strips on) and read `sources`; write the case-study tables and plots (module doc).
    `records_dir`: committed run records restored and written (a restored run has no figure strips)."""
    out = Path(out_dir)
    results = [resolve_results(s) for s in sources]  # a bad --from fails before anything drives
    if not agents and not results:
        raise ConfigError("repro scenarios: no --agent and no --from")
    cols = drive_columns(agents, suite or DEFAULT_SUITE, seeds, workers, out, None, max_routes, max_steps, progress,
                         say, scenes=True, records=records_dir) if agents else []
    results += [Path(c.source) for c in cols]
    rows = [r for p in results for r in collect(p)]
    if not rows:
        raise ConfigError("repro scenarios: the runs hold no scenario records (made before idvs.eval.casestudy, or "
                          "a suite without scenarios)")
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "scenarios.md", "csv": out / "scenarios.csv", "json": out / "scenarios.json"}
    paths["csv"].write_text(csv_text(rows))
    plots = plot_timelines(rows, out)
    paths["md"].write_text(markdown(rows, out))
    from idvs.eval.run_manifest import _git_commit

    paths["json"].write_text(json.dumps({
        "rows": [{k: v for k, v in r.items() if k != "timeline"} for r in rows],
        "sources": [str(p) for p in results],
        "generated": {"commit": _git_commit(), "command": command, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    }, indent=1))
    for p in plots:
        paths[p.stem] = p
    say(paths["md"].read_text())
    return paths


__all__ = ["DEFAULT_AGENTS", "collect", "scenarios"]

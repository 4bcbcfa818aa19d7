"""Driving score vs action delay: ``idvs repro delay`` (issue 15: latency that costs driving score).

    idvs repro delay [--agent expert,interfuser,interfuser_dvs,snn_aft] [--delays 0,50,100,200,measured]
                     [--suite town_short] [--seeds ...] [--workers 2] [--out runs/repro/delay] [--max-routes K]

Each (agent, delay) cell is one closed-loop run with ``idvs eval --action-delay-ms X`` (idvs.eval.delay: the
control computed from the readings of step k acts at step k + round(X / 50 ms), the previous control held),
kept under ``OUT/runs/<agent>_<suite>[_delay<X>ms]`` so a rerun of the same command resumes, then only
tabulates. ``measured`` is the agent's own closed-loop step p50 read from its 0 ms run of the same command
(that run's results.json: preprocessing + model + controller as timed on this machine), so 0 comes first
and the measured delay is written into the table; the expert does not time itself and has no measured cell.
``--zero-from DIR`` (``zero_from``): each agent's 0 ms cell is a plain closed-loop run of the suite, the one
``idvs repro scenarios`` drives too; a finished run of the same name in DIR (that command's OUT/runs) is copied in
(its figure strips left out) instead of driven again, when neither OUT nor the records hold the cell. The
evaluator checks the copy's identity as any resume's: a run of another agent config, suite or checkpoint is
refused, the copy dropped with a line saying why and the cell driven.

Writes ``delay.md``, ``delay.csv``, ``delay.json`` (every cell's column: DS / RC / IS with their std over the
routes, its run directory, commit and config hashes; each delayed cell paired route by route with the agent's 0 ms
cell, ``pair_with_zero``: the delay's effect with the route-to-route spread taken out) and ``delay.png`` (DS vs
delay per agent).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

from idvs.configio import ConfigError
from paper_repro.runs import Column, dict_csv, drive_columns, run_dir_for

DEFAULT_AGENTS = ("expert", "interfuser", "interfuser_dvs", "snn_aft")
DEFAULT_DELAYS = ("0", "50", "100", "200")  # [ms] issue 15
DEFAULT_SUITE = "town_short"


def parse_delays(text: str | Sequence[str] | None) -> list[str]:
    """"0,50,measured" -> ["0", "50", "measured"]: numbers >= 0 or 'measured', no repeats (ConfigError)."""
    items = list(DEFAULT_DELAYS) if text is None else (
        [t.strip() for t in text.split(",")] if isinstance(text, str) else [str(t) for t in text])
    out: list[str] = []
    for t in items:
        if t != "measured":
            try:
                v = float(t)
            except ValueError:
                raise ConfigError(f"--delays: expected ms values or 'measured', got {t!r}") from None
            if not 0.0 <= v < float("inf"):
                raise ConfigError(f"--delays: {t} is not a finite delay >= 0 ms")
            t = f"{v:g}"
        if t in out:
            raise ConfigError(f"--delays: {t} given twice")
        out.append(t)
    if not out:
        raise ConfigError("--delays: no delay given")
    return out


def _cell_row(agent: str, delay_ms: float, tag: str, col: Column) -> dict:
    return {"agent": agent, "delay": tag, "delay_ms": round(delay_ms, 2), "DS": col.DS, "DS_std": col.DS_std,
            "RC": col.RC, "RC_std": col.RC_std, "IS": col.IS, "IS_std": col.IS_std, "n_routes": col.n_routes,
            "source": col.source, "commit": col.provenance.get("commit"),
            "agent_config": col.provenance.get("agent_config"), "checkpoint": col.provenance.get("checkpoint")}


def pair_with_zero(rows: list[dict]) -> None:
    """Add to each delayed cell its DS paired route by route with the same agent's 0 ms cell (paper_repro.paired:
    the same routes and seeds, so the route-to-route spread cancels): "dDS" (mean of delayed - 0 ms), "dDS_se" (its
    standard error), "n_pairs", "up_same_down" and "same_machine" (a pair is a paired draw only on one CPU
    fingerprint). None where the agent has no 0 ms cell."""
    from paper_repro.paired import load_run, paired

    zero = {r["agent"]: r for r in rows if r["delay_ms"] == 0.0 and r["delay"] != "measured"}
    for r in rows:
        z = zero.get(r["agent"])
        keys = ("dDS", "dDS_se", "n_pairs", "up_same_down", "same_machine")
        if z is None or z is r:
            r.update(dict.fromkeys(keys))
            continue
        p = paired(load_run(z["source"]), load_run(r["source"]))
        se = p["se_diff"]
        r.update({"dDS": round(p["mean_diff"], 2), "dDS_se": None if se != se else round(se, 2),
                  "n_pairs": p["n"], "up_same_down": [p["up"], p["same"], p["down"]],
                  "same_machine": p["same_machine"]})


def markdown(rows: list[dict], suite: str) -> str:
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    tags = list(dict.fromkeys(r["delay"] for r in rows))
    by = {(r["agent"], r["delay"]): r for r in rows}
    head = ["agent"] + [f"{t} ms" if t != "measured" else "measured" for t in tags]
    lines = [f"DS +- std over routes vs action delay, ours: {suite} (idvs repro delay)", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in agents:
        cells = []
        for t in tags:
            r = by.get((a, t))
            if r is None:
                cells.append("-")
                continue
            std = f" +- {r['DS_std']:.1f}" if r["DS_std"] is not None else ""
            cells.append(f"{r['DS']:.1f}{std}" + (f" ({r['delay_ms']:.0f} ms)" if t == "measured" else ""))
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    paired_rows = [r for r in rows if r.get("n_pairs")]
    if paired_rows:
        lines += ["", "Paired with the agent's 0 ms cell route by route (same routes and seeds): mean DS difference "
                  "delayed - 0 ms +- its standard error, and how many routes went up / stayed / went down "
                  "(paper_repro.paired)", "", "| agent | delay | dDS vs 0 ms | routes up / same / down |",
                  "|---|---|---:|---|"]
        for r in paired_rows:
            se = f" +- {r['dDS_se']:.1f}" if r["dDS_se"] is not None else ""
            flag = "" if r["same_machine"] else " (another CPU: not a paired draw)"
            d = f"{r['delay']} ms" if r["delay"] != "measured" else f"measured ({r['delay_ms']:.0f} ms)"
            lines.append(f"| {r['agent']} | {d} | {r['dDS']:+.1f}{se}{flag} | "
                         f"{' / '.join(map(str, r['up_same_down']))} |")
    lines += ["", "RC % / IS per cell: delay.csv. A delay is whole 50 ms sim steps (idvs.eval.delay)."]
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict]) -> str:
    return dict_csv(rows, ["agent", "delay", "delay_ms", "DS", "DS_std", "RC", "RC_std", "IS", "IS_std", "n_routes",
                           "dDS", "dDS_se", "n_pairs", "source"])


def plot(rows: list[dict], path: Path, suite: str) -> None:
    """Left: DS +- std over routes vs delay per agent (each agent's points a few ms apart so the bars do not hide each
    other). Right, when there are pairs (``pair_with_zero``): the paired DS difference to the agent's 0 ms cell +- its
    standard error -- the delay's effect with the route-to-route spread taken out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agents = list(dict.fromkeys(r["agent"] for r in rows))
    has_pairs = any(r.get("n_pairs") for r in rows)
    fig, axes = plt.subplots(1, 2 if has_pairs else 1, figsize=(11.0 if has_pairs else 6.4, 4.0), dpi=110,
                             squeeze=False)
    ax, axd = axes[0][0], (axes[0][1] if has_pairs else None)
    span = max((r["delay_ms"] for r in rows), default=0.0) or 1.0
    for i, a in enumerate(agents):
        dodge = (i - (len(agents) - 1) / 2) * 0.012 * span
        mine = sorted((r for r in rows if r["agent"] == a), key=lambda r: r["delay_ms"])
        x = [r["delay_ms"] + dodge for r in mine]
        line = ax.errorbar(x, [r["DS"] for r in mine], yerr=[r["DS_std"] or 0.0 for r in mine], marker="o",
                           capsize=3, label=a)
        for r in mine:
            if r["delay"] == "measured":
                ax.annotate("measured", (r["delay_ms"] + dodge, r["DS"]), textcoords="offset points", xytext=(4, 4),
                            fontsize=7)
        if axd is not None:
            pairs = [r for r in mine if r.get("n_pairs")]
            if pairs:
                axd.errorbar([r["delay_ms"] + dodge for r in pairs], [r["dDS"] for r in pairs],
                             yerr=[r["dDS_se"] or 0.0 for r in pairs], marker="o", capsize=3,
                             color=line[0].get_color(), label=a)
    ax.set_xlabel("action delay [ms] (control acts this long after its readings)")
    ax.set_ylabel("driving score (mean +- std over routes)")
    ax.set_title(f"DS vs action delay, {suite}")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    if axd is not None:
        axd.axhline(0.0, color="k", lw=0.8)
        axd.set_xlim(ax.get_xlim())
        axd.set_xlabel("action delay [ms]")
        axd.set_ylabel("DS delayed - DS at 0 ms, paired by route (+- s.e.)")
        axd.set_title("the delay's effect, route by route")
        axd.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def delay_sweep(agents: Sequence[str] = DEFAULT_AGENTS, delays: Sequence[str] | str | None = None,
                suite: str = DEFAULT_SUITE, seeds: Sequence[int] | None = None, workers: int = 2,
                out_dir: str | Path = "runs/repro/delay", max_routes: int | None = None,
                max_steps: int | None = None, progress: bool = True, command: str | None = None,
                say=print, records_dir: str | Path | None = None,
                zero_from: str | Path | None = None) -> dict[str, Path]:
    """Drive every (agent, delay) cell (module doc; `zero_from` as ``--zero-from``); write the table, CSV, JSON
    and plot; their paths."""
    from idvs.eval.delay import delay_steps, measured_delay_ms

    tags = parse_delays(delays)
    if not agents:
        raise ConfigError("repro delay: no --agent")
    if "measured" in tags and "0" not in tags:
        raise ConfigError("repro delay: 'measured' reads the agent's step latency from its 0 ms run; add 0 to --delays")
    for t in tags:
        if t != "measured":
            delay_steps(float(t))
    out = Path(out_dir)
    rows: list[dict] = []
    for agent in agents:
        for t in sorted(tags, key=lambda t: (t == "measured", float(t) if t != "measured" else 0.0)):
            if t == "measured":
                base = run_dir_for(out, agent, suite, seeds, max_steps) / "results.json"
                try:
                    ms = measured_delay_ms(agent, base)
                except ConfigError as e:
                    say(f"{agent}: no measured delay ({e}); cell skipped")
                    continue
            else:
                ms = float(t)
            (col,) = drive_columns([agent], suite, seeds, workers, out, None, max_routes, max_steps, progress,
                                   say, action_delay_ms=ms, records=records_dir,
                                   copy_from=zero_from if ms == 0.0 else None)
            rows.append(_cell_row(agent, ms, t, col))
    pair_with_zero(rows)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "delay.md", "csv": out / "delay.csv", "json": out / "delay.json", "png": out / "delay.png"}
    paths["md"].write_text(markdown(rows, suite))
    paths["csv"].write_text(csv_text(rows))
    from idvs.eval.run_manifest import _git_commit

    paths["json"].write_text(json.dumps({"suite": suite, "seeds": list(seeds) if seeds else None, "cells": rows,
                                         "generated": {"commit": _git_commit(), "command": command,
                                                       "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}},
                                        indent=1))
    plot(rows, paths["png"], suite)
    say(paths["md"].read_text())
    return paths


__all__ = ["DEFAULT_AGENTS", "DEFAULT_DELAYS", "delay_sweep", "parse_delays"]

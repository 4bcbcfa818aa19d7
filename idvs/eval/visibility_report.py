"""The visibility measurement's output: the printed table, ``--json`` and ``--figure`` (PNG).

The computation is ``idvs.eval.visibility`` (rules, equations) and ``idvs.eval.visibility_run`` (the drive);
nothing here changes a number, it only formats them. Fractions with no observations are ``null`` in the
JSON and ``-`` in the table.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state
from matplotlib.patches import Rectangle

from idvs.configio import to_dict
from idvs.eval.visibility import CONDITIONS, ConditionSummary, VisibilityConfig, summarise
from idvs.eval.visibility_run import Moment, RouteVisibility
from idvs.fsio import atomic_write_text
from idvs.sensors.provenance import git_commit

VISIBLE_RGB, HIDDEN_RGB = "lime", "magenta"  # box colours in the image strip: seen / not seen by that sensor
EVENT_GAIN = 80  # event frame display: 8-bit level per event (ON red, OFF blue), as paper_repro.hdr_exit


def _num(x: float) -> float | None:
    return None if isinstance(x, float) and math.isnan(x) else x


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100 * x:5.1f} %"


def format_table(summary: dict[str, ConditionSummary], title: str) -> str:
    """One row per condition (then "all"): observations, RGB / DVS visible, DVS only, saturation, CNR."""
    head = (f"{'condition':18s} {'objects':>8s} {'RGB vis':>9s} {'DVS vis':>9s} {'DVS only':>9s} "
            f"{'RGB sat':>9s} {'CNR med':>8s} {'DVS grd':>9s} {'moving':>8s} {'RGB mov':>9s} {'DVS mov':>9s}")
    lines = [title, head, "-" * len(head)]
    for name, s in summary.items():
        cnr = "-" if math.isnan(s.cnr_median) else f"{s.cnr_median:8.2f}"
        lines.append(f"{name:18s} {s.objects:8d} {_pct(s.rgb_visible):>9s} {_pct(s.dvs_visible):>9s} "
                     f"{_pct(s.dvs_only):>9s} {_pct(s.rgb_saturated):>9s} {cnr:>8s} {_pct(s.dvs_visible_guard):>9s} "
                     f"{_pct(s.ego_moving):>8s} "
                     f"{_pct(s.rgb_visible_moving):>9s} {_pct(s.dvs_visible_moving):>9s}")
    return "\n".join(lines)


def results_dict(routes: Sequence[RouteVisibility], cfg: VisibilityConfig, meta: dict[str, Any]) -> dict:
    """The ``--json`` document: conditions, "all", the run's parameters, timings and per-route lines."""
    obs = np.concatenate([r.observations for r in routes]) if routes else np.zeros(0)
    summary = summarise(obs)
    hashes = sorted({r.sensor_hash for r in routes})
    measured = sum(r.measured_steps for r in routes)
    steps = sum(r.steps for r in routes)
    wall = sum(r.wall_s for r in routes)
    return {
        "conditions": {c: {k: _num(v) for k, v in asdict(summary[c]).items()} for c in CONDITIONS},
        "all": {k: _num(v) for k, v in asdict(summary["all"]).items()},
        "commit": git_commit(),
        **meta,
        "sensor_config_hash": hashes[0] if len(hashes) == 1 else hashes,
        "config": to_dict(cfg),
        "timing": {"steps": steps, "measured_steps": measured, "wall_s": round(wall, 3),
                   "route_steps_per_s": round(steps / max(wall, 1e-9), 2),  # per route process
                   "measure_ms_per_measured_step": round(1e3 * sum(r.measure_s for r in routes) / max(measured, 1),
                                                         3)},
        "routes": [{"route_id": r.route_id, "seed": r.seed, "status": r.status, "steps": r.steps,
                    "measured_steps": r.measured_steps, "observations": len(r.observations), "wall_s": r.wall_s,
                    "measure_s": r.measure_s} for r in routes],
    }


def write_json(path: Path, doc: dict) -> Path:
    path = Path(path)
    atomic_write_text(path, json.dumps(doc, indent=1))
    return path


def event_image(events: np.ndarray) -> np.ndarray:
    """(2, H, W) OFF / ON counts -> (H, W, 3) uint8: ON red, OFF blue."""
    img = np.zeros((*events.shape[1:], 3), np.float64)
    img[..., 0], img[..., 2] = events[1], events[0]
    return np.clip(img * EVENT_GAIN, 0, 255).astype(np.uint8)


def _boxes(ax, m: Moment, visible: np.ndarray) -> None:
    for (r0, r1, c0, c1), v in zip(m.rect, visible, strict=True):
        ax.add_patch(Rectangle((c0 - 0.5, r0 - 0.5), c1 - c0, r1 - r0, fill=False, lw=1.0,
                               ec=VISIBLE_RGB if v else HIDDEN_RGB))


def write_figure(path: Path, summary: dict[str, ConditionSummary], moments: dict[str, Moment], title: str) -> Path:
    """Bars (RGB vs DVS visible fraction per condition) over an image strip: per condition, RGB over the DVS
    event frame at its worst moment, each object's box lime if that sensor sees it, magenta if not."""
    n = len(CONDITIONS)
    fig = Figure(figsize=(2.3 * n, 7.4))
    gs = fig.add_gridspec(3, n, height_ratios=[1.3, 1, 1], hspace=0.6, wspace=0.08)
    ax = fig.add_subplot(gs[0, :])
    x = np.arange(n)
    rgb = [summary[c].rgb_visible for c in CONDITIONS]
    dvs = [summary[c].dvs_visible for c in CONDITIONS]
    dvs_g = [summary[c].dvs_visible_guard for c in CONDITIONS]
    ax.bar(x - 0.27, np.nan_to_num(rgb), 0.27, label="RGB (CNR > 3)", color="tab:orange")
    ax.bar(x, np.nan_to_num(dvs), 0.27, label="DVS (adjacent ring)", color="tab:blue")
    ax.bar(x + 0.27, np.nan_to_num(dvs_g), 0.27, label="DVS (guarded ring)", color="tab:cyan")
    ax.set_xticks(x, [f"{c}\nN={summary[c].objects}" for c in CONDITIONS], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("visible fraction")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title, fontsize=9)
    for i, c in enumerate(CONDITIONS):
        top, bottom = fig.add_subplot(gs[1, i]), fig.add_subplot(gs[2, i])
        for a in (top, bottom):
            a.set_xticks([])
            a.set_yticks([])
        m = moments.get(c)
        if m is None:
            top.set_title(f"{c}\n(no observations)", fontsize=7)
            top.set_axis_off()
            bottom.set_axis_off()
            continue
        top.imshow(m.image, interpolation="nearest")
        _boxes(top, m, m.rgb_visible)
        bottom.imshow(event_image(m.events), interpolation="nearest")
        _boxes(bottom, m, m.dvs_visible)
        k = len(m.rect)
        top.set_title(f"{c}\n{m.route_id} step {m.step} {m.camera}", fontsize=6)
        top.set_xlabel(f"RGB sees {int(m.rgb_visible.sum())}/{k}", fontsize=7)
        bottom.set_xlabel(f"DVS sees {int(m.dvs_visible.sum())}/{k}", fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path

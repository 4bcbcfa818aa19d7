"""Every table and figure into one folder with an index.html: ``idvs repro all``.

    idvs repro all [--records | --quick] [--data DIR] [--workers 2] [--out runs/repro/all] [--records-dir DIR]

What runs (each part in its own sub-folder, its wall time recorded in ``index.json`` and the page, and beside it
what its closed-loop runs cost when they were driven, ``drive_time``: a full mode restored from records runs in
minutes, and says how many hours of route time it stands on):

| part      | default (measure all)             | --quick                   | --records (no driving)  |
|-----------|-----------------------------------|---------------------------|-------------------------|
| table2    | interfuser_dvs + expert, town_long| interfuser_dvs, town_short| committed town_long (+ interfuser) |
| table1    | 4 agents, town_long 7001-7003     | committed seed records    | committed seed records  |
| energy    | profiled on --data, else committed| committed profile         | committed profile       |
| latency   | (the energy part's profile)       | committed profile         | committed profile       |
| attention | on --data (skipped without)       | on --data                 | on --data               |
| scenarios | 4 agents, town_short, strips      | skipped                   | skipped                 |
| delay     | 4 agents x 0/50/100/200 ms        | skipped                   | skipped                 |
| ablation  | the 5 models x 9 rows (38 cells)  | committed cell records    | committed cell records  |

The committed records are the results JSONs of ``docs/results/closed_loop/`` (each with its manifest: commit,
configs, seeds, checkpoint sha256), listed in ``RECORDS``; a part whose record is missing is skipped, and
the page says so. ``scenarios`` and ``delay`` (town_short per agent) run in the default mode only;
delay's 0 ms cells are the scenarios part's finished runs (``--zero-from``), not driven twice. The ablation is
that of the models trained by one recipe (``ABLATION_CONFIG``, configs/eval/ablation_models.yaml: with / without
DVS, DVS from RGB vs from scratch, the camera-only pair; checkpoints/ablation/): the default mode drives its cells
(each recorded in docs/results/ablation_models/ as it finishes, restored from there by a rerun); the other modes
tabulate the cells recorded there and mark the rest "not yet driven" (``idvs repro ablation --records``).

``--records-dir DIR`` (the modes that drive): every run of every part is restored from ``DIR/<part>/`` when
recorded there and recorded there when finished (paper_repro.runs.eval_recorded) -- commit DIR, and the next
session (on another machine) drives only what is missing.
"""

from __future__ import annotations

import html
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from idvs.configio import ConfigError

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "closed_loop"
# the ablation of the models trained by one recipe (a fair pair); configs/eval/ablation.yaml is the shipped pair's
ABLATION_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "eval" / "ablation_models.yaml"
RECORDS = {
    "table2": ["town_long_interfuser_dvs_tiny.json", "town_long_interfuser_tiny.json", "town_long_snn_aft_tiny.json",
               "town_long_expert.json"],
    "table1": ["seeds7001-7003_expert.json", "seeds7001-7003_interfuser_tiny.json",
               "seeds7001-7003_interfuser_dvs_tiny.json", "seeds7001-7003_snn_aft_tiny.json"],
}


def _records(part: str) -> tuple[list[Path], list[str]]:
    have = [RESULTS / n for n in RECORDS[part] if (RESULTS / n).exists()]
    missing = [n for n in RECORDS[part] if not (RESULTS / n).exists()]
    return have, missing


def run_all(out_dir: str | Path = "runs/repro/all", quick: bool = False, records: bool = False,
            data: str | Path | None = None, workers: int = 2, progress: bool = True,
            say: Callable[[str], Any] = print, records_dir: str | Path | None = None) -> Path:
    """Run every part (module doc) into `out_dir`; the index.html path. `records_dir`: each driving part keeps
    its runs' records in its own sub-folder of it (paper_repro.runs.eval_recorded), so the default mode's hours
    can be spread over sessions and machines."""
    from paper_repro import attention, energy
    from paper_repro.table1 import table1
    from paper_repro.table2 import table2

    if quick and records:
        raise ConfigError("repro all: --quick (drive town_short) or --records (no driving), not both")
    if records and records_dir is not None:
        raise ConfigError("repro all: --records reads the committed records of docs/results; --records-dir is "
                          "for the modes that drive")

    def rec(name: str) -> Path | None:
        return None if records_dir is None else Path(records_dir) / name
    if data is not None and not Path(data).is_dir():
        raise ConfigError(f"--data {data}: not a directory (a collected dataset)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parts: list[dict] = []
    t_all = time.perf_counter()

    def part(name: str, fn: Callable[[], dict[str, Path]], how: str) -> None:
        t0 = time.perf_counter()
        say(f"repro all: {name} ({how})")
        paths = fn()
        parts.append({"part": name, "how": how, "wall_s": round(time.perf_counter() - t0, 1),
                      "files": {k: str(p.relative_to(out)) for k, p in paths.items()},
                      **drive_time(out / name, list(paths.values()))})

    def skipped(name: str, why: str) -> None:
        say(f"repro all: {name} skipped ({why})")
        parts.append({"part": name, "how": "skipped", "why": why, "wall_s": 0.0, "files": {}})

    def from_records(name: str, tabulate: Callable[..., dict[str, Path]], what: str) -> None:
        """Part `name` from its committed records (RECORDS[name]), or skipped when there is none."""
        have, missing = _records(name)
        if have:
            part(name, lambda: tabulate([], sources=have, out_dir=out / name, say=say),
                 f"committed {what}" + (f" (missing: {', '.join(missing)})" if missing else ""))
        else:
            skipped(name, f"no committed {what}")

    mode = "records" if records else "quick" if quick else "full"
    # Table 2
    if records:
        from_records("table2", table2, "town_long records")
    elif quick:
        part("table2", lambda: table2(["interfuser_dvs"], quick=True, workers=workers, out_dir=out / "table2",
                                      progress=progress, say=say, records_dir=rec("table2")),
             "interfuser_dvs drove town_short")
    else:
        part("table2", lambda: table2(["interfuser_dvs", "expert"], workers=workers, out_dir=out / "table2",
                                      progress=progress, say=say, records_dir=rec("table2")),
             "interfuser_dvs and expert drove town_long")
    # Table 1
    if records or quick:
        from_records("table1", table1, "seed records")
    else:
        part("table1", lambda: table1(workers=workers, out_dir=out / "table1", progress=progress, say=say,
                                      records_dir=rec("table1")),
             "4 agents drove town_long seeds 7001-7003")
    # Energy and latency: one profile for both
    prof = energy.load_profile(None, data if (data is not None and mode == "full") else None)
    how = f"profiled on {data}" if data is not None and mode == "full" else "committed profile"
    part("energy", lambda: energy.write("energy", prof, out / "energy"), how)
    part("latency", lambda: energy.write("latency", prof, out / "latency"), how)
    # Attention
    if data is not None:
        part("attention", lambda: attention.write(attention.measure(data), out / "attention"), f"measured on {data}")
    else:
        skipped("attention", "needs --data DIR (a collected dataset)")
    # Case studies and DS vs delay drive town_short (the default mode only: hours on 2 cores)
    if mode == "full":
        from paper_repro.delay import delay_sweep
        from paper_repro.scenarios import scenarios

        part("scenarios", lambda: scenarios(workers=workers, out_dir=out / "scenarios", progress=progress, say=say,
                                            records_dir=rec("scenarios")),
             "4 agents drove town_short with figure strips")
        part("delay", lambda: delay_sweep(workers=workers, out_dir=out / "delay", progress=progress, say=say,
                                          records_dir=rec("delay"), zero_from=out / "scenarios" / "runs"),
             "4 agents x 0/50/100/200 ms on town_short (a 0 ms run copied from the scenarios part when it finished)")
    else:
        for name in ("scenarios", "delay"):
            skipped(name, f"drives town_short per agent (hours); not in --{mode}: run `idvs repro {name}`")
    from paper_repro.ablation import ablation

    if mode == "full":
        part("ablation", lambda: ablation(ABLATION_CONFIG, workers=workers, out_dir=out / "ablation",
                                          progress=progress, say=say, records_dir=rec("ablation")),
             "the ablation's models drove town_short per lighting condition and sensor fault")
    else:
        part("ablation", lambda: ablation(ABLATION_CONFIG, out_dir=out / "ablation", say=say, records_only=True),
             "the ablation's recorded cells (docs/results/ablation_models; the rest not yet driven)")
    return write_index(out, parts, mode, time.perf_counter() - t_all)


def _sources(node: Any) -> list[str]:
    """Every ``"source"`` string in a part's JSON output (the results file each column / cell was read from)."""
    if isinstance(node, dict):
        own = [node["source"]] if isinstance(node.get("source"), str) else []
        return own + [s for k, v in node.items() if k != "source" for s in _sources(v)]
    if isinstance(node, list):
        return [s for v in node for s in _sources(v)]
    return []


def drive_time(part_dir: Path, outputs: Sequence[Path] = ()) -> dict:
    """What the closed-loop runs a part stands on cost when they were driven: {"runs", "routes", "route_wall_s"} --
    the sum of every route's recorded wall time (one core each) over the runs under ``part_dir/runs/`` and the results
    files its JSON `outputs` name as a column's or cell's ``source`` (a committed record read by --records). A run
    restored from a record or resumed keeps the seconds of the session that drove it, so a part that drove nothing
    today still says what it stands on."""
    import json

    found = {p.resolve() for p in part_dir.glob("runs/*/results.json")}
    for out in outputs:
        if out.suffix == ".json" and out.is_file():
            for src in _sources(json.loads(out.read_text())):
                q = Path(src)
                if q.suffix == ".json" and q.is_file():
                    found.add(q.resolve())
    runs = routes = 0
    total = 0.0
    for res in sorted(found):
        rs = json.loads(res.read_text()).get("routes", [])
        runs += 1
        routes += len(rs)
        total += sum(float(r.get("wall_s") or 0.0) for r in rs)
    return {"runs": runs, "routes": routes, "route_wall_s": round(total, 1)}


def _hours(s: float) -> str:
    return f"{s / 3600:.2f} h"


def write_index(out: Path, parts: list[dict], mode: str, wall_s: float) -> Path:
    from idvs.eval.results import atomic_write_json
    from idvs.fsio import atomic_write_text
    from idvs.sensors.provenance import git_commit

    route_s = round(sum(p.get("route_wall_s", 0.0) for p in parts), 1)
    meta = {"mode": mode, "commit": git_commit(), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_s": round(wall_s, 1), "route_wall_s": route_s, "parts": parts}
    atomic_write_json(out / "index.json", meta)
    rows = []
    for p in parts:
        links = " ".join(f'<a href="{html.escape(f)}">{html.escape(Path(f).name)}</a>' for f in p["files"].values())
        imgs = "".join(f'<br><img src="{html.escape(f)}" style="max-width:900px">' for f in p["files"].values()
                       if f.endswith(".png"))
        md = next((f for f in p["files"].values() if f.endswith(".md")), None)
        body = f"<pre>{html.escape((out / md).read_text())}</pre>" if md else ""
        note = html.escape(p.get("why") or p["how"])
        if p.get("runs"):
            note += (f" &middot; its {p['runs']} runs ({p['routes']} routes) took {_hours(p['route_wall_s'])} of "
                     f"route time when driven")
        rows.append(f"<h2>{html.escape(p['part'])}</h2><p>{note} &middot; {p['wall_s']:.1f} s &middot; {links}</p>"
                    f"{body}{imgs}")
    page = (f"<!doctype html><meta charset='utf-8'><title>idvs repro all</title>"
            f"<h1>idvs repro all ({html.escape(mode)})</h1><p>commit {html.escape(meta['commit'])}, "
            f"{html.escape(meta['created'])}, wall {wall_s:.1f} s"
            + (f"; its closed-loop runs took {_hours(route_s)} of route time when driven (one core per route, the "
               f"sessions that drove them; a run restored from a record is not driven again)" if route_s else "")
            + "</p>" + "".join(rows))
    atomic_write_text(out / "index.html", page)
    return out / "index.html"

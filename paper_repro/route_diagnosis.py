"""Where each route of an evaluation run went wrong, from its records alone (no re-simulation).

    python -m paper_repro.route_diagnosis RUN_DIR [--md OUT.md]

For every route: how far it got, how it ended, the seconds stopped per cause (``idvs.eval.stops``), and each
infraction placed on the route -- route distance, lateral offset from the route line, and what is there
(a junction pass with its turn, a scenario, a tunnel). The route's end is placed the same way. This says
*where* and *under which rule*; *why* (what the model believed) needs ``idvs view`` on that moment.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from idvs.eval.results import load_route_records
from idvs.sim.config import load_world_config
from idvs.sim.routegen import load_suite
from idvs.sim.routes import Route, interpolate_route
from idvs.sim.town import build_town
from idvs.sim.types import RoadOption
from idvs.sim.world import lanemap_for

NEAR_M = 25.0  # [m] a place within this route distance of a junction / scenario is "at" it


def _context(route: Route, s: float, scen: list[tuple[str, float]]) -> str:
    parts = []
    for jp in route.junctions:
        if jp.s_entry - NEAR_M <= s <= jp.s_exit + 5.0:
            where = "in" if jp.s_entry <= s <= jp.s_exit else (f"{jp.s_entry - s:.0f} m before" if s < jp.s_entry
                                                               else f"{s - jp.s_exit:.0f} m after")
            parts.append(f"{where} junction {jp.junction} ({jp.kind}, {RoadOption.NAMES[int(jp.turn)].lower()})")
    for kind, sk in scen:
        if abs(s - sk) <= NEAR_M:
            parts.append(f"scenario {kind} {'%.0f m ahead' % (sk - s) if sk >= s else '%.0f m behind' % (s - sk)}")
    for a, b in route.tunnels:
        if a <= s <= b:
            parts.append("in a tunnel")
    return "; ".join(parts) or "open road"


def diagnose(run_dir: str | Path) -> list[dict]:
    run_dir = Path(run_dir)
    res = json.loads((run_dir / "results.json").read_text())
    meta = res["meta"]
    cfg = load_world_config()
    town = build_town(cfg.town)
    lm = lanemap_for(town)
    specs = {(s.route_id, s.seed): s for s in load_suite(town, lm, meta["suite"], meta.get("seeds_arg"))}
    rows = []
    for r in sorted(load_route_records(run_dir), key=lambda r: r.route_id):
        spec = specs[(r.route_id, r.seed)]
        route = interpolate_route(town, lm, spec)
        scen = [(sc.kind, float(route.s[route.project(np.array(sc.at), 0, len(route.points))[0]]))
                for sc in spec.scenarios]
        inf = []
        for i in r.infractions:
            k, lat = route.project(np.array([i.x, i.y]), 0, len(route.points))
            s = float(route.s[k])
            inf.append({"type": i.type, "t": i.t, "s": round(s, 1), "lateral_m": round(lat, 1),
                        "at": _context(route, s, scen)})
        main = max(r.stopped_s, key=r.stopped_s.__getitem__) if r.stopped_s else None
        rows.append({"route_id": r.route_id, "DS": round(r.DS, 2), "completed_m": round(r.completed_m),
                     "length_m": round(r.length_m), "status": r.status, "end_at": _context(route, r.completed_m, scen),
                     "stopped_s": r.stopped_s, "main_stop": main, "infractions": inf,
                     "scenarios": {k: round(s) for k, s in scen}})
    return rows


def to_markdown(rows: list[dict], title: str) -> str:
    out = [f"# {title}", "", "| route | DS | m / length | end | ended at | main stop cause (s) | infractions |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        st = r["status"].removeprefix("Failed - ")
        main = f"{r['main_stop']} {r['stopped_s'][r['main_stop']]:.0f}" if r["main_stop"] else "-"
        inf = "<br>".join(f"{i['type']} s={i['s']:.0f} ({i['at']}, {i['lateral_m']} m off the line)"
                          for i in r["infractions"]) or "-"
        out.append(f"| {r['route_id']} | {r['DS']} | {r['completed_m']} / {r['length_m']} | {st} | {r['end_at']} "
                   f"| {main} | {inf} |")
    return "\n".join(out) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--md", default=None, help="write the markdown table here")
    a = p.parse_args()
    rows = diagnose(a.run_dir)
    md = to_markdown(rows, f"Route diagnosis: {a.run_dir}")
    if a.md:
        Path(a.md).write_text(md)
    print(md)


if __name__ == "__main__":
    main()

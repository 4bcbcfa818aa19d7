"""Plain-text tables: the paper's Table 2 layout for a suite, and one row per route.

Every numeric column is labelled with the benchmark it comes from: our measured suite under the caller's
``title``, the paper's numbers (optional) under "paper: CARLA Town05 Long".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from idvs.eval.records import INFRACTION_TYPES, RouteRecord
from idvs.eval.scoring import DEFAULT_CONFIG_PATH, InfractionTable, SuiteScore, read_leaderboard_yaml

# Table 2 rows after DS / RC / IS, in the paper's order: (label, infraction type), rates in [1/km].
TABLE2_INFRACTION_ROWS = (
    ("Collision (Pedestrian)", "collision_pedestrian"),
    ("Collision (Vehicle)", "collision_vehicle"),
    ("Collision (Layout)", "collision_layout"),
    ("Red Light Infraction", "red_light"),
    ("Stop Sign Infraction", "stop_sign"),
    ("Route Deviation", "route_deviation"),
    ("Route Timeout", "route_timeout"),
    ("Vehicle Blocked", "vehicle_blocked"),
)
assert tuple(t for _, t in TABLE2_INFRACTION_ROWS) == INFRACTION_TYPES


@dataclass(frozen=True)
class Table2Reference:
    """A reference column of Table 2 (e.g. the paper's numbers) and the benchmark it was measured on."""

    label: str  # column header, naming the benchmark, e.g. "paper: CARLA Town05 Long"
    DS: float  # driving score
    RC: float  # [%] route completion
    IS: float  # infraction score
    per_km: InfractionTable  # [1/km]


# The paper's Table 2 (InterFuserDVS on CARLA Town05 Long); the same numbers as
# configs/eval/leaderboard.yaml `paper_table2` (a test checks they agree).
PAPER_TABLE2 = Table2Reference(
    label="paper: CARLA Town05 Long",
    DS=77.200,
    RC=100.000,
    IS=0.772,
    per_km=InfractionTable(collision_pedestrian=0.008, collision_vehicle=0.036, red_light=0.010),
)


def load_paper_table2(path: Path | str | None = None) -> Table2Reference:
    """The ``paper_table2`` entry of ``configs/eval/leaderboard.yaml`` (or ``path``)."""
    if path is None and not DEFAULT_CONFIG_PATH.exists():
        return PAPER_TABLE2
    d: Mapping = read_leaderboard_yaml(path)["paper_table2"]
    rates = {k: float(v) for k, v in (d.get("per_km") or {}).items()}
    return Table2Reference(
        label=str(d.get("label", PAPER_TABLE2.label)),
        DS=float(d["DS"]),
        RC=float(d["RC"]),
        IS=float(d["IS"]),
        per_km=InfractionTable.from_mapping(rates),
    )


def _table2_values(DS: float, RC: float, IS: float, per_km: InfractionTable) -> list[str]:
    rates = [f"{per_km.get(t):.3f} /km" for _, t in TABLE2_INFRACTION_ROWS]
    return [f"{DS:.3f}", f"{RC:.3f}%", f"{IS:.3f}", *rates]


def _render(
    header: Sequence[str], rows: Sequence[Sequence[str]], left: frozenset[int] = frozenset({0})
) -> str:
    """Fixed-width text table; columns in ``left`` left-aligned, the others right-aligned."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        cells_w = enumerate(zip(cells, widths, strict=True))
        return "  ".join(str(c).ljust(w) if i in left else str(c).rjust(w) for i, (c, w) in cells_w).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


def format_table2(suite: SuiteScore, title: str, reference: Table2Reference | None = None) -> str:
    """The paper's Table 2 rows and units for ``suite`` (column ``title``), optionally beside ``reference``.

    Rows: Driving Score (DS) "77.200", Route Completion (RC) "100.000%", Infraction Score (IS) "0.772",
    then each infraction rate as "0.008 /km" (Leaderboard 1.0 per-km rates, see idvs.eval.scoring).
    A footer gives the number of routes, failures, km and the per-route standard deviations.
    """
    labels = ["Driving Score (DS)", "Route Completion (RC)", "Infraction Score (IS)"]
    labels += [lab for lab, _ in TABLE2_INFRACTION_ROWS]
    cols = [_table2_values(suite.DS, suite.RC, suite.IS, suite.per_km)]
    header = ["Metric", title]
    if reference is not None:
        cols.append(_table2_values(reference.DS, reference.RC, reference.IS, reference.per_km))
        header.append(reference.label)
    rows = [[lab, *(c[i] for c in cols)] for i, lab in enumerate(labels)]

    def std(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.3f}"

    footer = (
        f"{title}: {suite.n_routes} routes ({len(suite.failed)} not completed, {suite.n_crashed} crashed), "
        f"{suite.completed_km:.3f} km completed, {suite.driven_km:.3f} km driven\n"
        f"std over routes (n - 1): DS {std(suite.DS_std)}, RC {std(suite.RC_std)}, IS {std(suite.IS_std)}"
        + _scenario_c_line(suite.scenario_c)
    )
    return _render(header, rows) + "\n" + footer


def _scenario_c_line(c: dict) -> str:
    """Scenario C's reaction summary (idvs.eval.reaction), or nothing when no route had one."""
    if not c.get("n"):
        return ""

    def s(x: float | None, unit: str) -> str:
        return "n/a" if x is None else f"{x:.2f} {unit}"

    return (f"\nscenario C ({c['n']} pedestrians, {c['triggered']} stepped out): {c['visible']} visible, "
            f"{c['detected']} detected, {c['braked']} braked for; visible -> brake median "
            f"{s(c['reaction_s_median'], 's')} (max {s(c['reaction_s_max'], 's')}), visible -> detected median "
            f"{s(c['detection_s_median'], 's')}, min distance median {s(c['min_dist_m_median'], 'm')}")


def format_route_table(records: Sequence[RouteRecord]) -> str:
    """One row per route: route_id, seed, length [m], RC [%], IS, DS, status, wall [s]; and, when any route
    booked stopped time (``idvs.eval.stops``), the seconds stopped with the cause of most of them."""
    header = ["route_id", "seed", "length_m", "RC", "IS", "DS", "status", "wall_s"]
    stops = any(r.stopped_s for r in records)
    rows = [
        [
            r.route_id,
            str(r.seed),
            f"{r.length_m:.1f}",
            f"{r.RC:.3f}",
            f"{r.IS:.3f}",
            f"{r.DS:.3f}",
            r.status,
            f"{r.wall_s:.1f}",
            *([_stopped(r.stopped_s)] if stops else []),
        ]
        for r in records
    ]
    return _render(header + (["stopped_s (main cause)"] if stops else []), rows, left=frozenset({0, 6, 8}))


def _stopped(stopped: dict[str, float]) -> str:
    if not stopped:
        return "0"
    main = max(stopped, key=stopped.__getitem__)
    return f"{sum(stopped.values()):.1f} ({main} {stopped[main]:.1f})"

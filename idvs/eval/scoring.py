"""Leaderboard 1.0 scoring: per-route RC / IS / DS and the suite aggregates.

Mirrors ``StatisticsManager`` of CARLA Leaderboard 1.0 (``leaderboard/utils/statistics_manager.py``):
``compute_route_statistics`` for one route, ``compute_global_statistics`` for the suite.

Per route r:

    RC_r = 100                                          if the end was reached (ROUTE_COMPLETED)
         = clip(100 * completed_m / length_m, 0, 100)   otherwise (ROUTE_COMPLETION 'route_completed')
    IS_r = prod_k p_k ** n_{r,k}  *  (1 - outside_route_lanes_pct / 100)
    DS_r = max(RC_r * IS_r, 0)

with p = 0.50 pedestrian, 0.60 vehicle, 0.65 layout (static), 0.70 red light, 0.80 stop sign;
route deviation, route timeout and vehicle blocked carry no penalty (they end the route).

Suite over N routes:

    DS = mean_r DS_r,   RC = mean_r RC_r,   IS = mean_r IS_r
    std_X = sqrt( sum_r (X_r - X)^2 / (N - 1) )     (None where N == 1; the leaderboard writes 'NaN')
    rate_k = sum_r n_{r,k} / max(RC_r / 100 * length_r / 1000, 0.001)        [1/km]

The per-km rate is a *sum over routes of per-route rates*, not total count / total km: the leaderboard's
loop starts from a list, so its first route assigns ``len(...) / route_length_kms`` and every later
route adds to it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from idvs.configio import ConfigError, from_dict, read_yaml, require
from idvs.eval.records import INFRACTION_TYPES, RouteRecord
from idvs.sensors.faults import FaultSpec

# configs/eval/leaderboard.yaml inside the repository (editable install / checkout).
DEFAULT_CONFIG_PATH = Path(__file__).resolve().parents[2] / "configs" / "eval" / "leaderboard.yaml"

# Infraction types that end a route and carry no IS penalty in Leaderboard 1.0, with the failure
# message the leaderboard appends to the status ("Failed - <message>").
ROUTE_ENDING_FAILURES = {
    "route_timeout": "Agent timed out",
    "route_deviation": "Agent deviated from the route",
    "vehicle_blocked": "Agent got blocked",
}


@dataclass(frozen=True)
class ScoringConfig:
    """Leaderboard 1.0 penalty coefficients (statistics_manager.py) and the per-km floor.

    Each infraction of type k multiplies the route's IS by the coefficient of k.
    """

    collision_pedestrian: float = 0.50  # PENALTY_COLLISION_PEDESTRIAN
    collision_vehicle: float = 0.60  # PENALTY_COLLISION_VEHICLE
    collision_layout: float = 0.65  # PENALTY_COLLISION_STATIC
    red_light: float = 0.70  # PENALTY_TRAFFIC_LIGHT
    stop_sign: float = 0.80  # PENALTY_STOP
    min_route_km: float = 0.001  # [km] floor of the per-km denominator (compute_global_statistics)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "min_route_km":
                require(v > 0, f"min_route_km must be > 0, got {v}")
            else:
                require(0.0 <= v <= 1.0, f"penalty {f.name} must lie in [0, 1], got {v}")

    def penalty(self, infraction_type: str) -> float:
        """Multiplicative IS factor of one infraction; 1.0 for the route-ending (unpenalised) types."""
        if infraction_type in ROUTE_ENDING_FAILURES:
            return 1.0
        if infraction_type not in INFRACTION_TYPES:
            raise ValueError(f"unknown infraction type {infraction_type!r}")
        return float(getattr(self, infraction_type))


def read_leaderboard_yaml(path: Path | str | None = None) -> dict[str, Any]:
    """The raw mapping of ``configs/eval/leaderboard.yaml`` (or ``path``)."""
    p = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    data = read_yaml(p) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping at the top level")
    return data


def load_scoring_config(path: Path | str | None = None) -> ScoringConfig:
    """ScoringConfig from ``configs/eval/leaderboard.yaml`` (or ``path``); defaults if the default file
    is absent (non-editable install)."""
    if path is None and not DEFAULT_CONFIG_PATH.exists():
        return ScoringConfig()
    p = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    data = read_leaderboard_yaml(p)
    values = {**(data.get("penalties") or {}), **({"min_route_km": data["min_route_km"]} if "min_route_km" in data
                                                   else {})}
    return from_dict(ScoringConfig, values, where=f"{p}:penalties")


@dataclass(frozen=True)
class InfractionTable:
    """One number per Leaderboard infraction type (a count, or a rate in [1/km])."""

    collision_pedestrian: float = 0.0
    collision_vehicle: float = 0.0
    collision_layout: float = 0.0
    red_light: float = 0.0
    stop_sign: float = 0.0
    route_deviation: float = 0.0
    route_timeout: float = 0.0
    vehicle_blocked: float = 0.0

    def get(self, infraction_type: str) -> float:
        if infraction_type not in INFRACTION_TYPES:
            raise ValueError(f"unknown infraction type {infraction_type!r}")
        return getattr(self, infraction_type)

    def as_dict(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in INFRACTION_TYPES}

    @classmethod
    def from_mapping(cls, m: Mapping[str, float]) -> InfractionTable:
        unknown = set(m) - set(INFRACTION_TYPES)
        if unknown:
            raise ValueError(f"unknown infraction types {sorted(unknown)}")
        return cls(**dict(m))


assert tuple(f.name for f in fields(InfractionTable)) == INFRACTION_TYPES


def route_completion(record: RouteRecord) -> float:
    """RC [%] = 100 if ``reached_end`` else clip(100 * completed_m / length_m, 0, 100)."""
    if record.reached_end:
        return 100.0
    if record.length_m <= 0:
        return 0.0
    return min(max(100.0 * record.completed_m / record.length_m, 0.0), 100.0)


def infraction_score(record: RouteRecord, config: ScoringConfig | None = None) -> float:
    """IS = prod over infractions of their penalty  x  (1 - outside_route_lanes_pct / 100).

    Multiplied in the order the infractions were recorded, as the leaderboard walks its events.
    """
    cfg = config or ScoringConfig()
    score = 1.0
    for inf in record.infractions:
        score *= cfg.penalty(inf.type)
    if record.outside_route_lanes_pct > 0:  # OUTSIDE_ROUTE_LANES_INFRACTION fires only when > 0
        score *= 1.0 - record.outside_route_lanes_pct / 100.0
    return score


def _derived_status(record: RouteRecord) -> str:
    """'Completed' when the end was reached, else 'Failed[ - <message of the last route-ending event>]'."""
    if record.reached_end:
        return "Completed"
    failure = ""
    if any(i.type == "route_timeout" for i in record.infractions):
        failure = ROUTE_ENDING_FAILURES["route_timeout"]  # the leaderboard sets this one first
    for inf in record.infractions:
        if inf.type in ("route_deviation", "vehicle_blocked"):
            failure = ROUTE_ENDING_FAILURES[inf.type]  # later events overwrite, as in the leaderboard
    return f"Failed - {failure}" if failure else "Failed"


def score_route(record: RouteRecord, config: ScoringConfig | None = None) -> RouteRecord:
    """A copy of ``record`` with RC, IS and DS = max(RC * IS, 0) filled in (see the module docstring).

    ``status`` is kept when the runner set one ("Completed", "Failed - ...", "Crashed - ..."); a record
    still at "Started" gets the leaderboard's status: "Completed" if the end was reached, else
    "Failed - <reason>" from its route-ending infraction. A crashed route keeps the RC of what it
    completed before the crash.
    """
    rc = route_completion(record)
    is_ = infraction_score(record, config)
    status = record.status if record.status not in ("", "Started") else _derived_status(record)
    return replace(record, RC=rc, IS=is_, DS=max(rc * is_, 0.0), status=status)


@dataclass(frozen=True)
class FailedRoute:
    route_id: str
    seed: int
    status: str  # "Failed - <reason>" | "Crashed - <ExcType: msg>" | anything but "Completed"


@dataclass(frozen=True)
class SuiteScore:
    """Suite aggregates of Leaderboard 1.0 ``compute_global_statistics`` (formulas: module docstring)."""

    n_routes: int
    DS: float  # mean driving score, [0, 100]
    RC: float  # mean route completion, [%]
    IS: float  # mean infraction score, [0, 1]
    DS_std: float | None  # sample std (n - 1); None for one route ('NaN' in the leaderboard)
    RC_std: float | None
    IS_std: float | None
    per_km: InfractionTable  # [1/km] sum_r n_{r,k} / max(RC_r/100 * length_r/1000, min_route_km)
    counts: InfractionTable  # total number of each infraction type over the suite
    outside_route_lanes_per_km: float  # [1/km] same sum for the OUTSIDE_ROUTE_LANES event (0/1 per route)
    outside_route_lanes_pct: float  # [%] mean over routes of outside_route_lanes_pct
    driven_km: float  # [km] sum of RouteRecord.driven_km (odometer)
    completed_km: float  # [km] sum_r RC_r / 100 * length_r / 1000 (the leaderboard's km, no floor)
    wall_s: float  # [s] sum of per-route wall-clock time
    failed: tuple[FailedRoute, ...]  # every route whose status is not "Completed" (leaderboard 'exceptions')
    n_crashed: int  # routes whose status starts with "Crashed"
    faults: tuple[FaultSpec, ...] = ()  # the distinct sensor faults of its routes, in first-seen order
    # per component: median over routes of each route's p50 / p95 [ms] and the routes timed (learned agents)
    latency_ms: dict[str, dict[str, float]] = field(default_factory=dict)
    # seconds stopped per cause summed over the routes (idvs.eval.stops; agents with a HybridController)
    stopped_s: dict[str, float] = field(default_factory=dict)
    # scenario C over the routes: pedestrian visible -> detected -> brake onset (idvs.eval.reaction)
    scenario_c: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["per_km"] = self.per_km.as_dict()
        d["counts"] = self.counts.as_dict()
        d["failed"] = [asdict(f) for f in self.failed]
        return d

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> SuiteScore:
        d = dict(d)
        d["per_km"] = InfractionTable.from_mapping(d["per_km"])
        d["counts"] = InfractionTable.from_mapping(d["counts"])
        d["failed"] = tuple(FailedRoute(**f) for f in d.get("failed", []))
        d["faults"] = tuple(FaultSpec(**f) for f in d.get("faults", []))
        return cls(**{k: v for k, v in d.items() if k in cls.__dataclass_fields__})


def _mean_std(xs: Sequence[float]) -> tuple[float, float | None]:
    n = len(xs)
    if n == 0:
        return 0.0, None
    mean = sum(xs) / n
    if n == 1:
        return mean, None
    return mean, math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))


def score_suite(records: Sequence[RouteRecord], config: ScoringConfig | None = None) -> SuiteScore:
    """Suite aggregates from per-route records (scored here again, so unscored records are fine).

    An empty suite gives zero means, no std and zero rates (the leaderboard would divide by zero).
    """
    cfg = config or ScoringConfig()
    scored = [score_route(r, cfg) for r in records]
    ds_mean, ds_std = _mean_std([r.DS for r in scored])
    rc_mean, rc_std = _mean_std([r.RC for r in scored])
    is_mean, is_std = _mean_std([r.IS for r in scored])

    rates = dict.fromkeys(INFRACTION_TYPES, 0.0)
    counts = dict.fromkeys(INFRACTION_TYPES, 0)
    outside_rate = 0.0
    for r in scored:
        route_km = max(r.RC / 100.0 * r.length_m / 1000.0, cfg.min_route_km)
        for k in INFRACTION_TYPES:
            n_k = sum(1 for i in r.infractions if i.type == k)
            counts[k] += n_k
            rates[k] += n_k / route_km
        outside_rate += (1 if r.outside_route_lanes_pct > 0 else 0) / route_km

    n = len(scored)
    return SuiteScore(
        n_routes=n,
        DS=ds_mean,
        RC=rc_mean,
        IS=is_mean,
        DS_std=ds_std,
        RC_std=rc_std,
        IS_std=is_std,
        per_km=InfractionTable.from_mapping(rates),
        counts=InfractionTable.from_mapping(counts),
        outside_route_lanes_per_km=outside_rate,
        outside_route_lanes_pct=sum(r.outside_route_lanes_pct for r in scored) / n if n else 0.0,
        driven_km=sum(r.driven_km for r in scored),
        completed_km=sum(r.RC / 100.0 * r.length_m / 1000.0 for r in scored),
        wall_s=sum(r.wall_s for r in scored),
        failed=tuple(FailedRoute(r.route_id, r.seed, r.status) for r in scored if r.status != "Completed"),
        n_crashed=sum(1 for r in scored if r.status.startswith("Crashed")),
        faults=tuple(dict.fromkeys(f for r in scored for f in r.faults)),
        latency_ms=suite_latency(scored),
        stopped_s=suite_stopped(scored),
        scenario_c=suite_scenario_c(scored),
    )


def suite_stopped(records: Sequence[RouteRecord]) -> dict[str, float]:
    """Seconds stopped per cause, summed over the routes, in the order causes first appear."""
    out: dict[str, float] = {}
    for r in records:
        for k, v in r.stopped_s.items():
            out[k] = round(out.get(k, 0.0) + v, 2)
    return out


def suite_latency(records: Sequence[RouteRecord]) -> dict[str, dict[str, float]]:
    """Per component, the median over the timed routes of their p50 and of their p95 [ms] (percentiles of
    different routes do not pool exactly; the median over routes is robust to one slow route)."""
    comps = list(dict.fromkeys(k for r in records for k in r.latency_ms))
    out = {}
    for c in comps:
        rows = [r.latency_ms[c] for r in records if c in r.latency_ms]
        out[c] = {"p50": float(np.median([x["p50"] for x in rows])), "p95": float(np.median([x["p95"] for x in rows])),
                  "routes": len(rows)}
    return out


def suite_scenario_c(records: Sequence[RouteRecord]) -> dict[str, Any]:
    """Suite block over the routes' scenario-C rows (idvs.eval.reaction): for how many pedestrians she stepped
    out / was seen / detected / braked for, median (and max) visible -> detection and visible -> brake [s],
    median min distance [m]."""
    rows = [h for r in records for h in r.scenario_c]

    def med(key: str) -> float | None:
        xs = [r[key] for r in rows if r.get(key) is not None]
        return round(float(np.median(xs)), 3) if xs else None

    def top(key: str) -> float | None:
        xs = [r[key] for r in rows if r.get(key) is not None]
        return round(float(np.max(xs)), 3) if xs else None

    return {"n": len(rows), "triggered": sum(r.get("t_trigger_s") is not None for r in rows),
            "visible": sum(r.get("t_visible_s") is not None for r in rows),
            "detected": sum(r.get("t_detected_s") is not None for r in rows),
            "braked": sum(r.get("t_brake_s") is not None for r in rows),
            "braking_at_visible": sum(bool(r.get("braking_at_visible")) for r in rows),
            "detection_s_median": med("detection_s"), "reaction_s_median": med("reaction_s"),
            "reaction_s_max": top("reaction_s"), "min_dist_m_median": med("min_dist_m")}

"""What one route run produces: the typed record the scorer, the results file and the table read."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from idvs.sensors.faults import FaultSpec

# Leaderboard 1.0 infraction type names, as written to results.json.
INFRACTION_TYPES = (
    "collision_pedestrian",
    "collision_vehicle",
    "collision_layout",
    "red_light",
    "stop_sign",
    "route_deviation",
    "route_timeout",
    "vehicle_blocked",
)


@dataclass(frozen=True)
class Infraction:
    type: str  # one of INFRACTION_TYPES
    t: float  # [s] simulation time
    x: float  # [m] world frame
    y: float  # [m]
    # the flight recorder's trace of the seconds before it (idvs.eval.flight: {"fields", "rows"}); empty in
    # records written before it existed and for monitors run without a recorder
    context: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.type not in INFRACTION_TYPES:
            raise ValueError(f"unknown infraction type {self.type!r}; expected one of {INFRACTION_TYPES}")


@dataclass
class RouteRecord:
    """Everything measured on one route. RC/IS/DS are filled by idvs.eval.scoring.score_route."""

    route_id: str
    seed: int
    length_m: float
    completed_m: float = 0.0
    driven_km: float = 0.0
    outside_route_lanes_pct: float = 0.0
    offroad_m: float = 0.0
    infractions: list[Infraction] = field(default_factory=list)
    reached_end: bool = False
    status: str = "Started"  # "Completed" | "Failed - <reason>" | "Crashed - <exception>"
    RC: float = 0.0
    IS: float = 1.0
    DS: float = 0.0
    wall_s: float = 0.0
    sim_steps: int = 0
    sim_s: float = 0.0
    agent: str = ""
    suite: str = ""
    faults: list[FaultSpec] = field(default_factory=list)  # the sensor faults the route ran with
    # the status of every crashed attempt of this route in its results directory, oldest first (this one
    # included if it crashed); a resumed run retries a crashed route until it crashed the same way
    # ``EvaluatorConfig.max_identical_crashes`` times in a row
    crash_history: list[str] = field(default_factory=list)
    # an agent's wall ms per component over the route's steps (agents with ``latency_summary()``, the learned
    # ones): component -> {"p50", "p95", "n"}; empty for agents that do not time themselves
    latency_ms: dict[str, dict[str, float]] = field(default_factory=dict)
    # seconds below the stop speed per cause (idvs.eval.stops: obstacle_true / obstacle_false / red_light /
    # stop_sign / waypoints / starting); empty for agents without a HybridController debug
    stopped_s: dict[str, float] = field(default_factory=dict)
    # per scenario-C pedestrian: trigger / visible / detected / brake times and distances (idvs.eval.reaction)
    scenario_c: list[dict] = field(default_factory=list)
    # per scenario A / B / C of the route: its measures, key moments and timeline (idvs.eval.casestudy)
    scenarios: list[dict] = field(default_factory=list)
    # the traffic rules' crossover events -- lamp releases, other crossovers, lamp aborts -- with the true light
    # state at each (idvs.eval.crossings); empty for agents without a HybridController debug and in older records
    crossovers: list[dict] = field(default_factory=list)
    # every stop of >= 30 s: start, duration, causes and the ground-truth object standing first on the planned
    # path at its start and end (idvs.eval.stops ``stand_offs``); empty without a HybridController debug and in
    # records made before session 36
    stand_offs: list[dict] = field(default_factory=list)

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> RouteRecord:
        d = dict(d)
        d["infractions"] = [Infraction(**i) for i in d.get("infractions", [])]
        d["faults"] = [FaultSpec(**f) for f in d.get("faults", [])]
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in d.items() if k in known})

"""World configuration dataclasses (defaults in configs/town/default.yaml)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from idvs.configio import CONFIG_DIR, ConfigError, load, require

DT = 0.05  # [s] 20 Hz simulation and control, the paper's control loop (§3.7: 1000 steps = 50 s)


@dataclass(frozen=True)
class SignalConfig:
    green_s: float = 14.0  # [s]
    yellow_s: float = 3.0  # [s]
    all_red_s: float = 1.5  # [s]
    ped_clearance_s: float = 9.0  # [s] no new crossing starts this long before the walk phase ends


@dataclass(frozen=True)
class TunnelConfig:
    a: tuple[int, int]  # grid node at one end of the tunnelled edge
    b: tuple[int, int]  # grid node at the other end
    start_frac: float = 0.2  # tunnel covers [start_frac, end_frac] of the edge between stop lines
    end_frac: float = 0.85
    height_m: float = 5.0


@dataclass(frozen=True)
class TownConfig:
    """A grid town: nx x ny grid nodes spaced `spacing_m` apart.

    Corner nodes become curved roads, perimeter nodes T-junctions, interior nodes 4-way junctions
    (one of them a roundabout). Row `arterial_row` is a multi-lane arterial.
    """

    seed: int = 5  # layout randomness (parked cars, buildings, signal offsets)
    nx: int = 5
    ny: int = 4
    spacing_m: float = 160.0
    lane_width_m: float = 3.5
    parking_width_m: float = 2.5
    sidewalk_width_m: float = 3.0
    crosswalk_width_m: float = 4.0
    arterial_row: int = 1
    arterial_lanes: int = 2  # lanes per direction on the arterial
    corner_radius_m: float = 30.0  # curved perimeter corners
    roundabout: tuple[int, int] = (2, 2)
    roundabout_radius_m: float = 16.0  # ring lane centre radius
    stop_nodes: list[tuple[int, int]] = field(default_factory=lambda: [(0, 2), (4, 2), (1, 3), (3, 0)])
    tunnels: list[TunnelConfig] = field(default_factory=list)
    town_speed_mps: float = 8.3  # 30 km/h
    arterial_speed_mps: float = 11.1  # 40 km/h
    parked_prob: float = 0.35  # probability that a kerbside parking slot holds a car
    parking_slot_m: float = 7.0
    signal: SignalConfig = field(default_factory=SignalConfig)

    def __post_init__(self) -> None:
        check_town_config(self)


def check_town_config(town: TownConfig) -> None:
    """The invariants ``build_town`` assumes of a TownConfig; ConfigError naming the field."""
    def need(ok: bool, field: str, rule: str) -> None:
        if not ok:
            raise ConfigError(f"town.{field}: {rule}, got {getattr(town, field, '?')!r}")

    def inside(node: tuple[int, int] | list[int]) -> bool:
        return len(node) == 2 and 0 <= node[0] < town.nx and 0 <= node[1] < town.ny

    need(town.nx >= 2, "nx", "must be >= 2 (grid nodes)")
    need(town.ny >= 2, "ny", "must be >= 2 (grid nodes)")
    need(town.seed >= 0, "seed", "must be >= 0")
    for f in ("spacing_m", "lane_width_m", "corner_radius_m", "roundabout_radius_m", "parking_slot_m",
              "town_speed_mps", "arterial_speed_mps"):
        need(getattr(town, f) > 0, f, "must be > 0")
    for f in ("parking_width_m", "sidewalk_width_m", "crosswalk_width_m"):
        need(getattr(town, f) >= 0, f, "must be >= 0")
    need(0.0 <= town.parked_prob <= 1.0, "parked_prob", "must be in [0, 1]")
    need(0 <= town.arterial_row < town.ny, "arterial_row", f"must be a grid row in [0, {town.ny - 1}]")
    need(town.arterial_lanes >= 1, "arterial_lanes", "must be >= 1")
    need(inside(town.roundabout), "roundabout", f"must be a grid node inside {town.nx} x {town.ny}")
    need(all(inside(n) for n in town.stop_nodes), "stop_nodes", f"must be grid nodes inside {town.nx} x {town.ny}")
    for k, t in enumerate(town.tunnels):
        ok = inside(t.a) and inside(t.b) and abs(t.a[0] - t.b[0]) + abs(t.a[1] - t.b[1]) == 1
        if not ok:
            raise ConfigError(f"town.tunnels[{k}]: a {t.a} and b {t.b} must be neighbouring grid nodes")
        if not (0.0 <= t.start_frac < t.end_frac <= 1.0 and t.height_m > 0):
            raise ConfigError(f"town.tunnels[{k}]: need 0 <= start_frac < end_frac <= 1 and height_m > 0")
    s = town.signal
    if not (s.green_s > 0 and s.yellow_s > 0 and s.all_red_s >= 0 and s.ped_clearance_s >= 0):
        raise ConfigError("town.signal: need green_s, yellow_s > 0 and all_red_s, ped_clearance_s >= 0")


@dataclass(frozen=True)
class JunctionRules:
    """Constants of the one junction rule set (idvs.sim.junction_rules), carried by each kind of driver.

    The background traffic (``traffic.rules``, configs/town/default.yaml) and the expert
    (configs/control/expert.yaml) obey the same rules with their own values: each measures distances its
    own way (an NPC from its centre, the expert from its front bumper less a margin), and the expert
    leaves larger gaps. All values "ours" (tuned on the town suites; no paper number applies).
    """

    lookahead_m: float  # [m] junction rules apply within this distance (centre to stop line)
    comfort_dec: float  # [m/s2] a yellow is run when stopping needs more than this
    yellow_margin_m: float  # [m] ... or when the room to stop is below v^2 / (2 comfort_dec) + this
    left_gap_base_m: float  # [m] an unprotected left waits while oncoming traffic is closer than
    left_gap_per_mps: float  # [s]   base + per_mps * v
    priority_base_m: float  # [m] a stop-sign stem waits while through traffic is closer than
    priority_per_mps: float  # [s]   base + per_mps * v
    full_stop_m: float  # [m] the stop at a stop sign counts within this distance of the line
    full_stop_speed: float  # [m/s] ... below this speed
    ring_check_m: float = 20.0  # [m] a roundabout entry yields to the ring within this distance
    conflict_check_m: float = 15.0  # [m] a conflicting connector in use blocks entry within this distance
    courtesy_s: float = 0.0  # [s] > 0: through traffic lets in a stop-sign car that waited this long; 0 off
    through_left_yields: bool = False  # a left turn off a stop junction's through road yields to oncoming

    def __post_init__(self) -> None:
        require(self.lookahead_m > 0 and self.comfort_dec > 0, "junction rules: need lookahead_m, comfort_dec > 0")
        require(self.left_gap_base_m >= 0 and self.left_gap_per_mps >= 0 and self.priority_base_m >= 0
                and self.priority_per_mps >= 0, "junction rules: gap constants must be >= 0")
        require(self.full_stop_speed > 0 and self.courtesy_s >= 0,
                "junction rules: need full_stop_speed > 0, courtesy_s >= 0")


NPC_RULES = JunctionRules(lookahead_m=60.0, comfort_dec=5.0, yellow_margin_m=2.0, left_gap_base_m=12.0,
                          left_gap_per_mps=4.5, priority_base_m=10.0, priority_per_mps=4.0, full_stop_m=1.6,
                          full_stop_speed=0.2, courtesy_s=6.0, through_left_yields=True)


@dataclass(frozen=True)
class NPCBehaviour:
    """Background-vehicle behaviour constants (idvs.sim.traffic); all "ours" unless marked."""

    gap_vehicle_m: float = 3.0  # bumper gap at standstill behind a vehicle (highway-env: 5 m; tighter queues)
    gap_stopline_m: float = 0.6  # front bumper to stop line
    gap_ped_m: float = 3.0  # front bumper to a pedestrian
    lookahead_m: float = 60.0  # leader search along the NPC's lanes
    corridor_m: float = 25.0  # path-corridor check length for pedestrians / the ego
    ego_disc_r_m: float = 1.1  # radius of each disc standing for the ego's body in an NPC's corridor check
    ego_disc_at: tuple[float, ...] = (-1.0, 0.0, 1.0)  # disc centres, units of (half length - radius)
    merge_lat_m: float = 4.5  # an ego signalling into the lane is let in from at most this far beside it
    merge_max_v: float = 1.0  # [m/s] ... only while it waits (slower than this)
    merge_max_dh_deg: float = 35.0  # [deg] ... heading within this of the lane
    merge_range_m: float = 20.0  # ... and this far ahead of the NPC at most
    left_courtesy_line_m: float = 8.0  # an oncoming car standing this close to its line for courtesy_s goes first
    standing_v: float = 1.0  # [m/s] at a stop-sign junction, slower than this counts as standing (creeping)
    spawn_spacing_m: float = 9.0  # minimum centre distance between a new NPC and any other vehicle

    def __post_init__(self) -> None:
        require(min(self.gap_vehicle_m, self.gap_stopline_m, self.gap_ped_m) >= 0, "npc: gaps must be >= 0")
        require(self.lookahead_m > 0 and self.corridor_m > 0 and self.ego_disc_r_m > 0,
                "npc: lookahead_m, corridor_m, ego_disc_r_m must be > 0")


@dataclass(frozen=True)
class TrafficConfig:
    """Background traffic kept in a bubble around the ego (hybrid-physics style, like CARLA's TM)."""

    n_vehicles: int = 64
    n_pedestrians: int = 26
    spawn_radius_m: float = 120.0
    despawn_radius_m: float = 130.0
    min_spawn_dist_m: float = 35.0  # never spawn closer than this to the ego
    ped_speed_mps: tuple[float, float] = (1.0, 1.6)
    cross_prob: float = 0.5  # probability a pedestrian crosses at a corner
    stuck_despawn_s: float = 35.0  # an NPC standing still this long (and > 30 m from the ego) is removed
    speed_factor: tuple[float, float] = (0.8, 1.05)
    behaviour: NPCBehaviour = field(default_factory=NPCBehaviour)
    rules: JunctionRules = NPC_RULES

    def __post_init__(self) -> None:
        require(self.n_vehicles >= 0 and self.n_pedestrians >= 0, "traffic: n_vehicles and n_pedestrians must be >= 0")


@dataclass(frozen=True)
class WorldConfig:
    town: TownConfig = field(default_factory=TownConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)


def load_world_config(path: str | Path | None = None) -> WorldConfig:
    return load(WorldConfig, path or CONFIG_DIR / "town" / "default.yaml")

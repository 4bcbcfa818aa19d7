"""World configuration dataclasses (defaults in configs/town/default.yaml)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from idvs.configio import CONFIG_DIR, load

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


@dataclass(frozen=True)
class WorldConfig:
    town: TownConfig = field(default_factory=TownConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)


def load_world_config(path: str | Path | None = None) -> WorldConfig:
    return load(WorldConfig, path or CONFIG_DIR / "town" / "default.yaml")

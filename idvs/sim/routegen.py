"""Route suites: recipes in configs/routes/*.yaml, generated deterministically from seeds.

A recipe says how long routes are, which scenarios each must contain, how many signalised junctions
they pass, whether they go through a tunnel, and which lighting presets to cycle. `generate_route(seed)`
draws a junction-level random walk with `np.random.default_rng(seed)` until the dense route satisfies
the recipe, then places the scenarios on it. The same recipe and seed always give the same route.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, from_dict, named_config, read_yaml
from idvs.sim.geometry import DIRS
from idvs.sim.lanemap import LaneMap
from idvs.sim.routes import (
    LIGHTING_PRESETS,
    SCENARIO_KINDS,
    LightingSegment,
    Route,
    RouteError,
    RouteSpec,
    ScenarioSpec,
    interpolate_route,
)
from idvs.sim.town import Town
from idvs.sim.types import RoadOption

ROUTES_DIR = CONFIG_DIR / "routes"
MAX_TRIES = 4000


@dataclass(frozen=True)
class Recipe:
    length_m: tuple[float, float] = (1000.0, 1600.0)
    min_signalised: int = 4
    scenarios: list[str] = field(default_factory=lambda: ["A", "B", "C"])  # every route has these
    scenario_cycle: list[str] = field(default_factory=list)  # or: route k has scenario_cycle[k % n]
    require_tunnel: bool = False
    lighting: list[str] = field(default_factory=lambda: ["noon"])  # cycled over routes
    start_margin_m: float = 60.0  # no scenario closer than this to the route start


@dataclass(frozen=True)
class SuiteFile:
    suite: str
    recipe: Recipe = field(default_factory=Recipe)
    seeds: list[int] = field(default_factory=list)
    lighting_override: list[str] = field(default_factory=list)  # adverse: same routes, other lighting
    exclude_suites: list[str] = field(default_factory=list)  # train: never coincide with these
    base_suite: str = ""  # adverse: take recipe and seeds from this suite
    routes: list[dict] = field(default_factory=list)  # explicit hand-written routes


def suite_path(name: str) -> Path:
    return named_config(name, ROUTES_DIR, "suite")


def load_suite_file(name: str) -> tuple[SuiteFile, Path]:
    path = suite_path(name)
    data = read_yaml(path)
    sf = from_dict(SuiteFile, data, where=str(path))
    for k in sf.recipe.scenarios + sf.recipe.scenario_cycle:
        if k not in SCENARIO_KINDS:
            raise ConfigError(f"{path}: recipe.scenarios: unknown scenario {k!r}; known {SCENARIO_KINDS}")
    for k in sf.recipe.lighting + sf.lighting_override:
        if k not in LIGHTING_PRESETS:
            raise ConfigError(f"{path}: lighting preset {k!r} not in {LIGHTING_PRESETS}")
    return sf, path


def _explicit_spec(d: dict, k: int, suite: str, where: str) -> RouteSpec:
    if not isinstance(d, dict):
        raise RouteError(f"{where}: routes[{k}] must be a mapping")
    unknown = set(d) - {"route_id", "seed", "keypoints", "scenarios", "lighting"}
    if unknown:
        raise RouteError(f"{where}: routes[{k}] unknown field(s) {sorted(unknown)}")
    for f in ("route_id", "keypoints"):
        if f not in d:
            raise RouteError(f"{where}: routes[{k}] missing field '{f}'")
    try:
        kps = tuple((float(p[0]), float(p[1])) for p in d["keypoints"])
        if any(len(p) != 2 for p in d["keypoints"]):
            raise ValueError
    except (TypeError, ValueError, IndexError):
        raise RouteError(f"{where}: routes[{k}].keypoints must be a list of [x, y] pairs") from None
    try:
        sc = tuple(ScenarioSpec(s["kind"], (float(s["at"][0]), float(s["at"][1]))) for s in d.get("scenarios", []))
        lt = tuple(LightingSegment(float(s.get("from_m", 0.0)), s["preset"])
                   for s in d.get("lighting", [{"from_m": 0.0, "preset": "noon"}]))
    except (TypeError, KeyError, IndexError, ValueError) as e:
        raise RouteError(f"{where}: routes[{k}] malformed scenarios/lighting ({e!r})") from None
    return RouteSpec(str(d["route_id"]), int(d.get("seed", 0)), kps, sc, lt, suite)


def load_suite(town: Town, lanemap: LaneMap, name: str, seeds: list[int] | None = None) -> list[RouteSpec]:
    """The route specs of a suite (validated: every route interpolates onto the road network)."""
    sf, path = load_suite_file(name)
    recipe_sf = sf
    if sf.base_suite:
        recipe_sf, _ = load_suite_file(sf.base_suite)
    seeds = list(seeds) if seeds is not None else list(sf.seeds or recipe_sf.seeds)
    exclude = set()
    for other in sf.exclude_suites:
        osf, _ = load_suite_file(other)
        base = load_suite_file(osf.base_suite)[0] if osf.base_suite else osf
        for s in base.seeds:
            exclude.add(route_signature(town, lanemap, generate_spec(town, lanemap, base.recipe, s, 0, other)))
    specs = []
    for k, seed in enumerate(seeds):
        spec = generate_spec(town, lanemap, recipe_sf.recipe, seed, k, sf.suite, exclude=exclude)
        if sf.lighting_override:
            preset = sf.lighting_override[k % len(sf.lighting_override)]
            spec = RouteSpec(spec.route_id, spec.seed, spec.keypoints, spec.scenarios,
                             (LightingSegment(0.0, preset),), sf.suite)
        specs.append(spec)
    for k, d in enumerate(sf.routes):
        spec = _explicit_spec(d, k, sf.suite, str(path))
        interpolate_route(town, lanemap, spec, where=str(path))  # validate now: fail before any run
        specs.append(spec)
    return specs


def route_signature(town: Town, lanemap: LaneMap, spec: RouteSpec) -> tuple[int, ...]:
    r = interpolate_route(town, lanemap, spec)
    return tuple(p.lane for p in r.pieces)


# ------------------------------------------------------------------------------------------ generation
def generate_spec(town: Town, lanemap: LaneMap, recipe: Recipe, seed: int, index: int, suite: str,
                  exclude: set | None = None) -> RouteSpec:
    rng = np.random.default_rng(seed)
    wanted = list(recipe.scenarios) or ([recipe.scenario_cycle[index % len(recipe.scenario_cycle)]]
                                        if recipe.scenario_cycle else [])
    lighting = (LightingSegment(0.0, recipe.lighting[index % len(recipe.lighting)]),)
    for _ in range(MAX_TRIES):
        kps = _random_walk(town, rng, recipe.length_m)
        if kps is None:
            continue
        spec = RouteSpec(f"{suite}_{index:02d}_s{seed}", seed, kps, (), lighting, suite)
        try:
            route = interpolate_route(town, lanemap, spec)
        except RouteError:
            continue
        if not recipe.length_m[0] <= route.length <= recipe.length_m[1]:
            continue
        if sum(j.kind == "signal" for j in route.junctions) < recipe.min_signalised:
            continue
        if recipe.require_tunnel and not route.tunnels:
            continue
        if exclude and tuple(p.lane for p in route.pieces) in exclude:
            continue
        scen = place_scenarios(town, route, wanted, rng, recipe.start_margin_m)
        if scen is None:
            continue
        return RouteSpec(spec.route_id, seed, kps, tuple(scen), lighting, suite)
    raise RouteError(f"suite '{suite}': no route satisfies the recipe for seed {seed} after {MAX_TRIES} tries")


def _random_walk(town: Town, rng: np.random.Generator, length_m: tuple[float, float]):
    """Junction-level random walk; keypoints at the middle of each edge lane driven."""
    target = rng.uniform(*length_m)
    e = town.edges[int(rng.integers(len(town.edges)))]
    fwd = bool(rng.integers(2))
    g_prev, g = (e.a, e.b) if fwd else (e.b, e.a)
    lanes = e.fwd if fwd else e.bwd
    kps = [tuple(town.lanes[lanes[0]].point_at(0.3 * town.lanes[lanes[0]].length))]
    total = 0.7 * town.lanes[lanes[0]].length
    visited = {(g_prev, g)}
    while total < target:
        jn = town.junctions[town.node_junction[g]]
        eid = _edge_between(town, g_prev, g)
        d_in = next(d for d, a in jn.arms.items() if a.edge == eid)
        options = [d for d in jn.arms if d != d_in]
        weights = []
        for d in options:
            a, b = -DIRS[d_in], DIRS[d]
            cross = float(a[0] * b[1] - a[1] * b[0])
            weights.append(0.45 if abs(cross) < 0.5 else (0.3 if cross > 0 else 0.25))
        weights = np.array(weights) / np.sum(weights)
        d_out = options[int(rng.choice(len(options), p=weights))]
        ed = town.edges[jn.arms[d_out].edge]
        g_next = ed.b if ed.a == g else ed.a
        if (g, g_next) in visited:
            return None
        visited.add((g, g_next))
        lanes = ed.fwd if ed.a == g else ed.bwd
        k = int(rng.integers(len(lanes)))
        ln = town.lanes[lanes[k]]
        total += ln.length + 20.0
        frac = 0.5 if total < target else float(np.clip(0.5 - (total - target) / ln.length, 0.25, 0.75))
        kps.append(tuple(ln.point_at(frac * ln.length)))
        g_prev, g = g, g_next
    return tuple((float(x), float(y)) for x, y in kps)


def _edge_between(town: Town, a, b) -> int:
    for e in town.edges:
        if {e.a, e.b} == {a, b}:
            return e.id
    return -1


def place_scenarios(town: Town, route: Route, kinds: list[str], rng: np.random.Generator,
                    margin: float) -> list[ScenarioSpec] | None:
    """Positions for scenarios A/B/C on this route, or None if the route cannot host them all."""
    out: list[ScenarioSpec] = []
    used_s: list[float] = []

    def free(s: float, gap: float = 70.0) -> bool:
        return s > margin and all(abs(s - u) > gap for u in used_s) and s < route.length - 40.0

    for kind in kinds:
        if kind == "A":
            cands = [j for j in route.junctions if j.kind == "signal" and j.turn == RoadOption.LEFT
                     and ((j.arm_in + 2) % 4) in town.junctions[j.junction].arms and free(j.s_entry)]
            if not cands:
                return None
            j = cands[int(rng.integers(len(cands)))]
            c = town.junctions[j.junction].center
            out.append(ScenarioSpec("A", (float(c[0]), float(c[1]))))
            used_s.append(j.s_entry)
        else:
            spots = []
            for p in route.pieces:
                L = town.lanes[p.lane]
                if L.kind != "road" or L.edge < 0:
                    continue
                e = town.edges[L.edge]
                if e.n_lanes != 1 or not e.parking or e.tunnel is not None:
                    continue
                lo, hi = max(p.s0, 45.0), min(p.s1, L.length - 55.0)
                for s in np.arange(lo, hi, 5.0):
                    rs = p.route_s0 + s - p.s0
                    if free(rs):
                        spots.append((L.idx, float(s), rs))
            if not spots:
                return None
            lane, s, rs = spots[int(rng.integers(len(spots)))]
            L = town.lanes[lane]
            p = L.point_at(s)
            if kind == "C":  # the truck stands in the kerbside parking strip on the ego's right
                h = float(np.interp(s, L.s, L.heading))
                rn = np.array([np.sin(h), -np.cos(h)])
                p = p + rn * (L.width / 2 + town.cfg.parking_width_m / 2)
            out.append(ScenarioSpec(kind, (float(p[0]), float(p[1]))))
            used_s.append(rs)
    return out

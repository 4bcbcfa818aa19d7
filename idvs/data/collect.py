"""What data collection saves: its config, the episode list, the frame buffer and the manifest entries.

The driving (expert, noise injection, worker processes) lives in ``idvs.eval.collect_runner`` beside the
evaluator's route runner; this module imports neither ``idvs.control`` nor ``idvs.eval``.

One *episode* = one training route under one lighting preset and one traffic seed: route k's episode e
gets ``lighting_cycle[(k E + e) % len]`` (E = ``episodes_per_route``; ``dataclasses.replace(spec,
lighting=...)``) and the traffic seed ``spec.seed * traffic_seed_stride + e`` (``replace(spec, seed=...)``;
the seed only drives traffic and pedestrians once the route's keypoints and scenarios are fixed). The
collection config's ``lighting_cycle`` is the only place an episode's lighting is defined: a collection
recipe suite may not set lighting of its own (``load_recipe_routes`` refuses ``recipe.lighting``,
``lighting_override`` and per-route ``lighting``). Only recipe suites (a suite file with
``exclude_suites``, whose routes never coincide lane by lane with an evaluation route) are accepted.

A frame is saved every ``save_every`` steps (default 2 = 10 Hz): what a model sees of the step
(``idvs.data.features.frame_features``, the one preprocessing shared with the agents: the rig's views, the
LiDAR BEV as uint8 counts, each DVS camera's raw events over the event window and their (OFF, ON) polarity
histogram), measurements and labels (``idvs.data.shards.shard_schema``); ``FrameBuffer`` writes a shard
part every ``frames_per_part`` frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, load, read_yaml, require, to_dict
from idvs.data import shards as sh
from idvs.data.features import FrameFeatures
from idvs.data.labels import Labels
from idvs.sensors.provenance import git_commit, resolved_sensor_configs, sensor_hash
from idvs.sensors.rig import DVS, RGB, RigConfig
from idvs.sim.config import DT
from idvs.sim.routes import LIGHTING_PRESETS, LightingSegment, RouteSpec
from idvs.sim.types import Control

EVAL_SUITES = ("town_long", "town_short", "adverse")
DAGGER_TAG = "__dagger-"  # episode id suffix (+ the driver's name) of an episode a learned agent drove
COLLECT_YAML = CONFIG_DIR / "data" / "collect.yaml"


@dataclass(frozen=True)
class NoiseConfig:
    enabled: bool = True
    interval_s: tuple[float, float] = (6.0, 14.0)  # [s] gap between two disturbances, uniform
    duration_s: float = 1.0  # [s] one disturbance
    steer_min: float = 0.15  # |a|, peak steer offset (Control.steer units, [-1, 1])
    steer_max: float = 0.35
    min_speed: float = 2.0  # [m/s] a disturbance only starts above this speed


@dataclass(frozen=True)
class DriverConfig:
    """Who drives while the expert labels (DAgger, Ross et al. 2011): ``agent: expert`` is plain expert
    collection. Any other registered agent drives in segments of ``segment_s``; each segment the expert drives
    instead with probability ``expert_share`` (DAgger's beta), so a stalled learner is carried on and its later
    states are still its own. Every frame's labels are the expert's, computed from the state the driver
    reached; ``control_expert`` / ``control_executed`` tell the two apart (the manifest counts
    ``agent_frames``)."""

    agent: str = "expert"
    checkpoint: str | None = None  # the driver's --checkpoint (None: its shipped one)
    agent_config: str | None = None  # the driver's --agent-config
    expert_share: float = 0.3  # beta: probability that a segment is driven by the expert
    segment_s: float = 3.0  # [s]

    def __post_init__(self) -> None:
        require(0.0 <= self.expert_share <= 1.0, f"driver.expert_share must be in [0, 1], got {self.expert_share}")
        require(self.segment_s > 0, f"driver.segment_s must be > 0, got {self.segment_s}")

    @property
    def dagger(self) -> bool:
        return self.agent != "expert"


@dataclass(frozen=True)
class CollectConfig:
    recipe: str = "train"  # route suite (a collection recipe, never an evaluation suite)
    rig: str = "tiny"
    save_every: int = 2  # [steps] 20 Hz / 2 = 10 Hz
    event_window_steps: int = 2  # [steps] DVS events of the last 2 steps (0.1 s) per frame (features.py)
    frames_per_part: int = 500  # a route episode longer than this is split into several shard parts
    max_frames_per_route: int = 3000  # stop an episode after this many saved frames (status "frame cap")
    episodes_per_route: int = 1
    lighting_cycle: tuple[str, ...] = ("noon", "dusk", "night", "glare")  # the episodes' lighting (module doc)
    traffic_seed_stride: int = 1000
    compress: bool = False  # deflate shard arrays (smaller; the Dataset then cannot memory-map them)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    driver: DriverConfig = field(default_factory=DriverConfig)

    def __post_init__(self) -> None:
        require(self.save_every >= 1 and self.frames_per_part >= 1 and self.max_frames_per_route >= 1
                and self.event_window_steps >= 1,
                "collect: need save_every, event_window_steps, frames_per_part and max_frames_per_route >= 1")
        require(self.episodes_per_route >= 1, "collect: need episodes_per_route >= 1")
        bad = [p for p in self.lighting_cycle if p not in LIGHTING_PRESETS]
        require(not bad and bool(self.lighting_cycle),
                f"lighting_cycle: {bad or 'empty'}; presets are {LIGHTING_PRESETS}")


def load_collect_config(path: str | Path | None = None) -> CollectConfig:
    return load(CollectConfig, path or COLLECT_YAML, section="collect")


@dataclass(frozen=True)
class Episode:
    """One route under one lighting preset and traffic seed (picklable: sent to a worker)."""

    episode_id: str
    spec: RouteSpec
    preset: str
    traffic_seed: int
    route_seed: int


@dataclass(frozen=True)
class EpisodeResult:
    episode_id: str
    status: str  # monitor end reason | "frame cap" | "truncated" (the --frames budget ran out)
    shards: list[sh.ShardInfo]
    frames: int
    steps: int
    noise_frames: int
    wall_s: float  # [s]
    agent_frames: int = 0  # frames whose executed control was the learned driver's (DAgger)


@dataclass(frozen=True)
class EpisodeFailure:
    """An episode that raised or whose worker died: nothing of it is listed in the manifest's episodes."""

    episode_id: str
    status: str  # "Crashed - <ExcType>: <message>" (idvs.eval.evaluator.crash_status)
    wall_s: float  # [s]


def make_episodes(specs: list[RouteSpec], cfg: CollectConfig) -> list[Episode]:
    out = []
    E = cfg.episodes_per_route
    for k, spec in enumerate(specs):
        for e in range(E):
            preset = cfg.lighting_cycle[(k * E + e) % len(cfg.lighting_cycle)]
            ts = spec.seed * cfg.traffic_seed_stride + e
            ep_spec = replace(spec, lighting=(LightingSegment(0.0, preset),), seed=ts)
            tag = f"{DAGGER_TAG}{cfg.driver.agent}" if cfg.driver.dagger else ""  # never the id of an expert episode
            out.append(Episode(f"{spec.route_id}__{preset}__t{ts}{tag}", ep_spec, preset, ts, spec.seed))
    return out


def _check_recipe_has_no_lighting(data: Any, path: Path) -> None:
    """An episode's lighting comes from collect.lighting_cycle only; a recipe's own lighting would be ignored."""
    if not isinstance(data, dict):
        return
    recipe = data.get("recipe")
    routes = data.get("routes")
    where = [k for k, hit in (("recipe.lighting", isinstance(recipe, dict) and "lighting" in recipe),
                              ("lighting_override", "lighting_override" in data),
                              ("routes[].lighting", isinstance(routes, list) and any(
                                  isinstance(r, dict) and "lighting" in r for r in routes))) if hit]
    if where:
        raise ConfigError(f"{path}: {', '.join(where)}: a collection recipe sets no lighting; each episode's "
                          f"lighting is collect.lighting_cycle in {COLLECT_YAML} (episode e of route k gets "
                          "lighting_cycle[(k E + e) % len])")


def load_recipe_routes(recipe: str, seeds: list[int] | None = None, world_config: str | None = None) -> list[RouteSpec]:
    """The routes of a collection recipe; evaluation suites, and recipes that set lighting, are refused."""
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite, load_suite_file
    from idvs.sim.town import build_town
    from idvs.sim.world import lanemap_for

    sf, path = load_suite_file(recipe)
    if sf.suite in EVAL_SUITES or not sf.exclude_suites:
        raise ConfigError(f"{path}: suite '{sf.suite}' is not a collection recipe (it needs exclude_suites, and "
                          f"evaluation suites {EVAL_SUITES} are never collected on)")
    _check_recipe_has_no_lighting(read_yaml(path), path)
    town = build_town(load_world_config(world_config).town)
    return load_suite(town, lanemap_for(town), recipe, seeds)


# ------------------------------------------------------------------------------------------ one frame
@dataclass(frozen=True)
class FrameLabels:
    """The expert's output saved with one frame (clean, computed from the disturbed state)."""

    labels: Labels
    command: int  # RoadOption of the route planner's target
    target_point: np.ndarray  # (2,) [m] the route planner's target in the ego frame from GNSS + compass


class FrameBuffer:
    """Accumulates frames of one episode, writes a shard part every `frames_per_part` frames."""

    def __init__(self, root: Path, episode: Episode, rig: RigConfig, cfg: CollectConfig) -> None:
        self.root, self.ep, self.rig, self.cfg = root, episode, rig, cfg
        self.schema = sh.shard_schema(rig)
        self.rgb = sh.camera_roles(rig, RGB)
        self.dvs = sh.camera_roles(rig, DVS)
        self.rows: dict[str, list] = {k: [] for k in self.schema if self.schema[k].kind == "frame"}
        self.events: dict[str, list[np.ndarray]] = {r: [] for r in self.dvs}
        self.shards: list[sh.ShardInfo] = []

    def __len__(self) -> int:
        return len(self.rows["t"])

    def add(self, data: dict[str, tuple[int, Any]], feats: FrameFeatures, expert: FrameLabels, control: Control,
            executed: Control, noise: bool, t: float, step: int, lighting: str) -> None:
        """One saved frame: `data` the sensor readings of this step, `feats` what a model sees of them
        (`idvs.data.features.frame_features`, the DVS over the event window), `t` [s] and `step` the world's,
        `lighting` the preset name."""
        r = self.rows
        for key, a in feats.arrays().items():
            r[key].append(a)
        for role in self.dvs:
            self.events[role].append(feats.events[role])
        gps = np.asarray(data["gps"][1], np.float64)
        compass = float(data["imu"][1][6])
        lab = expert.labels
        r["speed"].append(data["speed"][1])
        r["command"].append(expert.command)
        r["target_point"].append(expert.target_point)
        r["gps"].append(gps)
        r["compass"].append(compass)
        r["lighting"].append(sh.LIGHTING_NAMES.index(lighting))
        r["t"].append(t)
        r["step"].append(step)
        r["control_expert"].append((control.steer, control.throttle, control.brake))
        r["control_executed"].append((executed.steer, executed.throttle, executed.brake))
        r["noise_active"].append(noise)
        r["waypoints"].append(lab.waypoints)
        r["traffic_light"].append(lab.traffic_light)
        r["stop_sign"].append(lab.stop_sign)
        r["junction"].append(lab.junction)
        r["density"].append(lab.density)
        r["light_ahead"].append(lab.light_ahead)
        r["light_dist"].append(lab.light_dist_m)
        if len(self) >= self.cfg.frames_per_part:
            self.flush()

    def flush(self) -> None:
        n = len(self)
        if n == 0:
            return
        arrays: dict[str, np.ndarray] = {}
        for k, spec in self.schema.items():
            if spec.kind == "frame":
                arrays[k] = np.asarray(self.rows[k], dtype=spec.dtype).reshape(n, *spec.shape)
        for role, evs in self.events.items():
            arrays[f"events_{role}"] = np.concatenate(evs).astype(sh.EVENT_DTYPE)
            arrays[f"events_{role}_offsets"] = np.concatenate([[0], np.cumsum([len(e) for e in evs])]).astype(np.int64)
        path = self.root / f"{self.ep.episode_id}.p{len(self.shards):03d}{sh.SHARD_SUFFIX}"
        header = {"episode": self.ep.episode_id, "part": len(self.shards), "frames": n, "rig": self.rig.name}
        self.shards.append(sh.write_shard(path, arrays, header, self.cfg.compress))
        for v in self.rows.values():
            v.clear()
        for v in self.events.values():
            v.clear()


def remove_episode_parts(root: Path, episode_id: str) -> None:
    """Delete every shard part of `episode_id` in `root` (an earlier, unlisted try of it)."""
    for stale in Path(root).glob(f"{episode_id}.p*{sh.SHARD_SUFFIX}"):
        sh.remove_shard(stale)


# ------------------------------------------------------------------------------------------ manifest
def new_manifest(rig: RigConfig, cfg: CollectConfig, run: dict | None = None) -> dict:
    """An empty manifest for `rig` and `cfg`: format, schema, provenance; no episodes yet.

    run: what drives the collection (``idvs.eval.run_manifest.collect_run``: the expert and its config,
    world, criteria, recipe routes, seeds, idvs version, commit), compared on resume by ``check_compatible``.
    """
    import idvs

    return {"schema_version": sh.SCHEMA_VERSION, "format": sh.FORMAT, "rig": {"name": rig.name, **to_dict(rig)},
            "config": to_dict(cfg), "save_hz": 1.0 / (DT * cfg.save_every),
            "keys": {k: s.to_dict() for k, s in sh.shard_schema(rig).items()},
            "lighting_names": list(sh.LIGHTING_NAMES), "sensor_hash": sensor_hash(rig),
            "sensor_configs": resolved_sensor_configs(rig), "commit": git_commit(), "version": idvs.__version__,
            **({"run": run} if run is not None else {}),
            "episodes": {}, "failed": {}, "frames": 0, "bytes": 0}


MANIFEST_CHECKED = ("rig", "keys", "save_hz", "sensor_hash", "config")  # a resume must match these exactly
_LABELS = {"rig": "rig (--rig / --fault)", "keys": "shard keys", "save_hz": "save rate (save_every)",
           "sensor_hash": "sensor hash (camera / DVS / lighting configs)",
           "config": "collection config (--config / --recipe)"}


def check_compatible(m: dict, fresh: dict, root: Path) -> None:
    """Resuming the dataset of manifest `m` with a run whose fresh manifest is `fresh`: same rig, keys, rate,
    sensors and collection config (ConfigError naming the first that differs). A manifest from before
    faults existed has none; one from before DAgger was driven by the expert. The ``run`` sections (expert,
    world, recipe routes, seeds) are compared by the driver (``idvs.eval.run_manifest.check_identity``)."""
    where = root / sh.MANIFEST
    for key in MANIFEST_CHECKED:
        old = m.get(key)
        if key == "rig" and isinstance(old, dict):
            old = {"faults": [], **old}
        if key == "config" and isinstance(old, dict):  # a manifest from before DAgger: the expert drove
            old = {**old, "driver": old.get("driver", to_dict(DriverConfig()))}
        if old != fresh[key]:
            field = _first_field(old, fresh[key], key)
            raise ConfigError(f"{where}: collected with a different {_LABELS[key]} than this run asks for ({field}); "
                              "rerun with the settings that made it to resume, or use another --out")


def _first_field(old: Any, new: Any, path: str) -> str:
    """'<dotted field>: <old> there, <new> now' for the first leaf where two manifest values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        for k in [*new, *(k for k in old if k not in new)]:
            if old.get(k, "<not recorded>") != new.get(k, "<not recorded>"):
                return _first_field(old.get(k, "<not recorded>"), new.get(k, "<not recorded>"), f"{path}.{k}")
    text_old, text_new = str(old), str(new)
    return f"{path}: {text_old[:60]} there, {text_new[:60]} now"


def episode_entry(ep: Episode, res: EpisodeResult) -> dict:
    """The manifest's ``episodes[<id>]`` of a finished episode."""
    return {"status": res.status, "frames": res.frames, "steps": res.steps, "noise_frames": res.noise_frames,
            "wall_s": res.wall_s, "lighting": ep.preset, "traffic_seed": ep.traffic_seed,
            "route_seed": ep.route_seed, "route": ep.spec.to_dict(), "shards": [s.to_dict() for s in res.shards],
            **({"agent_frames": res.agent_frames} if DAGGER_TAG in ep.episode_id else {})}


def failure_entry(ep: Episode, fail: EpisodeFailure, log_file: str) -> dict:
    """The manifest's ``failed[<id>]``: the episode is retried by the next run with the same --out."""
    return {"status": fail.status, "log": log_file, "wall_s": round(fail.wall_s, 3), "lighting": ep.preset,
            "traffic_seed": ep.traffic_seed, "route_seed": ep.route_seed}


def update_totals(manifest: dict) -> None:
    """Recompute the manifest's ``frames`` and ``bytes`` from its episodes."""
    manifest["frames"] = sum(e["frames"] for e in manifest["episodes"].values())
    manifest["bytes"] = sum(s["bytes"] for e in manifest["episodes"].values() for s in e["shards"])

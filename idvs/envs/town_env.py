"""``idvs/Town-v0``: one route of a suite as a gymnasium environment, scored by the evaluator's rules.

    import gymnasium, idvs.envs
    env = gymnasium.make("idvs/Town-v0", suite="town_short", route=0, rig="tiny", seed=7)
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

No second simulator: an episode is exactly the evaluator's route loop (``idvs.eval.route_runner``),
with the policy in the agent's place. ``reset`` builds a ``World`` for the route, a ``SensorSuite`` for
the rig and the evaluator's ``RouteMonitor``; every ``step(action)`` is ``world.step(control)`` then
``monitor.update()`` then ``suite.read()``, as ``run_route`` does around ``agent.run_step``.

Observation (``spaces.Dict``): what an agent's ``run_step(input_data, ...)`` receives from the rig, one
key per sensor id (the frame number dropped; ``info["step"]`` has it), plus what an agent derives from
its global plan (``route_runner.global_plan``) with the Leaderboard-style ``RoutePlanner``:

* ``sensor.other.gnss``   (2,) float64 world x, y [m]
* ``sensor.other.imu``    (7,) float64 accelerometer x, y, z [m/s2], gyroscope x, y, z [rad/s], compass =
  world yaw [rad] (not wrapped: the kinematic model integrates it)
* ``sensor.speedometer``  () float64 [m/s], a 0-d array (the agent API gives a Python float)
* ``sensor.camera.rgb``   (H, W, 3) uint8 RGB, the raw render (not the InterFuser views)
* ``sensor.camera.dvs``   (2, H, W) uint8: the step's events as a polarity histogram, channel 0 = OFF,
  1 = ON counts per pixel, saturated at 255 (``event_frames.polarity_histogram``; the dataset's
  ``evframe_*``). The raw events are a variable-length (N,) array, which no Box holds.
* ``sensor.lidar.ray_cast`` (2, B, B) float32 in [0, 1]: the BEV histogram of the sweep
  (``lidar.bev_from_config(points, rig.lidar)``, what the model side computes), B = ``rig.lidar.bev_size``.
  The raw (N, 4) point cloud is variable-length.
* ``target_point``        (2,) float32 [m], ego frame (x forward, y left): the RoutePlanner's target
  (d_min / d_max of ``configs/control/default.yaml``) from the GNSS and the compass, as collected data has it
* ``command``             ``Discrete(6, start=1)``: the target's ``RoadOption`` (1 LEFT ... 6 CHANGELANERIGHT)

Box bounds are hard limits of the model, so every observation lies inside: positions within the
town's extent plus the route-deviation distance, speed within ``EgoVehicle.MAX_SPEED``, accelerations
within ``MAX_SPEED * pi / DT``, yaw rates within ``pi / DT`` (the IMU wraps the yaw difference), the
compass within ``pi + MAX_SPEED / (LENGTH / 2) * (T + 1 s)`` for the suite's longest timeout T. They
depend on the suite, not the route, so every route of a suite has the same spaces.

Action: ``Box([-1, 0, 0], [1, 1, 1], float32)`` = steer (+1 full right, CARLA's convention), throttle,
brake; clipped into that range, then ``idvs.sim.types.Control``. Non-finite values raise ValueError.

Reward [m of route], per step t, with c = ``RouteMonitor.completed_m`` (the route progress RC is made of),
o = ``RouteMonitor.outside_m`` (metres driven off the road or against the lane direction outside
junctions: the outside-route-lanes distance), L the route length [m], K = ``penalty_scale_m`` (default
L), and p_k the evaluator's penalty coefficient of each infraction k recorded during the step
(``ScoringConfig.penalty``: pedestrian 0.50, vehicle 0.60, layout 0.65, red light 0.70, stop sign 0.80;
1.0, i.e. no penalty, for the route-ending route_deviation / vehicle_blocked / route_timeout)::

    r_t = (c_t - c_{t-1})  -  K * sum_k (1 - p_k)  -  (K / L) * (o_t - o_{t-1})

With K = L an episode's return is G = L * (RC / 100 - sum_k (1 - p_k) - outside_pct / 100), i.e.
L / 100 times the first-order expansion of DS = RC * prod_k p_k * (1 - outside_pct / 100) around an
infraction-free drive: G = L * DS / 100 exactly when no factor is below 1, or when RC = 100 % and exactly
one is (one infraction, or only outside-lane driving). ``info["DS"]`` has the exact score.

Episode end, as the evaluator's ``RouteMonitor`` ends a route: ``terminated`` on completion, route
deviation (> ``route_deviation_m``) or vehicle blocked (no progress for ``blocked_s``); ``truncated`` on
the timeout (sim time > max(min_timeout_s, seconds_per_meter * L), ``configs/eval/criteria.yaml``).
Stepping a finished episode raises RuntimeError: call ``reset``.

``info``: ``route_record`` (the scored ``RouteRecord`` so far, as the evaluator writes it, status
"Started" until the end), its RC [%] / IS / DS, ``completed_m`` / ``length_m`` [m], ``infractions``
(count per Leaderboard type), ``new_infractions`` (types recorded this step), ``reward_terms``
(``RewardTerms``), ``status``, ``route_id``, ``seed`` (the world's), ``step``, ``sim_t`` [s],
``timeout_s`` [s]. Nothing in it is wall-clock, so equal seeds and actions give equal infos.

Seeding: the world's randomness (traffic, pedestrians, sensor faults) comes from one integer seed.
``reset(seed=s)`` uses s; the first ``reset()`` uses the ``seed`` kwarg, or, when that is None, the
route's own seed from the suite (the world the evaluator runs for that route); a later ``reset()``
draws the next seed from ``np_random``. Same seed + same actions -> same observations, bit for bit.

Rendering: ``render_mode="rgb_array"`` returns the top-down view (``idvs.sim.topdown``), RGB uint8,
``RENDER_VIEW_M`` around the ego at ``RENDER_PX_PER_M``.

Caveat: the worlds of one process share the cached ``Town``, and scenario A shifts a junction's
signal phase on it, so several TownEnvs stepped in alternation should live in separate processes
(``gymnasium.vector.AsyncVectorEnv``); one after another in one process is fine (``reset`` restores it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, SupportsFloat

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

from idvs.configio import CONFIG_DIR, ConfigError
from idvs.control.agent import GlobalPlan
from idvs.control.config import PlannerConfig, load_controller_config
from idvs.control.planner import RoutePlanner, world_to_ego
from idvs.eval.infractions import CriteriaConfig, RouteMonitor, load_criteria
from idvs.eval.records import INFRACTION_TYPES, Infraction, RouteRecord
from idvs.eval.route_runner import global_plan
from idvs.eval.scoring import ScoringConfig, load_scoring_config, score_route
from idvs.sensors.camera import CameraConfig, load_camera_config
from idvs.sensors.dvs import DVSConfig, load_dvs_config
from idvs.sensors.event_frames import polarity_histogram
from idvs.sensors.lidar import bev_from_config
from idvs.sensors.rig import CAMERAS, RigConfig, SensorSuite, load_rig, rig_path
from idvs.sensors.spec import DVS, LIDAR, RGB, SensorSpec
from idvs.sim.config import DT, WorldConfig, load_world_config
from idvs.sim.ego import EgoVehicle
from idvs.sim.routegen import load_suite
from idvs.sim.routes import RouteSpec, interpolate_route
from idvs.sim.topdown import TopDown
from idvs.sim.town import Town, build_town
from idvs.sim.types import Control, RoadOption
from idvs.sim.world import World, lanemap_for

__all__ = ["ACTION_HIGH", "ACTION_LOW", "RewardTerms", "TownEnv", "TownEnvConfig", "action_to_control"]

GNSS, IMU, SPEEDOMETER = "sensor.other.gnss", "sensor.other.imu", "sensor.speedometer"
TARGET_POINT, COMMAND = "target_point", "command"  # observation keys besides the sensor ids

ACTION_LOW = np.array([-1.0, 0.0, 0.0], dtype=np.float32)  # steer, throttle, brake
ACTION_HIGH = np.array([1.0, 1.0, 1.0], dtype=np.float32)

DVS_SATURATION = 255  # events per pixel and polarity a uint8 DVS frame holds
ACCEL_BOUND = EgoVehicle.MAX_SPEED * math.pi / DT  # [m/s2] |IMU accelerometer| <= v_max * |gyro|_max
GYRO_BOUND = math.pi / DT  # [rad/s] the IMU wraps the yaw difference of one step into [-pi, pi)
MAX_YAW_RATE = EgoVehicle.MAX_SPEED / (EgoVehicle.LENGTH / 2)  # [rad/s] bicycle model: v sin(beta) / (l / 2)
COMPASS_SLACK_S = 1.0  # [s] added to the longest timeout for the compass bound
POSITION_SLACK_M = 1.0  # [m] beyond route deviation + one step of travel

RENDER_VIEW_M = 64.0  # [m] side of the top-down crop around the ego
RENDER_PX_PER_M = 4.0  # [px/m]

_TOPDOWNS: dict[int, TopDown] = {}  # one TopDown per town (its base raster takes ~1 s to draw)


@dataclass(frozen=True)
class TownEnvConfig:
    """What ``TownEnv`` runs: one route of one suite, a rig, the world's seed and the reward scale.

    suite: name in configs/routes/ or a suite YAML path. route: index into the suite or a route id.
    rig: ``tiny`` / ``paper`` or a rig YAML path. seed: world seed of the first episode (None: the
    route's own). world_config / criteria: YAML paths (None: configs/town/default.yaml,
    configs/eval/criteria.yaml, the evaluator's). penalty_scale_m: K of the reward [m] (None: route length).
    """

    suite: str | Path = "town_short"
    route: int | str = 0
    rig: str | Path = "tiny"
    seed: int | None = None
    world_config: str | Path | None = None
    criteria: str | Path | None = None
    penalty_scale_m: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.suite, str | Path) or not str(self.suite):
            raise ConfigError(f"TownEnv: suite must be a suite name or a YAML path, got {self.suite!r}")
        if isinstance(self.route, bool) or not isinstance(self.route, int | str):
            raise ConfigError(f"TownEnv: route must be a route index or a route id, got {self.route!r}")
        if isinstance(self.route, int) and self.route < 0:
            raise ConfigError(f"TownEnv: route index must be >= 0, got {self.route}")
        if not isinstance(self.rig, str | Path) or not str(self.rig):
            raise ConfigError(f"TownEnv: rig must be a rig name or a YAML path, got {self.rig!r}")
        if self.seed is not None and (isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer)
                                      or self.seed < 0):
            raise ConfigError(f"TownEnv: seed must be None or an integer >= 0, got {self.seed!r}")
        k = self.penalty_scale_m
        if k is not None and (isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) or k <= 0):
            raise ConfigError(f"TownEnv: penalty_scale_m must be None or a finite number > 0 [m], got {k!r}")


@dataclass(frozen=True)
class RewardTerms:
    """One step's reward [m of route]: ``reward = progress_m - infraction_penalty_m - outside_lanes_penalty_m``."""

    progress_m: float = 0.0  # [m] growth of RouteMonitor.completed_m
    infraction_penalty_m: float = 0.0  # [m] K * sum (1 - p_k) over the infractions of the step
    outside_lanes_penalty_m: float = 0.0  # [m] K / L * growth of RouteMonitor.outside_m

    @property
    def reward(self) -> float:
        return self.progress_m - self.infraction_penalty_m - self.outside_lanes_penalty_m


def action_to_control(action: np.ndarray | Sequence[float]) -> Control:
    """(3,) steer, throttle, brake -> ``Control``, each clipped into [-1, 1], [0, 1], [0, 1].

    Raises ValueError on another shape or a non-finite value.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"action must have shape (3,) = steer, throttle, brake; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}")
    a = np.clip(a, ACTION_LOW.astype(np.float64), ACTION_HIGH.astype(np.float64))
    return Control(steer=float(a[0]), throttle=float(a[1]), brake=float(a[2]))


def _topdown_for(town: Town) -> TopDown:
    if id(town) not in _TOPDOWNS:
        _TOPDOWNS[id(town)] = TopDown(town, px_per_m=RENDER_PX_PER_M)
    return _TOPDOWNS[id(town)]


def _pick_route(specs: list[RouteSpec], route: int | str, suite: str) -> RouteSpec:
    ids = [s.route_id for s in specs]
    if isinstance(route, str):
        if route not in ids:
            raise ConfigError(f"TownEnv: suite '{suite}' has no route {route!r}; route ids: {ids}")
        return specs[ids.index(route)]
    if route >= len(specs):
        raise ConfigError(f"TownEnv: route index {route} out of range: suite '{suite}' has {len(specs)} routes "
                          f"(0..{len(specs) - 1}): {ids}")
    return specs[route]


def _load_rig(rig: str | Path) -> RigConfig:
    path = rig_path(rig)
    if not path.is_file():
        known = sorted(p.stem.removeprefix("rig_") for p in (CONFIG_DIR / "sensors").glob("rig_*.yaml"))
        raise ConfigError(f"TownEnv: unknown rig {str(rig)!r} (no {path}); known rigs: {known} or a YAML path")
    rig_cfg = load_rig(path)
    types = [s.type for s in rig_cfg.sensors]
    for needed in (GNSS, IMU):
        if needed not in types:
            raise ConfigError(f"TownEnv: rig '{rig_cfg.name}' ({path}) has no {needed}; the observation's "
                              f"{TARGET_POINT} / {COMMAND} come from the GNSS and the IMU compass")
    clash = sorted({s.id for s in rig_cfg.sensors} & {TARGET_POINT, COMMAND})
    if clash:
        raise ConfigError(f"TownEnv: rig '{rig_cfg.name}' ({path}) uses reserved sensor id(s) {clash}")
    return rig_cfg


class TownEnv(gymnasium.Env[dict[str, Any], np.ndarray]):
    """One route of a suite, closed loop, scored by the evaluator (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / DT)}

    def __init__(self, suite: str | Path = "town_short", route: int | str = 0, rig: str | Path = "tiny",
                 seed: int | None = None, render_mode: str | None = None, world_config: str | Path | None = None,
                 criteria: str | Path | None = None, penalty_scale_m: float | None = None) -> None:
        self.config = TownEnvConfig(suite, route, rig, seed, world_config, criteria, penalty_scale_m)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"TownEnv: render_mode must be None or one of {self.metadata['render_modes']}, "
                             f"got {render_mode!r}")
        self.render_mode = render_mode
        self._world_cfg: WorldConfig = load_world_config(world_config)
        self._town = build_town(self._world_cfg.town)
        self._lanemap = lanemap_for(self._town)
        specs = load_suite(self._town, self._lanemap, str(suite))
        self._spec = _pick_route(specs, route, str(suite))
        self._rig = _load_rig(rig)
        has_cameras = any(s.type in CAMERAS for s in self._rig.sensors)
        self._camera_cfg: CameraConfig | None = load_camera_config(self._rig.camera) if has_cameras else None
        self._dvs_cfg: DVSConfig = load_dvs_config(self._rig.dvs)
        self._criteria: CriteriaConfig = load_criteria(criteria)
        self._scoring: ScoringConfig = load_scoring_config()
        self._planner_cfg: PlannerConfig = load_controller_config().planner
        self._gnss_id = next(s.id for s in self._rig.sensors if s.type == GNSS)
        self._imu_id = next(s.id for s in self._rig.sensors if s.type == IMU)
        lengths = [interpolate_route(self._town, self._lanemap, s, where=f"suite {suite}").length for s in specs]
        c = self._criteria
        longest_timeout_s = max(max(c.min_timeout_s, c.seconds_per_meter * L) for L in lengths)  # RouteMonitor's
        self.observation_space = self._make_observation_space(longest_timeout_s)
        self.action_space = spaces.Box(low=ACTION_LOW, high=ACTION_HIGH, dtype=np.float32)

        self._world: World | None = None
        self._sensors: SensorSuite | None = None
        self._monitor: RouteMonitor | None = None
        self._planner: RoutePlanner | None = None
        self._world_seed = self._spec.seed
        self._has_reset = False
        self._prev_completed_m = 0.0
        self._prev_outside_m = 0.0

    @property
    def route_spec(self) -> RouteSpec:
        """The suite's spec of this env's route (its own seed: the world the evaluator runs)."""
        return self._spec

    @property
    def global_plan(self) -> GlobalPlan:
        """The sparse plan an agent gets for the current episode's route (``route_runner.global_plan``)."""
        if self._world is None:
            raise RuntimeError("TownEnv.global_plan before reset(): call reset() first")
        return global_plan(self._world.route)

    # ----------------------------------------------------------------------------------------- spaces
    def _make_observation_space(self, longest_timeout_s: float) -> spaces.Dict:
        town = self._town
        pts = np.concatenate([ln.pts for ln in town.lanes])
        margin = self._criteria.route_deviation_m + EgoVehicle.MAX_SPEED * DT + POSITION_SLACK_M
        lo = np.minimum(np.array(town.extent[:2]), pts.min(axis=0)) - margin  # [m] world x, y
        hi = np.maximum(np.array(town.extent[2:]), pts.max(axis=0)) + margin
        reach = float(np.ceil(np.linalg.norm(hi - lo)))  # [m] no target is farther from the ego
        compass = math.pi + MAX_YAW_RATE * (longest_timeout_s + COMPASS_SLACK_S)  # [rad]
        imu_hi = np.array([ACCEL_BOUND] * 3 + [GYRO_BOUND] * 3 + [compass])
        out: dict[str, spaces.Space[Any]] = {}
        for s in self._rig.sensors:
            if s.type == GNSS:
                out[s.id] = spaces.Box(lo, hi, shape=(2,), dtype=np.float64)
            elif s.type == IMU:
                out[s.id] = spaces.Box(-imu_hi, imu_hi, shape=(7,), dtype=np.float64)
            elif s.type == SPEEDOMETER:
                out[s.id] = spaces.Box(0.0, EgoVehicle.MAX_SPEED, shape=(), dtype=np.float64)
            elif s.type == RGB:
                out[s.id] = spaces.Box(0, 255, shape=(s.height, s.width, 3), dtype=np.uint8)
            elif s.type == DVS:
                out[s.id] = spaces.Box(0, DVS_SATURATION, shape=(2, s.height, s.width), dtype=np.uint8)
            elif s.type == LIDAR:
                b = self._rig.lidar.bev_size
                out[s.id] = spaces.Box(0.0, 1.0, shape=(2, b, b), dtype=np.float32)
            else:  # check_rig accepts only the types above; a new sensor type must be added here
                raise ConfigError(f"TownEnv: sensor type {s.type!r} (id '{s.id}') has no observation space")
        out[TARGET_POINT] = spaces.Box(-reach, reach, shape=(2,), dtype=np.float32)
        out[COMMAND] = spaces.Discrete(6, start=RoadOption.LEFT)  # RoadOption 1..6
        return spaces.Dict(out)

    # --------------------------------------------------------------------------------------- episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        if options:
            raise ValueError(f"TownEnv.reset takes no options, got {sorted(options)}")
        if seed is None and not self._has_reset:
            seed = self.config.seed
        super().reset(seed=seed)
        if seed is not None:
            world_seed = int(seed)
        elif not self._has_reset:
            world_seed = int(self._spec.seed)  # the evaluator's world of this route
        else:
            world_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._has_reset = True
        self._world_seed = world_seed
        world = World(replace(self._spec, seed=world_seed), self._world_cfg, where=f"suite {self.config.suite}")
        self._world = world
        self._sensors = SensorSuite.from_rig(self._rig, world, self._camera_cfg, self._dvs_cfg, fault_seed=world_seed)
        self._monitor = RouteMonitor(world, self._criteria)
        plan = global_plan(world.route)
        self._planner = RoutePlanner(plan.points, plan.commands, self._planner_cfg)
        self._prev_completed_m = self._monitor.completed_m
        self._prev_outside_m = self._monitor.outside_m
        return self._observation(), self._info(RewardTerms(), [])

    def step(self, action: np.ndarray) -> tuple[dict[str, Any], SupportsFloat, bool, bool, dict[str, Any]]:
        world, monitor = self._world, self._monitor
        if world is None or monitor is None:
            raise RuntimeError("TownEnv.step before reset(): call reset() first")
        if monitor.done:
            raise RuntimeError(f"TownEnv: the episode is over ({monitor.end_reason}); call reset()")
        control = action_to_control(action)
        n_before = len(monitor.infractions)
        world.step(control)
        monitor.update()
        new = monitor.infractions[n_before:]
        terms = self._reward_terms(new)
        obs = self._observation()
        timed_out = monitor.done and any(i.type == "route_timeout" for i in new)
        terminated = bool(monitor.done and not timed_out)
        truncated = bool(timed_out)
        return obs, float(terms.reward), terminated, truncated, self._info(terms, new)

    def _reward_terms(self, new: list[Infraction]) -> RewardTerms:
        m = self._monitor
        length = max(self._world.route.length, 1e-6)
        k = self.config.penalty_scale_m if self.config.penalty_scale_m is not None else length
        progress = m.completed_m - self._prev_completed_m
        outside = m.outside_m - self._prev_outside_m
        self._prev_completed_m, self._prev_outside_m = m.completed_m, m.outside_m
        infraction = k * sum(1.0 - self._scoring.penalty(i.type) for i in new)
        return RewardTerms(float(progress), float(infraction), float(k * outside / length))

    # ----------------------------------------------------------------------------------- observation
    def _observation(self) -> dict[str, Any]:
        data = self._sensors.read()
        obs: dict[str, Any] = {}
        for s in self._rig.sensors:
            obs[s.id] = self._convert(s, data[s.id][1])
        gps = np.asarray(data[self._gnss_id][1], dtype=np.float64)
        compass = float(data[self._imu_id][1][6])
        target, cmd = self._planner.target(gps)
        obs[TARGET_POINT] = world_to_ego(target[None], gps[0], gps[1], compass)[0].astype(np.float32)
        obs[COMMAND] = np.int64(int(cmd))
        return obs

    def _convert(self, spec: SensorSpec, reading: Any) -> np.ndarray:
        """A sensor reading as its Box holds it; always a new array (readings may share buffers)."""
        if spec.type == RGB:
            return np.array(reading, dtype=np.uint8, copy=True)
        if spec.type == DVS:
            frame = polarity_histogram(reading, spec.height, spec.width)
            return np.minimum(frame, DVS_SATURATION).astype(np.uint8)
        if spec.type == LIDAR:
            return bev_from_config(reading, self._rig.lidar).astype(np.float32, copy=True)
        return np.array(reading, dtype=np.float64, copy=True)  # GNSS (2,), IMU (7,), speedometer ()

    # ------------------------------------------------------------------------------------------ info
    def _record(self) -> RouteRecord:
        """The route's record so far, with the fields and rounding of ``route_runner.run_route``'s, scored."""
        w, m = self._world, self._monitor
        status = m.end_reason if m.done else "Started"
        rec = RouteRecord(
            route_id=self._spec.route_id, seed=self._world_seed, length_m=round(w.route.length, 3),
            completed_m=round(m.completed_m, 3), driven_km=round(w.ego.odometer / 1000.0, 5),
            outside_route_lanes_pct=round(m.outside_route_lanes_pct, 4), offroad_m=round(m.offroad_m, 3),
            infractions=list(m.infractions), reached_end=m.reached_end, status=status, wall_s=0.0,
            sim_steps=w.steps, sim_s=round(w.t, 3), agent="gym", suite=str(self.config.suite),
            faults=list(self._rig.faults))
        return replace(score_route(rec, self._scoring), status=status)  # score_route would call it "Failed"

    def _info(self, terms: RewardTerms, new: list[Infraction]) -> dict[str, Any]:
        rec = self._record()
        counts = dict.fromkeys(INFRACTION_TYPES, 0)
        for inf in rec.infractions:
            counts[inf.type] += 1
        return {
            "route_id": rec.route_id, "seed": rec.seed, "step": rec.sim_steps, "sim_t": float(self._world.t),
            "status": rec.status, "length_m": float(self._world.route.length),
            "completed_m": float(self._monitor.completed_m), "RC": rec.RC, "IS": rec.IS, "DS": rec.DS,
            "infractions": counts, "new_infractions": tuple(i.type for i in new), "reward_terms": terms,
            "timeout_s": float(self._monitor.timeout_s), "route_record": rec,
        }

    # ----------------------------------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """Top-down RGB (H, W, 3) uint8 view around the ego (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._world is None:
            raise RuntimeError("TownEnv.render before reset(): call reset() first")
        w = self._world
        gt = w.ground_truth(radius=RENDER_VIEW_M)
        img = _topdown_for(self._town).frame(gt, w.route.points, center=w.ego.position, size_m=RENDER_VIEW_M)
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        self._world = self._sensors = self._monitor = self._planner = None
        super().close()

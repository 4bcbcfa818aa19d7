"""The learned driving agents (registered as ``interfuser`` and ``interfuser_dvs``): a trained model behind the
same hybrid safety controller the expert uses.

    run_step(input_data, t):
        EventWindow.push + frame_features          (idvs.data.features: the collector's preprocessing)
        GNSS + compass + speedometer -> ego state  (never the world: the agent is not privileged)
        RoutePlanner.target(gps) -> target point and command (ego frame by GNSS + compass, as collected)
        RouteLine.offset(gps, compass) -> the ego against the plan polyline (only with lateral.route_keeping)
        frame_sample -> the model (Conv-BN folded) -> decode.to_perception -> HybridController.step -> Control

The checkpoint is ``checkpoint_path`` when the evaluator set it before ``setup`` (``idvs eval --checkpoint``),
else the agent config's ``checkpoint:`` key, else the checkpoint shipped for the agent in ``checkpoints/``.
A checkpoint is a weights ``.safetensors`` file (fp32 or fp16) whose metadata holds its model config (the
trainer writes it), or a training run directory. Its recorded sensor hash must equal this code's sensors
(``idvs.sensors.provenance``): a model never drives with sensors it was not trained on.

A model without LiDAR (camera-only, ``configs/model/rgb_*.yaml``) drives without the controller's LiDAR check
(``lidar_check.enabled`` is switched off at setup), so nothing the agent does depends on the LiDAR.

Each step records wall ms per component (``preprocess``, each backbone, ``tokenizer``, ``encoder``,
``decoder``, ``heads``, ``decode``, ``controller``, ``step``); ``latency_summary()`` gives p50 / p95.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from idvs.configio import ConfigError, read_yaml, to_dict
from idvs.control.agent import AutonomousAgent, GlobalPlan, SensorSpec
from idvs.control.config import LEARNED_CONFIG_PATH, controller_config_from_dict, load_controller_config
from idvs.control.controller import INTENT_WAYPOINT, ControllerDebug, HybridController
from idvs.control.lamp_check import camera_square
from idvs.control.perception import Perception
from idvs.control.planner import RouteLine, RoutePlanner, world_to_ego
from idvs.data.collect import load_collect_config
from idvs.data.dataset import Normalizer, Sample, collate, events_tensor, frame_sample, load_norm_config
from idvs.data.features import EventWindow, frame_features
from idvs.data.shards import camera_roles, focus_camera
from idvs.models.decode import to_perception
from idvs.models.interfuser import fuse_for_inference
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import EXPOSURE_KEY, RGB, RigConfig, load_rig
from idvs.sim.types import Control, EgoState
from idvs.train.export import CHECKPOINT_DIR
from idvs.train.trainer import load_checkpoint

COMPONENTS = ("rgb_backbone", "lidar_backbone", "dvs_backbone", "tokenizer", "encoder", "aft", "decoder", "heads")


class ComponentTimer:
    """Wall ms of each model component per forward, by forward pre / post hooks (batch-1 driving only)."""

    def __init__(self, model: torch.nn.Module) -> None:
        self.ms: dict[str, float] = {}
        self._t0: dict[str, float] = {}
        for name in COMPONENTS:
            mod = getattr(model, name, None)
            if mod is None:
                continue
            mod.register_forward_pre_hook(self._pre(name))
            mod.register_forward_hook(self._post(name))

    def _pre(self, name: str):
        def hook(module, args):
            self._t0[name] = time.perf_counter()
        return hook

    def _post(self, name: str):
        def hook(module, args, out):
            self.ms[name] = self.ms.get(name, 0.0) + (time.perf_counter() - self._t0[name]) * 1e3
        return hook

    def take(self) -> dict[str, float]:
        out, self.ms = self.ms, {}
        return out


@dataclass(frozen=True)
class LearnedStep:
    """What `idvs view` draws of a learned agent's last step: what the model believes and what the
    controller did with it."""

    perception: Perception
    debug: ControllerDebug
    target_world: np.ndarray  # (2,) [m] the route planner's target, world frame
    command: int  # its RoadOption


@dataclass(frozen=True)
class Observation:
    """One step's model input (a batch of one) and the car's own state it was made from."""

    batch: Sample
    gps: np.ndarray  # (2,) [m] world frame (GNSS)
    yaw: float  # [rad] compass
    speed: float  # [m/s] speedometer, >= 0
    target: np.ndarray  # (2,) [m] the route planner's target, world frame
    command: Any  # its RoadOption, as the route planner gives it
    target_ego: np.ndarray  # (2,) [m] the target in the ego frame
    focus: np.ndarray | None = None  # (F, F, 3) uint8 the focus view the batch was normalised from


class InterFuserAgent(AutonomousAgent):
    """InterFuser (RGB + LiDAR) behind the hybrid controller; `InterFuserDVSAgent` adds the DVS views."""

    model_family = "interfuser"
    default_checkpoint = CHECKPOINT_DIR / "interfuser_tiny.safetensors"
    checkpoint_path: str | None = None  # set by the evaluator before setup (--checkpoint) to override

    def setup(self, config: Any = None) -> None:
        super().setup(config)
        raw = read_yaml(config) if config is not None else {}
        raw = raw or {}
        unknown = sorted(set(raw) - {"checkpoint", "controller", "threads"})
        if unknown:
            raise ConfigError(f"{config}: unknown agent config key(s) {unknown}; known: checkpoint, controller, "
                              "threads")
        ckpt = Path(self.checkpoint_path or raw.get("checkpoint") or self.default_checkpoint)
        model, meta, weights = load_checkpoint(ckpt)
        self.checkpoint_path = str(weights)  # the file the run manifest hashes
        mc = model.cfg
        self.check_model(mc, ckpt)
        self.uses_events = bool(mc.uses_events)  # the model reads the window's raw events (idvs_snn)
        self.rig: RigConfig = load_rig(mc.rig)
        have, recorded = sensor_hash(self.rig), meta.get("sensor_hash")
        if recorded and recorded != have:
            raise ConfigError(f"{ckpt}: trained on sensors with hash {recorded}, this code's '{mc.rig}' rig has "
                              f"{have}; retrain on data collected with today's sensors")
        self.threads = int(raw.get("threads", 1))
        torch.set_num_threads(self.threads)
        self.model = fuse_for_inference(model)
        self.timer = ComponentTimer(self.model)
        self.norm = Normalizer(load_norm_config(), int(self.rig.lidar.bev_max_per_cell))
        self.window = EventWindow(self.rig, load_collect_config().event_window_steps)
        # a controller YAML path, or configs/control/learned.yaml (the defaults + the tracker settings a learned
        # density map needs)
        ctl = raw.get("controller")  # a path, or (a frozen config, ``frozen_config``) the resolved mapping itself
        self.cfg = controller_config_from_dict(ctl, source=f"{config}: controller") if isinstance(ctl, dict) \
            else load_controller_config(ctl or LEARNED_CONFIG_PATH)
        if not mc.lidar and self.cfg.lidar_check.enabled:
            # a camera-only model (configs/model/rgb_*): its agent reads no LiDAR either, so the controller's LiDAR
            # check of the boxes is off (frozen_config records the switch); the rig still mounts the LiDAR
            self.cfg = replace(self.cfg, lidar_check=replace(self.cfg.lidar_check, enabled=False))
        heading = (json.loads(meta.get("model_config") or "{}").get("loss") or {}).get("density_heading", "direction")
        if heading == "axis" and self.cfg.tracker.velocity_source == "detection":
            raise ConfigError(f"{ckpt}: its density map gives box axes, not directions of travel (loss "
                              "density_heading: axis), so the tracker cannot take velocity from the detections; use a "
                              "controller with tracker.velocity_source window (configs/control/learned.yaml)")
        self.controller = HybridController(self.cfg)
        self.route_line: RouteLine | None = None  # set with the plan when lateral.route_keeping is on
        self.latency: dict[str, list[float]] = {}
        self.last: LearnedStep | None = None
        self.last_lamp_image: np.ndarray | None = None  # the image the lamp check read last step (run_step)

    def check_model(self, mc: Any, ckpt: Path) -> None:
        """Refuse a checkpoint of another family (ConfigError)."""
        want = "interfuser_dvs" if self.model_family == "interfuser_dvs" else "interfuser"
        if mc.uses_events or (want == "interfuser_dvs") != bool(mc.dvs_views):
            raise ConfigError(f"{ckpt}: a '{mc.name}' model ({'with' if mc.dvs_views else 'without'} DVS views), "
                              f"not an {want} checkpoint")

    def frozen_config(self) -> dict:
        """The agent config with its controller resolved inline (``setup`` takes the mapping as ``controller``) and
        the checkpoint and thread count it set up with."""
        return {"checkpoint": self.checkpoint_path, "threads": self.threads, "controller": to_dict(self.cfg)}

    def sensors(self) -> list[SensorSpec]:
        return list(self.rig.sensors)

    def set_global_plan(self, plan: GlobalPlan) -> None:
        super().set_global_plan(plan)
        self.route_planner = RoutePlanner(plan.points, plan.commands, self.cfg.planner)
        lat = self.cfg.lateral
        self.route_line = RouteLine(plan.points, plan.commands, lat.route_bend_max, lat.route_lane_change_m,
                                    lat.route_turns, lat.route_lane_change_after_m, lat.route_roundabouts) \
            if lat.route_keeping and len(plan.points) >= 2 else None
        self.window = EventWindow(self.rig, self.window.steps)

    def observe(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Observation:
        """The step's model input from the sensors (the collector's preprocessing) and the car's own state:
        pushes the step's DVS reads into the event window, so call it once per step."""
        self.window.push(input_data)
        feats = frame_features(input_data, self.rig, self.window.reads())
        gps = np.asarray(input_data["gps"][1], np.float64)
        yaw = float(input_data["imu"][1][6])
        speed = max(0.0, float(input_data["speed"][1]))
        target, cmd = self.route_planner.target(gps)
        target_ego = world_to_ego(target[None], gps[0], gps[1], yaw)[0]
        arrays = {**feats.arrays(), "speed": speed, "command": int(cmd), "target_point": target_ego, "t": timestamp}
        events = {v: events_tensor(e) for v, e in feats.events.items()} if self.uses_events else None
        batch = collate([frame_sample(arrays, self.norm, events=events)])
        return Observation(batch, gps, yaw, speed, np.asarray(target, np.float64), cmd, target_ego,
                           arrays.get("rgb_focus"))

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        t0 = time.perf_counter()
        ob = self.observe(input_data, timestamp)
        gps, yaw, speed = ob.gps, ob.yaw, ob.speed
        t1 = time.perf_counter()
        with torch.inference_mode():
            out = self.model(ob.batch)
        t2 = time.perf_counter()
        perception = to_perception(out, 0)
        t3 = time.perf_counter()
        ego = EgoState(x=float(gps[0]), y=float(gps[1]), yaw=yaw, speed=speed, steer_angle=0.0, t=float(timestamp))
        route = None if self.route_line is None else \
            self.route_line.offset(ego.x, ego.y, yaw, perception.waypoints[INTENT_WAYPOINT])
        lidar = input_data["lidar"][1] if self.cfg.lidar_check.enabled else None
        focus = self.lamp_image(input_data, ob) if self.cfg.lamp_check.enabled else None
        self.last_lamp_image = focus  # what the lamp check read this step (paper_repro.moment draws it)
        exposure = self.lamp_exposure(input_data) if self.cfg.lamp_check.enabled else None
        control, debug = self.controller.step(perception, ego, ob.target_ego, ob.command, route, lidar, focus,
                                              exposure)
        t4 = time.perf_counter()
        ms = {"preprocess": (t1 - t0) * 1e3, "model": (t2 - t1) * 1e3, **self.timer.take(),
              "decode": (t3 - t2) * 1e3, "controller": (t4 - t3) * 1e3, "step": (t4 - t0) * 1e3}
        for k, v in ms.items():
            self.latency.setdefault(k, []).append(v)
        self.last = LearnedStep(perception, debug, ob.target, int(ob.command))
        return control

    def lamp_image(self, input_data: dict[str, tuple[int, Any]], ob: Observation) -> np.ndarray | None:
        """The image the lamp check reads (``lamp_check.source``): the focus view, or the focus camera's own
        square render (a rig without a focus camera has only the view, a crop of the front)."""
        cam = self.rig.views.focus_camera
        if self.cfg.lamp_check.source == "camera" and cam and cam in input_data:
            return camera_square(np.asarray(input_data[cam][1]))
        return ob.focus

    def lamp_exposure(self, input_data: dict[str, tuple[int, Any]]) -> float | None:
        """The exposure [s x gain] of the camera the lamp image came from (the focus camera, else the front one
        the view is cropped from; ``EXPOSURE_KEY``), None where the readings carry none."""
        cam = focus_camera(self.rig) or camera_roles(self.rig, RGB).get("front")
        meta = input_data.get(EXPOSURE_KEY)
        e = None if meta is None or cam is None else meta[1].get(cam.id)
        return None if e is None or not np.isfinite(e) else float(e)

    def controller_debug(self):
        return None if self.last is None else self.last.debug

    def last_perception(self):
        return None if self.last is None else self.last.perception

    def latency_summary(self) -> dict[str, dict[str, float]]:
        """Per component: p50 / p95 wall ms over the steps so far."""
        return {k: {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "n": len(v)}
                for k, v in self.latency.items()}


class InterFuserDVSAgent(InterFuserAgent):
    model_family = "interfuser_dvs"
    default_checkpoint = CHECKPOINT_DIR / "interfuser_dvs_tiny.safetensors"


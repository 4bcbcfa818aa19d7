"""The expert: the hybrid safety controller fed by the ground-truth oracle and a privileged planner.

    ground truth -> ExpertPlanner (path + speed profile -> waypoints)
                 -> make_labels (the training labels) -> oracle_perception -> HybridController -> Control

It is the oracle row of every table and the driver of data collection: ``step_labels()`` returns what
the collector saves of the last step (clean labels, route command, target); ``last`` keeps the whole
step, planner and controller debug included, for `idvs view`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from idvs.configio import to_dict
from idvs.control.agent import AgentError, AutonomousAgent, GlobalPlan, SensorSpec
from idvs.control.config import load_controller_config
from idvs.control.controller import ControllerDebug, HybridController
from idvs.control.expert_planner import ExpertPlan, ExpertPlanner
from idvs.control.oracle import oracle_perception
from idvs.control.planner import RoutePlanner, world_to_ego
from idvs.data.labels import Labels, make_labels, route_context
from idvs.sim.types import Control


@dataclass(frozen=True)
class ExpertStep:
    labels: Labels
    plan: ExpertPlan
    debug: ControllerDebug
    target_world: np.ndarray  # (2,) [m] world x, y of the route planner's target
    command: int  # RoadOption of that target


@dataclass(frozen=True)
class StepLabels:
    """What data collection saves of one expert step (the labels are clean: from ground truth)."""

    labels: Labels
    command: int  # RoadOption of the route planner's target
    target_world: np.ndarray  # (2,) [m] world x, y of that target (the collector maps it to the ego frame)


class ExpertAgent(AutonomousAgent):
    privileged = True

    def setup(self, config: Any = None) -> None:
        super().setup(config)
        self.cfg = load_controller_config(config)
        self.controller = HybridController(self.cfg)
        self.world = None
        self.last: ExpertStep | None = None

    def frozen_config(self) -> dict:
        """The resolved controller config (its YAML is what ``setup`` reads)."""
        return to_dict(self.cfg)

    def sensors(self) -> list[SensorSpec]:
        return [SensorSpec("sensor.other.gnss", "gps"), SensorSpec("sensor.other.imu", "imu"),
                SensorSpec("sensor.speedometer", "speed")]

    def set_privileged(self, world) -> None:
        self.world = world
        self.planner = ExpertPlanner(world)

    def set_global_plan(self, plan: GlobalPlan) -> None:
        super().set_global_plan(plan)
        self.route_planner = RoutePlanner(plan.points, plan.commands, self.cfg.planner)

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        w = self.world
        gt = w.ground_truth()
        plan = self.planner.plan(gt)
        in_junction = int(w.town.raster.lookup(w.town.raster.junction, np.array([gt.ego.x, gt.ego.y]))[0]) >= 0
        ctx = route_context(w.town, w.route, gt.route_progress_m, gt.lights, in_junction)
        labels = make_labels(gt, plan.waypoints, ctx)
        target, cmd = self.route_planner.target(np.array([gt.ego.x, gt.ego.y]))
        target_ego = world_to_ego(target[None], gt.ego.x, gt.ego.y, gt.ego.yaw)[0]
        control, debug = self.controller.step(oracle_perception(labels), gt.ego, target_ego, cmd)
        self.last = ExpertStep(labels, plan, debug, target, int(cmd))
        return control

    def controller_debug(self) -> ControllerDebug | None:
        return None if self.last is None else self.last.debug

    def last_perception(self):
        return None if self.last is None else oracle_perception(self.last.labels)

    def step_labels(self) -> StepLabels:
        """The labels, command and target of the last ``run_step``; AgentError before the first step."""
        if self.last is None:
            raise AgentError("expert: step_labels() before the first run_step()")
        return StepLabels(self.last.labels, self.last.command, self.last.target_world)

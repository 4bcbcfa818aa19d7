"""The agent API, shaped like the CARLA Leaderboard's `AutonomousAgent`, and the agent registry.

    agent = make_agent("expert")
    agent.setup(config_path)                 # once per route
    agent.sensors() -> list[SensorSpec]      # the rig it wants (Leaderboard style)
    agent.set_global_plan(plan)              # the route, sparse, with navigation commands
    agent.run_step(input_data, timestamp) -> Control      # every 20 Hz step
    agent.destroy()

`input_data` maps sensor id -> (frame, reading) as in CARLA. A learned agent only ever sees
`input_data`; an agent that needs privileged ground truth says so with `privileged = True` and then
receives `set_privileged(world)` — only the expert and the label generator do that.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from idvs.sensors.spec import SensorSpec
from idvs.sim.types import Control

__all__ = ["AgentError", "AutonomousAgent", "GlobalPlan", "SensorSpec", "make_agent", "resolve_agent"]


class AgentError(ValueError):
    """Unknown agent name or a broken agent spec."""


@dataclass(frozen=True)
class GlobalPlan:
    """The route as the Leaderboard gives it: sparse world-frame points and their RoadOption commands."""

    points: np.ndarray  # (K, 2) world frame [m]
    commands: np.ndarray  # (K,) RoadOption ints


class AutonomousAgent(ABC):
    """Base class. Subclasses override `sensors` and `run_step`."""

    privileged: bool = False
    table_row: bool = True  # False for test fixtures: never a row of a results table

    def setup(self, config: Any = None) -> None:
        self.config = config
        self.plan: GlobalPlan | None = None

    def sensors(self) -> list[SensorSpec]:
        return []

    def frozen_config(self) -> Any:
        """After ``setup``: the config it resolved, self-contained (plain YAML-able data that names no other config
        file), such that ``setup`` of a YAML file holding it resolves the same config; None (the default): the
        agent's config is handed on as given. The evaluator and the collector write it once at the start of a run
        and set every route's / episode's agent up from that file (``idvs.eval.run_manifest.freeze_agent_config``),
        so a config file edited while a run goes on never reaches it."""
        return None

    def set_global_plan(self, plan: GlobalPlan) -> None:
        self.plan = plan

    def set_privileged(self, world: Any) -> None:
        raise AgentError(f"{type(self).__name__} is not a privileged agent")

    @abstractmethod
    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        """One 20 Hz step: sensor readings in, actuator command out."""

    def destroy(self) -> None:  # noqa: B027 (optional hook, like the Leaderboard's)
        """Release resources at the end of a route (optional)."""

    def controller_debug(self):
        """The ``HybridController``'s ControllerDebug of the last step (None: no such controller, or no step
        yet); the evaluator books stopped time by it (``idvs.eval.stops``)."""
        return None

    def last_perception(self):
        """The Perception the controller acted on in the last step (None: no step yet, or no such thing);
        the flight recorder (``idvs.eval.flight``) logs it before infractions."""
        return None


AGENTS: dict[str, str] = {
    "expert": "idvs.control.expert:ExpertAgent",
    "lane_follow": "idvs.control.fixtures:LaneFollowAgent",
    "interfuser": "idvs.models.agent:InterFuserAgent",  # learned agents: a checkpoint behind the same controller
    "interfuser_dvs": "idvs.models.agent:InterFuserDVSAgent",
    "snn_aft": "idvs_snn.agent:SnnAftAgent",  # §5: SNN event backbone + AFT behind the same controller
}


def resolve_agent(name: str) -> type[AutonomousAgent]:
    """A registered name or 'module:Class'."""
    spec = AGENTS.get(name, name)
    if ":" not in spec:
        raise AgentError(f"unknown agent '{name}'; known agents: {sorted(AGENTS)} (or 'module:Class')")
    mod, cls = spec.split(":", 1)
    try:
        obj = getattr(importlib.import_module(mod), cls)
    except (ImportError, AttributeError) as e:
        raise AgentError(f"agent '{name}' -> '{spec}' cannot be loaded: {e}") from None
    if not (isinstance(obj, type) and issubclass(obj, AutonomousAgent)):
        raise AgentError(f"agent '{name}' -> '{spec}' is not an AutonomousAgent subclass")
    return obj


def make_agent(name: str) -> AutonomousAgent:
    return resolve_agent(name)()

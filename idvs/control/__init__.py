"""Perception boundary and the hybrid safety controller (§3.4, §3.5, §3.7, App. B). Plain numpy, no torch.

Data flow: ``Perception`` (model or oracle) -> ``HybridController.step`` -> ``idvs.sim.types.Control``.
"""

from idvs.control.config import ControllerConfig, load_controller_config
from idvs.control.controller import ControllerDebug, HybridController
from idvs.control.perception import Perception, cell_center, cell_index, density_to_objects
from idvs.control.planner import Command, RoutePlanner, ego_to_world, world_to_ego
from idvs.control.safety import SafetyRule
from idvs.control.tracker import Tracker, TrackSet

__all__ = [
    "Command",
    "ControllerConfig",
    "ControllerDebug",
    "HybridController",
    "Perception",
    "RoutePlanner",
    "SafetyRule",
    "TrackSet",
    "Tracker",
    "cell_center",
    "cell_index",
    "density_to_objects",
    "ego_to_world",
    "load_controller_config",
    "world_to_ego",
]

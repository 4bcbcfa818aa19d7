"""The SNN-AFT driving agent (registered as ``snn_aft``): ``idvs.models.agent.InterFuserAgent``'s loop (the
same preprocessing, ego state from the car's sensors, route planner, hybrid controller and latency record),
with the step's raw DVS events and time handed to the model, which bins them itself."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from idvs.configio import ConfigError
from idvs.models.agent import InterFuserAgent
from idvs.train.export import CHECKPOINT_DIR


class SnnAftAgent(InterFuserAgent):
    model_family = "snn_aft"
    default_checkpoint = CHECKPOINT_DIR / "snn_aft_tiny.safetensors"

    def check_model(self, mc: Any, ckpt: Path) -> None:
        if mc.name != "snn_aft":
            raise ConfigError(f"{ckpt}: a '{mc.name}' model, not an snn_aft checkpoint")

"""Test agents for the CLI fault tests, loaded as ``tests.eval._agents:<Class>`` (module:Class).

    SlowAgent         lane following, sleeping IDVS_TEST_STEP_S seconds (default 0) per step
    DieOnceAgent      SIGKILLs its own process on its first step unless the file IDVS_TEST_MARKER exists
                      (it creates the file first): a worker that dies once, then drives
    BrokenSetupAgent  setup() raises RuntimeError
    CheckpointAgent   names the checkpoint of its config's ``checkpoint:`` key in ``checkpoint_path``
    FullThrottleAgent lane following with throttle 1 on every step
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

import yaml

from idvs.control.fixtures import LaneFollowAgent
from idvs.sim.types import Control


class SlowAgent(LaneFollowAgent):
    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        time.sleep(float(os.environ.get("IDVS_TEST_STEP_S", "0")))
        return super().run_step(input_data, timestamp)


class DieOnceAgent(LaneFollowAgent):
    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        marker = Path(os.environ["IDVS_TEST_MARKER"])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return super().run_step(input_data, timestamp)


class BrokenSetupAgent(LaneFollowAgent):
    def setup(self, config: Any = None) -> None:
        raise RuntimeError("no accelerator for this model\nsecond line of the message")


class CheckpointAgent(LaneFollowAgent):
    def setup(self, config: Any = None) -> None:
        super().setup(config)
        data = yaml.safe_load(Path(config).read_text()) if config else {}
        self.checkpoint_path = (data or {}).get("checkpoint")


class FullThrottleAgent(LaneFollowAgent):
    """Lane following's steering, throttle 1 from the first step: a constant control (delay tests)."""

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        c = super().run_step(input_data, timestamp)
        return Control(steer=c.steer, throttle=1.0, brake=0.0)

"""Latency in the loop: a control takes effect some time after the sensor readings it was computed from.

Without it a slow agent costs nothing: the world waits for it. With ``idvs eval --action-delay-ms X`` the
control the agent computes from the readings of step k is applied at step k + d, d = round(X / DT) (DT the
20 Hz sim step, ``idvs.sim.config.DT``); meanwhile the last applied control is held (before the first delayed
control arrives: ``Control()``, no throttle, steer or brake -- a car whose computer has not answered yet).
d = 0 is today's loop (the control of step k acts over step k's interval).

``--action-delay-ms measured`` uses the agent's own step latency from a profile file (``--latency-profile``):
the ``suite.latency_ms.step.p50`` of an ``idvs eval`` results.json (the whole agent step: preprocessing,
model, controller, measured closed loop) or the ``models.<agent>.latency_ms.forward.p50`` of an ``idvs profile
latency --json`` (the model forward only); the file, not this run's timing, fixes the delay, so a comparison
reruns with the same delay on any machine.

Approximation: the delay is a whole number of sim steps (50 ms); a real computer's latency varies from step
to step (its p95 is ~1.5x its p50 here) and it would skip frames while busy -- we hold a fixed delay.
"""

from __future__ import annotations

import json
import math
from collections import deque
from pathlib import Path

from idvs.configio import ConfigError
from idvs.sim.config import DT
from idvs.sim.types import Control


def delay_steps(delay_ms: float) -> int:
    """Sim steps a control waits before it acts: round(delay / DT); 0 <= delay < inf (ConfigError otherwise)."""
    if not 0.0 <= delay_ms < math.inf:  # also NaN
        raise ConfigError(f"--action-delay-ms must be a finite number >= 0, got {delay_ms}")
    return int(round(delay_ms / (DT * 1000.0)))


class ActionDelay:
    """FIFO of computed controls: ``push`` the control of this step, get the one that acts now."""

    def __init__(self, steps: int) -> None:
        if steps < 0:
            raise ValueError(f"delay steps must be >= 0, got {steps}")
        self.steps = steps
        self._queue: deque[Control] = deque()
        self._held = Control()

    def push(self, control: Control) -> Control:
        if self.steps == 0:
            return control
        self._queue.append(control)
        if len(self._queue) > self.steps:
            self._held = self._queue.popleft()
        return self._held


def measured_delay_ms(agent: str, profile: str | Path) -> float:
    """The agent's step latency p50 [ms] from `profile` (an eval results.json or a profile latency JSON)."""
    p = Path(profile)
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"--latency-profile {profile}: no such file") from None
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"--latency-profile {profile}: not readable JSON ({e})") from None
    step = d.get("suite", {}).get("latency_ms", {}).get("step") if isinstance(d, dict) else None
    if step is not None:
        who = d.get("meta", {}).get("agent")
        if who is not None and who != agent:
            raise ConfigError(f"--latency-profile {profile}: measured agent '{who}', not '{agent}'")
        return float(step["p50"])
    models = d.get("models", {}) if isinstance(d, dict) else {}
    if agent in models and "forward" in models[agent].get("latency_ms", {}):
        return float(models[agent]["latency_ms"]["forward"]["p50"])
    raise ConfigError(f"--latency-profile {profile}: no step latency of agent '{agent}' (expected an idvs eval "
                      f"results.json with suite.latency_ms.step, or an idvs profile latency JSON with models.{agent})")


def resolve_delay_ms(arg: str | float | None, agent: str, profile: str | Path | None) -> float:
    """``--action-delay-ms`` (a number of ms or "measured") and ``--latency-profile`` -> the delay in ms."""
    if arg is None:
        if profile is not None:
            raise ConfigError("--latency-profile is for --action-delay-ms measured")
        return 0.0
    if str(arg) == "measured":
        if profile is None:
            raise ConfigError("--action-delay-ms measured needs --latency-profile FILE (an idvs eval results.json "
                              "or an idvs profile latency --json of the agent)")
        ms = measured_delay_ms(agent, profile)
    else:
        if profile is not None:
            raise ConfigError("--latency-profile is for --action-delay-ms measured, not a fixed delay")
        try:
            ms = float(arg)
        except ValueError:
            raise ConfigError(f"--action-delay-ms: expected a number of ms or 'measured', got {arg!r}") from None
    delay_steps(ms)  # range check
    return ms

"""Traffic-light phase cycles (green / yellow / red with an all-red clearance) and pedestrian walk phases.

Each signalised junction runs a two-group cycle, offset per junction:
    group g green for G s, yellow for Y s, then all-red for A s, then the other group.
Cycle length = 2 (G + Y + A). Pedestrians crossing an arm walk while the *other* group is green
(they walk parallel to the moving traffic) and do not start in the last `ped_clearance_s` of it.
"""

from __future__ import annotations

from dataclasses import dataclass

from idvs.sim.config import SignalConfig

RED, YELLOW, GREEN = 0, 1, 2
STATE_NAMES = {RED: "red", YELLOW: "yellow", GREEN: "green"}


@dataclass(frozen=True)
class SignalTiming:
    cfg: SignalConfig

    @property
    def half(self) -> float:
        return self.cfg.green_s + self.cfg.yellow_s + self.cfg.all_red_s

    @property
    def cycle(self) -> float:
        return 2 * self.half

    def state(self, group: int, t: float, offset: float) -> int:
        """Light state of signal `group` (0 or 1) at time t [s]."""
        tau = (t + offset) % self.cycle - group * self.half
        if tau < 0:
            tau += self.cycle
        if tau < self.cfg.green_s:
            return GREEN
        if tau < self.cfg.green_s + self.cfg.yellow_s:
            return YELLOW
        return RED

    def time_to_change(self, group: int, t: float, offset: float) -> float:
        """Seconds until the state of `group` changes."""
        tau = (t + offset) % self.cycle - group * self.half
        if tau < 0:
            tau += self.cycle
        for edge in (self.cfg.green_s, self.cfg.green_s + self.cfg.yellow_s, self.cycle):
            if tau < edge:
                return edge - tau
        return 0.0

    def ped_walk(self, arm_group: int, t: float, offset: float) -> bool:
        """May a pedestrian start crossing an arm whose vehicles belong to `arm_group`?"""
        other = 1 - arm_group
        green = self.state(other, t, offset) == GREEN
        return green and self.time_to_change(other, t, offset) > self.cfg.ped_clearance_s

    def offset_for_green(self, group: int, t_arrive: float, min_green_left: float) -> float:
        """An offset that makes `group` green at t_arrive with at least `min_green_left` s left (scenarios)."""
        want_tau = max(self.cfg.green_s - min_green_left, 0.0) * 0.5
        return (want_tau + group * self.half - t_arrive) % self.cycle

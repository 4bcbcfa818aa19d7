"""The one rule set for entering a junction, obeyed by the background traffic and by the expert.

A driver approaching junction ``jn`` to enter connector ``conn`` (from arm ``conn.arm_in``) may not
enter, in this order, when:

1. signal: the light is red; it is yellow and the room to stop exceeds ``v^2 / (2 comfort_dec) +
   yellow_margin_m`` (a comfortable stop is possible); or the turn is an unprotected left whose waiting
   point inside the junction is taken (one turner at a time);
2. stop sign: the full stop (within ``full_stop_m`` of the line, below ``full_stop_speed``) has not been
   made; after it, while through traffic would arrive within ``priority_base_m + priority_per_mps * v``;
3. (``courtesy_s`` > 0) on the through road of a stop junction: a car has waited ``courtesy_s`` at the
   stop sign (let it in) — unless stopping is no longer comfortable;
4. roundabout (yield) within ``ring_check_m``: the ring is busy at the merge;
5. (``through_left_yields``) a left off a stop junction's through road within ``conflict_check_m``:
   oncoming traffic would arrive within the left-turn gap;
6. within ``conflict_check_m``: a conflicting connector is in use (at a signal, oncoming traffic is left
   to the waiting point of an unprotected left, and oncoming left turners standing at their waiting
   point yield to us).

Inside the junction an unprotected left at a signal waits at its waiting point while oncoming traffic
would arrive within ``left_gap_base_m + left_gap_per_mps * v`` (`waits_for_gap`).

Each driver brings its own `idvs.sim.config.JunctionRules` (NPCs: ``traffic.rules`` in
configs/town/default.yaml; the expert: configs/control/expert.yaml) and measures the distances its own
way (``room_m`` and ``line_m`` of `Approach`). The occupancy queries (oncoming traffic, priority traffic,
the ring) are `idvs.sim.traffic.Traffic`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from idvs.sim.config import JunctionRules
from idvs.sim.signals import RED, YELLOW
from idvs.sim.town import CONTROL_SIGNAL, CONTROL_STOP, CONTROL_YIELD
from idvs.sim.types import RoadOption


@dataclass(frozen=True)
class Approach:
    """One driver's approach to a junction entry, as the driver measures it."""

    junction: object  # idvs.sim.town.Junction
    conn: object  # idvs.sim.town.Lane, the connector to be entered
    t: float  # [s] simulation time
    v: float  # [m/s] the driver's speed
    dist_m: float  # [m] centre to the stop line
    room_m: float  # [m] room to stop before the line (yellow decision)
    line_m: float  # [m] distance that counts for the full stop at a stop sign
    stopped: bool  # the full stop at this stop sign has been made


@dataclass(frozen=True)
class Decision:
    reason: str  # why the driver may not enter ("" = it may)
    stopped: bool  # the full-stop flag after this step


def entry_decision(traffic, a: Approach, rules: JunctionRules, occ: dict,
                   is_busy: Callable[[frozenset[int]], bool]) -> Decision:
    """May the driver enter? `occ` is `Traffic.occupancy()`; `is_busy(connectors)` says whether any of
    the given connectors is in use as the driver sees it."""
    jn, conn = a.junction, a.conn
    arm = jn.arms[conn.arm_in]
    stopped = a.stopped
    reason = ""
    if arm.control == CONTROL_SIGNAL:
        st = traffic.timing.state(arm.group, a.t, jn.signal_offset)
        if st == RED:
            reason = "red light"
        elif st == YELLOW and a.room_m > a.v**2 / (2 * rules.comfort_dec) + rules.yellow_margin_m:
            reason = "yellow light"
        elif conn.turn == RoadOption.LEFT and traffic.left_wait_taken(conn, occ):
            reason = "unprotected left: waiting point taken"
    elif arm.control == CONTROL_STOP:
        if not stopped:
            if a.line_m < rules.full_stop_m and a.v < rules.full_stop_speed:
                stopped = True
            else:
                reason = "stop sign"
        if stopped and traffic.priority_traffic(jn, arm.d, occ, rules.priority_base_m, rules.priority_per_mps):
            reason = "stop sign: priority traffic"
    elif rules.courtesy_s > 0 and jn.kind == "stop" and traffic.stem_wait_s(jn) > rules.courtesy_s and \
            (a.v < 0.5 or (a.dist_m > 2.0 and a.dist_m > a.v**2 / (2 * rules.comfort_dec))):
        reason = "stop sign courtesy: letting a waiting car in"
    elif arm.control == CONTROL_YIELD and a.dist_m < rules.ring_check_m:
        if traffic.ring_traffic(jn, conn, occ):
            reason = "roundabout: yield to the ring"
    if not reason and rules.through_left_yields and jn.kind == "stop" and arm.control != CONTROL_STOP and \
            conn.turn == RoadOption.LEFT and a.dist_m < rules.conflict_check_m and \
            traffic.oncoming(jn, conn, occ, rules.left_gap_base_m, rules.left_gap_per_mps):
        reason = "left off the through road: oncoming traffic"
    if not reason and a.dist_m < rules.conflict_check_m:
        conflicts = jn.conflicts.get(conn.idx, frozenset())
        if conn.turn == RoadOption.LEFT and arm.control == CONTROL_SIGNAL:
            conflicts = conflicts - traffic.from_arm(jn, (conn.arm_in + 2) % 4)  # handled by waiting inside
        elif arm.control == CONTROL_SIGNAL:
            conflicts = conflicts - traffic.yielding_lefts(jn, conn.arm_in, occ)
        if is_busy(conflicts):
            reason = "junction: conflicting traffic inside"
    return Decision(reason, stopped)


def waits_for_gap(traffic, jn, conn, occ: dict, t: float, rules: JunctionRules) -> bool:
    """Inside the junction, an unprotected left at its waiting point: is oncoming traffic too close?"""
    return traffic.oncoming(jn, conn, occ, rules.left_gap_base_m, rules.left_gap_per_mps, t=t)

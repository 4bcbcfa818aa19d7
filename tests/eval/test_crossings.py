"""idvs.eval.crossings: lamp releases, other crossovers and lamp aborts booked with the true light, by hand on a
real signal approach, through the route record's JSON and the CLI."""

import json
from types import SimpleNamespace

import pytest

from idvs.control.safety import SafetyRule, TrafficDecision
from idvs.eval.crossings import CrossoverLedger, counts, main
from idvs.eval.records import RouteRecord
from idvs.sim.signals import RED
from tests.eval.test_infractions import _signal_world


def _decision(left: int = 0, lamp: bool = False, aborted: bool = False) -> TrafficDecision:
    return TrafficDecision(False, SafetyRule.FORCED_CROSSOVER if left else SafetyRule.NONE, 0, left, "armed",
                           lamp_crossing=lamp, lamp_aborted=aborted)


class _Scripted:
    """An agent whose controller debug replays a list of TrafficDecisions (None: no debug)."""

    def __init__(self, decisions):
        self.decisions, self.k = decisions, -1

    def controller_debug(self):
        d = self.decisions[self.k]
        return None if d is None else SimpleNamespace(traffic=d)


def test_each_start_and_abort_is_booked_once_with_the_true_light(suites, tmp_path):
    """10 m before a red line at 5 m/s (the world not stepped): a lamp release (3 steps of crossover), its abort
    (held 2 steps), then a forced crossover: three events, each with light "R" and the line's distance; a step
    without debug books nothing; counts by hand; the events survive the record's JSON and the CLI prints them."""
    w = _signal_world(suites, RED)
    seq = [_decision(), _decision(199, lamp=True), _decision(198, lamp=True), _decision(197, lamp=True),
           _decision(aborted=True), _decision(aborted=True), None, _decision(), _decision(199), _decision(198)]
    agent, ledger = _Scripted(seq), CrossoverLedger()
    for k in range(len(seq)):
        agent.k = k
        ledger.update(agent, w)
    assert [e["kind"] for e in ledger.events] == ["lamp", "abort", "forced"]
    assert all(e["light"] == "R" and 5.0 < e["light_m"] < 10.0 and e["speed"] == 5.0 for e in ledger.events)
    c = counts(ledger.events)
    assert c["lamp"] == {"G": 0, "Y": 0, "R": 1, "": 0} and c["abort"]["R"] == 1 and c["forced"]["R"] == 1
    rec = RouteRecord("r", 1, 10.0, crossovers=ledger.events)
    back = RouteRecord.from_json(json.loads(json.dumps(rec.to_json())))
    assert back.crossovers == ledger.events
    assert RouteRecord.from_json({"route_id": "old", "seed": 1, "length_m": 1.0}).crossovers == []
    (tmp_path / "routes").mkdir()
    (tmp_path / "routes" / "r.json").write_text(json.dumps(back.to_json()))
    main([str(tmp_path)])
    with pytest.raises(SystemExit, match="no routes"):
        main([str(tmp_path / "missing")])

"""The flight recorder: the trace before an infraction is attached to it and survives the record's JSON."""

import json
import math
from types import SimpleNamespace

import numpy as np

from idvs.control.perception import Perception
from idvs.control.safety import SafetyRule, TrafficDecision
from idvs.eval.flight import FIELDS, FlightConfig, FlightRecorder, explain, governing_light
from idvs.eval.infractions import RouteMonitor
from idvs.eval.records import RouteRecord
from idvs.sim.signals import RED
from tests.eval.test_infractions import _cruise, _signal_world


class _Blind:
    """An agent with a perception (nothing seen) but no controller debug."""

    def last_perception(self):
        return Perception.empty()


def test_red_light_infraction_carries_the_seconds_before_it(suites, tmp_path):
    w = _signal_world(suites, RED)
    light, dist = governing_light(w)
    assert light == "R" and 5.0 < dist < 10.0  # placed 10 m before the entry, the front ~2.3 m ahead of it
    mon = RouteMonitor(w)
    rec = FlightRecorder(FlightConfig(seconds=1.0, every=5))
    agent = _Blind()
    for _ in range(80):
        c = _cruise(w)
        rec.update(agent, w, c)
        w.step(c)
        mon.update()
        rec.attach(mon)
    reds = [i for i in mon.infractions if i.type == "red_light"]
    assert len(reds) == 1
    ctx = reds[0].context
    assert ctx["fields"] == list(FIELDS)
    rows = [dict(zip(ctx["fields"], r, strict=True)) for r in ctx["rows"]]
    assert len(rows) == 4  # the last 1 s at one row per 5 steps (the line is crossed at ~1.3 s)
    ts = [r["t"] for r in rows]
    assert np.all(np.diff(ts) == 0.25) and ts[-1] <= reds[0].t
    assert all(r["light"] == "R" for r in rows)
    assert rows[-1]["light_m"] < rows[0]["light_m"] and rows[-1]["light_m"] < 2.0  # closing on the line
    assert all(r["p_red"] == 0.0 and r["rule"] is None for r in rows)  # what this agent had: a blank perception
    assert all(r["speed"] > 3.0 for r in rows)
    # later infractions do not rewrite the earlier one's context; the record keeps it through JSON
    back = RouteRecord.from_json(json.loads(json.dumps(RouteRecord("r", 1, 10.0, infractions=[reds[0]]).to_json())))
    assert back.infractions[0].context == ctx
    (tmp_path / "routes").mkdir()
    (tmp_path / "routes" / "r.json").write_text(json.dumps(back.to_json()))
    (line,) = explain([str(tmp_path)])
    assert line.startswith("r red_light") and "not seen" in line and "light R" in line
    # a stand-off of the record (idvs.eval.stops) is one more line
    so = {"t_s": 400.0, "duration_s": 190.0, "x_m": 1.0, "y_m": 2.0, "causes": {"obstacle_true": 185.0},
          "blocker_first": None, "blocker_last": {"kind": "vehicle", "id": 17, "along_m": 6.2, "offset_m": 0.4,
                                                  "speed_mps": 0.0}, "same_blocker": False, "open_at_end": True}
    (tmp_path / "routes" / "r.json").write_text(json.dumps({**back.to_json(), "stand_offs": [so]}))
    assert explain([str(tmp_path)])[1] == ("r stand_off              t   400.0  190 s at t 400 (obstacle_true 185) "
                                           "behind vehicle 17 at 6.2 m, 0.0 m/s")
    assert RouteRecord.from_json({**back.to_json(), "stand_offs": [so]}).stand_offs == [so]


def test_a_trace_row_carries_the_route_laws_weight_and_gate(suites):
    """The route law's weight, what set it and the plan's next junction node are in each row (session 28: seed
    7001's kerb strike needed a replay to learn its gate); no junction ahead (inf) is None, as JSON keeps it."""
    w = _signal_world(suites, RED)
    traffic = TrafficDecision(False, SafetyRule.NONE, 0, 0, "armed")
    dbg = SimpleNamespace(rule=SafetyRule.NONE, path_source="waypoints", overtake="", d_safe=12.0, traffic=traffic,
                          lamp=None, route_weight=0.333, route_gate="intent", junction_ahead_m=17.26)
    agent = SimpleNamespace(controller_debug=lambda: dbg, last_perception=Perception.empty)
    rec = FlightRecorder(FlightConfig(seconds=1.0, every=1))
    rec.update(agent, w, _cruise(w))
    dbg.junction_ahead_m = math.inf
    rec.update(agent, w, _cruise(w))
    rows = [dict(zip(FIELDS, r, strict=True)) for r in rec.rows]
    assert (rows[0]["route_w"], rows[0]["route_gate"], rows[0]["junction_m"]) == (0.33, "intent", 17.3)
    assert rows[1]["junction_m"] is None and rows[1]["rule"] == SafetyRule.NONE.value


def test_records_without_context_still_load():
    d = RouteRecord("r", 1, 10.0).to_json()
    d["infractions"] = [{"type": "red_light", "t": 1.0, "x": 0.0, "y": 0.0}]  # a record from before the recorder
    assert RouteRecord.from_json(d).infractions[0].context == {}


def _ctx(rows):
    keys = ("t", "speed", "rule", "p_red", "light", "light_m")
    return {"fields": list(FIELDS), "rows": [[dict(zip(keys, r, strict=True)).get(f) for f in FIELDS] for r in rows]}


def test_red_light_causes_from_hand_made_traces():
    from idvs.eval.flight import red_light_cause

    steady = [(t * 0.25, 8.0, "none", 0.1, "R", 16.0 - 2.0 * t) for t in range(9)]  # 16 m -> the line in 2 s
    assert red_light_cause(_ctx(steady)) == "not seen"
    seen = [(t, v, rule, 0.9, "R", d) for t, v, rule, _, _, d in steady]
    assert red_light_cause(_ctx(seen)) == "seen, not enforced"
    braking = [(t, v, "red_light" if t > 1 else "none", p, light, d) for t, v, _, p, light, d in seen]
    assert red_light_cause(_ctx(braking)) == "seen, stopped late"
    released = braking[:-1] + [(2.0, 1.0, "forced_crossover", 0.9, "R", 0.5)]
    assert red_light_cause(_ctx(released)) == "forced crossover"
    # released 1.5 s before the line, held by something else in between, then over: still the crossover's ...
    late = braking[:2] + [(0.5, 1.0, "forced_crossover", 0.9, "R", 3.0), (0.75, 0.0, "emergency_brake", 0.2, "R", 2.5)]
    late += [(1.0 + 0.25 * k, 0.9, "none", 0.1, "R", 2.0 - 0.5 * k) for k in range(5)]
    assert red_light_cause(_ctx(late)) == "forced crossover"
    # ... unless the red-light rule held the car again after the release
    held = late[:4] + [(1.0, 0.5, "red_light", 0.9, "R", 2.0)] + late[5:]
    assert red_light_cause(_ctx(held)) == "seen, stopped late"
    # held standing at the red 3 m before the line, then the head's P(red) sinks to 0.3 and the car drives over
    stood = [(0.25 * k, 0.0, "red_light", 0.85, "R", 3.0) for k in range(8)]
    stood += [(2.0 + 0.25 * k, 1.0 + k, "none", 0.3, "R", 3.0 - 0.75 * k) for k in range(4)]
    assert red_light_cause(_ctx(stood)) == "released at red"
    # the same with the head still sure of the red (the rule let go for another reason): not a release
    assert red_light_cause(_ctx([r[:3] + (0.9,) + r[4:] for r in stood])) == "seen, stopped late"
    # green until 0.5 s before the line at 8 m/s, 4 m away: 8 m of braking needed
    turned = [(t, v, "none", p, "G" if t < 1.5 else "R", d) for t, v, _, p, _, d in seen]
    assert red_light_cause(_ctx(turned)) == "turned red at the line"
    assert red_light_cause({}) == "unknown"


def test_a_crossover_the_lamp_check_started_is_named_so():
    """The row before the crossover read a lit green lamp (lamp_g >= 90, lamp_r <= 80, 30 below): "lamp release",
    else the forced one."""
    from idvs.eval.flight import red_light_cause

    keys = ("t", "speed", "rule", "p_red", "light", "light_m", "lamp_g", "lamp_r")
    rows = [(0.25 * k, 0.0, "red_light", 0.9, "R", 3.0, 20, 160) for k in range(6)]
    rows += [(1.5, 0.0, "red_light", 0.9, "R", 3.0, 112, 65)]
    rows += [(1.75 + 0.25 * k, 1.0 + k, "forced_crossover", 0.9, "R", 3.0 - k, 112, 65) for k in range(4)]

    def ctx(rs):
        return {"fields": list(FIELDS), "rows": [[dict(zip(keys, r, strict=True)).get(f) for f in FIELDS] for r in rs]}

    assert red_light_cause(ctx(rows)) == "lamp release"
    dark = [r[:6] + (20, 160) for r in rows]
    assert red_light_cause(ctx(dark)) == "forced crossover"
    # at night both lamps can read lit (adverse route 8, session 24: G 151, R 166 before a forced crossover after
    # 25 s at a red): no lamp release
    both = [r[:6] + (151, 166) for r in rows]
    assert red_light_cause(ctx(both)) == "forced crossover"
    # with the check's own verdict recorded (lamp_lit, session 25) it decides: a camera-source margin of 105 that
    # did not call 95 lit, or the dusk white read that calls a peak of 18 lit
    keys += ("lamp_lit",)
    assert red_light_cause(ctx([r[:6] + (95, 20, 0) for r in rows])) == "forced crossover"
    assert red_light_cause(ctx([r[:6] + (18, 62, 1) for r in rows])) == "lamp release"


def test_the_command_line_explains_a_record_and_refuses_a_missing_path(tmp_path, capsys):
    import json

    from idvs.eval.flight import main

    rec = {"route_id": "r0", "infractions": [{"type": "collision_layout", "t": 3.5}]}
    (tmp_path / "r0.json").write_text(json.dumps(rec))
    assert main([str(tmp_path)]) == 0
    assert capsys.readouterr().out.split() == ["r0", "collision_layout", "t", "3.5", "(no", "context)"]
    assert main([str(tmp_path / "none.json")]) == 2
    assert "none.json: not a run directory" in capsys.readouterr().err

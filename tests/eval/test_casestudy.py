"""Case studies A, B, C (idvs.eval.casestudy): the measures of a drive through each scenario, its key moments and
timeline, and the figure strip."""

from pathlib import Path

import cv2
import numpy as np

from idvs.eval.casestudy import FIELDS, CaseWatch
from idvs.eval.route_runner import RouteJob, run_route
from idvs.sim.geometry import wrap_angle
from idvs.sim.types import Control
from idvs.sim.world import World
from tests.eval.test_infractions import _cruise


def _spec(suites, kind):
    return next(s for s in suites["town_short"] if s.scenarios and s.scenarios[0].kind == kind)


def _cruise_left(w, v, lateral):
    """Like test_infractions._cruise, aiming `lateral` m left of the route."""
    e = w.ego
    i = min(w.route_index + 6, len(w.route.points) - 1)
    t = w.route.points[i] - w.route.points[i - 1]
    t = t / np.linalg.norm(t)
    d = w.route.points[i] + lateral * np.array([-t[1], t[0]]) - e.position
    err = float(wrap_angle(np.arctan2(d[1], d[0]) - e.heading))
    return Control(float(np.clip(-1.6 * err, -1, 1)), 0.5 if e.speed < v else 0.0, 0.0)


def _drive_through(w, watch, until_s, v=6.0, n=2400, lateral=0.0):
    for _ in range(n):
        c = _cruise_left(w, v, lateral) if lateral else _cruise(w, v)
        watch.update(None, c)
        w.step(c)
        if w.progress_m > until_s:
            break


def test_scenario_a_gap_and_moments(suites):
    w = World(_spec(suites, "A"))
    (case,) = [c for c in CaseWatch(w).cases if c.kind == "A"]
    jp = case.data["jp"]
    w.place_ego(jp.s_entry - 80.0, speed=6.0)
    watch = CaseWatch(w)
    _drive_through(w, watch, jp.s_exit + 12.0)  # through on its own, ignoring the light and the platoon
    (a,) = watch.summary()
    assert a["kind"] == "A" and a["reached"]
    m, mo = a["metrics"], a["moments"]
    assert mo["trigger"] < mo["entry"] < mo["exit"]
    assert m["wait_s"] == 0.0  # it never stood
    # the platoon was released at the trigger: at the entry some oncoming car was approaching the centre
    assert m["gap_accepted_s"] is not None and 0.0 < m["gap_accepted_s"] < 30.0
    assert isinstance(m["oncoming_passed"], int) and m["min_vehicle_m"] > 0.0
    rows = [dict(zip(a["timeline"]["fields"], r, strict=True)) for r in a["timeline"]["rows"]]
    assert a["timeline"]["fields"] == list(FIELDS) and len(rows) > 10
    assert np.all(np.diff([r["t"] for r in rows]) > 0)
    hz = [r["hazard_m"] for r in rows]
    assert hz[0] > hz[-1] and min(hz) < 0  # route distance to the entry falls through zero


def test_scenario_b_pass_and_clearance(suites):
    w = World(_spec(suites, "B"))
    (case,) = [c for c in CaseWatch(w).cases if c.kind == "B"]
    w.place_ego(case.data["s_obs"] - 95.0, speed=6.0)
    watch = CaseWatch(w)
    _drive_through(w, watch, case.data["s_obs"] - 20.0)
    w.place_ego(w.progress_m, speed=4.0, lateral=3.5)  # over to the oncoming lane by hand, then past it
    _drive_through(w, watch, case.data["s_obs"] + 25.0, v=4.0, n=400, lateral=3.5)
    (b,) = watch.summary()
    m = b["metrics"]
    assert b["reached"] and m["t_pass_s"] is not None and b["moments"]["pass"] == m["t_pass_s"]
    assert "pull_out" in b["moments"] and m["wait_s"] == 0.0
    assert m["min_clearance_m"] is not None and m["min_clearance_m"] > 0.5  # a lane over: ~3.5 - 1.9 m
    lat = [r[FIELDS.index("lateral_m")] for r in b["timeline"]["rows"]]
    assert max(lat) > 2.5


def test_scenario_c_in_the_route_record_with_a_strip(suites, tmp_path):
    spec = _spec(suites, "C")
    rec = run_route(RouteJob(spec.route_id, spec.seed, spec, "expert", "town_short", max_steps=400,
                             scene_dir=str(tmp_path / "s")),
                    tmp_path / "log.txt")
    (c,) = rec.scenarios
    m, mo = c["metrics"], c["moments"]
    assert c["kind"] == "C" and c["reached"]
    # the reaction watch's times merged in: she became visible, the expert braked, and kept its distance
    assert m["t_visible_s"] == rec.scenario_c[0]["t_visible_s"] and m["reaction_s"] is not None
    assert 0.0 <= m["brake_onset_s"] < 5.0 and mo["trigger"] <= mo["closest"]
    hz = [r[FIELDS.index("hazard_m")] for r in c["timeline"]["rows"] if r[FIELDS.index("hazard_m")] is not None]
    assert abs(min(hz) - m["min_dist_m"]) < 1.0  # the timeline (every 4th step) and the watch agree
    (png,) = sorted(Path(tmp_path / "s").glob("*.png"))
    assert png.name == f"{spec.route_id}__C0.png"
    img = cv2.imread(str(png))
    assert img.shape[0] >= 420 and img.shape[1] > 3 * 300  # one column per key moment (>= 3)

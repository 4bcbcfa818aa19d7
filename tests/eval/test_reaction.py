"""Scenario C's reaction watch (idvs.eval.reaction): visible / detected / brake times in the closed loop."""

from __future__ import annotations

from pathlib import Path

import pytest

from idvs.configio import ConfigError
from idvs.eval.reaction import HazardTiming, ReactionConfig, load_reaction_config
from idvs.eval.records import RouteRecord
from idvs.eval.route_runner import RouteJob, run_route
from idvs.eval.scoring import score_suite, suite_scenario_c
from idvs.eval.table import format_table2
from idvs.sim.scenarios import C_TRIGGER_M


def _scenario_c_route(suites):
    spec = next(s for s in suites["town_short"] if [x.kind for x in s.scenarios] == ["C"])
    return spec


def test_timing_differences_and_json():
    h = HazardTiming("C", 7, t_trigger_s=6.0, t_visible_s=7.25, t_detected_s=5.5, t_brake_s=7.4)
    assert h.reaction_s == pytest.approx(0.15) and h.detection_s == pytest.approx(-1.75)
    d = h.to_json()
    assert d["reaction_s"] == 0.15 and d["detection_s"] == -1.75 and "done" not in d
    assert HazardTiming("C", 1, t_visible_s=3.0).reaction_s is None
    assert HazardTiming("C", 1, t_brake_s=3.0).reaction_s is None


def test_suite_block_counts_and_medians_by_hand():
    rows = [HazardTiming("C", 1, 1.0, 2.0, 2.5, 2.2, min_dist_m=5.0, braking_at_visible=False).to_json(),
            HazardTiming("C", 1, 1.0, 2.0, None, 3.0, min_dist_m=3.0, braking_at_visible=True).to_json(),
            HazardTiming("C", 1, 1.0, 2.0, 1.0, 2.6, min_dist_m=1.0, braking_at_visible=False).to_json(),
            HazardTiming("C", 1).to_json()]  # never reached
    recs = [RouteRecord("r0", 0, 100.0, scenario_c=rows[:2]), RouteRecord("r1", 1, 100.0, scenario_c=rows[2:]),
            RouteRecord("r2", 2, 100.0)]
    s = suite_scenario_c(recs)
    assert (s["n"], s["triggered"], s["visible"], s["detected"], s["braked"], s["braking_at_visible"]) == (4, 3, 3, 2,
                                                                                                          3, 1)
    assert s["reaction_s_median"] == pytest.approx(0.6)  # of 0.2, 1.0, 0.6
    assert s["reaction_s_max"] == pytest.approx(1.0)
    assert s["detection_s_median"] == pytest.approx(-0.25)  # of 0.5, -1.0
    assert s["min_dist_m_median"] == pytest.approx(3.0)
    suite = score_suite(recs)
    assert suite.scenario_c == s
    line = format_table2(suite, "t").splitlines()[-1]
    assert line.startswith("scenario C (4 pedestrians, 3 stepped out): 3 visible, 2 detected, 3 braked for")
    assert "visible -> brake median 0.60 s (max 1.00 s)" in line and "min distance median 3.00 m" in line
    assert "scenario C" not in format_table2(score_suite(recs[2:]), "t")
    assert suite_scenario_c([RouteRecord("r", 0, 1.0)])["reaction_s_median"] is None


def test_config_loads_and_rejects_bad_values():
    assert load_reaction_config().rig == "tiny"
    with pytest.raises(ConfigError, match="detect_radius_m"):
        ReactionConfig(detect_radius_m=0.0)


def test_expert_sees_brakes_and_keeps_its_distance(suites, tmp_path: Path):
    """The expert on town_short's scenario-C route: she steps out when the ego is C_TRIGGER_M away, a front
    camera sees her only after she left the truck's cover, the expert's privileged perception has her
    before any camera does, and it brakes within a few steps of her becoming visible."""
    spec = _scenario_c_route(suites)
    rec = run_route(RouteJob(spec.route_id, spec.seed, spec, "expert", "town_short", max_steps=220),
                    tmp_path / "log.txt")
    (h,) = rec.scenario_c
    assert h["kind"] == "C" and h["camera"] == "rgb"
    assert h["t_trigger_s"] < h["t_visible_s"]  # hidden behind the truck until she steps out
    assert h["dist_at_visible_m"] < C_TRIGGER_M
    assert h["detection_s"] < 0  # ground-truth perception
    assert 0.0 <= h["reaction_s"] <= 0.5
    assert h["min_dist_m"] > 2.0


def test_an_agent_without_perception_sees_her_but_never_detects_her(suites, tmp_path: Path):
    """The lane follower (no perception, no controller debug): she still becomes visible on its reference
    cameras (the learned agents' rig, the same moment as for any agent), but it never detects her."""
    spec = _scenario_c_route(suites)
    rec = run_route(RouteJob(spec.route_id, spec.seed, spec, "lane_follow", "town_short", max_steps=260),
                    tmp_path / "log.txt")
    (h,) = rec.scenario_c
    assert h["t_visible_s"] is not None and h["t_visible_s"] > h["t_trigger_s"]
    assert h["t_detected_s"] is None and h["detection_s"] is None

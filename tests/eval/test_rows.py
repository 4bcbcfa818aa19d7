"""paper_repro.rows: one Table 2 row per results directory, numbers as the scorer gives them."""

from __future__ import annotations

from pathlib import Path

from idvs.eval.records import Infraction, RouteRecord
from idvs.eval.results import write_results, write_route
from paper_repro.rows import HEADER, HEADER_RULE, row


def test_a_row_carries_the_suite_means_stds_rates_and_reaction(tmp_path: Path):
    c = {"kind": "C", "ped_uid": 1, "t_trigger_s": 1.0, "t_visible_s": 2.0, "t_brake_s": 2.4, "reaction_s": 0.4,
         "detection_s": 0.1, "t_detected_s": 2.1, "braking_at_visible": False, "min_dist_m": 5.0}
    recs = [RouteRecord("r0", 7001, 1000.0, completed_m=500.0, status="Failed - Agent got blocked",
                        infractions=[Infraction("red_light", 3.0, 0.0, 0.0)], scenario_c=[c],
                        latency_ms={"step": {"p50": 20.0, "p95": 30.0, "n": 10}}),
            RouteRecord("r1", 7002, 1000.0, completed_m=1000.0, reached_end=True, status="Completed",
                        scenario_c=[{**c, "t_brake_s": 2.2, "reaction_s": 0.2}],
                        latency_ms={"step": {"p50": 30.0, "p95": 40.0, "n": 10}})]
    for r in recs:
        write_route(tmp_path, r)
    write_results(tmp_path, {"agent": "interfuser_dvs", "suite": "town_long", "seeds_arg": [7001, 7002]})
    line = row(tmp_path)
    cells = [x.strip() for x in line.strip("|").split("|")]
    assert cells[:4] == ["interfuser_dvs", "town_long", "7001,7002", "2"]
    assert cells[4] == "67.50 +- 45.96"  # DS: 50 * 0.7 and 100 * 1.0
    assert cells[5] == "75.0 +- 35.4" and cells[6] == "0.850 +- 0.212"
    assert cells[10] == "2.00"  # sum over routes of n / completed km (the scorer's): 1 / 0.5 km
    assert cells[11] == "1/0/0" and cells[12] == "0.30 (2/2 braked)" and cells[13] == "25.0"
    assert HEADER.count("|") == HEADER_RULE.count("|")
    assert row(tmp_path / "results.json") == line  # a committed record (the results JSON alone) reads the same

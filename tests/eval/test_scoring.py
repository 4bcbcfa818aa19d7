"""Leaderboard 1.0 scoring against hand-computed numbers (statistics_manager.py semantics)."""

from __future__ import annotations

import math

import pytest

from idvs.eval.records import INFRACTION_TYPES, Infraction, RouteRecord
from idvs.eval.scoring import (
    ScoringConfig,
    SuiteScore,
    load_scoring_config,
    score_route,
    score_suite,
)
from idvs.eval.table import PAPER_TABLE2, format_route_table, format_table2, load_paper_table2


def _inf(kind: str, n: int = 1) -> list[Infraction]:
    return [Infraction(kind, t=float(i), x=0.0, y=0.0) for i in range(n)]


def _rec(route_id: str = "r", **kw) -> RouteRecord:
    kw.setdefault("seed", 0)
    kw.setdefault("length_m", 1000.0)
    return RouteRecord(route_id=route_id, **kw)


def test_yaml_penalties_equal_dataclass_defaults():
    assert load_scoring_config() == ScoringConfig()
    cfg = ScoringConfig()
    assert (cfg.collision_pedestrian, cfg.collision_vehicle, cfg.collision_layout) == (0.50, 0.60, 0.65)
    assert (cfg.red_light, cfg.stop_sign, cfg.min_route_km) == (0.70, 0.80, 0.001)
    for k in ("route_deviation", "route_timeout", "vehicle_blocked"):
        assert cfg.penalty(k) == 1.0


def test_yaml_paper_table2_equals_constant():
    assert load_paper_table2() == PAPER_TABLE2


def test_multiple_infractions_of_one_type_and_outside_lanes():
    # 2 vehicle collisions + 1 red light + 10 % outside route lanes: IS = 0.6^2 * 0.7 * 0.9 = 0.2268
    r = score_route(
        _rec(
            infractions=_inf("collision_vehicle", 2) + _inf("red_light"),
            outside_route_lanes_pct=10.0,
            reached_end=True,
            completed_m=1000.0,
        )
    )
    assert r.RC == 100.0
    assert r.IS == pytest.approx(0.2268, abs=1e-12)
    assert r.DS == pytest.approx(22.68, abs=1e-10)
    assert r.status == "Completed"  # derived from reached_end when the runner left "Started"


def test_every_penalised_type():
    # 1 pedestrian, 1 layout, 1 stop sign: 0.5 * 0.65 * 0.8 = 0.26
    r = score_route(
        _rec(
            infractions=_inf("collision_pedestrian") + _inf("collision_layout") + _inf("stop_sign"),
            reached_end=True,
        )
    )
    assert r.IS == pytest.approx(0.26, abs=1e-12)
    assert r.DS == pytest.approx(26.0, abs=1e-10)


def test_route_not_reaching_end():
    # 450 of 1000 m, one pedestrian collision: RC 45, IS 0.5, DS 22.5
    r = score_route(_rec(completed_m=450.0, infractions=_inf("collision_pedestrian")))
    assert (r.RC, r.IS) == (pytest.approx(45.0), pytest.approx(0.5))
    assert r.DS == pytest.approx(22.5)
    assert r.status == "Failed"


def test_rc_clipped_and_reached_end_wins():
    assert score_route(_rec(completed_m=1500.0)).RC == 100.0  # clipped to 100
    assert score_route(_rec(completed_m=-5.0)).RC == 0.0
    assert score_route(_rec(completed_m=990.0, reached_end=True)).RC == 100.0  # ROUTE_COMPLETED -> 100
    assert score_route(_rec(length_m=0.0, completed_m=0.0)).RC == 0.0


def test_route_ending_infractions_carry_no_penalty():
    r = score_route(
        _rec(
            completed_m=300.0,
            infractions=_inf("route_timeout") + _inf("route_deviation") + _inf("vehicle_blocked"),
        )
    )
    assert r.IS == 1.0 and r.RC == pytest.approx(30.0) and r.DS == pytest.approx(30.0)
    # the leaderboard sets "Agent timed out" first; later events (deviation, blocked) overwrite it
    assert r.status == "Failed - Agent got blocked"
    assert score_route(_rec(infractions=_inf("route_timeout"))).status == "Failed - Agent timed out"


def test_crashed_route_keeps_rc_of_what_was_completed():
    r = score_route(
        _rec(
            length_m=1200.0,
            completed_m=300.0,
            infractions=_inf("collision_vehicle"),
            status="Crashed - RuntimeError: boom",
        )
    )
    assert r.RC == pytest.approx(25.0) and r.IS == pytest.approx(0.6) and r.DS == pytest.approx(15.0)
    assert r.status == "Crashed - RuntimeError: boom"  # runner/evaluator status is kept


def test_score_route_does_not_mutate_its_input():
    rec = _rec(reached_end=True)
    out = score_route(rec)
    assert out.DS == 100.0 and rec.DS == 0.0


def _three_routes() -> list[RouteRecord]:
    return [
        # r1: 2 km, completed, 1 vehicle collision -> RC 100, IS .6, DS 60; 2.0 km -> 0.5 vehicle/km
        _rec(
            "r1", length_m=2000.0, reached_end=True, status="Completed", infractions=_inf("collision_vehicle")
        ),
        # r2: 1 km, half done, vehicle + red light, 20 % outside lanes -> RC 50, IS .6*.7*.8 = .336, DS 16.8
        #     0.5 km -> 2.0 vehicle/km, 2.0 red light/km, 2.0 outside-lanes events/km
        _rec(
            "r2",
            length_m=1000.0,
            completed_m=500.0,
            outside_route_lanes_pct=20.0,
            infractions=_inf("collision_vehicle") + _inf("red_light") + _inf("route_deviation"),
        ),
        # r3: crashed at the start with one layout collision -> RC 0, IS .65, DS 0;
        #     km = max(0, 0.001) -> 1 / 0.001 = 1000 layout/km
        _rec("r3", length_m=1500.0, infractions=_inf("collision_layout"), status="Crashed - RuntimeError: x"),
    ]


def test_suite_means_std_and_per_km_sum():
    s = score_suite(_three_routes())
    assert s.n_routes == 3
    assert s.DS == pytest.approx((60.0 + 16.8 + 0.0) / 3)
    assert s.RC == pytest.approx(50.0)
    assert s.IS == pytest.approx((0.6 + 0.336 + 0.65) / 3)
    # sample std with n - 1: DS deviations 34.4, -8.8, -25.6
    ds_mean = 76.8 / 3
    exp_ds_std = math.sqrt(sum((x - ds_mean) ** 2 for x in (60.0, 16.8, 0.0)) / 2)
    assert s.DS_std == pytest.approx(exp_ds_std)
    assert s.RC_std == pytest.approx(50.0)  # sqrt((50^2 + 0 + 50^2) / 2)
    # per-km: a sum over routes of count_r / max(RC_r/100 * len_r/1000, 0.001), not total/total
    assert s.per_km.collision_vehicle == pytest.approx(0.5 + 2.0)
    assert s.per_km.collision_vehicle != pytest.approx(2 / 2.5)
    assert s.per_km.red_light == pytest.approx(2.0)
    assert s.per_km.route_deviation == pytest.approx(2.0)
    assert s.per_km.collision_layout == pytest.approx(1000.0)  # zero-km guard 0.001
    assert s.per_km.collision_pedestrian == 0.0
    assert s.outside_route_lanes_per_km == pytest.approx(2.0)
    assert s.outside_route_lanes_pct == pytest.approx(20.0 / 3)
    assert s.counts.collision_vehicle == 2 and s.counts.collision_layout == 1
    assert s.completed_km == pytest.approx(2.5)
    assert [f.route_id for f in s.failed] == ["r2", "r3"]
    assert s.failed[0].status == "Failed - Agent deviated from the route"
    assert s.n_crashed == 1


def test_zero_km_guard_alone():
    # a route with RC 0 and 2 pedestrian collisions: 2 / 0.001 = 2000 /km
    s = score_suite([_rec(infractions=_inf("collision_pedestrian", 2))])
    assert s.per_km.collision_pedestrian == pytest.approx(2000.0)


def test_single_route_std_is_none_and_empty_suite():
    s = score_suite([_rec(reached_end=True)])
    assert s.DS == 100.0 and s.DS_std is None and s.RC_std is None and s.IS_std is None
    e = score_suite([])
    assert e.n_routes == 0 and e.DS == 0.0 and e.DS_std is None


def test_suite_json_round_trip():
    s = score_suite(_three_routes())
    d = s.to_json()
    assert set(d["per_km"]) == set(INFRACTION_TYPES)
    assert SuiteScore.from_json(d) == s


def test_table2_layout():
    s = score_suite(_three_routes())
    text = format_table2(s, "ours (test town)", reference=PAPER_TABLE2)
    lines = text.splitlines()
    assert "ours (test town)" in lines[0] and "paper: CARLA Town05 Long" in lines[0]
    body = {ln.split("  ")[0].strip(): ln for ln in lines[2:13]}
    assert list(body) == [
        "Driving Score (DS)",
        "Route Completion (RC)",
        "Infraction Score (IS)",
        "Collision (Pedestrian)",
        "Collision (Vehicle)",
        "Collision (Layout)",
        "Red Light Infraction",
        "Stop Sign Infraction",
        "Route Deviation",
        "Route Timeout",
        "Vehicle Blocked",
    ]
    assert "77.200" in body["Driving Score (DS)"] and "100.000%" in body["Route Completion (RC)"]
    assert "0.772" in body["Infraction Score (IS)"]
    assert "2.500 /km" in body["Collision (Vehicle)"] and "0.036 /km" in body["Collision (Vehicle)"]
    assert "0.008 /km" in body["Collision (Pedestrian)"]
    routes = format_route_table([score_route(r) for r in _three_routes()])
    assert routes.splitlines()[0].split() == [
        "route_id",
        "seed",
        "length_m",
        "RC",
        "IS",
        "DS",
        "status",
        "wall_s",
    ]
    assert "Crashed - RuntimeError: x" in routes

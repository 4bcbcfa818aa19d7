"""Controller config: YAML defaults, strict loading."""

import subprocess
import sys
from dataclasses import replace

import pytest

from idvs.configio import ConfigError
from idvs.control.config import (
    DEFAULT_CONFIG_PATH,
    ControllerConfig,
    controller_config_from_dict,
    load_controller_config,
)


def test_default_yaml_equals_dataclass_defaults():
    assert load_controller_config() == ControllerConfig()


def test_paper_constants():
    c = ControllerConfig()
    assert (c.planner.d_min, c.planner.d_max) == (4.0, 50.0)
    assert c.collision.horizons == (0.0, 0.5, 0.75, 1.0, 1.5, 2.0)
    assert (c.collision.buffer, c.collision.v_max, c.collision.emergency_min_distance) == (2.0, 6.5, 3.0)
    assert (c.traffic.light_threshold, c.traffic.forced_crossover_steps) == (0.7, 1000)
    assert (c.turn_pid.kp, c.turn_pid.ki, c.turn_pid.kd, c.turn_pid.n) == (1.25, 0.75, 0.3, 40)
    assert (c.speed_pid.kp, c.speed_pid.ki, c.speed_pid.kd, c.speed_pid.n) == (5.0, 0.5, 1.0, 40)
    assert c.tracker.alpha_scale == 0.4


def test_unknown_key_names_file_and_field(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("tracker:\n  match_gate: 2.0\n  bogus: 1\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*tracker.*bogus"):
        load_controller_config(p)
    p.write_text("nonsense: 1\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*nonsense"):
        load_controller_config(p)


def test_wrong_type_names_field(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("planner:\n  d_min: fast\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*planner\.d_min.*number"):
        load_controller_config(p)
    p.write_text("traffic:\n  forced_crossover_steps: 10.5\n")
    with pytest.raises(ValueError, match=r"traffic\.forced_crossover_steps.*integer"):
        load_controller_config(p)
    p.write_text("tracker:\n  velocity_source: magic\n")
    with pytest.raises(ValueError, match=r"tracker\.velocity_source"):
        load_controller_config(p)


def test_partial_override_and_invariants():
    c = controller_config_from_dict({"turn_pid": {"kp": 2.0}, "collision": {"buffer": 2.5}})
    assert c.turn_pid.kp == 2.0 and c.turn_pid.ki == 0.75 and c.collision.buffer == 2.5
    with pytest.raises(ValueError, match="horizons"):
        controller_config_from_dict({"collision": {"horizons": [0.0, 1.0]}})
    with pytest.raises(ValueError, match="d_min"):
        controller_config_from_dict({"planner": {"d_min": 60.0}})


def test_default_path_exists():
    assert DEFAULT_CONFIG_PATH.is_file()


def test_invariants_hold_without_asserts():
    """Invariants raise ConfigError (not assert): they still hold under `python -O`."""
    code = ("from idvs.control.config import controller_config_from_dict as f\n"
            "try:\n    f({'turn_pid': {'n': 0}})\n"
            "except Exception as e:\n    print(type(e).__name__)\n")
    out = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "ConfigError"


def test_learned_agents_config_overrides_only_what_it_says():
    """learned.yaml = the defaults + the tracker velocity, lateral, LiDAR-check, traffic and overtake settings it
    documents."""
    from dataclasses import replace

    from idvs.control.config import LEARNED_CONFIG_PATH, ControllerConfig, load_controller_config

    learned = load_controller_config(LEARNED_CONFIG_PATH)
    base = ControllerConfig()
    assert learned == replace(
        base,
        tracker=replace(base.tracker, velocity_source="window", velocity_window_s=0.5, heading_from_velocity_above=2.0),
        lateral=replace(base.lateral, aim_fallback="far_waypoint", route_keeping=True, route_max_m=2.0,
                        route_turns=True, plan_path=True, route_lane_change_after_m=10.0, route_roundabouts=True),
        lidar_check=replace(base.lidar_check, enabled=True, trim_free_space=True, trim_max_m=0.6),
        traffic=replace(base.traffic, red_release_steps=20, forced_crossover_steps=500, cross_clear_steps=40,
                        green_evidence_steps=0, green_after_steps=100, lamp_green_steps=10,
                        lamp_green_after_steps=20, lamp_abort_steps=10, lamp_abort_decel=4.0,
                        lamp_abort_min_m=2.0, lamp_crossover_speed=4.0),
        overtake=replace(base.overtake, enabled=True, queue_speed=2.0, queue_resets_wait=True),
        lamp_check=replace(base.lamp_check, enabled=True, source="camera", green_margin=105))
    # session 26's arm, adopted in session 27, is learned.yaml; the A/B arm of that adoption (learned_session24.yaml)
    # is learned.yaml as sessions 24-26 drove it, and the arms written against it extend that
    s26 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_s26.yaml")
    assert s26 == learned
    side = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_side_on.yaml")
    assert side == replace(learned, lamp_check=replace(learned.lamp_check, side_on_px=2))
    s27 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_s27.yaml")
    assert s27 == replace(side, traffic=replace(learned.traffic, lamp_red_hold=True))
    s24 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_session24.yaml")
    assert s24 == replace(
        learned, traffic=replace(learned.traffic, lamp_abort_steps=0, lamp_crossover_speed=None),
        overtake=replace(learned.overtake, queue_speed=0.5, queue_resets_wait=False),
        lamp_check=replace(learned.lamp_check, source="view", green_margin=90))
    learned = s24
    # the A/B arm of the lamp's adoption (session 24) is learned.yaml without it
    s23 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_session23.yaml")
    assert s23 == replace(learned, lamp_check=replace(learned.lamp_check, enabled=False),
                          traffic=replace(learned.traffic, lamp_green_steps=0))
    # the A/B baseline arm is learned.yaml without junction traffic as evidence
    no_junction = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_no_junction.yaml")
    assert no_junction == replace(learned, traffic=replace(learned.traffic, cross_clear_steps=0,
                                                           green_evidence_steps=0))
    green = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_green_evidence.yaml")
    assert green == replace(learned, traffic=replace(learned.traffic, green_evidence_steps=10))
    s20 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_session20.yaml")
    s21 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_session21.yaml")
    assert s21 == replace(s23, lateral=replace(s23.lateral, route_roundabouts=False))
    gate = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_crossover_gate.yaml")
    assert gate == replace(learned, traffic=replace(learned.traffic, crossover_clear_steps=160, crossover_min_speed=1.5,
                                                    forced_crossover_speed=4.0))
    assert s20 == replace(s21, lidar_check=replace(s21.lidar_check, trim_free_space=False))
    cap = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_crossover_cap.yaml")
    assert cap == replace(gate, traffic=replace(gate.traffic, crossover_gate_max_steps=700))
    net = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_unexplained.yaml")
    assert net == replace(learned, lidar_check=replace(learned.lidar_check, unexplained_range_m=8.0))
    carve = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_carve.yaml")
    assert carve == replace(learned, lidar_check=replace(learned.lidar_check, carve_free_space=True))
    queue = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_overtake_queue.yaml")
    assert queue == replace(learned, overtake=replace(learned.overtake, queue_speed=2.0, queue_resets_wait=True))
    both = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_carve_queue.yaml")
    assert both == replace(carve, overtake=queue.overtake)
    cam = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_lamp_camera.yaml")
    assert cam == replace(learned, lamp_check=replace(learned.lamp_check, source="camera", green_margin=105))
    s25 = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_s25.yaml")
    assert s25 == replace(both, lamp_check=cam.lamp_check)
    lamp_red = load_controller_config(LEARNED_CONFIG_PATH.parent / "learned_lamp_red.yaml")
    assert lamp_red == replace(learned, traffic=replace(learned.traffic, lamp_red_first=True))


def test_a_controller_yaml_extends_another(tmp_path):
    """``extends: learned`` reads configs/control/learned.yaml first and lays the file's keys over it (the model
    configs' mechanism, ``configio.read_extends``); an unknown parent and a loop are errors naming the file."""
    from idvs.control.config import LEARNED_CONFIG_PATH

    child = tmp_path / "child.yaml"
    child.write_text("extends: learned\ntraffic:\n  cross_clear_steps: 7\n")
    c, base = load_controller_config(child), load_controller_config(LEARNED_CONFIG_PATH)
    assert c.traffic.cross_clear_steps == 7 and c.traffic.forced_crossover_steps == base.traffic.forced_crossover_steps
    assert replace(c, traffic=base.traffic) == base
    (tmp_path / "grand.yaml").write_text(f"extends: {child}\nlateral:\n  route_keeping: false\n")
    g = load_controller_config(tmp_path / "grand.yaml")
    assert not g.lateral.route_keeping and g.traffic.cross_clear_steps == 7
    (tmp_path / "arm").mkdir()  # a relative path is read beside the extending file, wherever the cwd is
    (tmp_path / "arm" / "rel.yaml").write_text("extends: ../grand.yaml\ntraffic:\n  cross_clear_steps: 9\n")
    r = load_controller_config(tmp_path / "arm" / "rel.yaml")
    assert not r.lateral.route_keeping and r.traffic.cross_clear_steps == 9
    (tmp_path / "bad.yaml").write_text("extends: nowhere\n")
    with pytest.raises(ConfigError, match="unknown controller config 'nowhere'"):
        load_controller_config(tmp_path / "bad.yaml")
    (tmp_path / "a.yaml").write_text(f"extends: {tmp_path / 'b.yaml'}\n")
    (tmp_path / "b.yaml").write_text(f"extends: {tmp_path / 'a.yaml'}\n")
    with pytest.raises(ConfigError, match="loops back to itself"):
        load_controller_config(tmp_path / "a.yaml")

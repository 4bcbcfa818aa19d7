"""paper_repro.crossover_gate: the gate's release moments against a hand-built signal cycle, and the crossing flag
through the controller's own junction_scene."""

import pickle

import numpy as np
import pytest

from paper_repro.crossover_gate import crossing_flags, gate_outcome, main

DT = 0.05
CYCLE = "G" * 280 + "Y" * 60 + "R" * 400  # 14 s green, 3 s yellow, 20 s red: 37 s at 20 Hz


def _light(cycles: int) -> np.ndarray:
    return np.array(list(CYCLE * cycles))


def test_with_no_crossers_the_gate_releases_at_once_and_only_green_moments_are_good():
    light = _light(3)  # 111 s; moments o = 5, 6, ..., 95 s
    out = gate_outcome(light, np.zeros(len(light), bool), 0, cross_s=2.5)
    # good: o mod 37 in [0, 14) (the 3 s yellow covers the 2.5 s to the line): o = 5..13, 37..50, 74..87
    assert (out["good"], out["bad"], out["never"]) == (9 + 14 + 14, 91 - 37, 0)
    assert max(out["waits"]) == 0.0


def test_crossers_outside_the_green_make_every_release_good():
    light = _light(3)
    crossing = light != "G"  # cross traffic moves whenever the ego's light is not green
    out = gate_outcome(light, crossing, 20, cross_s=2.5)  # 1 s clear: a release 1 s into the ego's green
    assert out["bad"] == 0
    assert out["never"] == 8  # o = 88..95 s: the third cycle's green is over and the stand ends before the next
    assert out["good"] == 91 - 8
    never = gate_outcome(light, crossing, 400, cross_s=2.5)  # 20 s clear never happens
    assert never["good"] == never["bad"] == 0 and never["never"] == 91


def test_crossing_flags_use_the_controller_scene_and_its_speed_threshold():
    # ego frame: x ahead, y left; columns x, y, vx, vy
    rows = [{"tracks": np.array([[12.0, 5.0, 0.0, -2.0]])},  # crossing at 2 m/s
            {"tracks": np.array([[12.0, 1.0, -6.0, 0.0]])},  # oncoming: along the ego's axis
            {"tracks": np.zeros((0, 4))}]
    assert crossing_flags(rows, "tracks", 1.5).tolist() == [True, False, False]
    assert crossing_flags(rows, "tracks", 3.0).tolist() == [False, False, False]


def test_sweep_reads_logged_stands_and_refuses_an_empty_folder(tmp_path, capsys):
    with pytest.raises(SystemExit, match="no logged stands"):
        main(["sweep", str(tmp_path)])
    light = _light(2)
    cross = light != "G"
    rows = [{"light": s, "tracks": np.array([[10.0, 4.0, 0.0, 5.0]]) if c else np.zeros((0, 4)),
             "truth": np.zeros((0, 4))} for s, c in zip(light, cross, strict=True)]
    with open(tmp_path / "r.pkl", "wb") as f:
        pickle.dump({"route": "r", "rows": rows}, f)
    main(["sweep", str(tmp_path), "--speeds", "3.0", "--clear-s", "1", "--json", str(tmp_path / "s.json")])
    import json

    res = json.loads((tmp_path / "s.json").read_text())
    tracks = [g for g in res["gates"] if g["source"] == "tracks"][0]
    truth = [g for g in res["gates"] if g["source"] == "truth"][0]
    assert tracks["bad"] == 0 and tracks["good"] > 0  # the tracks show the cross traffic: every release good
    assert truth["bad"] > 0  # no truth vehicles: the gate is open, releases at once, also at red

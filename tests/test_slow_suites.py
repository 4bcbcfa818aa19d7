"""Slow tier (`pytest -m slow`): whole suites closed loop. Deterministic given the code and seeds."""

import json

import pytest

from idvs.cli import main


@pytest.mark.slow
def test_expert_on_town_short(tmp_path):
    out = tmp_path / "short"
    assert main(["eval", "--agent", "expert", "--suite", "town_short", "--workers", "2", "--out", str(out),
                 "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert len(res["routes"]) == 6
    assert res["suite"]["DS"] > 85.0  # measured 95.35 at commit a0a668c
    assert all(i["type"] != "collision_pedestrian" for r in res["routes"] for i in r["infractions"])

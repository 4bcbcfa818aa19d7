"""Slow tier (`pytest -m slow`): whole suites closed loop. Deterministic given the code and seeds."""

import json
from pathlib import Path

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


# What the shipped checkpoints scored on town_short when they were shipped (docs/results/town_short_shipped.json,
# written from the results.json of `idvs eval --agent A --suite town_short --workers 2`).
SHIPPED_PATH = Path(__file__).resolve().parents[1] / "docs" / "results" / "town_short_shipped.json"
SHIPPED = json.loads(SHIPPED_PATH.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("agent", sorted(SHIPPED["agents"]))
def test_shipped_checkpoint_reproduces_town_short(tmp_path, agent):
    from idvs.eval.run_manifest import machine

    doc = SHIPPED["agents"][agent]
    if doc.get("machine") != machine():
        pytest.skip(f"recorded on {doc.get('machine')}, this is {machine()}: a closed-loop drive reproduces only "
                    "on the same CPU fingerprint (idvs.eval.run_manifest.machine)")
    out = tmp_path / agent
    assert main(["eval", "--agent", agent, "--suite", "town_short", "--workers", "2", "--out", str(out),
                 "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    manifest = json.loads((out / "run_manifest.json").read_text())
    assert manifest["identity"]["checkpoint"] == doc["checkpoint_sha256"]  # the shipped file, unchanged
    assert len(res["routes"]) == doc["routes"]
    assert res["suite"]["DS"] == pytest.approx(doc["DS"], abs=2.0)

"""`idvs repro table2`: a real (step-limited) closed-loop run tabulated beside the paper's Table 2, resumable,
re-readable from the recorded run; bad input fails in one line before anything drives."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from idvs.cli import main
from idvs.eval.table import load_paper_table2
from paper_repro.table2 import ROW_LABELS, column_from_results


def test_table2_drives_tabulates_and_resumes(tmp_path, capsys):
    out = tmp_path / "t2"
    argv = ["repro", "table2", "--agent", "expert", "--quick", "--max-routes", "2", "--max-steps", "60",
            "--workers", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    md = (out / "table2.md").read_text()
    lines = md.splitlines()
    assert lines[0] == "| Metric | ours: town_short (expert) | paper: CARLA Town05 Long |"
    assert [ln.split("|")[1].strip() for ln in lines[2:2 + len(ROW_LABELS)]] == list(ROW_LABELS)
    assert "| Driving Score (DS) |" in md and "77.20 |" in md  # the paper's DS in its own column
    doc = json.loads((out / "table2.json").read_text())
    (col,) = doc["columns"]
    run = out / "runs" / "expert_town_short_steps60"
    res = json.loads((run / "results.json").read_text())
    assert col["DS"] == pytest.approx(res["suite"]["DS"]) and col["n_routes"] == 2 == len(res["routes"])
    assert col["seeds"] == [2001, 2002] and col["provenance"]["max_steps"] == 60
    assert col["provenance"]["commit"] and col["provenance"]["suite_routes"]
    paper = load_paper_table2()
    assert doc["paper"]["DS"] == paper.DS and doc["paper"]["per_km"]["collision_vehicle"] == 0.036
    rows = list(csv.DictReader((out / "table2.csv").open()))
    assert {r["column"] for r in rows} == {"ours: town_short (expert)", paper.label}
    assert len(rows) == 2 * len(ROW_LABELS)
    # a rerun resumes the finished run: no route drives again, the tables are rewritten the same
    mtimes = {p.name: p.stat().st_mtime_ns for p in (run / "routes").iterdir()}
    assert main(argv) == 0
    assert mtimes == {p.name: p.stat().st_mtime_ns for p in (run / "routes").iterdir()}
    assert json.loads((out / "table2.json").read_text())["columns"] == doc["columns"]
    # the recorded run read back with --from gives the same column, without driving
    assert main(["repro", "table2", "--from", str(run), "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "table2.json").read_text())["columns"]
    assert [{k: v for k, v in c.items() if k != "source"} for c in again] == \
        [{k: v for k, v in c.items() if k != "source"} for c in doc["columns"]]
    capsys.readouterr()


def test_table2_reads_a_committed_record():
    """The committed town_long record of the expert (docs/results/closed_loop) as a column: its numbers."""
    from pathlib import Path

    rec = Path(__file__).resolve().parents[1] / "docs/results/closed_loop/town_long_expert.json"
    c = column_from_results(rec)
    d = json.loads(rec.read_text())["suite"]
    assert (c.DS, c.RC, c.n_routes) == (d["DS"], d["RC"], 10) and c.label == "ours: town_long (expert)"
    assert c.provenance["manifest"].endswith("town_long_expert.manifest.json")


@pytest.mark.parametrize("args, msg", [
    (["--quick", "--suite", "town_long"], "--quick runs town_short"),
    (["--from", "/nonexistent/run"], "no results.json"),
    (["--agent", "expert,interfuser", "--checkpoint", "x.safetensors"], "--checkpoint needs exactly one --agent"),
    (["--agent", "nope", "--quick"], "unknown agent 'nope'"),
])
def test_table2_bad_input_fails_in_one_line(tmp_path, args, msg):
    out = tmp_path / "never"
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "table2", *args, "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and msg in lines[0]
    assert not (out / "table2.md").exists()


def test_table2_refuses_an_unfinished_run(tmp_path):
    from idvs.configio import ConfigError

    (tmp_path / "results.json").write_text(json.dumps({"meta": {"pending": [["r", 1]]}, "suite": {}}))
    with pytest.raises(ConfigError, match="not finished"):
        column_from_results(tmp_path)


def test_table1_has_the_papers_seven_rows_then_ours_over_seeds(tmp_path, capsys):
    """The paper's Table 1 as published (tab:comparison) from config, then our agent over three seeds."""
    from paper_repro.table1 import load_paper_table1

    _, rows = load_paper_table1()
    assert [(r.method, r.DS, r.RC, r.IS) for r in rows] == [
        ("M2DA", 85.34, None, None), ("ReasonNet", 79.95, 89.89, 0.89), ("InterFuserDVS (paper)", 77.20, 100.0, 0.77),
        ("InterFuser", 76.18, 88.23, 0.84), ("TCP", 75.14, 85.63, 0.87), ("LAV", 61.85, 94.46, 0.64),
        ("TransFuser", 61.18, 86.69, 0.71)]
    out = tmp_path / "t1"
    assert main(["repro", "table1", "--agent", "expert", "--suite", "town_short", "--seeds", "2001,2002,2003",
                 "--max-steps", "30", "--workers", "1", "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "table1.json").read_text())
    (ours,) = doc["ours"]
    assert ours["agent"] == "expert" and ours["seeds"] == [2001, 2002, 2003] and ours["n_routes"] == 3
    assert ours["DS_std"] is not None
    md = (out / "table1.md").read_text().splitlines()
    assert md[2].startswith("| paper: CARLA leaderboard (rank 1) | M2DA | 85.34 | - | - |")
    assert md[9].startswith("| ours: town_short | expert |") and md[9].endswith("| 3 (2001, 2002, 2003) |")
    capsys.readouterr()

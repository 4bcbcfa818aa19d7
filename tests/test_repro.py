"""`idvs repro table2`: a real (step-limited) closed-loop run tabulated beside the paper's Table 2, resumable,
re-readable from the recorded run; bad input fails in one line before anything drives."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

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
    assert "today's default drive" in md and "not today's" not in md  # driven now: today's identity
    capsys.readouterr()


def test_a_record_of_an_older_config_is_not_called_todays_default_drive(tmp_path):
    """A recorded column is "today's default drive" only when its whole identity is what `idvs eval` would drive
    with today's configs; a run made before an option existed names the key (absent there) and both hashes."""
    from paper_repro.runs import default_drive_difference, default_drive_note

    out = tmp_path / "t2"
    assert main(["repro", "table2", "--agent", "expert", "--quick", "--max-routes", "1", "--max-steps", "10",
                 "--workers", "1", "--out", str(out), "--quiet"]) == 0
    run = out / "runs" / "expert_town_short_steps10"
    assert default_drive_difference(column_from_results(run)) is None
    man = run / "run_manifest.json"
    m = json.loads(man.read_text())
    del m["configs"]["agent"]["traffic"]["green_after_steps"]  # as a run from before that option was made
    m["identity"]["agent_config"] = "0123456789abcdef"
    man.write_text(json.dumps(m))
    note = default_drive_note(column_from_results(run))
    assert note.startswith("not today's default drive: agent config") and "0123456789abcdef there" in note
    assert "(1 keys: traffic.green_after_steps absent -> " in note
    assert main(["repro", "table2", "--from", str(run), "--out", str(tmp_path / "r")]) == 0
    assert "traffic.green_after_steps absent" in (tmp_path / "r" / "table2.md").read_text()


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


def _profile(tmp_path):
    m = {"interfuser": {"event_branch": {"macs": 0.0, "acs": 0.0, "energy_pj": 0.0},
                        "total": {"macs": 1e8, "acs": 0.0, "energy_pj": 4.6e8, "memory_energy_pj": 1e7},
                        "latency_ms": {"forward": {"p50": 14.0, "p95": 20.0},
                                       "rgb_backbone": {"p50": 4.0, "p95": 8.0}}},
         "interfuser_dvs": {"event_branch": {"macs": 2e7, "acs": 0.0, "energy_pj": 9.2e7, "memory_energy_pj": 2e6},
                            "total": {"macs": 1.3e8, "acs": 0.0, "energy_pj": 5.98e8},
                            "latency_ms": {"forward": {"p50": 18.0, "p95": 30.0}}},
         "snn_aft": {"event_branch": {"macs": 2.5e6, "acs": 5.5e6, "energy_pj": 2.5e6 * 4.6 + 5.5e6 * 0.9},
                     "total": {"macs": 1.6e8, "acs": 5.8e6, "energy_pj": 7.4e8},
                     "latency_ms": {"forward": {"p50": 61.0, "p95": 96.0}, "dvs_backbone": {"p50": 29.0, "p95": 45.0}}}}
    p = tmp_path / "profile.json"
    p.write_text(json.dumps({"models": m, "frames": 4, "data": "d", "threads": 1, "commit": "c",
                             "constants": {"E_MAC_pJ": 4.6, "E_AC_pJ": 0.9, "E_word_pJ": 5.0}}))
    return p


def test_repro_energy_and_latency_tabulate_and_draw_a_profile(tmp_path, capsys):
    prof = _profile(tmp_path)
    assert main(["repro", "energy", "--profile", str(prof), "--out", str(tmp_path / "o")]) == 0
    md = (tmp_path / "o" / "energy.md").read_text()
    # the SNN's event branch: (2.5e6 x 4.6 + 5.5e6 x 0.9) pJ = 16.45 uJ, 0.179x the ANN branch's 92 uJ
    assert "| snn_aft | event_branch | 2.5e+06 | 5.5e+06 | 16.45 |" in md and "| 0.179x |" in md
    assert "| interfuser | event_branch" not in md and "| interfuser | total |" in md
    rows = list(csv.DictReader((tmp_path / "o" / "energy.csv").open()))
    assert len(rows) == 5 and (tmp_path / "o" / "energy.png").stat().st_size > 10_000
    assert main(["repro", "latency", "--profile", str(prof), "--out", str(tmp_path / "o")]) == 0
    lat = (tmp_path / "o" / "latency.md").read_text()
    assert "| snn_aft | dvs_backbone | 29.00 | 45.00 |" in lat and "| interfuser | forward | 14.00 | 20.00 |" in lat
    assert (tmp_path / "o" / "latency.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "o" / "profile.json").read_text())["models"].keys() == {
        "interfuser", "interfuser_dvs", "snn_aft"}
    capsys.readouterr()


def test_repro_energy_reads_the_committed_profile(tmp_path, capsys):
    assert main(["repro", "energy", "--out", str(tmp_path)]) == 0
    assert "| snn_aft | event_branch |" in (tmp_path / "energy.md").read_text()
    capsys.readouterr()


@pytest.mark.parametrize("content, msg", [(None, "no such file"), ("{}", "no 'models'"), ("{", "not JSON")])
def test_repro_energy_bad_profile_fails_in_one_line(tmp_path, content, msg):
    p = tmp_path / "p.json"
    if content is not None:
        p.write_text(content)
    r = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "energy", "--profile", str(p), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and msg in r.stderr


def test_repro_all_from_the_committed_records(tmp_path, capsys):
    """--records: every table from docs/results (no driving) into one folder, an index.html linking them."""
    out = tmp_path / "all"
    assert main(["repro", "all", "--records", "--out", str(out)]) == 0
    idx = json.loads((out / "index.json").read_text())
    parts = {p["part"]: p for p in idx["parts"]}
    assert idx["mode"] == "records" and idx["wall_s"] > 0
    for name in ("table2", "table1", "energy", "latency"):
        assert parts[name]["how"] != "skipped", name
        for f in parts[name]["files"].values():
            assert (out / f).is_file(), f
    assert parts["attention"]["how"] == "skipped" and "--data" in parts["attention"]["why"]
    for name in ("scenarios", "delay"):  # they drive: the default mode only
        assert parts[name]["how"] == "skipped" and f"idvs repro {name}" in parts[name]["why"]
    # the ablation of the models by one recipe, from its committed cell records: every cell of its config is in the
    # table, a recorded one with its DS, the others "not yet driven" (or no cell: a fault on a sensor it lacks)
    from paper_repro.ablation import load_ablation_config, rows_of
    from paper_repro.all import ABLATION_CONFIG

    cfg = load_ablation_config(ABLATION_CONFIG)
    abl = json.loads((out / "ablation" / "ablation.json").read_text())
    assert parts["ablation"]["how"] != "skipped" and abl["records_only"] and abl["config"] == str(ABLATION_CONFIG)
    want = {(v.name, r.name) for r in rows_of(cfg) for v in cfg.variants if v.rows is None or r.name in v.rows}
    assert {(c["variant"], c["row"]) for c in abl["cells"]} == want
    recorded = Path(abl["records"])
    for c in abl["cells"]:
        if (recorded / f"{c['variant']}_{c['row']}.json").is_file():
            assert c["skipped"] is None and 0.0 <= c["DS"] <= 100.0, c
        else:
            assert c["skipped"] == "not yet driven" or c["skipped"].startswith("no sensor"), c
    page = (out / "index.html").read_text()
    assert 'href="table2/table2.md"' in page and 'src="energy/energy.png"' in page and "Driving Score" in page
    t2 = json.loads((out / "table2" / "table2.json").read_text())
    assert [c["agent"] for c in t2["columns"]] == ["interfuser_dvs", "interfuser", "snn_aft", "expert"]
    capsys.readouterr()


def test_index_reports_what_the_parts_runs_cost_when_driven(tmp_path):
    """drive_time sums the recorded route wall times of a part's runs (two runs, hand-computed); the page says it."""
    from paper_repro.all import drive_time, write_index

    for name, secs in (("a", [10.0, 20.5]), ("b", [100.0])):
        run = tmp_path / "table1" / "runs" / name
        run.mkdir(parents=True)
        (run / "results.json").write_text(json.dumps({"routes": [{"wall_s": s} for s in secs]}))
    assert drive_time(tmp_path / "table1") == {"runs": 2, "routes": 3, "route_wall_s": 130.5}
    assert drive_time(tmp_path / "energy") == {"runs": 0, "routes": 0, "route_wall_s": 0.0}
    # a committed record a part's JSON output names as a column's source counts too; a run named twice, once
    rec = tmp_path / "rec.json"
    rec.write_text(json.dumps({"routes": [{"wall_s": 7.0}]}))
    table = tmp_path / "table1" / "table1.json"
    table.write_text(json.dumps({"columns": [{"source": str(rec)}, {"source": str(tmp_path / "table1" / "runs" / "b" /
                                                                               "results.json")}]}))
    assert drive_time(tmp_path / "table1", [table]) == {"runs": 3, "routes": 4, "route_wall_s": 137.5}
    parts = [{"part": "table1", "how": "driven", "wall_s": 1.0, "files": {}, **drive_time(tmp_path / "table1")}]
    write_index(tmp_path, parts, "full", 2.0)
    assert json.loads((tmp_path / "index.json").read_text())["route_wall_s"] == 130.5
    page = (tmp_path / "index.html").read_text()
    assert "its 2 runs (3 routes) took 0.04 h of route time" in page and "runs took 0.04 h" in page


def test_repro_all_quick_and_records_do_not_combine(tmp_path):
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "all", "--quick", "--records", "--out",
                        str(tmp_path / "x")], capture_output=True, text=True)
    assert p.returncode == 2 and "not both" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_records_dir_carries_runs_to_a_fresh_out_and_is_refused_where_nothing_drives(tmp_path, capsys):
    """`--records-dir`: a finished run is recorded there (results + manifest); a fresh --out restores it and drives
    nothing; a --checkpoint run is never recorded (the record's name does not carry it); the parts that drive
    nothing refuse the flag in one line."""
    rec = tmp_path / "rec"
    argv = ["repro", "table2", "--agent", "expert", "--quick", "--max-routes", "1", "--max-steps", "20",
            "--workers", "1", "--quiet", "--records-dir", str(rec)]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert sorted(p.name for p in rec.iterdir()) == ["expert_town_short_steps20.json",
                                                      "expert_town_short_steps20.manifest.json"]
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    run_b = tmp_path / "b" / "runs" / "expert_town_short_steps20"
    assert not list(run_b.glob("logs/*"))  # restored: no route ran
    cols = [json.loads((tmp_path / d / "table2.json").read_text())["columns"][0] for d in ("a", "b")]
    assert cols[0]["DS"] == cols[1]["DS"] and cols[0]["n_routes"] == cols[1]["n_routes"] == 1
    for args, msg in [(["repro", "energy", "--records-dir", str(rec)], "--records-dir not for energy"),
                      (["repro", "models", "--data", str(tmp_path), "--records-dir", str(rec)],
                       "--records-dir not for models"),
                      (["repro", "all", "--records", "--records-dir", str(rec)], "--records-dir is for the modes")]:
        p = subprocess.run([sys.executable, "-m", "idvs.cli", *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True)
        assert p.returncode == 2 and msg in p.stderr and "Traceback" not in p.stderr, p.stderr
    capsys.readouterr()


def test_record_run_refuses_an_unfinished_run_and_restore_never_overwrites(tmp_path):
    from idvs.configio import ConfigError
    from paper_repro.runs import record_run, restore_run

    run = tmp_path / "run"
    run.mkdir()
    with pytest.raises(ConfigError, match="no results.json"):
        record_run(run, tmp_path / "r.json")
    (run / "results.json").write_text(json.dumps({"meta": {"pending": [["r", 1]]}, "routes": [], "suite": {}}))
    (run / "run_manifest.json").write_text(json.dumps({"identity": {"suite": "s"}}))
    with pytest.raises(ConfigError, match="not finished"):
        record_run(run, tmp_path / "r.json")
    (run / "results.json").write_text(json.dumps({"meta": {"pending": []}, "routes": [], "suite": {}}))
    assert record_run(run, tmp_path / "r.json") and not record_run(run, tmp_path / "r.json")  # unchanged: no write
    assert (tmp_path / "r.manifest.json").is_file()
    assert not restore_run(tmp_path / "r.json", run)  # a run is there: untouched
    with pytest.raises(ConfigError, match="needs its results JSON"):
        restore_run(tmp_path / "missing.json", tmp_path / "fresh")

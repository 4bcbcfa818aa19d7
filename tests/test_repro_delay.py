"""`idvs repro delay`: real (step-limited) closed-loop cells per (agent, delay), 'measured' from the 0 ms run,
resumable, and one-line errors for bad delays."""

import json
import subprocess
import sys

import pytest

from idvs.cli import main
from idvs.configio import ConfigError
from paper_repro.delay import parse_delays


@pytest.mark.parametrize("text, want", [("0,50,measured", ["0", "50", "measured"]), ("100.0, 0", ["100", "0"]),
                                        (None, ["0", "50", "100", "200"])])
def test_parse_delays(text, want):
    assert parse_delays(text) == want


@pytest.mark.parametrize("text, msg", [("0,-5", "finite delay >= 0"), ("0,x", "expected ms values"),
                                       ("50,50.0", "given twice"), ("nan", "finite delay")])
def test_parse_delays_refuses(text, msg):
    with pytest.raises(ConfigError, match=msg):
        parse_delays(text)


def test_repro_delay_drives_each_cell_and_reads_measured_from_the_zero_run(tmp_path, capsys):
    out = tmp_path / "d"
    argv = ["repro", "delay", "--agent", "expert,interfuser", "--delays", "0,200,measured", "--suite",
            "town_short", "--max-routes", "1", "--max-steps", "60", "--workers", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    d = json.loads((out / "delay.json").read_text())
    cells = {(c["agent"], c["delay"]): c for c in d["cells"]}
    # the expert does not time itself: no measured cell; interfuser's comes from its own 0 ms run
    assert set(cells) == {("expert", "0"), ("expert", "200"), ("interfuser", "0"), ("interfuser", "200"),
                          ("interfuser", "measured")}
    base = json.loads((tmp_path / "d" / "runs" / "interfuser_town_short_steps60" / "results.json").read_text())
    assert cells[("interfuser", "measured")]["delay_ms"] == pytest.approx(base["suite"]["latency_ms"]["step"]["p50"],
                                                                          abs=0.01)
    # a 200 ms delay is part of the run's identity and costs route progress in the first 60 steps (3 s)
    man = json.loads((tmp_path / "d" / "runs" / "expert_town_short_delay200ms_steps60" / "run_manifest.json")
                     .read_text())
    assert man["identity"]["action_delay_ms"] == 200.0
    assert cells[("expert", "200")]["RC"] < cells[("expert", "0")]["RC"]
    assert (out / "delay.png").stat().st_size > 5000 and "| expert |" in (out / "delay.md").read_text()
    # each delayed cell paired with its agent's 0 ms cell on the same route: one route, so the difference of the cells
    # (no standard error of one pair); the 0 ms cells are not paired with themselves
    e0, e200 = cells[("expert", "0")], cells[("expert", "200")]
    assert e200["n_pairs"] == 1 and e200["dDS"] == pytest.approx(e200["DS"] - e0["DS"], abs=0.01)
    assert e200["dDS_se"] is None and e200["same_machine"] is True and sum(e200["up_same_down"]) == 1
    assert e0["n_pairs"] is None and cells[("interfuser", "measured")]["n_pairs"] == 1
    assert "| expert | 200 ms |" in (out / "delay.md").read_text()
    # a rerun only tabulates: no route record rewritten
    files = sorted((out / "runs").rglob("routes/*.json"))
    mtimes = [f.stat().st_mtime_ns for f in files]
    assert main(argv) == 0
    assert [f.stat().st_mtime_ns for f in files] == mtimes


def test_repro_delay_zero_cell_copied_from_another_commands_run(tmp_path):
    """--zero-from: the 0 ms cell is a plain run (as `repro scenarios` drives): a finished one of the same name is
    copied in and only checked, not driven again; one of another identity is dropped and the cell driven."""
    src = tmp_path / "scen"
    common = ["--agent", "expert", "--suite", "town_short", "--max-routes", "1", "--max-steps", "40", "--workers",
              "1", "--quiet"]
    assert main(["repro", "scenarios", *common, "--out", str(src)]) == 0
    name = "expert_town_short_steps40"
    assert (src / "runs" / name / "scenes").is_dir()
    out = tmp_path / "d"
    recs = tmp_path / "records"
    assert main(["repro", "delay", *common, "--delays", "0", "--zero-from", str(src / "runs"), "--out", str(out),
                 "--records-dir", str(recs)]) == 0
    run = out / "runs" / name
    assert not (run / "scenes").exists()  # copied without its strips; no route driven: routes and logs as copied
    for sub in ("routes", "logs"):
        assert {p.name: p.read_bytes() for p in (run / sub).iterdir()} == {
            p.name: p.read_bytes() for p in (src / "runs" / name / sub).iterdir()}
    ds = json.loads((out / "delay.json").read_text())["cells"][0]["DS"]
    assert ds == json.loads((src / "runs" / name / "results.json").read_text())["suite"]["DS"]
    # a source run of another identity (here another agent-config hash) is refused by the evaluator: driven afresh
    man = src / "runs" / name / "run_manifest.json"
    m = json.loads(man.read_text())
    m["identity"]["agent_config"] = "0" * 16
    man.write_text(json.dumps(m))
    said: list[str] = []
    from paper_repro.delay import delay_sweep

    delay_sweep(["expert"], "0", "town_short", None, 1, tmp_path / "d2", 1, 40, False, say=said.append,
                zero_from=src / "runs")
    assert any("is another run's, dropped and driven afresh" in line for line in said)
    assert list((tmp_path / "d2" / "runs" / name / "logs").glob("*.log"))  # driven
    # the committed record comes first: restored (the copy, recorded by the first sweep), the stale source untouched
    said.clear()
    delay_sweep(["expert"], "0", "town_short", None, 1, tmp_path / "d3", 1, 40, False, say=said.append,
                zero_from=src / "runs", records_dir=recs)
    assert any("restored from the record" in line for line in said)
    assert not any("copied from" in line or "driven afresh" in line for line in said)
    assert not list((tmp_path / "d3" / "runs" / name / "logs").glob("*.log"))  # nothing driven
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "table2", "--zero-from", str(src), "--out",
                        str(tmp_path / "t")], capture_output=True, text=True)
    assert p.returncode != 0 and "--zero-from is for delay only" in p.stderr and "Traceback" not in p.stderr


def test_repro_delay_measured_needs_zero(tmp_path):
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "delay", "--agent", "expert", "--delays",
                        "50,measured", "--out", str(tmp_path)], capture_output=True, text=True)
    assert p.returncode != 0 and "add 0 to --delays" in p.stderr and "Traceback" not in p.stderr


def test_repro_delay_refuses_options_it_does_not_take(tmp_path):
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "delay", "--quick", "--from", str(tmp_path),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 2 and "--quick, --from not for delay" in p.stderr and "Traceback" not in p.stderr

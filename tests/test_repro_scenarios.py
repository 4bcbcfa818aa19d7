"""`idvs repro scenarios`: a real (step-limited) drive through scenario C tabulated, drawn and stripped; --from."""

import json
import subprocess
import sys

from idvs.cli import main


def test_repro_scenarios_drives_tabulates_and_draws(tmp_path, capsys):
    out = tmp_path / "sc"
    # town_short route 2 holds scenario C; the expert reaches her in the first 400 steps
    suite = tmp_path / "c.yaml"
    from idvs.eval.run import load_routes

    _, _, specs = load_routes("town_short", None, None)
    spec = next(s for s in specs if s.scenarios and s.scenarios[0].kind == "C")
    import yaml

    suite.write_text(yaml.safe_dump({"suite": "c_only", "routes": [spec.to_dict()]}))
    assert main(["repro", "scenarios", "--agent", "expert", "--suite", str(suite), "--max-steps", "400",
                 "--workers", "1", "--out", str(out), "--quiet"]) == 0
    md = (out / "scenarios.md").read_text()
    assert "Scenario C" in md and "| expert | 1 |" in md and "__C0.png" in md
    d = json.loads((out / "scenarios.json").read_text())
    (row,) = d["rows"]
    assert row["kind"] == "C" and row["reached"] and row["metrics"]["reaction_s"] is not None
    assert (out / "timeline_C.png").stat().st_size > 5000 and row["strip"].endswith("__C0.png")
    # the run tabulates again from the record alone
    assert main(["repro", "scenarios", "--from", str(out / "runs" / "expert_c_steps400"), "--out",
                 str(tmp_path / "again"), "--quiet"]) == 0
    assert "| expert | 1 |" in (tmp_path / "again" / "scenarios.md").read_text()


def test_repro_scenarios_from_a_run_without_scenario_records_fails_in_one_line(tmp_path):
    res = tmp_path / "r.json"
    res.write_text(json.dumps({"meta": {"agent": "x"}, "suite": {}, "routes": [{"route_id": "r", "scenarios": []}]}))
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "scenarios", "--from", str(res), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode != 0 and "no scenario records" in p.stderr and "Traceback" not in p.stderr

"""`idvs repro ablation`: the condition suites (same routes under another light; every route through a tunnel),
strict config, and real (step-limited) closed-loop cells -- a fault on a sensor the agent lacks is no cell."""

import json
import subprocess
import sys

import pytest

from idvs.cli import main
from idvs.configio import ConfigError
from paper_repro.ablation import condition_suite, load_ablation_config, rows_of


def _specs(suite):
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite
    from idvs.sim.routes import interpolate_route
    from idvs.sim.town import build_town
    from idvs.sim.world import lanemap_for

    town = build_town(load_world_config().town)
    lanemap = lanemap_for(town)
    specs = load_suite(town, lanemap, str(suite))
    return specs, [interpolate_route(town, lanemap, s) for s in specs]


def test_condition_suites_relight_the_same_routes_or_pass_a_tunnel(tmp_path):
    base, _ = _specs("town_short")
    night, _ = _specs(condition_suite("town_short", "night", tmp_path))
    assert [s.keypoints for s in night] == [s.keypoints for s in base]
    assert [s.scenarios for s in night] == [s.scenarios for s in base]
    assert {seg.preset for s in night for seg in s.lighting} == {"night"}
    assert all(s.route_id.startswith("town_short_night_") for s in night)
    tunnel, routes = _specs(condition_suite("town_short", "tunnel", tmp_path))
    assert [s.seed for s in tunnel] == [s.seed for s in base] and all(r.tunnels for r in routes)
    with pytest.raises(ConfigError, match="plain recipe suite"):
        condition_suite("adverse", "night", tmp_path)


def test_default_config_rows_and_refusals(tmp_path):
    cfg = load_ablation_config()
    assert [v.agent for v in cfg.variants] == ["interfuser", "interfuser_dvs"]
    rows = rows_of(cfg)
    assert [r.name for r in rows] == ["noon", "dusk", "night", "glare", "tunnel", "rgb_black", "rgb_frozen",
                                      "dvs_noise", "lidar_dropout"]
    assert {r.condition for r in rows if r.fault} == {"noon"}
    p = tmp_path / "a.yaml"
    for body, msg in [("conditions: [fog]", "condition 'fog'"), ("faults: ['rgb_black:rgb:0']", "--fault"),
                      ("fault_condition: tunnel", "fault_condition"), ("bogus: 1", "bogus"),
                      ("variants: [{name: a, agent: expert}, {name: a, agent: expert}]", "variant names repeat")]:
        p.write_text(f"ablation:\n  {body}\n")
        with pytest.raises(ConfigError, match=msg):
            load_ablation_config(p)


def test_repro_ablation_drives_each_cell_and_skips_faults_on_missing_sensors(tmp_path):
    cfg = tmp_path / "abl.yaml"
    cfg.write_text("ablation:\n  suite: town_short\n  conditions: [night]\n  faults: [rgb_black:rgb:0:5]\n"
                   "  variants:\n    - {name: priv, agent: expert}\n    - {name: rgb, agent: interfuser}\n"
                   "  pending: [the rest]\n")
    out = tmp_path / "o"
    argv = ["repro", "ablation", "--config", str(cfg), "--max-routes", "1", "--max-steps", "30", "--workers", "1",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0
    d = json.loads((out / "ablation.json").read_text())
    cells = {(c["row"], c["variant"]): c for c in d["cells"]}
    assert set(cells) == {("night", "priv"), ("night", "rgb"), ("rgb_black", "priv"), ("rgb_black", "rgb")}
    assert cells[("rgb_black", "priv")]["skipped"] == "no sensor rgb"  # the expert has no camera
    assert cells[("night", "rgb")]["skipped"] is None and cells[("night", "rgb")]["n_routes"] == 1
    rec = json.loads(next((out / "runs" / "rgb_night" / "routes").glob("*.json")).read_text())
    assert "town_short_night_00" in json.dumps(rec)
    man = json.loads((out / "runs" / "rgb_rgb_black" / "run_manifest.json").read_text())
    assert "rgb_black:rgb:0:5" in json.dumps(man["identity"]["faults"])
    md = (out / "ablation.md").read_text()
    assert "| rgb_black (rgb_black:rgb:0:5, noon) | n/a (no sensor rgb) |" in md and "rgb - priv" in md
    assert "Not yet measured: the rest." in md and (out / "ablation.png").stat().st_size > 5000
    files = sorted((out / "runs").rglob("routes/*.json"))
    mtimes = [f.stat().st_mtime_ns for f in files]
    assert main(argv) == 0  # a rerun only tabulates
    assert [f.stat().st_mtime_ns for f in files] == mtimes


def test_repro_ablation_refuses_options_it_does_not_take(tmp_path):
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "repro", "ablation", "--checkpoint", "x.safetensors",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 2 and "--checkpoint not for ablation" in p.stderr and "Traceback" not in p.stderr


def test_pairs_rows_and_the_models_config(tmp_path):
    from paper_repro.ablation import markdown

    cfg = load_ablation_config("configs/eval/ablation_models.yaml")
    assert [v.name for v in cfg.variants] == ["without_dvs", "with_dvs", "dvs_scratch", "rgb", "rgb_dvs"]
    assert all(v.checkpoint and v.checkpoint.startswith("checkpoints/ablation/") for v in cfg.variants)
    assert cfg.pairs == [["with_dvs", "without_dvs"], ["with_dvs", "dvs_scratch"], ["rgb_dvs", "rgb"]]
    p = tmp_path / "a.yaml"
    for body, msg in [("variants: [{name: a, agent: expert}]\n  pairs: [[a, b]]", "pair"),
                      ("variants: [{name: a, agent: expert, rows: [fog]}]", "row 'fog'")]:
        p.write_text(f"ablation:\n  {body}\n")
        with pytest.raises(ConfigError, match=msg):
            load_ablation_config(p)

    def cell(row, variant, ds):
        return {"row": row, "condition": row, "fault": None, "variant": variant, "DS": ds, "DS_std": None,
                "skipped": None}

    cells = [cell("noon", "a", 50.0), cell("noon", "b", 70.0), cell("noon", "c", 40.0), cell("night", "a", 20.0),
             cell("night", "b", 65.0)]  # c drives noon only (its rows)
    md = markdown(cells, "town_short", [["b", "a"], ["b", "c"]], ["x not run"])
    assert "| condition | a | b | c | b - a | b - c |" in md
    assert "| noon | 50.0 | 70.0 | 40.0 | +20.0 | +30.0 |" in md and "| night | 20.0 | 65.0 | - | +45.0 | - |" in md
    assert md.rstrip().endswith("Not yet measured: x not run.")
    assert "| noon | 50.0 | 70.0 | 40.0 | -10.0 |" in markdown(cells, "town_short")  # default: last minus first


def test_cells_are_recorded_restored_and_tabulated_from_records(tmp_path):
    """The config's `records` folder carries finished cells across machines: a driven cell is recorded there; a
    fresh OUT restores it (checked by the evaluator's identity, driven not again), `--records` tabulates without
    driving (the rest "not yet driven"), and a stale record (another run's identity) is driven afresh."""
    rec_dir = tmp_path / "rec"
    cfg = tmp_path / "abl.yaml"
    cfg.write_text(f"ablation:\n  suite: town_short\n  conditions: [night, dusk]\n  records: {rec_dir}\n"
                   "  variants:\n    - {name: priv, agent: expert, rows: [night]}\n"
                   "    - {name: rgb, agent: interfuser, rows: [dusk]}\n")
    common = ["--config", str(cfg), "--max-routes", "1", "--max-steps", "20", "--workers", "1", "--quiet"]
    # --records before anything was driven: no cell, nothing driven, nothing recorded
    assert main(["repro", "ablation", "--records", *common, "--out", str(tmp_path / "o0")]) == 0
    d0 = json.loads((tmp_path / "o0" / "ablation.json").read_text())
    assert [c["skipped"] for c in d0["cells"]] == ["not yet driven", "not yet driven"]
    assert not (tmp_path / "o0" / "runs").exists() and not rec_dir.exists()
    # drive: both cells finished and recorded (a record names its --max-steps)
    assert main(["repro", "ablation", *common, "--out", str(tmp_path / "o1")]) == 0
    assert sorted(p.name for p in rec_dir.iterdir()) == [
        "priv_night_steps20.json", "priv_night_steps20.manifest.json",
        "rgb_dusk_steps20.json", "rgb_dusk_steps20.manifest.json"]
    d1 = json.loads((tmp_path / "o1" / "ablation.json").read_text())
    # a rerun into the same OUT resumes its own finished runs, drives nothing, and leaves every record byte for byte
    before = {p.name: p.read_bytes() for p in rec_dir.iterdir()}
    assert main(["repro", "ablation", *common, "--out", str(tmp_path / "o1")]) == 0
    assert {p.name: p.read_bytes() for p in rec_dir.iterdir()} == before
    # a fresh OUT on "another machine": restored from the records, checked, not driven (no route log written)
    (rec_dir / "rgb_dusk_steps20.json").rename(tmp_path / "rgb.json")  # this one was not recorded there
    (rec_dir / "rgb_dusk_steps20.manifest.json").rename(tmp_path / "rgb.manifest.json")
    assert main(["repro", "ablation", "--records", *common, "--out", str(tmp_path / "o2")]) == 0
    d2 = json.loads((tmp_path / "o2" / "ablation.json").read_text())
    by1, by2 = ({c["variant"]: c for c in d["cells"]} for d in (d1, d2))
    assert by2["priv"]["DS"] == by1["priv"]["DS"] and by2["priv"]["n_routes"] == 1
    assert by2["rgb"]["skipped"] == "not yet driven"
    assert not list((tmp_path / "o2" / "runs" / "priv_night").glob("logs/*"))
    # driving mode in a fresh OUT: the evaluator accepts the restored cell (same identity) and drives none of it;
    # its record stays byte for byte as it was (no resuming session added to the manifest, no new `updated`)
    before = {p.name: p.read_bytes() for p in rec_dir.glob("priv_night*")}
    assert main(["repro", "ablation", *common, "--out", str(tmp_path / "o4")]) == 0
    assert {p.name: p.read_bytes() for p in rec_dir.glob("priv_night*")} == before
    d4 = json.loads((tmp_path / "o4" / "ablation.json").read_text())
    assert {c["variant"]: c["DS"] for c in d4["cells"]}["priv"] == by1["priv"]["DS"]
    assert not list((tmp_path / "o4" / "runs" / "priv_night").glob("logs/*"))  # no route ran (no route log)
    assert list((tmp_path / "o4" / "runs" / "rgb_dusk").glob("logs/*.log"))  # its record was gone: driven again
    # a record of another run (here: another agent config hash) is stale: dropped, driven afresh, recorded anew
    man = rec_dir / "priv_night_steps20.manifest.json"
    m = json.loads(man.read_text())
    real, m["identity"]["agent_config"] = m["identity"]["agent_config"], "0" * 16
    man.write_text(json.dumps(m))
    from paper_repro.ablation import ablation

    said: list[str] = []
    ablation(cfg, None, None, None, 1, tmp_path / "o3", 1, 20, False, say=said.append)
    assert any("is another run's, dropped and driven afresh" in line and "agent config" in line for line in said)
    assert list((tmp_path / "o3" / "runs" / "priv_night").glob("logs/*.log"))  # driven
    assert json.loads(man.read_text())["identity"]["agent_config"] == real  # re-recorded


def test_records_mode_tabulates_a_record_only_with_todays_whole_identity(tmp_path):
    """`--records` drives nothing, so the evaluator's identity check never runs there: a recorded cell is tabulated
    only when its manifest's identity is the one the cell's request would drive with today (the same check), else
    "stale record" naming the field -- another checkpoint file, another agent config, a fault; a committed record of
    the ablation's models (docs/results/ablation_models) as it was driven tabulates."""
    from idvs.eval.run import EvalRequest
    from idvs.sensors.faults import parse_fault
    from paper_repro.ablation import ROOT, Row, Variant, _recorded_cell, condition_suite, stale_record
    from paper_repro.runs import restore_run

    rec = ROOT / "docs" / "results" / "ablation_models" / "without_dvs_noon.json"
    suite = str(condition_suite("town_short", "noon", tmp_path / "suites"))
    run = tmp_path / "run"
    assert restore_run(rec, run, suite)
    row = Row("noon", "noon")
    same = Variant("without_dvs", "interfuser", str(ROOT / "checkpoints" / "ablation" / "without_dvs.safetensors"))

    def req(variant=same, **kw):
        return EvalRequest(variant.agent, suite, None, 1, str(run), checkpoint=variant.checkpoint, **kw)

    assert stale_record(req(), run) is None
    cell = _recorded_cell(same, row, run, req())
    routes = json.loads(rec.read_text())["routes"]
    assert cell["skipped"] is None and cell["DS"] == pytest.approx(sum(r["DS"] for r in routes) / len(routes))
    other = tmp_path / "other.safetensors"  # a replaced file (not a checkpoint at all: it cannot even be set up)
    other.write_bytes(b"not the recorded file")
    cell = _recorded_cell(Variant("without_dvs", "interfuser", str(other)), row, run, req(Variant("x", "interfuser",
                                                                                                  str(other))))
    assert cell["skipped"].startswith("stale record") and "DS" not in cell
    assert stale_record(req(same), run) is None
    # the file the shipped interfuser is (another training than the record's): the checkpoint field named
    shipped = Variant("x", "interfuser", str(ROOT / "checkpoints" / "interfuser_tiny.safetensors"))
    assert stale_record(req(shipped), run).startswith("stale record: agent checkpoint (sha256) 46b989e972fb there, "
                                                      "824450cbff2b now")
    # another controller (an --agent-config), a fault: another run, not tabulated
    a = tmp_path / "A.yaml"
    a.write_text("controller: configs/control/learned_dusk.yaml\n")
    assert stale_record(req(agent_config=str(a)), run).startswith("stale record: agent config")
    assert stale_record(req(faults=(parse_fault("rgb_black:rgb:10:20"),)), run).startswith("stale record: --fault")
    (run / "run_manifest.json").unlink()
    assert stale_record(req(), run) == "stale record: no run manifest"

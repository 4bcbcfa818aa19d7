"""The run manifest: what produced a results directory, checked field by field before a run resumes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from idvs.configio import ConfigError
from idvs.control.agent import AgentError
from idvs.eval import run_manifest as rm
from idvs.eval.infractions import load_criteria
from idvs.eval.scoring import load_scoring_config
from idvs.sim.config import load_world_config


class _Spec:
    def __init__(self, rid: str) -> None:
        self.rid = rid

    def to_dict(self) -> dict:
        return {"route_id": self.rid}


def _manifest(agent: str = "expert", agent_config: str | None = None, max_steps: int | None = 20, **kw) -> dict:
    args = dict(world=load_world_config(), suite="town_short", specs=[_Spec("r0"), _Spec("r1")], seeds=[1, 2],
                max_steps=max_steps, faults=(), criteria=load_criteria(), scoring=load_scoring_config())
    args.update(kw)
    return rm.eval_manifest(rm.inspect_agent(agent, agent_config), **args)


def test_manifest_records_every_field_and_resume_checks_them(tmp_path: Path):
    out = tmp_path / "run"
    m = _manifest()
    assert rm.open_run(out, m) == []
    doc = json.loads((out / rm.RUN_MANIFEST).read_text())
    ident = doc["identity"]
    assert ident["agent"] == "expert" and ident["checkpoint"] is None and ident["seeds"] == [1, 2]
    assert ident["max_steps"] == 20 and ident["suite"] == "town_short" and ident["version"] == "0.1.0"
    for k in ("agent_config", "world_config", "sensors", "criteria", "scoring", "suite_routes"):
        assert len(ident[k]) == rm.HASH_CHARS, k
    assert set(doc["configs"]) >= {"agent", "world", "sensors", "criteria", "scoring"}
    assert doc["configs"]["agent"]["planner"]  # the expert's resolved ControllerConfig
    assert rm.config_hash(doc["configs"]["world"]) == ident["world_config"]
    assert doc["provenance"]["commit"] and len(doc["runs"]) == 1
    assert doc["provenance"]["machine"] == rm.machine() and set(rm.machine()) == {"cpu", "isa", "llvm_cpu"}

    assert rm.open_run(out, _manifest()) == []  # same run: resumes, one more start recorded
    assert len(json.loads((out / rm.RUN_MANIFEST).read_text())["runs"]) == 2
    cases = [(_manifest("lane_follow"), "--agent: expert there, lane_follow now"),
             (_manifest(max_steps=30), "--max-steps: 20 there, 30 now"),
             (_manifest(seeds=None), "--seeds: [1, 2] there, the suite's own now"),
             (_manifest(specs=[_Spec("r0")]), "suite routes"),
             (_manifest(suite="town_long"), "--suite")]
    for other, msg in cases:
        with pytest.raises(ConfigError, match=re.escape(msg)) as e:
            rm.open_run(out, other)
        assert "start a fresh --out" in str(e.value) and "\n" not in str(e.value)
    assert len(json.loads((out / rm.RUN_MANIFEST).read_text())["runs"]) == 2  # a refused run writes nothing


def test_directories_that_say_nothing_are_refused(tmp_path: Path):
    legacy = tmp_path / "legacy"
    (legacy / "routes").mkdir(parents=True)
    (legacy / "results.json").write_text("{}")
    with pytest.raises(ConfigError, match="not empty and has no run_manifest.json"):
        rm.open_run(legacy, _manifest())
    assert not (legacy / rm.RUN_MANIFEST).exists()
    (tmp_path / "empty").mkdir()
    rm.open_run(tmp_path / "empty", _manifest())  # an empty directory is a fresh one
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / rm.RUN_MANIFEST).write_text("{not json")
    with pytest.raises(ConfigError, match="unreadable run manifest"):
        rm.open_run(bad, _manifest())
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match="exists and is not a directory"):
        rm.open_run(tmp_path / "file", _manifest())


def test_agent_config_and_setup_are_checked_up_front(tmp_path: Path):
    bad = tmp_path / "ac.yaml"
    bad.write_text("foo: [1\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        rm.inspect_agent("expert", str(bad))
    with pytest.raises(ConfigError, match="invalid YAML"):
        rm.inspect_agent("lane_follow", str(bad))  # checked even for an agent that ignores its config
    with pytest.raises(ConfigError, match="file not found"):
        rm.inspect_agent("expert", str(tmp_path / "missing.yaml"))
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("no_such_section: 1\n")
    with pytest.raises(ConfigError, match="no_such_section"):
        rm.inspect_agent("expert", str(unknown))
    with pytest.raises(AgentError, match=r"setup\(None\) failed: RuntimeError: no accelerator for this model$"):
        rm.inspect_agent("tests.eval._agents:BrokenSetupAgent")
    with pytest.raises(AgentError, match="unknown agent 'nope'"):
        rm.inspect_agent("nope")


def test_checkpoint_is_hashed_and_a_changed_one_refused(tmp_path: Path):
    ckpt = tmp_path / "model.pt"
    cfg = tmp_path / "agent.yaml"
    cfg.write_text(f"checkpoint: {ckpt}\n")
    with pytest.raises(ConfigError, match="checkpoint .*model.pt: file not found"):
        rm.inspect_agent("tests.eval._agents:CheckpointAgent", str(cfg))
    ckpt.write_bytes(b"weights v1")
    agent = "tests.eval._agents:CheckpointAgent"
    m = _manifest(agent, str(cfg))
    assert m["identity"]["checkpoint"] == rm.file_sha256(ckpt) and m["configs"]["checkpoint_path"] == str(ckpt)
    rm.open_run(tmp_path / "run", m)
    ckpt.write_bytes(b"weights v2")
    with pytest.raises(ConfigError, match=r"agent checkpoint \(sha256\)"):
        rm.open_run(tmp_path / "run", _manifest(agent, str(cfg)))


def test_a_worker_refuses_an_agent_config_changed_since_the_run_started(suites, tmp_path: Path):
    """The manifest hashes the agent's resolved config at the start; a route worker that resolves another one
    (here the learned agent's controller YAML, edited after the run started) raises instead of driving, so one
    results folder never mixes two controllers."""
    from idvs.eval.route_runner import ConfigChanged, RouteJob, run_route

    spec = suites["town_short"][0]
    ctl = tmp_path / "ctl.yaml"
    ctl.write_text("traffic:\n  red_release_steps: 20\n")
    agent_yaml = tmp_path / "agent.yaml"
    agent_yaml.write_text(f"controller: {ctl}\n")
    run_hash = rm.config_hash(rm.inspect_agent("interfuser_dvs", str(agent_yaml)).config)
    job = RouteJob(spec.route_id, spec.seed, spec, "interfuser_dvs", "town_short", agent_config=str(agent_yaml),
                   max_steps=2, agent_config_hash=run_hash)
    assert run_route(job, tmp_path / "log.txt").status == "Failed - step limit"
    ctl.write_text("traffic:\n  red_release_steps: 5\n")  # edited while the run goes on
    with pytest.raises(ConfigChanged, match="not the run's"):
        run_route(job, tmp_path / "log.txt")


@pytest.mark.parametrize("agent", ["expert", "interfuser_dvs"])
def test_frozen_config_resolves_to_what_the_agent_set_up_with(agent: str, tmp_path: Path):
    """``frozen_config`` is self-contained: an agent set up from the YAML it wrote resolves the same config (hash)
    as from the files it came from, and that YAML names no config file (the controller is inline)."""
    ctl = tmp_path / "ctl.yaml"
    ctl.write_text("extends: learned\ntraffic:\n  red_release_steps: 7\n")
    src = str(ctl)
    if agent != "expert":  # a learned agent's config points at its controller YAML
        src = str(tmp_path / "agent.yaml")
        Path(src).write_text(f"controller: {ctl}\nthreads: 1\n")
    info = rm.inspect_agent(agent, src)
    path = rm.freeze_agent_config(info, tmp_path / "run")
    assert path == str(tmp_path / "run" / "frozen" / "agent.yaml")
    assert str(tmp_path) not in Path(path).read_text().replace(str(info.checkpoint_path), "")
    ctl.write_text("traffic:\n  red_release_steps: 3\n")  # the source changes; the frozen file does not
    again = rm.inspect_agent(agent, path)
    assert rm.config_hash(again.config) == rm.config_hash(info.config)
    assert again.frozen == info.frozen


def test_an_eval_drives_with_the_configs_it_started_with(tmp_path: Path, monkeypatch):
    """`idvs eval` freezes the agent and world configs into OUT/frozen/ once the run is open; a controller YAML
    edited after that (here: right after open_run) never reaches a route, where before the worker refused to
    drive; the resume with the edited file is refused up front."""
    import yaml

    from idvs.eval.run import EvalRequest, run_eval

    ctl = tmp_path / "ctl.yaml"
    ctl.write_text("traffic:\n  red_release_steps: 20\n")
    real = rm.open_run

    def open_then_edit(*a, **kw):
        notes = real(*a, **kw)
        ctl.write_text("traffic:\n  red_release_steps: 40\n")
        return notes

    monkeypatch.setattr(rm, "open_run", open_then_edit)
    out = tmp_path / "run"
    req = EvalRequest(agent="expert", suite="town_short", agent_config=str(ctl), max_routes=1, max_steps=5,
                      workers=1, out=str(out), progress=False)
    outcome = run_eval(req, say=lambda _: None)
    (rec,) = outcome.records
    assert rec.status == "Failed - step limit"  # driven, not refused
    assert yaml.safe_load((out / "frozen" / "agent.yaml").read_text())["traffic"]["red_release_steps"] == 20
    assert (out / "frozen" / "world.yaml").is_file()
    monkeypatch.setattr(rm, "open_run", real)
    with pytest.raises(ConfigError, match="agent config"):
        run_eval(req, say=lambda _: None)

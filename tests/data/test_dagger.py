"""DAgger collection (a learned agent drives, the expert labels) and dataset unions."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.data import shards as sh
from idvs.data.collect import DAGGER_TAG, DriverConfig, load_collect_config
from idvs.data.dataset import DrivingDataset
from idvs.eval.collect_runner import DriverSchedule, check_driver_rig, collect
from idvs.sensors.rig import load_rig

FRAMES = 10


def _base(**driver) -> object:
    # the rig of the shipped interfuser_dvs (a DAgger driver must see the collection's sensors)
    cfg = replace(load_collect_config(), rig="tiny_focus", save_every=1,
                  noise=replace(load_collect_config().noise, enabled=False))
    return replace(cfg, driver=DriverConfig(**driver)) if driver else cfg


def _arrays(root: Path) -> dict[str, np.ndarray]:
    m = sh.read_manifest(root)
    (info,) = sh.manifest_shards(m)
    return sh.open_shard(root / info.file, sh.manifest_schema(m), info)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """The first train route, FRAMES steps: the expert alone, the shipped interfuser_dvs always driving
    (beta 0), and the learned driver with the expert driving every segment (beta 1)."""
    tmp = tmp_path_factory.mktemp("dagger")
    out = {}
    for name, cfg in (("expert", _base()), ("learner", _base(agent="interfuser_dvs", expert_share=0.0)),
                      ("beta1", _base(agent="interfuser_dvs", expert_share=1.0))):
        collect(tmp / name, cfg, workers=1, frames=FRAMES, max_routes=1, progress=False)
        out[name] = tmp / name
    return out


def test_the_learner_drives_and_the_expert_labels(runs):
    m = sh.read_manifest(runs["learner"])
    ((eid, ep),) = m["episodes"].items()
    assert eid.endswith(f"{DAGGER_TAG}interfuser_dvs") and ep["agent_frames"] == FRAMES == ep["frames"]
    ident = m["run"]["identity"]
    assert ident["agent"] == "expert" and ident["driver"] == "interfuser_dvs" and len(ident["driver_checkpoint"]) == 64
    a, e = _arrays(runs["learner"]), _arrays(runs["expert"])
    # The executed control is the learner's: from the first step on it differs from the expert's proposal,
    # and so the states (positions) part from the expert run's, while the labels stay the expert's.
    assert not np.allclose(a["control_executed"], a["control_expert"])
    assert np.array_equal(a["control_expert"][0], e["control_expert"][0])  # same first state, same expert
    assert np.abs(a["gps"] - e["gps"]).max() > 1e-4
    assert a["waypoints"].shape == (FRAMES, 10, 2) and np.isfinite(a["waypoints"]).all()
    assert "agent_frames" not in next(iter(sh.read_manifest(runs["expert"])["episodes"].values()))


def test_beta_one_is_the_expert_collection(runs):
    """With the expert driving every segment the learner only watches: the data equal plain collection."""
    a, e = _arrays(runs["beta1"]), _arrays(runs["expert"])
    assert next(iter(sh.read_manifest(runs["beta1"])["episodes"].values()))["agent_frames"] == 0
    for key in ("control_executed", "control_expert", "speed", "waypoints", "density", "rgb_front", "lidar_bev"):
        assert np.array_equal(a[key], e[key]), key


def test_schedule_segments_and_share():
    s = DriverSchedule(DriverConfig(agent="interfuser_dvs", expert_share=0.3, segment_s=1.0), np.random.default_rng(0))
    per_step = [s.expert_drives(k * 0.05) for k in range(20 * 2000)]
    segs = np.array(per_step).reshape(2000, 20)
    assert (segs == segs[:, :1]).all()  # one driver per 1 s segment
    assert segs[:, 0].mean() == pytest.approx(0.3, abs=0.04)
    assert all(DriverSchedule(DriverConfig(), np.random.default_rng(0)).expert_drives(t) for t in (0.0, 9.0))
    with pytest.raises(ValueError, match="expert_share"):
        DriverConfig(agent="interfuser_dvs", expert_share=1.5)
    with pytest.raises(ValueError, match="segment_s"):
        DriverConfig(segment_s=0.0)


def test_driver_rig_must_be_the_collection_rig():
    check_driver_rig(SimpleNamespace(rig=load_rig("tiny")), load_rig("tiny"))
    with pytest.raises(ConfigError, match="not the collection rig"):
        check_driver_rig(SimpleNamespace(rig=load_rig("paper")), load_rig("tiny"))
    with pytest.raises(ConfigError, match="no sensor rig"):
        check_driver_rig(SimpleNamespace(), load_rig("tiny"))


def test_a_collection_from_before_dagger_resumes(runs, tmp_path):
    import shutil

    root = shutil.copytree(runs["expert"], tmp_path / "old")
    m = json.loads((root / sh.MANIFEST).read_text())
    del m["config"]["driver"]  # what a manifest written before the driver section holds
    sh.write_manifest(root, m)
    again = collect(root, _base(), workers=1, frames=FRAMES, max_routes=1, progress=False)
    assert again["frames"] == FRAMES
    with pytest.raises(ConfigError, match="collection config"):  # another driver is another collection
        collect(root, _base(agent="interfuser_dvs"), workers=1, frames=FRAMES, max_routes=1, progress=False)


def test_union_joins_expert_and_dagger_data(runs, tmp_path):
    u = sh.write_union(tmp_path / "u", [runs["expert"], runs["learner"]])
    assert u["frames"] == 2 * FRAMES and len(u["episodes"]) == 2
    assert [s["frames"] for s in u["union_of"]] == [FRAMES, FRAMES]
    assert u["union_of"][1]["run"]["driver"] == "interfuser_dvs"
    ds = DrivingDataset(tmp_path / "u")
    assert len(ds) == 2 * FRAMES
    assert np.array_equal(ds.raw(FRAMES)["speed"], _arrays(runs["learner"])["speed"][0])
    assert sh.check_dataset(tmp_path / "u")[1] == []


def test_union_refusals(runs, tmp_path):
    with pytest.raises(sh.ShardError, match="at least two"):
        sh.write_union(tmp_path / "a", [runs["expert"]])
    with pytest.raises(sh.ShardError, match="also in"):
        sh.write_union(tmp_path / "b", [runs["expert"], runs["expert"]])
    import shutil

    other = shutil.copytree(runs["learner"], tmp_path / "other")
    m = json.loads((other / sh.MANIFEST).read_text())
    m["save_hz"] = 5.0
    sh.write_manifest(other, m)
    with pytest.raises(sh.ShardError, match="save_hz differs"):
        sh.write_union(tmp_path / "c", [runs["expert"], other])
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "f").write_text("")
    with pytest.raises(sh.ShardError, match="not empty"):
        sh.write_union(tmp_path / "full", [runs["expert"], runs["learner"]])


def test_a_driver_config_edited_after_the_collection_started_never_reaches_it(tmp_path, monkeypatch):
    """The collection resolves the driver's and the expert's configs once, at its start, into root/frozen/; an
    episode run after the driver's controller YAML was edited drives with the config the run started with, and a
    rerun (a resume) with the edited file is refused up front instead of mixing two controllers."""
    import yaml

    from idvs.eval import collect_runner

    ctl = tmp_path / "ctl.yaml"
    ctl.write_text("traffic:\n  red_release_steps: 20\n")
    agent_yaml = tmp_path / "agent.yaml"
    agent_yaml.write_text(f"controller: {ctl}\n")
    cfg = _base(agent="interfuser_dvs", expert_share=0.0, agent_config=str(agent_yaml))
    real = collect_runner.collect_run

    def collect_run_then_edit(*a, **kw):
        run = real(*a, **kw)  # the run's identity is made from the file as it was
        ctl.write_text("traffic:\n  red_release_steps: 40\n")
        return run

    monkeypatch.setattr(collect_runner, "collect_run", collect_run_then_edit)
    root = tmp_path / "ds"
    m = collect(root, cfg, workers=1, frames=2, max_routes=1, progress=False)
    assert m["failed"] == {} and len(m["episodes"]) == 1
    frozen = yaml.safe_load((root / "frozen" / "driver.yaml").read_text())
    assert frozen["controller"]["traffic"]["red_release_steps"] == 20  # what the episode drove with
    assert yaml.safe_load((root / "frozen" / "expert.yaml").read_text())["traffic"]["red_release_steps"] > 0
    assert (root / "frozen" / "world.yaml").is_file()
    monkeypatch.setattr(collect_runner, "collect_run", real)
    with pytest.raises(ConfigError, match="driver"):  # the file now says 40: not the run's driver config
        collect(root, cfg, workers=1, frames=4, max_routes=1, progress=False)
    ctl.write_text("traffic:\n  red_release_steps: 20\n")
    m = collect(root, cfg, workers=1, frames=4, max_routes=1, progress=False)
    assert m["failed"] == {}

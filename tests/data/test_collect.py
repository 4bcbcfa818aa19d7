"""Collection: a tiny run gives a valid manifest and loadable shards; resume; noise touches control only;
a failing episode fails alone and is retried; recipes cannot set lighting."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.data import shards as sh
from idvs.data.collect import CollectConfig, NoiseConfig, load_collect_config, load_recipe_routes
from idvs.eval import collect_runner
from idvs.eval.collect_runner import SteeringNoise, collect
from idvs.sim.types import Control

TINY = 12


def make_tiny_dataset(root: Path) -> Path:
    """TINY frames of the first train route, tiny rig (shared by the data tests)."""
    collect(root, load_collect_config(), workers=1, frames=TINY, max_routes=1, progress=False)
    return root


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def copy_dataset(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_tiny_collection_manifest_and_shards(tiny_dataset):
    m = sh.read_manifest(tiny_dataset)
    assert m["schema_version"] == sh.SCHEMA_VERSION and m["rig"]["name"] == "tiny" and m["frames"] == TINY
    assert m["save_hz"] == pytest.approx(10.0)
    (ep,) = m["episodes"].values()
    assert ep["status"] == "truncated" and ep["frames"] == TINY and ep["lighting"] == "noon"
    assert ep["route"]["route_id"].startswith("train_")
    schema = sh.manifest_schema(m)
    (info,) = sh.manifest_shards(m)
    a = sh.open_shard(tiny_dataset / info.file, schema, info)
    assert a["rgb_front"].shape == (TINY, 96, 96, 3) and a["rgb_front"].dtype == np.uint8
    assert a["rgb_left"].shape == (TINY, 64, 64, 3) and a["rgb_focus"].shape == (TINY, 64, 64, 3)
    assert a["lidar_bev"].shape == (TINY, 2, 96, 96) and a["lidar_bev"].max() <= 5
    assert a["evframe_front"].shape == (TINY, 2, 96, 128) and a["evframe_left"].shape == (TINY, 2, 72, 96)
    assert a["waypoints"].shape == (TINY, 10, 2) and a["density"].shape == (TINY, 20, 20, 7)
    assert np.all(np.diff(a["step"]) == 2)  # 10 Hz
    off = a["events_front_offsets"]
    assert off[-1] == len(a["events_front"]) and len(a["events_front"]) > 0
    j = TINY - 1  # events of frame j lie in the 0.1 s window before its step
    ev = a["events_front"][off[j]:off[j + 1]]
    t_frame = int(round(a["step"][j] * 0.05 * 1e6))
    assert ev["t"].max() <= t_frame and ev["t"].min() > t_frame - 100_000
    assert sh.check_dataset(tiny_dataset) == (TINY, [])


def test_evaluation_suite_refused(tmp_path):
    with pytest.raises(ConfigError, match="not a collection recipe"):
        collect(tmp_path / "x", replace(load_collect_config(), recipe="town_short"), frames=2, progress=False)


def test_approach_recipe_gives_short_routes_each_with_a_signal():
    """configs/data/collect_approach.yaml's recipe: every route 150-350 m long with a signalised junction whose
    stop line lies within the route, so each episode holds a full approach to a light."""
    from idvs.sim.config import load_world_config
    from idvs.sim.routes import interpolate_route
    from idvs.sim.town import build_town
    from idvs.sim.world import lanemap_for

    cfg = load_collect_config(Path(__file__).parents[2] / "configs" / "data" / "collect_approach.yaml")
    assert cfg.recipe == "approach" and cfg.max_frames_per_route * cfg.save_every * 0.05 == 60.0
    town = build_town(load_world_config(None).town)
    lanemap = lanemap_for(town)
    specs = load_recipe_routes(cfg.recipe)
    assert len(specs) == 32
    for spec in specs:
        r = interpolate_route(town, lanemap, spec)
        assert 150.0 <= r.length <= 350.0
        assert any(j.kind == "signal" and 0.0 < j.s_entry < r.length for j in r.junctions), spec.route_id


def test_resume_skips_finished_routes(tmp_path):
    cfg = replace(load_collect_config(), max_frames_per_route=4)
    root = tmp_path / "ds"
    m = collect(root, cfg, frames=8, max_routes=2, progress=False)
    assert [e["status"] for e in m["episodes"].values()] == ["frame cap", "frame cap"]
    assert [e["lighting"] for e in m["episodes"].values()] == ["noon", "dusk"]  # lighting cycled over routes
    stamps = {p.name: p.stat().st_mtime_ns for p in root.glob(f"*{sh.SHARD_SUFFIX}")}
    m2 = collect(root, cfg, frames=8, max_routes=2, progress=False)  # nothing left to do
    assert m2["episodes"] == m["episodes"]
    assert m2["frames"] == sh.read_manifest(root)["frames"] == 8  # the totals survive a resume with nothing to do
    (root / ".tmp-999-train_99.p000.shard").mkdir()  # what a killed run leaves: a half shard directory
    (root / ".tmp-999-train_99.p000.shard" / "rgb_front.npy").write_bytes(b"half")
    (root / ".tmp-998-manifest.json").write_bytes(b"{")  # ... or a half manifest
    m3 = collect(root, cfg, frames=12, max_routes=3, progress=False)
    assert len(m3["episodes"]) == 3 and m3["frames"] == 12
    assert {p.name: p.stat().st_mtime_ns for p in root.glob(f"*{sh.SHARD_SUFFIX}") if p.name in stamps} == stamps
    assert not list(root.glob(".tmp-*"))
    assert sh.check_dataset(root) == (12, [])


def test_two_workers(tmp_path):
    m = collect(tmp_path / "ds", load_collect_config(), workers=2, frames=6, max_routes=2, progress=False)
    assert m["frames"] == 6 and sum(e["frames"] for e in m["episodes"].values()) == 6
    assert sh.check_dataset(tmp_path / "ds")[1] == []


def test_steering_noise_schedule():
    n = SteeringNoise(NoiseConfig(interval_s=(1.0, 1.0), duration_s=0.5, steer_min=0.3, steer_max=0.3),
                      np.random.default_rng(0))
    offs = np.array([n.offset(k * 0.05, 5.0) for k in range(60)])
    active = offs != 0
    assert not active[:20].any() and active[20:30].all() and not active[30:50].any()  # 1 s gap, 0.5 s on
    assert np.abs(offs).max() == pytest.approx(0.3, abs=0.02)
    c, on = n.apply(Control(steer=0.95, throttle=0.5), 50 * 0.05 + 0.2, 5.0)
    assert not on or c.steer <= 1.0


def test_noise_changes_executed_control_not_labels(tmp_path):
    base = replace(load_collect_config(), save_every=1)  # every step saved: frame j = the first noisy step
    noise = NoiseConfig(interval_s=(0.4, 0.4), duration_s=0.6, steer_min=0.5, steer_max=0.5, min_speed=0.0)
    runs = {}
    for name, enabled in (("clean", False), ("noisy", True)):
        cfg = replace(base, noise=replace(noise, enabled=enabled))
        collect(tmp_path / name, cfg, frames=14, max_routes=1, progress=False)
        m = sh.read_manifest(tmp_path / name)
        (info,) = sh.manifest_shards(m)
        runs[name] = sh.open_shard(tmp_path / name / info.file, sh.manifest_schema(m), info)
    c, n = runs["clean"], runs["noisy"]
    on = n["noise_active"]
    assert on.any() and not c["noise_active"].any()
    j = int(np.argmax(on))  # first disturbed frame: same state in both runs up to here
    assert n["control_executed"][j, 0] != pytest.approx(n["control_expert"][j, 0])
    assert np.array_equal(n["control_expert"][:j + 1], c["control_expert"][:j + 1])
    for key in ("waypoints", "traffic_light", "density", "junction", "stop_sign", "target_point"):
        assert np.array_equal(n[key][:j + 1], c[key][:j + 1]), key  # labels are the expert's clean ones
    assert np.array_equal(c["control_executed"], c["control_expert"])
    assert json.loads((tmp_path / "noisy" / "manifest.json").read_text())["config"]["noise"]["enabled"]


def test_config_rejects_unknown_preset():
    with pytest.raises(ValueError, match="lighting_cycle"):
        CollectConfig(lighting_cycle=("noon", "fog"))


def test_faults_reach_the_sensors_and_the_manifest(tmp_path):
    from idvs.sensors.faults import FaultSpec

    drop = FaultSpec("lidar_dropout", "lidar", 0.0, 60.0)  # every point, for the whole (short) episode
    m = collect(tmp_path / "ds", load_collect_config(), frames=2, max_routes=1, progress=False, faults=(drop,))
    assert m["rig"]["faults"] == [{"kind": "lidar_dropout", "sensor": "lidar", "onset_s": 0.0, "duration_s": 60.0,
                                   "rate_hz": None, "fraction": 1.0}]
    assert sh.read_manifest(tmp_path / "ds")["rig"]["faults"] == m["rig"]["faults"]
    (shard,) = sh.manifest_shards(m)
    arrays = sh.open_shard(tmp_path / "ds" / shard.file, sh.manifest_schema(m), shard)
    assert not arrays["lidar_bev"].any()  # the LiDAR saw nothing
    with pytest.raises(ConfigError, match="rig 'tiny' has no sensor 'rgb_rear'"):
        collect(tmp_path / "never", load_collect_config(), frames=2, progress=False,
                faults=(FaultSpec("rgb_black", "rgb_rear", 0.0, 1.0),))
    assert not (tmp_path / "never").exists()


def test_crashing_episode_fails_alone_and_is_retried(tmp_path, monkeypatch):
    """An episode that raises is listed in 'failed' with its error, its parts are deleted and its frames go
    back to the --frames budget, the others complete; a rerun with the same --out retries it."""
    cfg = replace(load_collect_config(), max_frames_per_route=3, frames_per_part=2)
    real = collect_runner.run_episode

    def flaky(ep, root, *a, **kw):
        res = real(ep, root, *a, **kw)  # writes its parts and takes its frames from the budget
        if ep.episode_id.startswith("train_01_"):
            raise RuntimeError("simulated crash")
        return res

    monkeypatch.setattr(collect_runner, "run_episode", flaky)
    root = tmp_path / "ds"
    m = collect(root, cfg, frames=6, max_routes=3, progress=False)
    assert [k[:8] for k in m["episodes"]] == ["train_00", "train_02"] and m["frames"] == 6  # frames refunded
    (bad,) = m["failed"]
    f = m["failed"][bad]
    assert bad.startswith("train_01_") and f["status"] == "Crashed - RuntimeError: simulated crash"
    log_text = (root / f["log"]).read_text()
    assert "Traceback" in log_text and "RuntimeError: simulated crash" in log_text
    assert not list(root.glob(f"{bad}.p*"))  # its partial parts are gone
    assert sh.check_dataset(root) == (6, [])
    monkeypatch.setattr(collect_runner, "run_episode", real)
    m2 = collect(root, cfg, frames=9, max_routes=3, progress=False)
    assert m2["failed"] == {} and bad in m2["episodes"] and m2["frames"] == 9
    assert {k: v for k, v in m2["episodes"].items() if k != bad} == m["episodes"]  # the others are not rerun
    assert sh.check_dataset(root) == (9, [])


def test_recipe_lighting_is_refused(tmp_path):
    """Episode lighting is collect.lighting_cycle only: a recipe that sets its own is a one-line error."""
    import yaml

    from idvs.sim.routegen import suite_path

    data = yaml.safe_load(suite_path("train").read_text())
    assert "lighting" not in data["recipe"]
    data["recipe"]["lighting"] = ["night"]
    p = tmp_path / "train_lit.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"recipe.lighting: a collection recipe sets no lighting"):
        load_recipe_routes(str(p))


def test_killed_worker_fails_only_its_episode(tmp_path):
    """kill -9 of one collection worker mid-episode: that episode is listed as failed (WorkerDied, SIGKILL)
    and its parts are deleted; the other episodes complete and the dataset checks clean."""
    import multiprocessing as mp
    import os
    import signal
    import threading
    import time

    cfg = replace(load_collect_config(), max_frames_per_route=3, frames_per_part=1)
    root = tmp_path / "ds"
    killed: list[str] = []

    def killer() -> None:  # kill the first episode's worker once it has written a part
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for p in mp.active_children():
                if p.name.startswith("idvs-collect-train_00_") and list(root.glob("train_00_*.p000.shard")):
                    os.kill(p.pid, signal.SIGKILL)
                    killed.append(p.name)
            time.sleep(0.02)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    m = collect(root, cfg, workers=2, max_routes=3, progress=False)
    t.join()
    assert killed
    (bad,) = m["failed"]
    assert bad.startswith("train_00_")
    assert m["failed"][bad]["status"] == "Crashed - WorkerDied: worker process killed by signal SIGKILL"
    assert "died (killed by signal SIGKILL)" in (root / m["failed"][bad]["log"]).read_text()
    assert sorted(k[:8] for k in m["episodes"]) == ["train_01", "train_02"] and m["frames"] == 6
    assert not list(root.glob(f"{bad}.p*"))
    assert sh.check_dataset(root) == (6, [])


def test_cli_exit_code_says_whether_an_episode_failed_in_this_run(tmp_path, monkeypatch, capsys):
    from idvs.cli import main

    real = collect_runner.run_episode

    def first_fails(ep, root, *a, **kw):
        if ep.episode_id.startswith("train_00_"):
            raise RuntimeError("simulated crash")
        return real(ep, root, *a, **kw)

    monkeypatch.setattr(collect_runner, "run_episode", first_fails)
    out = str(tmp_path / "ds")
    assert main(["collect", "--out", out, "--frames", "2", "--max-routes", "2", "--quiet"]) == 1
    assert "1 episode(s) failed" in capsys.readouterr().out
    # the cap is reached by the other episode: nothing is retried, and nothing failed in this run
    assert main(["collect", "--out", out, "--frames", "2", "--max-routes", "2", "--quiet"]) == 0
    assert "1 failed episode(s) not retried" in capsys.readouterr().out


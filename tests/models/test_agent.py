"""The learned agent: loads a checkpoint with its config, sees only sensors, times its components, refuses
checkpoints of other sensors or of the other model."""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from idvs.configio import ConfigError
from idvs.control.agent import resolve_agent
from idvs.eval.route_runner import global_plan
from idvs.models.agent import InterFuserAgent, InterFuserDVSAgent
from idvs.models.config import load_model_config
from idvs.models.registry import build_model  # every family (InterFuser, idvs_snn's) by its config name
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import EXPOSURE_KEY, SensorSuite, load_rig
from idvs.sim.world import World
from idvs.train.trainer import load_checkpoint, model_config_dict, save_weights


def _checkpoint(tmp_path, name: str, fp16: bool = False, hash_: str | None = None) -> str:
    """A random-weights checkpoint of model config `name` with its config and sensor hash in the metadata."""
    torch.manual_seed(0)
    spec = load_model_config(name)
    model = build_model(spec.model)
    path = tmp_path / f"{name}.safetensors"
    meta = {"format": "idvs-model", "model": name, "sensor_hash": hash_ or sensor_hash(spec.model.rig),
            "model_config": json.dumps(model_config_dict(spec))}
    save_weights(path, model.state_dict(), meta, fp16=fp16)
    return str(path)


def _agent(cls, ckpt: str):
    a = cls()
    a.checkpoint_path = ckpt
    a.setup(None)
    return a


def test_registered_and_loads_fp16_weights_with_their_config(tmp_path):
    assert resolve_agent("interfuser_dvs") is InterFuserDVSAgent and resolve_agent("interfuser") is InterFuserAgent
    ckpt = _checkpoint(tmp_path, "interfuser_dvs_tiny", fp16=True)
    model, meta, weights = load_checkpoint(ckpt)
    assert model.cfg == load_model_config("interfuser_dvs_tiny").model and not model.training
    assert meta["sensor_hash"] == sensor_hash("tiny") and str(weights) == ckpt


def test_agent_drives_from_sensors_only(suites, tmp_path, monkeypatch):
    agent = _agent(InterFuserDVSAgent, _checkpoint(tmp_path, "interfuser_dvs_tiny"))
    assert {s.id for s in agent.sensors()} >= {"rgb", "dvs", "lidar", "gps", "imu", "speed"}
    world = World(suites["town_short"][0])
    agent.set_global_plan(global_plan(world.route))
    suite = SensorSuite.from_rig(agent.rig, world, fault_seed=1)
    reads = []
    for _ in range(3):
        reads.append(suite.read())
        world.step(agent.run_step(reads[-1], world.t))
    # the same readings through a fresh agent while the world's ground truth is garbage: same controls
    first, twin = (_agent(InterFuserDVSAgent, agent.checkpoint_path) for _ in range(2))
    for a in (first, twin):
        a.set_global_plan(global_plan(world.route))
    c1 = [first.run_step(r, 0.05 * k) for k, r in enumerate(reads)]
    monkeypatch.setattr(World, "ground_truth", lambda self, *a, **k: (_ for _ in ()).throw(RuntimeError("privileged")))
    c2 = [twin.run_step(r, 0.05 * k) for k, r in enumerate(reads)]
    assert c1 == c2
    lat = agent.latency_summary()
    for k in ("preprocess", "rgb_backbone", "lidar_backbone", "dvs_backbone", "encoder", "decoder", "heads",
              "controller", "step"):
        assert lat[k]["n"] == 3 and lat[k]["p50"] > 0, k
    assert lat["step"]["p50"] >= lat["model"]["p50"]
    assert np.isfinite([c1[-1].steer, c1[-1].throttle, c1[-1].brake]).all()


def test_refusals(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        _agent(InterFuserAgent, str(tmp_path / "none.safetensors"))
    with pytest.raises(ConfigError, match="not an interfuser_dvs checkpoint"):
        _agent(InterFuserDVSAgent, _checkpoint(tmp_path, "interfuser_tiny"))
    with pytest.raises(ConfigError, match="sensors with hash"):
        _agent(InterFuserAgent, _checkpoint(tmp_path, "interfuser_tiny", hash_="0" * 16))
    bad = tmp_path / "agent.yaml"
    bad.write_text("checkpont: x\n")
    a = InterFuserAgent()
    with pytest.raises(ConfigError, match="unknown agent config key"):
        a.setup(str(bad))


def test_view_draws_a_learned_agents_beliefs(suites, tmp_path):
    from idvs.eval.view import view_route

    out = tmp_path / "v.png"
    res = view_route(suites["town_short"][0], "interfuser_dvs", out, every=4, max_steps=8,
                     checkpoint=_checkpoint(tmp_path, "interfuser_dvs_tiny"))
    assert res["frames"] == 2 and out.stat().st_size > 0


def test_route_record_and_suite_carry_the_agents_latency(suites, tmp_path):
    from idvs.eval.records import RouteRecord
    from idvs.eval.route_runner import RouteJob, run_route
    from idvs.eval.scoring import score_suite

    spec = suites["town_short"][0]
    job = RouteJob(spec.route_id, spec.seed, spec, "interfuser_dvs", "town_short", max_steps=3,
                   checkpoint=_checkpoint(tmp_path, "interfuser_dvs_tiny"))
    rec = run_route(job, tmp_path / "log.txt")
    assert rec.status == "Failed - step limit" and rec.latency_ms["step"]["n"] == 3
    assert RouteRecord.from_json(rec.to_json()).latency_ms == rec.latency_ms
    a = RouteRecord("a", 1, 100.0, latency_ms={"step": {"p50": 10.0, "p95": 20.0, "n": 5}})
    b = RouteRecord("b", 1, 100.0, latency_ms={"step": {"p50": 30.0, "p95": 60.0, "n": 5}, "dvs": {"p50": 1.0,
                                                                                                 "p95": 2.0, "n": 5}})
    c = RouteRecord("c", 1, 100.0)  # an agent that does not time itself
    lat = score_suite([a, b, c]).latency_ms
    assert lat == {"step": {"p50": 20.0, "p95": 40.0, "routes": 2}, "dvs": {"p50": 1.0, "p95": 2.0, "routes": 1}}


def test_an_axis_heading_model_refuses_detection_velocity(tmp_path):
    """A map trained with density_heading: axis gives no direction of travel: the agent refuses a tracker
    that would take velocity from its detections, and runs with the learned default (window velocity)."""
    from idvs.models.config import ModelSpec

    torch.manual_seed(0)
    spec = load_model_config("interfuser_tiny")
    spec = ModelSpec(spec.model, dataclasses.replace(spec.loss, density_heading="axis"))
    path = tmp_path / "axis.safetensors"
    save_weights(path, build_model(spec.model).state_dict(),
                 {"format": "idvs-model", "model": "interfuser_tiny", "sensor_hash": sensor_hash(spec.model.rig),
                  "model_config": json.dumps(model_config_dict(spec))})
    _agent(InterFuserAgent, str(path))  # configs/control/learned.yaml: window velocity
    ctrl = tmp_path / "ctrl.yaml"
    ctrl.write_text("tracker:\n  velocity_source: detection\n")
    cfg = tmp_path / "agent.yaml"
    cfg.write_text(f"controller: {ctrl}\n")
    a = InterFuserAgent()
    a.checkpoint_path = str(path)
    with pytest.raises(ConfigError, match="box axes"):
        a.setup(str(cfg))


def test_with_lamp_check_the_agent_hands_its_focus_view_to_the_controller(suites, tmp_path):
    """lamp_check.enabled (learned.yaml since session 24): with ``lamp_check.source: view`` the controller reads the
    lamp from the same focus view the model saw (the 64 px uint8 view its input was normalised from); off, it reads
    none; with ``source: camera`` (learned.yaml since session 27) the focus camera's own 96 px render instead."""
    from idvs.control.controller import HybridController
    from idvs.control.lamp_check import LampReading, read_lamp

    agent = _agent(InterFuserDVSAgent, _checkpoint(tmp_path, "interfuser_dvs_tiny_focus"))  # the shipped rig
    world = World(suites["town_short"][0])
    agent.set_global_plan(global_plan(world.route))
    read = SensorSuite.from_rig(agent.rig, world, fault_seed=1).read()
    assert agent.cfg.lamp_check.enabled and agent.cfg.lamp_check.source == "camera"  # learned.yaml (session 27)
    on = dataclasses.replace(agent.cfg, lamp_check=dataclasses.replace(agent.cfg.lamp_check, source="view"))
    agent.cfg = dataclasses.replace(on, lamp_check=dataclasses.replace(on.lamp_check, enabled=False))
    agent.controller = HybridController(agent.cfg)
    agent.run_step(read, world.t)
    assert agent.controller_debug().lamp is None
    agent.cfg = on
    agent.controller = HybridController(agent.cfg)
    agent.run_step(read, world.t + 0.05)
    lamp = agent.controller_debug().lamp
    ob = agent.observe(read, world.t + 0.1)
    view = ob.focus
    assert isinstance(lamp, LampReading) and view.shape == (64, 64, 3) and view.dtype == np.uint8
    assert np.array_equal(agent.norm.rgb_inverse(ob.batch.rgb_focus[0]), view)  # the model's input, de-normalised
    assert lamp == read_lamp(view, agent.cfg.lamp_check)
    # source: camera -- the focus camera's own square render, the window scaled to it (96 / 64)
    cam = agent.rig.views.focus_camera
    assert cam and read[cam][1].shape[:2] == (96, 96)
    agent.cfg = dataclasses.replace(on, lamp_check=dataclasses.replace(on.lamp_check, source="camera"))
    agent.controller = HybridController(agent.cfg)
    agent.run_step(read, world.t + 0.15)
    assert agent.controller_debug().lamp == read_lamp(np.asarray(read[cam][1]), agent.cfg.lamp_check)
    # a rig without a focus camera (tiny: the view is a crop of the front) has only the view to give
    tiny = SimpleNamespace(rig=load_rig("tiny"), cfg=agent.cfg)
    assert InterFuserAgent.lamp_image(tiny, read, ob) is ob.focus
    # the exposure the dusk band reads: the focus camera's (tiny: the front camera's), none without the metadata
    assert InterFuserAgent.lamp_exposure(agent, read) == read[EXPOSURE_KEY][1][cam] > 0
    assert InterFuserAgent.lamp_exposure(agent, {k: v for k, v in read.items() if k != EXPOSURE_KEY}) is None
    assert InterFuserAgent.lamp_exposure(tiny, {EXPOSURE_KEY: (0, {"rgb": 2e-3})}) == 2e-3


@pytest.mark.parametrize("name, cls", [("rgb_tiny_focus_light", InterFuserAgent),
                                       ("rgb_dvs_tiny_focus_light", InterFuserDVSAgent)])
def test_a_camera_only_agent_reads_no_lidar(suites, tmp_path, name, cls):
    """The camera-only pair (issue 15): no LiDAR in the model and none in the controller -- learned.yaml's LiDAR
    check is switched off at setup (and recorded), and the controls are the same whatever the LiDAR returns."""
    agent = _agent(cls, _checkpoint(tmp_path, name))
    assert not agent.model.cfg.lidar and agent.model.cfg.density_bev == 0
    assert not agent.cfg.lidar_check.enabled and agent.frozen_config()["controller"]["lidar_check"]["enabled"] is False
    with_lidar = _agent(InterFuserDVSAgent, _checkpoint(tmp_path, "interfuser_dvs_tiny_focus_light"))
    assert with_lidar.cfg.lidar_check.enabled  # learned.yaml: on for a model with LiDAR
    world = World(suites["town_short"][0])
    reads = [SensorSuite.from_rig(agent.rig, world, fault_seed=1).read()]
    reads.append({**reads[0], "lidar": (reads[0]["lidar"][0], reads[0]["lidar"][1][:0])})  # every point lost
    controls = []
    for r in reads:
        a = _agent(cls, agent.checkpoint_path)
        a.set_global_plan(global_plan(world.route))
        controls.append([a.run_step(r, 0.05 * k) for k in range(2)])
    assert controls[0] == controls[1]
    assert "lidar_backbone" not in a.latency_summary()

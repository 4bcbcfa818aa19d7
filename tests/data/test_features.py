"""The one preprocessing (idvs.data.features): the collector's and an agent's paths give equal arrays."""

import numpy as np
import pytest
import torch

from idvs.data.features import RGB_VIEWS, EventWindow, frame_features
from idvs.data.shards import EVENT_DTYPE, VIEWS
from idvs.sensors.rig import SensorSuite, load_rig
from idvs.sim.types import Control
from idvs.sim.world import World

SAVE_EVERY = 2


def test_collector_and_agent_windows_give_equal_features(suites):
    rig = load_rig("tiny")
    world = World(suites["town_short"][0])
    sensors = SensorSuite.from_rig(rig, world, fault_seed=1)
    collector, agent = EventWindow(rig, SAVE_EVERY), EventWindow(rig, SAVE_EVERY)  # the collector saves every 2nd
    compared = 0
    for _ in range(7):
        data = sensors.read()
        collector.push(data)
        agent.push(data)
        if world.steps % SAVE_EVERY == 0:
            a = frame_features(data, rig, collector.reads())  # what the collector stores
            b = frame_features(data, rig, agent.reads())  # what the agent feeds its model
            for r in RGB_VIEWS:
                assert np.array_equal(a.rgb[r], b.rgb[r])
            assert np.array_equal(a.lidar_bev, b.lidar_bev)
            for r in VIEWS:
                assert np.array_equal(a.dvs[r], b.dvs[r]) and np.array_equal(a.events[r], b.events[r])
            compared += 1
        world.step(Control(throttle=0.6))
    assert compared == 4
    # shapes and dtypes are the stored ones; the histogram counts every event of the window once
    v = rig.views
    assert a.rgb["front"].shape == (v.front, v.front, 3) and a.rgb["left"].shape == (v.side, v.side, 3)
    assert a.rgb["focus"].shape == (v.focus, v.focus, 3) and a.lidar_bev.dtype == np.uint8
    for r in VIEWS:
        ev = a.events[r]
        assert a.dvs[r].dtype == np.uint8
        if a.dvs[r].max() < 255:
            assert int(a.dvs[r].sum()) == len(ev)


def test_window_keeps_the_last_steps_and_checks_input(suites):
    rig = load_rig("tiny")
    w = EventWindow(rig, 2)
    ev = np.zeros(1, dtype=EVENT_DTYPE)
    for k in range(3):
        w.push({sid: (k, ev) for sid in w.ids.values()})
    assert all(len(v) == 2 for v in w.reads().values())
    with pytest.raises(KeyError, match="DVS sensor"):
        w.push({})
    with pytest.raises(ValueError, match="steps"):
        EventWindow(rig, 0)


def test_stored_frames_equal_the_agent_path(tmp_path, monkeypatch):
    """A real collection's stored arrays equal what an agent computes from the same input_data."""
    from idvs.data.collect import load_collect_config
    from idvs.data.dataset import DrivingDataset, frame_sample
    from idvs.eval import collect_runner

    reads = []
    real_read = SensorSuite.read

    def recording_read(self):
        data = real_read(self)
        reads.append(data)
        return data

    monkeypatch.setattr(SensorSuite, "read", recording_read)
    cfg = load_collect_config()
    collect_runner.collect(tmp_path / "ds", cfg, workers=1, frames=4, max_routes=1, progress=False)
    ds = DrivingDataset(tmp_path / "ds")
    rig = load_rig(cfg.rig)
    agent = EventWindow(rig, cfg.event_window_steps)
    saved = 0
    for step, data in enumerate(reads):
        agent.push(data)
        if step % cfg.save_every or saved == len(ds):
            continue
        f, raw = frame_features(data, rig, agent.reads()), ds.raw(saved)
        for r in RGB_VIEWS:
            assert np.array_equal(raw[f"rgb_{r}"], f.rgb[r])
        assert np.array_equal(raw["lidar_bev"], f.lidar_bev)
        for r in VIEWS:
            assert np.array_equal(raw[f"evframe_{r}"], f.dvs[r]) and np.array_equal(raw[f"events_{r}"], f.events[r])
        # and the model's tensors: the agent's Sample (features + its measurements, no labels) = the Dataset's
        live = frame_sample({**f.arrays(), "speed": raw["speed"], "command": raw["command"],
                             "target_point": raw["target_point"]}, ds.norm, index=saved)
        stored = ds[saved]
        for k in ("rgb_front", "rgb_left", "rgb_right", "rgb_focus", "dvs_front", "dvs_left", "dvs_right", "lidar",
                  "speed", "command", "target_point", "index"):
            assert torch.equal(getattr(live, k), getattr(stored, k)), k
        assert live.density.shape == stored.density.shape and not live.density.any()  # no labels: zeros
        saved += 1
    assert saved == len(ds) == 4

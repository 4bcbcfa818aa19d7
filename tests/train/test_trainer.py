"""The trainer on a tiny collected dataset with the stand-in model: run directory contents, exact resume,
a weights_only training state, the two-stage init and refusals."""

from __future__ import annotations

import csv
import json

import pytest
import torch
import yaml
from safetensors.torch import load_file

from idvs.configio import ConfigError
from idvs.train.trainer import STATE, ResumableSampler, load_weights, train, weights_metadata
from tests.train.conftest import tiny_train_config
from tests.train.standin import STANDIN, build_standin, load_standin_config


def test_run_directory(trained_run, routes_data):
    run, s = trained_run
    for f in ("model.safetensors", "model_fp16.safetensors", "model_config.yaml", "train_config.yaml", "split.json",
              "state.pt", "metrics.csv", "summary.json"):
        assert (run / f).is_file(), f
    assert not list(run.glob(".tmp-*"))  # atomic writes leave no temporaries
    summary = json.loads((run / "summary.json").read_text())
    assert summary["steps"] == 8 and summary["total_steps"] == 8 and summary["status"] == "finished"
    assert summary["samples_per_s"] > 0 and summary["wall_s"] > 0 and summary["commit"]
    assert summary["sensor_hash"] == json.loads((routes_data / "manifest.json").read_text())["sensor_hash"]
    assert set(summary["val"]) >= {"loss", "wp", "density"} and summary["device"].startswith("cpu")
    r = summary["routes"]
    assert len(r["val_routes"]) == 1 and len(r["train_routes"]) == 2 and r["val_frames"] == 4
    assert summary["train_config"]["lr"] == 5e-4 and summary["model_config"]["model"]["hidden"] == 16
    with open(run / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["kind"] for r in rows] == ["train", "train", "val", "train", "train", "val"]
    assert [int(r["step"]) for r in rows] == [2, 4, 4, 6, 8, 8] and float(rows[0]["lr"]) == pytest.approx(5e-4)
    # weights: fp32 + fp16 export, the model config beside them rebuilds the model
    fp32, fp16 = load_file(str(run / "model.safetensors")), load_file(str(run / "model_fp16.safetensors"))
    assert fp32["wp.weight"].dtype == torch.float32 and fp16["wp.weight"].dtype == torch.float16
    assert torch.allclose(fp16["wp.weight"].float(), fp32["wp.weight"], atol=1e-3)
    assert weights_metadata(run / "model.safetensors")["step"] == "8"
    cfg = load_standin_config(run / "model_config.yaml")
    assert yaml.safe_load((run / "model_config.yaml").read_text())["loss"]["wp"] == 0.2
    m = build_standin(cfg.model)
    m.load_state_dict(load_weights(run))


def test_state_loads_weights_only(trained_run):
    run, _ = trained_run
    st = torch.load(run / STATE, weights_only=True)
    assert st["step"] == 8 and st["epoch"] == 2 and st["batch_in_epoch"] == 0
    assert {"optimizer", "scheduler", "rng", "model", "split"} <= set(st)
    assert {"python", "numpy", "torch"} <= set(st["rng"][0]) and st["scheduler"]["step"] == 8


@pytest.mark.parametrize("k", [3, 4])  # mid-epoch, and exactly at the end of epoch 0 (before its validation)
def test_resume_is_exact(trained_run, routes_data, tmp_path, k):
    run, full = trained_run
    part = train("standin", tiny_train_config(), routes_data, tmp_path / "r", max_steps=k, progress=False, **STANDIN)
    assert part["status"] == "stopped at max_steps" and part["steps"] == k
    st = torch.load(tmp_path / "r" / STATE, weights_only=True)
    assert (st["epoch"], st["batch_in_epoch"]) == (0, k)
    done = train("standin", tiny_train_config(), routes_data, tmp_path / "r", resume=True, progress=False, **STANDIN)
    assert done["steps"] == 8 and done["resumed"]
    a, b = load_file(str(run / "model.safetensors")), load_file(str(tmp_path / "r" / "model.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[n], b[n]) for n in a)
    assert done["val"] == full["val"]
    with open(run / "metrics.csv") as f1, open(tmp_path / "r" / "metrics.csv") as f2:
        strip = [[r[:6] for r in csv.reader(f)] for f in (f1, f2)]  # all but samples/s and the terms' order
    assert [r[:5] for r in strip[0]] == [r[:5] for r in strip[1]]


def test_refusals(trained_run, routes_data, tmp_path):
    run, _ = trained_run
    with pytest.raises(ConfigError, match="pass --resume"):
        train("standin", tiny_train_config(), routes_data, run, progress=False, **STANDIN)
    with pytest.raises(ConfigError, match="nothing to resume"):
        train("standin", tiny_train_config(), routes_data, tmp_path / "new", resume=True, progress=False, **STANDIN)
    with pytest.raises(ConfigError, match=r"another train config \(\['lr'\]"):
        train("standin", tiny_train_config(lr=1e-3), routes_data, run, resume=True, progress=False, **STANDIN)
    with pytest.raises(ConfigError, match="data directory not found"):
        train("standin", tiny_train_config(), tmp_path / "missing", tmp_path / "o", progress=False, **STANDIN)
    with pytest.raises(ConfigError, match="do not fill one batch"):
        train("standin", tiny_train_config(batch_size=16), routes_data, tmp_path / "o", progress=False, **STANDIN)


def test_init_from_transfers_weights(trained_run, routes_data, tmp_path):
    run, _ = trained_run
    seen = {}

    def init(model, sd):
        seen["keys"] = set(sd)
        return STANDIN["init_fn"](model, sd)

    s = train("standin", tiny_train_config(epochs=1), routes_data, tmp_path / "two", max_steps=1, init_from=run,
              progress=False, **{**STANDIN, "init_fn": init})
    assert "wp.weight" in seen["keys"] and s["init_from"]["report"]["copied"] == len(seen["keys"])
    with pytest.raises(ConfigError, match="no weights file"):
        train("standin", tiny_train_config(), routes_data, tmp_path / "x", init_from=tmp_path, progress=False,
              **STANDIN)


def test_sampler_skips_to_a_position_and_shards_like_distributed_sampler():
    data = list(range(10))
    s = ResumableSampler(data, seed=3)
    s.set_epoch(1)
    full = list(s)
    s.set_start(4)
    assert list(s) == full[4:] and len(s) == 6
    r0, r1 = ResumableSampler(data, 2, 0, seed=3), ResumableSampler(data, 2, 1, seed=3)
    for x in (r0, r1):
        x.set_epoch(1)
    assert sorted(list(r0)[:2] + list(r1)[:2]) == sorted(full[:4])  # rank batches of 2 = the first global 4


def test_light_label_braking_reaches_the_loss(routes_data, tmp_path):
    """train.light_label 'braking': the batches the loss sees carry the braking-distance light target
    (idvs.data.labels.braking_light_label of the stored light_ahead / light_dist / speed), not the 6 m label."""
    from idvs.data.labels import braking_light_label

    seen = []

    def loss(out, b, cfg):
        seen.append((b.traffic_light.clone(), b.index.clone()))
        return STANDIN["loss_fn"](out, b, cfg)

    train("standin", tiny_train_config(epochs=1, light_label="braking", light_brake_decel=1.0), routes_data,
          tmp_path / "braking", max_steps=2, progress=False, **{**STANDIN, "loss_fn": loss})
    from idvs.data.dataset import DrivingDataset

    ds = DrivingDataset(routes_data)
    assert seen
    for tl, idx in seen:
        for row, i in zip(tl, idx.tolist(), strict=True):
            raw = ds.raw(i)
            want = braking_light_label(raw["light_ahead"], raw["light_dist"], raw["speed"], 1.0)
            assert torch.equal(row, torch.from_numpy(want))
    with pytest.raises(ValueError, match="light_brake_decel > 0"):
        tiny_train_config(light_brake_decel=0.0)

"""`idvs train` / `idvs val` entry points: bad inputs are one stderr line and exit code 2."""

from __future__ import annotations

import argparse
import json
import shutil

import pytest

from idvs.train import openloop, trainer
from idvs.train.cli import add_train_args, add_val_args, run_train, run_val
from tests.train import standin


def _train_args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_train_args(p)
    return p.parse_args(["--quiet", *argv])


def _val_args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_val_args(p)
    return p.parse_args(list(argv))


def _one_error_line(capsys, rc: int, match: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert match in err[0]
    return err[0]


@pytest.fixture
def standin_models(monkeypatch):
    monkeypatch.setattr(trainer, "default_model_factory", standin.build_standin)
    monkeypatch.setattr(trainer, "default_loss_fn", standin.standin_loss)
    monkeypatch.setattr(trainer, "default_config_loader", standin.load_standin_config)
    monkeypatch.setattr(openloop, "default_model_factory", standin.build_standin)
    monkeypatch.setattr(openloop, "default_config_loader", standin.load_standin_config)


def test_train_bad_inputs(routes_data, tmp_path, capsys):
    rc = run_train(_train_args("--data", str(tmp_path / "missing"), "--out", str(tmp_path / "r")))
    _one_error_line(capsys, rc, "data directory not found")
    bad = tmp_path / "bad.yaml"
    bad.write_text("train:\n  batch_size: 2\n  bogus_key: 1\n")
    rc = run_train(_train_args("--config", str(bad), "--data", str(routes_data), "--out", str(tmp_path / "r")))
    _one_error_line(capsys, rc, "name the model config in full")
    rc = run_train(_train_args("--model", "interfuser_dvs_tiny", "--config", str(bad), "--data", str(routes_data),
                               "--out", str(tmp_path / "r")))
    _one_error_line(capsys, rc, "bogus_key")
    rc = run_train(_train_args("--model", "interfuser_xl", "--data", str(routes_data), "--out", str(tmp_path / "r")))
    _one_error_line(capsys, rc, "unknown model 'interfuser_xl' at size 'tiny'")
    other = tmp_path / "other"
    shutil.copytree(routes_data, other)
    m = json.loads((other / "manifest.json").read_text())
    m["sensor_hash"] = "0000000000000000"
    (other / "manifest.json").write_text(json.dumps(m))
    rc = run_train(_train_args("--data", str(other), "--out", str(tmp_path / "r")))
    _one_error_line(capsys, rc, "sensor hash")
    rc = run_train(_train_args("--data", str(tmp_path), "--out", str(tmp_path / "r")))  # a dir, no manifest
    _one_error_line(capsys, rc, "no manifest")


def test_train_and_val_with_stand_ins(standin_models, routes_data, tmp_path, capsys):
    run = tmp_path / "run"
    cfg = tmp_path / "train.yaml"  # 8 training frames: one batch of 8 per epoch
    cfg.write_text("train:\n  batch_size: 8\n  epochs: 10\n  num_workers: 0\n")
    assert run_train(_train_args("--model", "interfuser_dvs_tiny", "--config", str(cfg), "--data", str(routes_data),
                                 "--out", str(run), "--max-steps", "2")) == 0
    assert "stopped at max_steps at step 2/10" in capsys.readouterr().err
    rc = run_train(_train_args("--model", "interfuser_dvs_tiny", "--config", str(cfg), "--data", str(routes_data),
                               "--out", str(run)))
    _one_error_line(capsys, rc, "pass --resume")
    assert run_val(_val_args("--checkpoint", str(run), "--data", str(routes_data))) == 0
    assert "| **overall** |" in capsys.readouterr().out
    out = tmp_path / "res.json"
    assert run_val(_val_args("--checkpoint", str(run), "--data", str(routes_data), "--json", "--out", str(out))) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(out.read_text())
    # two checkpoints: one row per model under each preset, the second scored on the first's routes
    assert run_val(_val_args("--checkpoint", str(run), "--checkpoint", str(run / "model.safetensors"),
                             "--data", str(routes_data))) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| **overall** |")]
    assert len(rows) == 2 and rows[0].split("|")[3:] == rows[1].split("|")[3:]  # same weights, same numbers


def test_val_bad_inputs(routes_data, tmp_path, capsys):
    rc = run_val(_val_args("--checkpoint", str(tmp_path / "none"), "--data", str(routes_data)))
    _one_error_line(capsys, rc, "checkpoint not found")
    rc = run_val(_val_args("--checkpoint", str(tmp_path), "--data", str(tmp_path / "missing")))
    _one_error_line(capsys, rc, "data directory not found")

"""`idvs export`: a finished run -> checkpoints/<name>.safetensors + a record; unfinished or missing runs refused."""

from __future__ import annotations

import json

import pytest
import torch

from idvs.configio import ConfigError
from idvs.data.shards import sha256_file
from idvs.train.export import export_checkpoint
from idvs.train.trainer import SUMMARY, WEIGHTS_FP16, load_weights, save_weights


def _run(tmp_path, status="finished"):
    run = tmp_path / "run"
    run.mkdir()
    save_weights(run / WEIGHTS_FP16, {"w": torch.arange(4.0)}, {"step": "7", "sensor_hash": "ab" * 8}, fp16=True)
    (run / SUMMARY).write_text(json.dumps({"status": status, "command": "idvs train --model m", "commit": "c0ffee",
                                           "steps": 7, "routes": {"train_routes": ["a"], "train_episodes": ["x"],
                                                                  "train_frames": 4}}))
    return run


def test_export_copies_weights_and_writes_the_record(tmp_path):
    rec = export_checkpoint(_run(tmp_path), "m_tiny", tmp_path / "ckpt")
    dst = tmp_path / "ckpt" / "m_tiny.safetensors"
    assert torch.equal(load_weights(dst)["w"].float(), torch.arange(4.0))
    on_disk = json.loads((tmp_path / "ckpt" / "m_tiny.json").read_text())
    assert on_disk == json.loads(json.dumps(rec))
    assert rec["sha256"] == sha256_file(dst) and rec["step"] == "7" and rec["command"] == "idvs train --model m"
    assert rec["routes"] == {"train_routes": ["a"], "train_frames": 4}  # episode lists left out


def test_export_refusals(tmp_path):
    with pytest.raises(ConfigError, match="missing"):
        export_checkpoint(tmp_path / "nothing", "x", tmp_path / "ckpt")
    with pytest.raises(ConfigError, match="finished runs only"):
        export_checkpoint(_run(tmp_path, status="stopped at max_steps"), "x", tmp_path / "ckpt")

"""Ship a trained run as a repository checkpoint: ``checkpoints/<name>.safetensors`` + ``<name>.json``.

    idvs export --run runs/dvs --name interfuser_dvs_tiny            # -> checkpoints/interfuser_dvs_tiny.*

The weights are the run's fp16 export (``model_fp16.safetensors``: the model config, step and sensor hash
travel in its metadata, so the file alone drives); the record is what a reader needs to trust or redo it:
the training command, the data's sensor hash and frame counts, the commit, wall and training time, device,
samples/s, steps, the last validation metrics, the two-stage parent, and the file's sha256. A file over
`MAX_MB` is refused (the repository ships small checkpoints only).
"""

from __future__ import annotations

import json
from pathlib import Path

from idvs import fsio
from idvs.configio import REPO_ROOT, ConfigError
from idvs.data.shards import sha256_file
from idvs.train.trainer import SUMMARY, WEIGHTS_FP16, weights_metadata

CHECKPOINT_DIR = REPO_ROOT / "checkpoints"
MAX_MB = 25.0  # each shipped file at most this many MB


def export_checkpoint(run: str | Path, name: str, out_dir: str | Path = CHECKPOINT_DIR) -> dict:
    """Copy `run`'s fp16 weights to ``out_dir/<name>.safetensors`` and write ``<name>.json``; returns the record."""
    run, out_dir = Path(run), Path(out_dir)
    src, summary_path = run / WEIGHTS_FP16, run / SUMMARY
    for p in (src, summary_path):
        if not p.is_file():
            raise ConfigError(f"{p}: missing (export a finished training run)")
    summary = json.loads(summary_path.read_text())
    if summary.get("status") != "finished":
        raise ConfigError(f"{summary_path}: status {summary.get('status')!r}; export finished runs only")
    mb = src.stat().st_size / 1e6
    if mb > MAX_MB:
        raise ConfigError(f"{src}: {mb:.1f} MB, over the {MAX_MB:g} MB a shipped checkpoint may have")
    meta = weights_metadata(src)
    out_dir.mkdir(parents=True, exist_ok=True)
    dst = out_dir / f"{name}.safetensors"
    fsio.atomic_write_bytes(dst, src.read_bytes())
    keys = ("command", "commit", "sensor_hash", "data", "device", "torch", "world_size", "bf16", "steps", "epochs",
            "samples_per_s", "train_s", "wall_s", "val", "init_from", "model", "model_config", "train_config",
            "data_sources")
    record = {"name": name, "file": dst.name, "sha256": sha256_file(dst), "bytes": dst.stat().st_size,
              "dtype": "float16", "step": meta.get("step"), "run": str(run),
              "routes": {k: v for k, v in summary.get("routes", {}).items() if not k.endswith("episodes")},
              **{k: summary.get(k) for k in keys}}
    fsio.atomic_write_text(out_dir / f"{name}.json", json.dumps(record, indent=1, default=str))
    return record

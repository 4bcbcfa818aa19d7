"""``idvs train`` and ``idvs val`` argument parsing and entry points (wired into ``idvs.cli``).

    idvs train --model interfuser_dvs --config tiny --data data/train --out runs/dvs [--resume]
        [--max-steps N] [--init-from runs/rgb] [--device auto|cpu|cuda] [--quiet]
    torchrun --nproc-per-node 4 -m idvs.cli train ...          (DDP: same arguments)
    idvs val --checkpoint runs/dvs --data data/train [--split val|train|all] [--json] [--out results.json]

Input errors (bad config, missing data directory, damaged shards, data from other sensors, a missing or
mismatched checkpoint) print ONE line to stderr and return 2.
"""

from __future__ import annotations

import argparse
import sys

from idvs import fsio
from idvs.configio import ConfigError


def add_train_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default="interfuser_dvs", help="model: interfuser | interfuser_dvs | snn_aft (sized "
                   "by --config), a model config name (configs/model/, e.g. snn_aft_tiny, then --config names only "
                   "the train config) or a YAML path")
    p.add_argument("--config", default="tiny", help="train config name (configs/train/: tiny | paper) or YAML path")
    p.add_argument("--data", required=True, help="dataset directory (with manifest.json)")
    p.add_argument("--out", required=True, help="run directory (checkpoints, metrics.csv, summary.json)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out exactly where it stopped")
    p.add_argument("--max-steps", type=int, default=None, help="stop (with a checkpoint) after N optimizer steps")
    p.add_argument("--init-from", default=None, help="run directory or .safetensors of a trained `interfuser` to "
                   "initialise the DVS backbone from (two-stage recipe)")
    p.add_argument("--device", default="auto", help="auto | cpu | cuda | cuda:K (DDP: cuda:LOCAL_RANK)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_val_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--checkpoint", required=True, action="append",
                   help="run directory or model .safetensors (model_config.yaml beside); repeat to compare models "
                   "side by side on the same frames (the split of the first)")
    p.add_argument("--data", required=True, help="dataset directory (with manifest.json)")
    p.add_argument("--split", default="val", choices=["val", "train", "all"],
                   help="the run's held-out routes (val), its training routes, or every frame")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--detect-threshold", type=float, default=None,
                   help="density existence prob for a detection (default: the controller's, configs/control)")
    p.add_argument("--device", default="auto")
    p.add_argument("--json", action="store_true", help="print JSON instead of the markdown table")
    p.add_argument("--out", default=None, help="also write the results JSON here")


def _fail(cmd: str, e: BaseException) -> int:
    msg = " ".join(str(e).split()) or type(e).__name__
    print(f"idvs {cmd}: error: {msg}", file=sys.stderr)
    return 2


def _errors() -> tuple[type[BaseException], ...]:
    from idvs.data.shards import ShardError

    return ConfigError, ShardError, FileNotFoundError


def train_command(args: argparse.Namespace) -> str:
    """The ``idvs train`` command line of parsed `args` (recorded in summary.json)."""
    cmd = f"idvs train --model {args.model} --config {args.config} --data {args.data} --out {args.out}"
    if args.init_from:
        cmd += f" --init-from {args.init_from}"
    if args.max_steps is not None:
        cmd += f" --max-steps {args.max_steps}"
    if args.device != "auto":
        cmd += f" --device {args.device}"
    return cmd + (" --resume" if args.resume else "")


def run_train(args: argparse.Namespace) -> int:
    """Train (``idvs.train.trainer.train``); 0 on success, 2 (one stderr line) on bad inputs."""
    try:
        from idvs.models.config import resolve_model_name
        from idvs.train.trainer import train

        s = train(resolve_model_name(args.model, args.config), args.config, args.data, args.out, resume=args.resume,
                  max_steps=args.max_steps, init_from=args.init_from, device=args.device, progress=not args.quiet,
                  command=train_command(args))
    except ModuleNotFoundError as e:
        return _fail("train", ConfigError(f"model package not available ({e})"))
    except _errors() as e:
        return _fail("train", e)
    sps = s["samples_per_s"]
    print(f"idvs train: {s['status']} at step {s['steps']}/{s['total_steps']}, "
          f"{sps:.1f} samples/s" if sps else f"idvs train: {s['status']} at step {s['steps']}", file=sys.stderr)
    return 0


def run_val(args: argparse.Namespace) -> int:
    """Open-loop evaluation (``idvs.train.openloop.evaluate``); prints the table (or JSON)."""
    try:
        import json

        from idvs.train.openloop import evaluate, format_comparison, format_table, to_json

        ckpts = list(args.checkpoint)
        kw = {"batch_size": args.batch_size, "device": args.device, "detect_threshold": args.detect_threshold}
        first = evaluate(ckpts[0], args.data, split=args.split, **kw)
        runs = [first] + [evaluate(c, args.data, routes=first["routes"], **kw) for c in ckpts[1:]]
        text = to_json(first) if len(runs) == 1 else json.dumps({"runs": runs}, indent=1)
        if args.out:
            fsio.atomic_write_text(args.out, text)
    except ModuleNotFoundError as e:
        return _fail("val", ConfigError(f"model package not available ({e})"))
    except _errors() as e:
        return _fail("val", e)
    if args.json:
        print(text)
    else:
        print(format_table(first) if len(runs) == 1 else format_comparison(runs, ckpts))
    return 0

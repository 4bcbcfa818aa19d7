"""The training loop: AdamW, linear warm-up + cosine decay per step, gradient clipping, bf16 autocast,
validation on held-out routes every epoch, atomic checkpoints, exact resume, DDP (§4.2).

    summary = train("interfuser_dvs_tiny", load_train_config("tiny"), "data/train", "runs/dvs_tiny")
    torchrun --nproc-per-node 4 -m idvs.cli train ...      # the same entry point under DDP

Run directory (only DDP rank 0 writes):

    RUN/model.safetensors        fp32 weights (metadata: model config JSON, step, data sensor hash)
    RUN/model_fp16.safetensors   the same weights in fp16 (shipping)
    RUN/model_config.yaml        the resolved model config (sections model / loss)
    RUN/train_config.yaml        the resolved TrainConfig (section train)
    RUN/split.json               which routes / episodes trained and validated
    RUN/state.pt                 optimizer, scheduler, RNG (python / numpy / torch per rank), step, epoch,
                                 sampler position and the fp32 weights; plain tensors and containers only,
                                 loads with ``torch.load(path, weights_only=True)``
    RUN/metrics.csv              one row per log step (kind=train) and per epoch (kind=val), with a header
    RUN/tb/                      TensorBoard events (when tensorboard is installed)
    RUN/summary.json             at the end: samples/s, steps, wall time, val metrics, commit, sensor hash,
                                 device, resolved configs, train / val routes

Every file is written atomically (``idvs.fsio``: temporary + fsync + os.replace); ``state.pt`` is written
last, so a resume always sees a consistent state.

Exact resume: the data order is a seeded permutation per epoch (``ResumableSampler``, DistributedSampler
semantics) that can start at any position; the augmentation of a frame is seeded by (seed, epoch, dataset
index); the learning rate is a function of the step; dropout RNG states are restored. ``train(...,
max_steps=k)`` then ``train(..., resume=True)`` gives the same weights as one uninterrupted run
(bit-identical on CPU with ``num_workers`` 0 or more: workers only read frames).

The model, its loss, its config loader and the two-stage initialiser are injected (defaults: the
``idvs.models`` API), so tests train small stand-ins:

    model = model_factory(cfg.model); out = model(batch)         # Sample -> ModelOutput
    total, terms = loss_fn(out, batch, cfg.loss)                 # scalar, {name: scalar}
    report = init_fn(model, state_dict)                          # init_from: RGB InterFuser -> DVS backbone
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import random
import sys
import time
import types
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, is_dataclass
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
import yaml
from torch import nn
from torch.utils.data import DataLoader, DistributedSampler, Subset
from tqdm import tqdm

from idvs import fsio
from idvs.configio import ConfigError, require, to_dict
from idvs.data.dataset import DrivingDataset, Sample, collate
from idvs.models.outputs import ModelOutput
from idvs.sensors.provenance import git_commit
from idvs.train.augment import Augmenter, ViewGeometry, frame_seeds
from idvs.train.config import TrainConfig, load_train_config
from idvs.train.split import RouteSplit, split_dataset

STATE_FORMAT = "idvs-train-state"
STATE_VERSION = 1
WEIGHTS = "model.safetensors"
WEIGHTS_FP16 = "model_fp16.safetensors"
MODEL_CONFIG = "model_config.yaml"
TRAIN_CONFIG = "train_config.yaml"
STATE = "state.pt"
SPLIT = "split.json"
METRICS = "metrics.csv"
SUMMARY = "summary.json"
RESUME_FREE_KEYS = ("num_workers", "log_every", "checkpoint_every")  # may change on resume

LossFn = Callable[[ModelOutput, Sample, Any], tuple[torch.Tensor, dict[str, torch.Tensor]]]


# ------------------------------------------------------------------------------------------- model API defaults
def default_config_loader(name_or_path: str | Path) -> Any:
    """``idvs.models.config.load_model_config`` (an object with ``.model`` and ``.loss``)."""
    from idvs.models.config import load_model_config

    return load_model_config(name_or_path)


def default_model_factory(model_cfg: Any) -> nn.Module:
    from idvs.models.registry import build_model  # InterFuser(DVS), or a registered family (idvs_snn)

    return build_model(model_cfg)


def default_loss_fn(out: ModelOutput, batch: Sample, loss_cfg: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    from idvs.models.losses import compute_losses

    return compute_losses(out, batch, loss_cfg)


def _eval_only(module: nn.Module, mode: bool = True) -> nn.Module:
    """``train`` of a frozen module: stays in eval mode whatever it is asked (``freeze_except``)."""
    return nn.Module.train(module, False)


def freeze_except(model: nn.Module, prefixes: Sequence[str]) -> int:
    """Freeze every parameter whose name starts with none of `prefixes` (empty: freeze nothing) and pin each module
    that holds parameters, all of them frozen, to eval mode (its ``train`` is replaced: BatchNorm uses and keeps its
    running statistics, so the frozen part computes exactly what it computed before). Returns how many parameter
    tensors were frozen; ConfigError when a prefix names no parameter."""
    if not prefixes:
        return 0
    names = [n for n, _ in model.named_parameters()]
    unknown = [p for p in prefixes if not any(n.startswith(p) for n in names)]
    if unknown:
        raise ConfigError(f"train.trainable: {unknown} name no parameter of the model")
    frozen = 0
    for n, p in model.named_parameters():
        if not any(n.startswith(q) for q in prefixes):
            p.requires_grad_(False)
            frozen += 1
    for m in model.modules():
        own = list(m.parameters())
        if own and not any(p.requires_grad for p in own):
            m.train = types.MethodType(_eval_only, m)
            nn.Module.train(m, False)
    return frozen


def default_init_fn(model: nn.Module, state_dict: dict[str, torch.Tensor]) -> Any:
    """The model's own ``init_from_state`` when it has one (idvs_snn: ANN -> SNN transfer), else
    ``idvs.models.backbones.init_from_checkpoint``."""
    from idvs.models.backbones import init_from_checkpoint

    own = getattr(model, "init_from_state", None)
    return own(state_dict) if own is not None else init_from_checkpoint(model, state_dict)


def model_config_dict(cfg: Any) -> dict:
    """The resolved model config as plain data: ``{"model": ..., "loss": ...}`` (load_model_config sections)."""
    if hasattr(cfg, "model") and hasattr(cfg, "loss"):
        return {"model": to_dict(cfg.model), "loss": to_dict(cfg.loss)}
    if is_dataclass(cfg):
        return to_dict(cfg)
    if isinstance(cfg, dict):
        return cfg
    raise ConfigError(f"model config of type {type(cfg).__name__}: expected .model / .loss, a dataclass or a dict")


# ------------------------------------------------------------------------------------------- schedule
@dataclass
class WarmupCosine:
    """Per-step learning rate: linear warm-up, then cosine decay to ``min_lr``.

    lr(s) = base (s + 1) / W                                          s < W (warm-up steps)
    lr(s) = min + (base - min) (1 + cos(pi (s - W) / (T - W))) / 2    W <= s < T (total steps)
    """

    base_lr: float
    min_lr: float
    warmup_steps: int
    total_steps: int
    step: int = 0  # the step whose lr `lr()` returns (= optimizer steps taken)

    def lr_at(self, s: int) -> float:
        if s < self.warmup_steps:
            return self.base_lr * (s + 1) / self.warmup_steps
        if self.total_steps <= self.warmup_steps:
            return self.base_lr
        t = min(1.0, (s - self.warmup_steps) / (self.total_steps - self.warmup_steps))
        return self.min_lr + 0.5 * (self.base_lr - self.min_lr) * (1.0 + math.cos(math.pi * t))

    def lr(self) -> float:
        return self.lr_at(self.step)

    def state_dict(self) -> dict:
        return {"base_lr": self.base_lr, "min_lr": self.min_lr, "warmup_steps": self.warmup_steps,
                "total_steps": self.total_steps, "step": self.step}

    def load_state_dict(self, d: dict) -> None:
        self.step = int(d["step"])


# ------------------------------------------------------------------------------------------- data order
class ResumableSampler(DistributedSampler):
    """DistributedSampler (seeded shuffle per epoch, rank r takes every W-th index, tail dropped so all
    ranks get the same count) that can start at a position within the epoch (`set_start`)."""

    def __init__(self, dataset: Any, num_replicas: int = 1, rank: int = 0, seed: int = 0, shuffle: bool = True) -> None:
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=shuffle, seed=seed, drop_last=True)
        self.start = 0

    def set_start(self, start: int) -> None:
        """Skip the first `start` indices of this rank's share of the epoch."""
        self.start = int(start)

    def __iter__(self) -> Iterator[int]:
        return iter(list(super().__iter__())[self.start:])

    def __len__(self) -> int:
        return max(0, self.num_samples - self.start)


# ------------------------------------------------------------------------------------------- distributed
@dataclass
class DistContext:
    """This process's place in a (possibly single-process) run."""

    world_size: int = 1
    rank: int = 0
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    owns_group: bool = False  # this module initialised the process group (and destroys it)

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    def all_reduce_sum(self, values: dict[str, float]) -> dict[str, float]:
        """Sum each value over the ranks (identity for one process); every rank must call it."""
        if not self.distributed or not values:
            return dict(values)
        keys = sorted(values)
        t = torch.tensor([float(values[k]) for k in keys], dtype=torch.float64, device=self._comm_device())
        dist.all_reduce(t)
        return dict(zip(keys, t.tolist(), strict=True))

    def all_reduce_mean(self, values: dict[str, float]) -> dict[str, float]:
        return {k: v / self.world_size for k, v in self.all_reduce_sum(values).items()}

    def gather(self, obj: Any) -> list[Any]:
        """[obj of rank 0, ..., obj of rank W-1] on every rank."""
        if not self.distributed:
            return [obj]
        out: list[Any] = [None] * self.world_size
        dist.all_gather_object(out, obj)
        return out

    def _comm_device(self) -> torch.device:
        return self.device if dist.get_backend() == "nccl" else torch.device("cpu")

    def close(self) -> None:
        if self.owns_group and dist.is_initialized():
            dist.destroy_process_group()


def resolve_device(device: str | torch.device | None, local_rank: int = 0) -> torch.device:
    """``None`` / ``"auto"``: CUDA device `local_rank` when available, else the CPU."""
    if device is None or str(device) == "auto":
        return torch.device(f"cuda:{local_rank}") if torch.cuda.is_available() else torch.device("cpu")
    d = torch.device(device)
    if d.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device {device}: CUDA is not available")
    return d


def init_distributed(device: str | torch.device | None = None) -> DistContext:
    """From torchrun's WORLD_SIZE / RANK / LOCAL_RANK (absent: one process). Initialises the process group
    (nccl on CUDA, gloo on CPU) unless one exists."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", str(rank)))
    dev = resolve_device(device, local)
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    if world <= 1:
        return DistContext(1, 0, 0, dev, False)
    owns = False
    if not dist.is_initialized():
        dist.init_process_group("nccl" if dev.type == "cuda" else "gloo", rank=rank, world_size=world,
                                timeout=timedelta(minutes=30))
        owns = True
    return DistContext(world, rank, local, dev, owns)


def wrap_model(model: nn.Module, ctx: DistContext, find_unused: bool = False) -> nn.Module:
    """DistributedDataParallel under DDP (gradients averaged over the ranks), else the model itself."""
    if not ctx.distributed:
        return model
    ids = [ctx.device.index] if ctx.device.type == "cuda" else None
    return nn.parallel.DistributedDataParallel(model, device_ids=ids, find_unused_parameters=find_unused)


def unwrap(model: nn.Module) -> nn.Module:
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def use_bf16(mode: str, device: torch.device) -> bool:
    """bf16 autocast? ``on`` / ``off``; ``auto`` only on CUDA with bf16 support (CPU autocast is slow here)."""
    if mode == "on":
        return True
    if mode == "off":
        return False
    return device.type == "cuda" and torch.cuda.is_bf16_supported()


def forward_backward(model: nn.Module, batch: Sample, loss_fn: LossFn, loss_cfg: Any, bf16: bool = False,
                     ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Forward (autocast bf16 when asked) and backward of one batch; gradients accumulate in ``.grad``
    (DDP averages them over the ranks). Returns the detached total and terms."""
    dev_type = batch.waypoints.device.type
    with torch.autocast(dev_type, dtype=torch.bfloat16, enabled=bf16):
        out = model(batch)
        total, terms = loss_fn(out, batch, loss_cfg)
    total.backward()
    return total.detach(), {k: torch.as_tensor(v).detach() for k, v in terms.items()}


# ------------------------------------------------------------------------------------------- RNG / state
def rng_state() -> dict:
    """Python, numpy and torch (CPU and CUDA) RNG states as tensors / plain containers (weights_only)."""
    name, key, pos, has_gauss, gauss = np.random.get_state(legacy=True)
    out = {"python": random.getstate(),
           "numpy": {"name": name, "key": torch.from_numpy(key.astype(np.int64)), "pos": int(pos),
                     "has_gauss": int(has_gauss), "cached_gaussian": float(gauss)},
           "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        out["cuda"] = torch.cuda.get_rng_state_all()
    return out


def set_rng_state(s: dict) -> None:
    py = s["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    n = s["numpy"]
    np.random.set_state((n["name"], n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
                         n["cached_gaussian"]))
    torch.set_rng_state(s["torch"])
    if "cuda" in s and torch.cuda.is_available() and len(s["cuda"]) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(s["cuda"])


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def _cpu_state_dict(model: nn.Module) -> dict[str, torch.Tensor]:
    """fp32-as-stored weights on the CPU, each its own contiguous tensor (safetensors refuses shared memory)."""
    return {k: v.detach().to("cpu", copy=True).contiguous() for k, v in unwrap(model).state_dict().items()}


def data_sources(manifest: dict, root: Path) -> list[dict]:
    """What the training data were collected by: per source dataset (one, or each part of an ``idvs data
    union``) its root, frames, episodes and run identity (expert, DAgger driver and its checkpoint, seeds)."""
    if manifest.get("union_of"):
        return [{k: u.get(k) for k in ("root", "frames", "episodes", "run")} for u in manifest["union_of"]]
    return [{"root": str(root), "frames": manifest.get("frames"), "episodes": len(manifest.get("episodes", {})),
             "run": (manifest.get("run") or {}).get("identity")}]


def save_weights(path: Path, state: dict[str, torch.Tensor], metadata: dict[str, str], fp16: bool = False) -> None:
    """Atomic ``.safetensors``; `fp16` casts floating tensors to float16 (integers kept)."""
    from safetensors.torch import save

    if fp16:
        state = {k: v.half() if v.is_floating_point() else v for k, v in state.items()}
    fsio.atomic_write_bytes(path, save(state, metadata=metadata))


def load_weights(path: str | Path) -> dict[str, torch.Tensor]:
    """A ``.safetensors`` file, or ``RUN/model.safetensors`` of a run directory (fp32 copies)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    p = Path(path)
    if p.is_dir():
        p = p / WEIGHTS
    if not p.is_file():
        raise ConfigError(f"{p}: no weights file (a run directory with {WEIGHTS}, or a .safetensors file)")
    try:
        sd = load_file(str(p))
    except (SafetensorError, OSError) as e:
        raise ConfigError(f"{p}: unreadable safetensors file ({e})") from None
    return {k: v.float() if v.is_floating_point() else v for k, v in sd.items()}


def load_checkpoint(path: str | Path, model_factory: Callable[[Any], nn.Module] | None = None,
                    config_loader: Callable[[Any], Any] | None = None) -> tuple[nn.Module, dict[str, str], Path]:
    """A trained model from a training run directory or a weights ``.safetensors`` file -> (model in eval mode,
    the weights' metadata, the weights file). Its config is the ``model_config.yaml`` beside the weights, else
    the one in their metadata (a shipped checkpoint). One-line ConfigError on a missing, unreadable or
    unfitting checkpoint. `model_factory`, `config_loader`: None = the ``idvs.models`` API."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{p}: checkpoint not found")
    if not (p.is_dir() or p.suffix == ".safetensors"):
        raise ConfigError(f"{p}: not a run directory or a .safetensors file")
    weights = p / WEIGHTS if p.is_dir() else p
    if not weights.is_file():
        raise ConfigError(f"{weights}: no weights file")
    meta = weights_metadata(weights)
    cfg_path = weights.parent / MODEL_CONFIG
    if cfg_path.is_file():
        mcfg = (config_loader or default_config_loader)(cfg_path)
    elif "model_config" in meta:
        from idvs.models.config import model_config_from_json

        mcfg = model_config_from_json(meta["model_config"], str(weights))
    else:
        raise ConfigError(f"{weights}: no model config (neither {MODEL_CONFIG} beside it nor in its metadata)")
    model = (model_factory or default_model_factory)(mcfg.model if hasattr(mcfg, "model") else mcfg)
    try:
        model.load_state_dict(load_weights(weights))
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0]
        raise ConfigError(f"{weights}: weights do not fit their model config ({first})") from None
    return model.eval(), meta, weights


def weights_metadata(path: str | Path) -> dict[str, str]:
    """The string metadata of a ``.safetensors`` file (``{}`` when it has none)."""
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        return dict(f.metadata() or {})


def save_state(path: Path, state: dict) -> None:
    """Atomic ``torch.save``; the file loads with ``torch.load(path, weights_only=True)``."""
    buf = io.BytesIO()
    torch.save(state, buf)
    fsio.atomic_write_bytes(path, buf.getvalue())


def load_state(path: Path) -> dict:
    try:
        s = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, EOFError) as e:
        raise ConfigError(f"{path}: unreadable training state ({e})") from None
    if not isinstance(s, dict) or s.get("format") != STATE_FORMAT or s.get("version") != STATE_VERSION:
        raise ConfigError(f"{path}: not an {STATE_FORMAT} v{STATE_VERSION} file")
    return s


# ------------------------------------------------------------------------------------------- logging
class MetricsLog:
    """``RUN/metrics.csv`` (rank 0): fixed header from the first row; TensorBoard scalars beside it."""

    BASE = ("kind", "epoch", "step", "lr", "loss", "grad_norm", "samples_per_s")

    def __init__(self, run: Path, enabled: bool, resume_step: int | None) -> None:
        self.path, self.enabled = run / METRICS, enabled
        self.header: list[str] | None = None
        self.tb = None
        if not enabled:
            return
        if resume_step is not None and self.path.is_file():
            with open(self.path, newline="") as f:
                rows = list(csv.reader(f))
            if rows:
                self.header = rows[0]
                i = self.header.index("step")
                kept = [r for r in rows[1:] if r and int(r[i]) <= resume_step]
                buf = io.StringIO()
                csv.writer(buf).writerows([self.header, *kept])
                fsio.atomic_write_text(self.path, buf.getvalue())
        elif self.path.exists():
            self.path.unlink()
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            print("idvs train: tensorboard is not installed; logging to metrics.csv only", file=sys.stderr)
        else:
            self.tb = SummaryWriter(str(run / "tb"), purge_step=resume_step)

    def write(self, kind: str, epoch: int, step: int, values: dict[str, float]) -> None:
        if not self.enabled:
            return
        if self.header is None:
            terms = sorted(k for k in values if k not in self.BASE)
            self.header = [*self.BASE, *terms]
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self.header)
        row = {"kind": kind, "epoch": epoch, "step": step, **values}
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow(["" if row.get(k) is None else _fmt(row.get(k)) for k in self.header])
        if self.tb is not None:
            for k, v in values.items():
                if v is not None:
                    self.tb.add_scalar(f"{kind}/{k}", float(v), step)

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


# ------------------------------------------------------------------------------------------- validation
@torch.no_grad()
def validate(model: nn.Module, loader: DataLoader, loss_fn: LossFn, loss_cfg: Any, ctx: DistContext,
             bf16: bool = False) -> dict[str, float]:
    """Frame-weighted mean of the loss total and terms over this rank's share, then over all ranks.
    `model` is the unwrapped module (no DDP collectives: the ranks' shares may differ in length)."""
    was = model.training
    model.eval()
    sums: dict[str, float] = {}
    n = 0
    for batch in loader:
        batch = batch.to(ctx.device)
        with torch.autocast(ctx.device.type, dtype=torch.bfloat16, enabled=bf16):
            out = model(batch)
            total, terms = loss_fn(out, batch, loss_cfg)
        b = int(batch.waypoints.shape[0])
        for k, v in {"loss": total, **terms}.items():
            sums[k] = sums.get(k, 0.0) + float(v) * b
        n += b
    model.train(was)
    tot: dict[str, float] = {}
    frames = 0
    for part, m in ctx.gather((sums, n)):  # a rank may have no frames (then no keys): sum in Python
        frames += m
        for k, v in part.items():
            tot[k] = tot.get(k, 0.0) + v
    return {k: v / frames for k, v in tot.items()} if frames > 0 else {}


# ------------------------------------------------------------------------------------------- train
def _resolve_train_cfg(train_cfg: TrainConfig | str | Path) -> TrainConfig:
    return train_cfg if isinstance(train_cfg, TrainConfig) else load_train_config(train_cfg)


def _check_resume_config(saved: dict, now: dict, path: Path) -> None:
    diff = sorted(k for k in set(saved) | set(now) if k not in RESUME_FREE_KEYS and saved.get(k) != now.get(k))
    if diff:
        raise ConfigError(f"{path}: the run was started with another train config ({diff} differ); resume with "
                          f"the same config or start a new run directory")


def train(model_cfg_name_or_path: str | Path | Any, train_cfg: TrainConfig | str | Path, data_dir: str | Path,
          out_dir: str | Path, resume: bool = False, max_steps: int | None = None, *,
          init_from: str | Path | None = None,
          model_factory: Callable[[Any], nn.Module] | None = None,
          loss_fn: LossFn | None = None,
          config_loader: Callable[[Any], Any] | None = None,
          init_fn: Callable[[nn.Module, dict[str, torch.Tensor]], Any] | None = None,
          device: str | torch.device | None = None, progress: bool = True, command: str | None = None) -> dict:
    """Train a model on `data_dir`, writing the run directory `out_dir` (module docstring); returns the
    summary (also ``RUN/summary.json``).

    `model_cfg_name_or_path`: a model config name / YAML path for `config_loader`, or an already loaded
    config object. `max_steps`: stop (with a checkpoint) once this many optimizer steps were taken in total;
    the schedule is still that of the full run, so ``resume=True`` continues it exactly. `init_from`: a run
    directory or ``.safetensors`` whose weights `init_fn` transfers into the new model (two-stage recipe:
    RGB ``interfuser`` -> ``interfuser_dvs``); ignored on resume. `model_factory`, `loss_fn`, `config_loader`,
    `init_fn`: None = the ``idvs.models`` API (``default_*`` of this module). `device`: ``auto`` (default) / ``cpu`` /
    ``cuda[:k]`` (under DDP each process takes ``cuda:LOCAL_RANK``).
    `command`: the command line to record in the summary (the CLI passes its own).
    Errors in the inputs raise ConfigError (one line) or ShardError (damaged data).
    """
    t_start = time.perf_counter()
    tc = _resolve_train_cfg(train_cfg)
    data_dir, run = Path(data_dir), Path(out_dir)
    if not data_dir.is_dir():
        raise ConfigError(f"{data_dir}: data directory not found")
    require(max_steps is None or max_steps >= 1, f"max_steps must be >= 1, got {max_steps}")
    state_path = run / STATE
    if resume and not state_path.is_file():
        raise ConfigError(f"{run}: nothing to resume (no {STATE}); drop --resume to start a new run")
    if not resume and state_path.is_file():
        raise ConfigError(f"{run}: a run exists here ({STATE}); pass --resume to continue it or choose a new --out")
    # data errors first (missing manifest, other sensors, a light label the data cannot give)
    ds = DrivingDataset(data_dir, light_label=tc.light_label, light_brake_decel=tc.light_brake_decel,
                        light_range_m=tc.light_range_m)
    split = split_dataset(ds, tc.split)
    model_factory = model_factory or default_model_factory
    loss_fn = loss_fn or default_loss_fn
    init_fn = init_fn or default_init_fn
    config_loader = config_loader or default_config_loader
    mcfg = config_loader(model_cfg_name_or_path) if isinstance(model_cfg_name_or_path, str | Path) \
        else model_cfg_name_or_path
    mcfg_dict = model_config_dict(mcfg)
    if getattr(getattr(mcfg, "model", mcfg), "uses_events", False):
        ds.with_events = True  # an event-based model (idvs_snn) reads each frame's raw DVS events
    model_name = str(model_cfg_name_or_path) if isinstance(model_cfg_name_or_path, str | Path) else "object"
    ctx = init_distributed(device)
    try:
        return _train(tc, mcfg, mcfg_dict, model_name, ds, split, run, resume, max_steps, init_from, model_factory,
                      loss_fn, init_fn, ctx, progress, t_start, command)
    finally:
        ctx.close()


def _train(tc: TrainConfig, mcfg: Any, mcfg_dict: dict, model_name: str, ds: DrivingDataset, split: RouteSplit,
           run: Path, resume: bool, max_steps: int | None, init_from: str | Path | None,
           model_factory: Callable[[Any], nn.Module], loss_fn: LossFn,
           init_fn: Callable[[nn.Module, dict[str, torch.Tensor]], Any], ctx: DistContext, progress: bool,
           t_start: float, command: str | None = None) -> dict:
    world = ctx.world_size
    require(tc.batch_size % world == 0, f"train: batch_size {tc.batch_size} is not divisible by the {world} processes")
    per_rank = tc.batch_size // world
    n_train = len(split.train_indices)
    steps_per_epoch = (n_train // world) // per_rank
    if steps_per_epoch < 1:
        raise ConfigError(f"{ds.root}: {n_train} training frames ({len(split.train_routes)} routes) do not fill one "
                          f"batch of {tc.batch_size}; collect more data or lower batch_size")
    total_steps = steps_per_epoch * tc.epochs
    sched = WarmupCosine(tc.lr, tc.min_lr, round(tc.warmup_epochs * steps_per_epoch), total_steps)
    sensor_hash = str(ds.manifest.get("sensor_hash"))

    ds.verify_all(progress=progress and ctx.is_main)  # hash every shard once, before the loader workers fork
    train_set = Subset(ds, split.train_indices.tolist())
    sampler = ResumableSampler(train_set, world, ctx.rank, tc.seed)
    loader = DataLoader(train_set, batch_size=per_rank, sampler=sampler, collate_fn=collate,
                        num_workers=tc.num_workers, drop_last=True, pin_memory=ctx.device.type == "cuda",
                        persistent_workers=tc.num_workers > 0, generator=torch.Generator().manual_seed(tc.seed))
    val_loader = None
    if len(split.val_indices):
        val_set = Subset(ds, split.val_indices[ctx.rank::world].tolist())
        val_loader = DataLoader(val_set, batch_size=per_rank, shuffle=False, collate_fn=collate,
                                num_workers=tc.num_workers, generator=torch.Generator().manual_seed(tc.seed))
    augmenter = Augmenter(tc.augment, ViewGeometry.from_rig(ds.manifest["rig"]), ds.norm.cfg) \
        if tc.augment.enabled else None

    seed_everything(tc.seed)  # identical initial weights on every rank
    model = model_factory(mcfg.model if hasattr(mcfg, "model") else mcfg)
    loss_cfg = mcfg.loss if hasattr(mcfg, "loss") else None
    seed_everything(tc.seed + ctx.rank)
    init_report = None
    if init_from is not None and not resume:
        init_report = init_fn(model, load_weights(init_from))
    frozen = freeze_except(model, tc.trainable)
    if frozen and ctx.is_main:
        print(f"idvs train: {frozen} parameter tensors frozen; training only {', '.join(tc.trainable)}")
    model.to(ctx.device)
    decay, no_decay = [], []
    for _, p in sorted(model.named_parameters()):
        if p.requires_grad:
            (no_decay if tc.no_decay_1d and p.ndim <= 1 else decay).append(p)
    groups = [{"params": decay, "weight_decay": tc.weight_decay}]
    if no_decay:
        groups.append({"params": no_decay, "weight_decay": 0.0})
    opt = torch.optim.AdamW(groups, lr=tc.lr, betas=tc.betas, eps=tc.eps)

    start_epoch, start_pos, step = 0, 0, 0
    tc_dict = to_dict(tc)
    if resume:
        st = load_state(run / STATE)
        _check_resume_config({k: v for k, v in st["train_config"].items()}, tc_dict, run / STATE)
        if int(st["world_size"]) != world:
            raise ConfigError(f"{run / STATE}: written by {st['world_size']} processes, resumed with {world}; "
                              "exact resume needs the same number")
        if st["split"] != split.to_dict():
            raise ConfigError(f"{run / STATE}: the data's route split differs from the run's (data changed?)")
        unwrap(model).load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        sched.load_state_dict(st["scheduler"])
        step, start_epoch, start_pos = int(st["step"]), int(st["epoch"]), int(st["batch_in_epoch"])
        set_rng_state(st["rng"][ctx.rank])
    prepare = getattr(model, "prepare_batch", None)  # an event model's raw-events -> dense step (idvs.models.registry)
    model = wrap_model(model, ctx, tc.ddp_find_unused)
    params = [p for p in model.parameters() if p.requires_grad]
    bf16 = use_bf16(tc.amp, ctx.device)

    main = ctx.is_main
    if main:
        run.mkdir(parents=True, exist_ok=True)
        fsio.atomic_write_text(run / MODEL_CONFIG, yaml.safe_dump(mcfg_dict, sort_keys=False))
        fsio.atomic_write_text(run / TRAIN_CONFIG, yaml.safe_dump({"train": tc_dict}, sort_keys=False))
        fsio.atomic_write_text(run / SPLIT, json.dumps(split.to_dict(), indent=1))
    log = MetricsLog(run, main, step if resume else None)
    meta = {"format": "idvs-model", "model": model_name, "sensor_hash": sensor_hash,
            "model_config": json.dumps(mcfg_dict, sort_keys=True)}

    acc: dict[str, float] = {}  # this rank's sums over the current log window (saved: resume keeps it)
    acc_n = 0

    def checkpoint(epoch: int, pos: int) -> None:
        rngs = ctx.gather(rng_state())  # collective: every rank
        windows = ctx.gather({"sums": dict(acc), "n": acc_n})
        if not main:
            return
        sd = _cpu_state_dict(model)
        m = {**meta, "step": str(step), "epoch": str(epoch)}
        save_weights(run / WEIGHTS, sd, m)
        save_weights(run / WEIGHTS_FP16, sd, m, fp16=True)
        save_state(run / STATE, {
            "format": STATE_FORMAT, "version": STATE_VERSION, "step": step, "epoch": epoch, "batch_in_epoch": pos,
            "samples_seen": step * tc.batch_size, "world_size": world, "model": sd, "optimizer": opt.state_dict(),
            "scheduler": sched.state_dict(), "rng": rngs, "log_window": windows, "train_config": tc_dict,
            "split": split.to_dict(), "model_config": mcfg_dict, "sensor_hash": sensor_hash, "val": val_metrics})

    bar = tqdm(total=total_steps, initial=step, unit="step", desc="train", disable=not (progress and main),
               dynamic_ncols=True)
    val_metrics: dict[str, float] = {}  # of the last finished epoch
    if resume:
        acc, acc_n = dict(st["log_window"][ctx.rank]["sums"]), int(st["log_window"][ctx.rank]["n"])
        val_metrics = dict(st["val"])
    win_t, win_samples = time.perf_counter(), 0
    train_time, session_samples = 0.0, 0
    last_loss: float | None = None
    stopped = False
    model.train()
    epoch = start_epoch
    for epoch in range(start_epoch, tc.epochs):
        pos = start_pos if epoch == start_epoch else 0
        sampler.set_epoch(epoch)
        sampler.set_start(pos * per_rank)
        t_ep = time.perf_counter()
        for bi, batch in enumerate(loader, start=pos):
            lr = sched.lr()
            for g in opt.param_groups:
                g["lr"] = lr
            batch = batch.to(ctx.device)
            if augmenter is not None:
                if prepare is not None:  # raw events -> dense tensors the augmenter can flip / warp
                    batch = prepare(batch)
                batch = augmenter(batch, seeds=frame_seeds(tc.seed, epoch, batch.index))
            opt.zero_grad(set_to_none=True)
            total, terms = forward_backward(model, batch, loss_fn, loss_cfg, bf16)
            gnorm = torch.nn.utils.clip_grad_norm_(params, tc.grad_clip if tc.grad_clip > 0 else float("inf"))
            opt.step()
            step += 1
            sched.step = step
            for k, v in {"loss": total, **terms, "grad_norm": gnorm}.items():
                acc[k] = acc.get(k, 0.0) + float(v)
            acc_n += 1
            win_samples += tc.batch_size
            session_samples += tc.batch_size
            done_epoch = bi + 1 == steps_per_epoch
            stop_now = max_steps is not None and step >= max_steps
            if step % tc.log_every == 0 or done_epoch:
                vals = ctx.all_reduce_mean({k: v / acc_n for k, v in acc.items()})
                dt = time.perf_counter() - win_t
                vals.update(lr=lr, samples_per_s=win_samples / dt if dt > 0 else None)
                log.write("train", epoch, step, vals)
                last_loss = vals["loss"]
                bar.set_postfix(loss=f"{vals['loss']:.4f}", sps=f"{vals['samples_per_s'] or 0:.1f}")
                acc, acc_n, win_samples, win_t = {}, 0, 0, time.perf_counter()
            bar.update(1)
            if stop_now:
                train_time += time.perf_counter() - t_ep
                checkpoint(epoch, bi + 1)
                stopped = True
                break
            if tc.checkpoint_every and step % tc.checkpoint_every == 0 and not done_epoch:
                t_ck = time.perf_counter()
                checkpoint(epoch, bi + 1)
                t_ep += time.perf_counter() - t_ck
                win_t += time.perf_counter() - t_ck
        if stopped:
            break
        train_time += time.perf_counter() - t_ep
        if val_loader is not None:
            val_metrics = validate(unwrap(model), val_loader, loss_fn, loss_cfg, ctx, bf16)
            log.write("val", epoch, step, val_metrics)
        checkpoint(epoch + 1, 0)
        win_t = time.perf_counter()
    bar.close()
    log.close()
    summary = {
        "status": "stopped at max_steps" if stopped else "finished",
        "steps": step, "total_steps": total_steps, "steps_per_epoch": steps_per_epoch, "last_epoch": epoch,
        "epochs": tc.epochs,
        "samples_per_s": session_samples / train_time if train_time > 0 else None,
        "session_steps": session_samples // tc.batch_size, "train_s": train_time,
        "wall_s": time.perf_counter() - t_start, "last_train_loss": last_loss, "val": val_metrics,
        "commit": git_commit(), "sensor_hash": sensor_hash, "data": str(ds.root),
        "device": _device_name(ctx.device), "world_size": world, "bf16": bf16, "model": model_name,
        "model_config": mcfg_dict, "train_config": tc_dict, "routes": split.to_dict(),
        "init_from": None if init_from is None else {"path": str(init_from), "report": _plain(init_report)},
        "resumed": resume, "torch": torch.__version__, "command": command,
        "data_sources": data_sources(ds.manifest, ds.root),
    }
    if main:
        fsio.atomic_write_text(run / SUMMARY, json.dumps(summary, indent=1, default=str))
    return summary


def _device_name(d: torch.device) -> str:
    if d.type == "cuda":
        return f"{d} ({torch.cuda.get_device_name(d)})"
    return f"cpu ({torch.get_num_threads()} threads)"


def _plain(x: Any) -> Any:
    """JSON-able view of an init report (dataclass, dict, or its str)."""
    if is_dataclass(x) or isinstance(x, dict | list | tuple):
        return to_dict(x)
    return x if x is None or isinstance(x, int | float | str | bool) else str(x)

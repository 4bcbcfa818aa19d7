"""Model cost: parameters and MACs per component, CPU latency of a forward and training throughput.

MACs come from ``torch.utils.flop_counter.FlopCounterMode`` (MACs = counted FLOPs / 2: convolutions,
matrix products and attention; normalisations and element-wise ops are not counted), attributed to the
model's top-level components. Latency is the median over timed repeats after warm-up, on CPU with
``threads`` intra-op threads; wall time and this process's CPU time are both reported (the CPU time is the
steadier number on a shared machine).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from contextlib import contextmanager
from typing import Any

import torch
from torch.utils.flop_counter import FlopCounterMode

from idvs.data.dataset import Sample
from idvs.models.config import LossConfig, ModelConfig
from idvs.models.inputs import input_shapes, random_batch
from idvs.models.interfuser import InterFuser, build_model, fuse_for_inference
from idvs.models.losses import compute_losses

COMPONENTS = ("rgb_backbone", "lidar_backbone", "dvs_backbone", "tokenizer", "encoder", "decoder", "heads")


@contextmanager
def num_threads(n: int):
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def component_params(model: InterFuser) -> dict[str, int]:
    """Component -> parameter count (0 for an absent branch), plus ``total``."""
    out = {c: sum(p.numel() for p in getattr(model, c).parameters()) if getattr(model, c) is not None else 0
           for c in COMPONENTS}
    out["total"] = sum(p.numel() for p in model.parameters())
    return out


def component_macs(model: InterFuser, batch: Sample) -> dict[str, float]:
    """Component -> MACs of one forward of `batch` (FlopCounterMode FLOPs / 2), plus ``total``."""
    prefix = type(model).__name__
    fast = torch.backends.mha.get_fastpath_enabled()
    torch.backends.mha.set_fastpath_enabled(False)  # the fused inference kernels are invisible to the counter
    try:
        with torch.no_grad(), FlopCounterMode(display=False) as fc:
            model(batch)
    finally:
        torch.backends.mha.set_fastpath_enabled(fast)
    counts = fc.get_flop_counts()
    out = {c: sum(counts.get(f"{prefix}.{c}", {}).values()) / 2 for c in COMPONENTS}
    out["total"] = fc.get_total_flops() / 2
    return out


def _timed(fn: Callable[[], Any], repeats: int, warmup: int) -> tuple[list[float], list[float]]:
    """Wall and process-CPU milliseconds of `repeats` calls after `warmup` untimed ones."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return wall, cpu


def forward_ms(model: InterFuser, batch: Sample, repeats: int = 20, warmup: int = 3) -> tuple[list[float], list[float]]:
    """(wall, cpu) ms of eval-mode forwards under ``torch.inference_mode``."""
    model.eval()
    with torch.inference_mode():
        return _timed(lambda: model(batch), repeats, warmup)


def component_times(model: torch.nn.Module, batches: list[Sample], repeats: int,
                    components: tuple[str, ...] = COMPONENTS) -> dict[str, list[float]]:
    """Wall ms of every eval forward of `batches` (`repeats` passes after one untimed pass) under
    ``inference_mode``: ``forward`` and each of `components` present on the model (forward hooks on the
    top-level modules; a backbone called once per view-size group counts all its calls)."""
    acc: dict[str, float] = {}
    start: dict[str, float] = {}
    hooks = []
    for c in components:
        m = getattr(model, c, None)
        if m is None:
            continue
        hooks.append(m.register_forward_pre_hook(lambda _m, _a, c=c: start.__setitem__(c, time.perf_counter())))
        hooks.append(m.register_forward_hook(
            lambda _m, _a, _o, c=c: acc.__setitem__(c, acc.get(c, 0.0) + time.perf_counter() - start[c])))
    runs: dict[str, list[float]] = {}
    model.eval()
    try:
        with torch.inference_mode():
            for b in batches:
                model(b)
            for _ in range(repeats):
                for b in batches:
                    acc.clear()
                    t0 = time.perf_counter()
                    model(b)
                    runs.setdefault("forward", []).append((time.perf_counter() - t0) * 1e3)
                    for c, v in acc.items():
                        runs.setdefault(c, []).append(v * 1e3)
    finally:
        for h in hooks:
            h.remove()
    return runs


def component_ms(model: InterFuser, batch: Sample, repeats: int = 10) -> dict[str, float]:
    """Component -> median wall ms per eval forward of `batch` (``component_times``)."""
    runs = component_times(model, [batch], repeats)
    runs.pop("forward")
    return {c: statistics.median(v) for c, v in runs.items()}


def train_step_ms(model: InterFuser, batch: Sample, loss_cfg: LossConfig, repeats: int = 5, warmup: int = 2,
                  ) -> tuple[list[float], list[float]]:
    """(wall, cpu) ms of one training step on `batch`: forward, loss, backward, AdamW step (weights change)."""
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4, weight_decay=0.01)

    def step() -> None:
        opt.zero_grad(set_to_none=True)
        loss, _ = compute_losses(model(batch), batch, loss_cfg)
        loss.backward()
        opt.step()

    return _timed(step, repeats, warmup)


def profile_model(cfg: ModelConfig, batch_size: int = 1, threads: int = 2, repeats: int = 20, warmup: int = 3,
                  train_batch_size: int = 0, train_repeats: int = 5,
                  loss_cfg: LossConfig | None = None, fused: bool = True, seed: int = 0) -> dict[str, Any]:
    """Parameters, MACs and CPU latency of the model `cfg` on random inputs at its rig's sizes (as the dataset
    stores them; ``cfg.dvs_geometry`` decides what the DVS backbone sees).

    `train_batch_size` > 0 also times training steps (forward + loss + backward + AdamW) on such a batch;
    `fused` also times the Conv-BN-folded inference copy (``fuse_for_inference``).
    Returns a plain dict (``format_profile`` prints it): ``params`` / ``macs`` / ``fwd_component_ms`` per
    component, ``fwd_ms`` / ``fwd_cpu_ms`` (p50, p90 of `repeats` forwards at `batch_size`), with `fused`
    ``fwd_fused_ms``, and with training ``train_samples_per_s`` (from the median step) and
    ``train_cpu_ms_per_sample``.
    """
    torch.manual_seed(seed)
    shapes = input_shapes(cfg.rig)
    with num_threads(threads):
        model = build_model(cfg)
        batch = random_batch(shapes, batch_size, seed=seed)
        layout = model.token_layout(shapes)
        wall, cpu = forward_ms(model, batch, repeats, warmup)
        out: dict[str, Any] = {
            "name": cfg.name, "rig": cfg.rig, "dvs_geometry": cfg.dvs_geometry if cfg.dvs_views else "-",
            "threads": threads,
            "batch_size": batch_size, "tokens": layout.n_tokens, "layout": layout.describe(),
            "queries": model.decoder.n_queries, "params": component_params(model),
            "macs": component_macs(model, batch),
            "fwd_component_ms": component_ms(model, batch, repeats=min(repeats, 10)),
            "fwd_ms": {"p50": statistics.median(wall), "p90": _quantile(wall, 0.9)},
            "fwd_cpu_ms": {"p50": statistics.median(cpu), "p90": _quantile(cpu, 0.9)}}
        if fused:
            fw, _ = forward_ms(fuse_for_inference(model), batch, repeats, warmup)
            out["fwd_fused_ms"] = {"p50": statistics.median(fw), "p90": _quantile(fw, 0.9)}
        if train_batch_size > 0:
            tb = random_batch(shapes, train_batch_size, seed=seed + 1)
            tw, tc = train_step_ms(model, tb, loss_cfg or LossConfig(), repeats=train_repeats)
            out["train_batch_size"] = train_batch_size
            out["train_samples_per_s"] = train_batch_size / (statistics.median(tw) / 1e3)
            out["train_cpu_ms_per_sample"] = statistics.median(tc) / train_batch_size
    return out


def _quantile(x: list[float], q: float) -> float:
    s = sorted(x)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def format_profile(d: dict[str, Any]) -> str:
    """A ``profile_model`` result as a text table (one row per component)."""
    lines = [f"model {d['name']}  rig {d['rig']}  dvs geometry {d['dvs_geometry']}  threads {d['threads']}  "
             f"batch {d['batch_size']}", f"{d['layout']}; {d['queries']} decoder queries",
             f"{'component':<16}{'params':>12}{'MMACs':>12}{'fwd ms':>10}"]
    for c in (*COMPONENTS, "total"):
        ms = d["fwd_component_ms"].get(c, 0.0) if c != "total" else d["fwd_ms"]["p50"]
        lines.append(f"{c:<16}{d['params'][c]:>12,d}{d['macs'][c] / 1e6:>12.1f}{ms:>10.2f}")
    fused = f", Conv-BN folded p50 {d['fwd_fused_ms']['p50']:.2f} ms" if "fwd_fused_ms" in d else ""
    lines.append(f"forward p50 {d['fwd_ms']['p50']:.2f} ms (p90 {d['fwd_ms']['p90']:.2f}), "
                 f"cpu p50 {d['fwd_cpu_ms']['p50']:.2f} ms{fused}")
    if "train_samples_per_s" in d:
        lines.append(f"training {d['train_samples_per_s']:.1f} samples/s at batch {d['train_batch_size']} "
                     f"({d['train_cpu_ms_per_sample']:.1f} cpu ms / sample)")
    return "\n".join(lines)

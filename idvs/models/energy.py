"""Energy proxy of one inference, measured on real dataset frames: MACs of real-valued layers, synaptic
accumulates (ACs) of spike-fed layers, a memory-access estimate, firing rates and CPU latency per component.

    E_compute = MACs x 4.6 pJ + ACs x 0.9 pJ        (32-bit float MAC / add, 45 nm: Horowitz, ISSCC 2014, as
                                                    Spikformer and SEW-ResNet report)

MACs: ``torch.utils.flop_counter`` on the forward (convolutions, matrix products, attention; FLOPs / 2),
minus the dense MACs of every spike-fed layer. ACs: a layer is spike-fed when the model lists it
(``model.spike_fed_layers()``, e.g. the SEW-ResNet's convolutions after its first, the AFT's event projection)
AND its input in this call is integer-valued (spike counts; SEW's ADD residual gives 0, 1, 2, ...); such a
layer performs, per input unit of value s, s accumulates into every output it reaches:

    conv    ACs = sum_{c, y, x} s[c, y, x] * (C_out / groups) * fan(y, x)   fan = output positions whose kernel
                                                                           window covers (y, x) (exact at borders)
    linear  ACs = sum_i s_i * out_features

A 1x1 conv whose input is the k x k, stride-k average pool of spikes (timm's avg-pool downsample) is exactly a
k x k, stride-k conv with weights W / k^2 on the spikes, in which each input spike reaches one output: ACs =
sum s * C_out (the pooled values themselves are 0.25-steps). Any other listed layer whose input is not
integer-valued stays a MAC layer. Per model the ``event_branch`` (its ``dvs_backbone``: the ANN DVS ResNet or
the SNN) and the ``total`` are reported.

Memory-access estimate (reported separately; it is an estimate, not a measurement): every parameter read
once and every weight layer's input read and output written once per inference, 32-bit words, at 5 pJ per
word (Horowitz 2014: ~10 pJ per 64-bit access of an 8 KB SRAM). Spike maps are counted as 32-bit words too,
as this implementation stores them (a neuromorphic chip would store 1 bit and skip zeros: a lower bound
would be far smaller), and attention's intermediate matrices are not counted.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from idvs.data.dataset import Sample

E_MAC_PJ = 4.6  # [pJ] 32-bit float multiply-accumulate, 45 nm (Horowitz 2014)
E_AC_PJ = 0.9  # [pJ] 32-bit float add, 45 nm (Horowitz 2014)
E_WORD_PJ = 5.0  # [pJ] one 32-bit SRAM access (Horowitz 2014: 10 pJ per 64-bit, 8 KB SRAM)
EVENT_BRANCH = "dvs_backbone"
LATENCY_COMPONENTS = ("rgb_backbone", "lidar_backbone", "dvs_backbone", "tokenizer", "encoder", "aft", "decoder",
                      "heads")


def _fan_1d(n_in: int, n_out: int, k: int, stride: int, pad: int, dil: int) -> np.ndarray:
    """(n_in,) how many (output position, kernel tap) pairs read each input position along one axis."""
    pos = (np.arange(n_out)[:, None] * stride - pad + np.arange(k)[None, :] * dil).ravel()
    return np.bincount(pos[(pos >= 0) & (pos < n_in)], minlength=n_in)


def conv_fan(x_hw: tuple[int, int], conv: nn.Conv2d, out_hw: tuple[int, int], device) -> torch.Tensor:
    """(H, W): for each input position, the number of output positions whose kernel window covers it (exact at
    every border; separable, computed in numpy so that no torch op of the count reaches the flop counter)."""
    fy = _fan_1d(x_hw[0], out_hw[0], conv.kernel_size[0], conv.stride[0], conv.padding[0], conv.dilation[0])
    fx = _fan_1d(x_hw[1], out_hw[1], conv.kernel_size[1], conv.stride[1], conv.padding[1], conv.dilation[1])
    return torch.from_numpy(np.outer(fy, fx).astype(np.float32)).to(device)


class _Counter:
    """Forward hooks on every Conv2d / Linear: dense MACs of spike-fed layers, their ACs, memory words."""

    def __init__(self, model: nn.Module) -> None:
        fed = set(model.spike_fed_layers()) if hasattr(model, "spike_fed_layers") else set()
        self.names = {m: n for n, m in model.named_modules()}
        self.fed = fed
        self.dense_fed: dict[str, float] = {}  # top component -> dense MACs of spike-fed calls
        self.acs: dict[str, float] = {}
        self.words: dict[str, float] = {}
        self.pooled: dict[int, tuple[torch.Tensor, nn.AvgPool2d]] = {}  # id(pool output) -> (its spike input, pool)
        self.hooks = [m.register_forward_hook(self._hook) for m in model.modules()
                      if isinstance(m, nn.Conv2d | nn.Linear)]
        self.hooks += [m.register_forward_hook(self._pool_hook) for m in model.modules() if isinstance(m, nn.AvgPool2d)]

    def _pool_hook(self, m: nn.AvgPool2d, args: tuple, out: torch.Tensor) -> None:
        x = args[0]
        if bool(torch.equal(x, x.round())):
            self.pooled[id(out)] = (x, m)

    def close(self) -> None:
        for h in self.hooks:
            h.remove()

    def _hook(self, m: nn.Module, args: tuple, out: torch.Tensor) -> None:
        x = args[0]
        name = self.names[m]
        comp = name.split(".", 1)[0]
        self.words[comp] = self.words.get(comp, 0.0) + x.numel() + out.numel()
        if name not in self.fed:
            return
        pooled = self.pooled.pop(id(x), None)
        if not bool(torch.equal(x, x.round())):
            # avg-pool (k x k, stride k) of spikes then a 1x1 conv = a k x k, stride-k conv with weights W / k^2 on
            # the spikes themselves: each input spike reaches one output position, C_out accumulates
            if pooled is None or not _pool_then_pointwise(pooled[1], m):
                return
            dense = out.numel() * (m.in_channels // m.groups)
            self.dense_fed[comp] = self.dense_fed.get(comp, 0.0) + dense
            self.acs[comp] = self.acs.get(comp, 0.0) + float(pooled[0].sum()) * (m.out_channels // m.groups)
            return
        if isinstance(m, nn.Conv2d):
            dense = out.numel() * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1]
            fan = conv_fan(tuple(x.shape[-2:]), m, tuple(out.shape[-2:]), x.device)
            acs = float((x.sum(dim=tuple(range(x.ndim - 2))) * fan).sum()) * (m.out_channels // m.groups)
        else:
            dense = out.numel() * m.in_features
            acs = float(x.sum()) * m.out_features
        self.dense_fed[comp] = self.dense_fed.get(comp, 0.0) + dense
        self.acs[comp] = self.acs.get(comp, 0.0) + acs


def _pool_then_pointwise(pool: nn.AvgPool2d, conv: nn.Module) -> bool:
    """Whether avg-pool then `conv` is exactly one strided conv: non-overlapping windows, a 1x1 stride-1 conv."""
    k, st = pool.kernel_size, pool.stride
    k = k if isinstance(k, int) else k[0]
    st = st if isinstance(st, int) else st[0]
    return (isinstance(conv, nn.Conv2d) and k == st and tuple(conv.kernel_size) == (1, 1)
            and tuple(conv.stride) == (1, 1) and tuple(conv.padding) == (0, 0) and pool.padding in (0, (0, 0)))


def measure_energy(model: nn.Module, batches: Iterable[Sample]) -> dict[str, Any]:
    """Per inference (mean over the frames of `batches`, each a batch of 1): ``event_branch`` and ``total``
    {macs, acs, energy_pj, memory_words, memory_energy_pj}, ``firing_rates`` (mean per neuron layer, if the
    model records ``rates``), ``frames``."""
    model.eval()
    sums: dict[str, dict[str, float]] = {"event_branch": {}, "total": {}}
    rates: dict[str, list[float]] = {}
    n = 0
    fast = torch.backends.mha.get_fastpath_enabled()
    torch.backends.mha.set_fastpath_enabled(False)  # fused attention kernels are invisible to the flop counter
    try:
        for batch in batches:
            counter = _Counter(model)
            try:
                with torch.no_grad(), FlopCounterMode(display=False) as fc:
                    model(batch)
            finally:
                counter.close()
            prefix = type(model).__name__
            comp_macs = {k.removeprefix(prefix + "."): sum(v.values()) / 2 for k, v in fc.get_flop_counts().items()
                         if k.count(".") == 1 and k.startswith(prefix + ".")}
            total_macs = fc.get_total_flops() / 2
            params = sum(p.numel() for p in model.parameters())
            ev_params = sum(p.numel() for p in getattr(model, EVENT_BRANCH).parameters()) \
                if getattr(model, EVENT_BRANCH, None) is not None else 0
            parts = {
                "event_branch": (comp_macs.get(EVENT_BRANCH, 0.0) - counter.dense_fed.get(EVENT_BRANCH, 0.0),
                                 counter.acs.get(EVENT_BRANCH, 0.0), counter.words.get(EVENT_BRANCH, 0.0) + ev_params),
                "total": (total_macs - sum(counter.dense_fed.values()), sum(counter.acs.values()),
                          sum(counter.words.values()) + params)}
            for key, (macs, acs, words) in parts.items():
                s = sums[key]
                for k, v in (("macs", macs), ("acs", acs), ("memory_words", words)):
                    s[k] = s.get(k, 0.0) + v
            for k, v in (getattr(model, "rates", None) or {}).items():
                rates.setdefault(k, []).append(v)
            n += 1
    finally:
        torch.backends.mha.set_fastpath_enabled(fast)
    if n == 0:
        raise ValueError("measure_energy: no frames")
    out: dict[str, Any] = {"frames": n}
    for key, s in sums.items():
        d = {k: v / n for k, v in s.items()}
        d["energy_pj"] = d["macs"] * E_MAC_PJ + d["acs"] * E_AC_PJ
        d["memory_energy_pj"] = d["memory_words"] * E_WORD_PJ
        out[key] = d
    out["firing_rates"] = {k: statistics.fmean(v) for k, v in rates.items()}
    return out


def measure_latency(model: nn.Module, batches: list[Sample], repeats: int = 3) -> dict[str, dict[str, float]]:
    """CPU wall ms per component and per forward (``forward``), p50 / p95 over `repeats` passes over `batches`
    (batch-1 eval forwards under inference_mode, after one untimed pass; ``idvs.models.profile``)."""
    from idvs.models.profile import component_times

    runs = component_times(model, batches, repeats, LATENCY_COMPONENTS)
    return {c: {"p50": statistics.median(v), "p95": sorted(v)[min(len(v) - 1, round(0.95 * (len(v) - 1)))]}
            for c, v in runs.items()}


SHIPPED = {"interfuser": "checkpoints/interfuser_tiny.safetensors",
           "interfuser_dvs": "checkpoints/interfuser_dvs_tiny.safetensors",
           "snn_aft": "checkpoints/snn_aft_tiny.safetensors"}


def profile_models(checkpoints: dict[str, str], data_dir: str, frames: int = 32, threads: int = 1,
                   repeats: int = 3) -> dict[str, Any]:
    """``idvs profile energy|latency``: every model of `checkpoints` (name -> checkpoint) on the same `frames`
    frames of `data_dir` (evenly spaced, with their raw events): ``{"models": {name: {"event_branch", "total",
    "latency_ms", "firing_rates", "checkpoint"}}, "frames", "data", "threads", "constants"}``. Latency is of the
    Conv-BN-folded copy the driving agent runs, batch 1, `threads` intra-op threads."""
    from idvs.configio import REPO_ROOT, ConfigError
    from idvs.data.dataset import DrivingDataset, collate
    from idvs.data.shards import sha256_file
    from idvs.models.interfuser import fuse_for_inference
    from idvs.sensors.provenance import git_commit
    from idvs.train.trainer import load_checkpoint

    ds = DrivingDataset(data_dir, with_events=True)
    if len(ds) == 0:
        raise ConfigError(f"{data_dir}: no frames")
    idx = np.unique(np.linspace(0, len(ds) - 1, min(frames, len(ds))).round().astype(int))
    batches = [collate([ds[int(i)]]) for i in idx]
    out: dict[str, Any] = {"frames": len(batches), "data": str(data_dir), "threads": threads, "commit": git_commit(),
                           "constants": {"E_MAC_pJ": E_MAC_PJ, "E_AC_pJ": E_AC_PJ, "E_word_pJ": E_WORD_PJ},
                           "models": {}}
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for name, ckpt in checkpoints.items():
            p = Path(ckpt)
            model, _, weights = load_checkpoint(p if p.exists() or p.is_absolute() else REPO_ROOT / p)
            e = measure_energy(model, batches)
            lat = measure_latency(fuse_for_inference(model), batches, repeats)
            out["models"][name] = {"event_branch": e["event_branch"], "total": e["total"], "latency_ms": lat,
                                   "firing_rates": e["firing_rates"],
                                   "checkpoint": {"path": str(weights), "sha256": sha256_file(weights)}}
    finally:
        torch.set_num_threads(old)
    return out


def format_energy(d: dict[str, Any]) -> str:
    """The energy table: per model, event branch and total MACs / ACs / compute energy / memory estimate."""
    rows = [f"{d['frames']} frames of {d['data']}; E = MACs x {E_MAC_PJ} pJ + ACs x {E_AC_PJ} pJ; memory "
            f"estimate {E_WORD_PJ} pJ per 32-bit word (separate)",
            f"{'model':<16}{'part':<14}{'MMACs':>10}{'kACs':>10}{'E uJ':>9}{'mem uJ':>9}"]
    for name, m in d["models"].items():
        for part in ("event_branch", "total"):
            p = m[part]
            rows.append(f"{name:<16}{part:<14}{p['macs'] / 1e6:>10.2f}{p['acs'] / 1e3:>10.1f}"
                        f"{p['energy_pj'] / 1e6:>9.2f}{p['memory_energy_pj'] / 1e6:>9.2f}")
    base = d["models"].get("interfuser_dvs")
    if base and "snn_aft" in d["models"] and base["event_branch"]["energy_pj"] > 0:
        r = d["models"]["snn_aft"]["event_branch"]["energy_pj"] / base["event_branch"]["energy_pj"]
        rows.append(f"event branch energy snn_aft / interfuser_dvs: {r:.3f}")
    return "\n".join(rows)


def format_latency(d: dict[str, Any]) -> str:
    comps = ("forward", *LATENCY_COMPONENTS)
    rows = [f"batch-1 CPU ms p50 (p95), {d['threads']} thread(s), {d['frames']} frames",
            f"{'component':<16}" + "".join(f"{n:>18}" for n in d["models"])]
    for c in comps:
        cells = []
        for m in d["models"].values():
            v = m["latency_ms"].get(c)
            cells.append(f"{v['p50']:>9.2f} ({v['p95']:>5.2f})" if v else f"{'-':>18}")
        rows.append(f"{c:<16}" + "".join(f"{x:>18}" for x in cells))
    return "\n".join(rows)

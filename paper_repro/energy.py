"""Energy and latency of the three models as tables and charts (the SNN-AFT issue's profile, drawn).

    idvs repro energy  [--profile docs/results/energy_tiny.json | --data DIR [--frames 32]] [--out DIR]
    idvs repro latency [--profile ... | --data DIR] [--out DIR]

The numbers are ``idvs profile energy --json``'s (``idvs.models.energy.profile_models``: MACs of every
real-valued layer, synaptic ACs of every spiking layer counted on real dataset frames, E = MACs x 4.6 pJ +
ACs x 0.9 pJ, the memory-access estimate apart; CPU latency per component). By default they are read from
the committed profile (``docs/results/energy_tiny.json``, its commit / data / frames recorded inside); with
``--data`` the models are profiled again on that dataset first (minutes). Writes ``energy.md`` /
``energy.csv`` / ``energy.png`` (event branch and whole model: compute vs memory energy per inference, log
scale) or ``latency.md`` / ``latency.csv`` / ``latency.png`` (p50 ms per component, stacked), and the profile
itself as ``profile.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from idvs.configio import ConfigError
from paper_repro.runs import dict_csv

DEFAULT_PROFILE = Path(__file__).resolve().parents[1] / "docs" / "results" / "energy_tiny.json"
MODELS = ("interfuser", "interfuser_dvs", "snn_aft")


def load_profile(profile: str | Path | None = None, data: str | Path | None = None, frames: int = 32,
                 threads: int = 1) -> dict:
    """The profile dict: measured now on `data`, or read from `profile` (default: the committed one)."""
    if data is not None:
        if profile is not None:
            raise ConfigError("repro energy/latency: --profile (read) or --data (measure), not both")
        from idvs.models.energy import SHIPPED, profile_models

        return profile_models(dict(SHIPPED), str(data), frames=frames, threads=threads)
    p = Path(profile) if profile is not None else DEFAULT_PROFILE
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"--profile {p}: no such file (write one with `idvs profile energy --data DIR --json F`)"
                          ) from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"--profile {p}: not JSON ({e})") from None
    if not isinstance(d, dict) or not isinstance(d.get("models"), dict) or not d["models"]:
        raise ConfigError(f"--profile {p}: no 'models' (expected `idvs profile energy --json` output)")
    return d


def _models(d: dict) -> list[str]:
    return [m for m in MODELS if m in d["models"]] + [m for m in d["models"] if m not in MODELS]


def _has_events(d: dict, m: str) -> bool:
    e = d["models"][m]["event_branch"]
    return e["macs"] + e["acs"] > 0


def energy_rows(d: dict) -> list[dict]:
    rows = []
    for m in _models(d):
        r = d["models"][m]
        for part in ("event_branch", "total") if _has_events(d, m) else ("total",):
            e = r[part]
            rows.append({"model": m, "part": part, "macs": e["macs"], "acs": e["acs"], "energy_pj": e["energy_pj"],
                         "memory_words": e.get("memory_words"), "memory_energy_pj": e.get("memory_energy_pj")})
    return rows


def energy_markdown(d: dict) -> str:
    rows = energy_rows(d)
    ann = {r["model"]: r for r in rows if r["part"] == "event_branch"}.get("interfuser_dvs")
    lines = ["| model | part | MACs | ACs | compute energy [uJ] | memory energy [uJ] | event branch vs "
             "interfuser_dvs |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = (f"{r['energy_pj'] / ann['energy_pj']:.3f}x" if r["part"] == "event_branch" and ann
                 and ann["energy_pj"] > 0 else "")
        mem = "" if r["memory_energy_pj"] is None else f"{r['memory_energy_pj'] / 1e6:.2f}"
        lines.append(f"| {r['model']} | {r['part']} | {r['macs']:.3g} | {r['acs']:.3g} | "
                     f"{r['energy_pj'] / 1e6:.2f} | {mem} | {ratio} |")
    c = d.get("constants", {})
    lines += ["", "A model without DVS (interfuser) has no event-branch row.",
              f"E = MACs x {c.get('E_MAC_pJ', 4.6)} pJ + ACs x {c.get('E_AC_pJ', 0.9)} pJ (45 nm, Horowitz "
              f"ISSCC 2014); memory: words moved x {c.get('E_word_pJ', 5.0)} pJ, reported apart. Profile of "
              f"{d.get('frames')} frames of {d.get('data')}, {d.get('threads')} thread(s), commit {d.get('commit')}."]
    return "\n".join(lines) + "\n"


def latency_rows(d: dict) -> list[dict]:
    return [{"model": m, "component": k, "p50_ms": v["p50"], "p95_ms": v["p95"]}
            for m in _models(d) for k, v in d["models"][m].get("latency_ms", {}).items()]


def latency_markdown(d: dict) -> str:
    lines = ["| model | component | p50 ms | p95 ms |", "|---|---|---|---|"]
    lines += [f"| {r['model']} | {r['component']} | {r['p50_ms']:.2f} | {r['p95_ms']:.2f} |" for r in latency_rows(d)]
    lines += ["", f"CPU, {d.get('threads')} thread(s), batch 1, {d.get('frames')} frames of {d.get('data')}, "
              f"commit {d.get('commit')}; 'forward' is the whole model, the others its parts."]
    return "\n".join(lines) + "\n"


def _csv(rows: list[dict]) -> str:
    return dict_csv(rows)


def energy_figure(d: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    models = _models(d)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, part in zip(axes, ("event_branch", "total"), strict=True):
        # a model without an event branch (interfuser: no DVS) has no bar there, only its label
        ms = [m for m in models if part == "total" or _has_events(d, m)]
        comp = np.array([d["models"][m][part]["energy_pj"] / 1e6 for m in ms])
        mem = np.array([(d["models"][m][part].get("memory_energy_pj") or 0.0) / 1e6 for m in ms])
        x = np.arange(len(ms))
        ax.bar(x - 0.2, comp, 0.4, label="compute (MAC + AC)")
        ax.bar(x + 0.2, mem, 0.4, label="memory (estimate)")
        ax.set_xticks(x, ms)
        ax.set_yscale("log")
        ax.set_title("event branch" if part == "event_branch" else "whole model")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("energy per inference [uJ]")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def latency_figure(d: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = _models(d)
    fig, ax = plt.subplots(figsize=(8, 4))
    comps = sorted({k for m in models for k in d["models"][m].get("latency_ms", {}) if k != "forward"})
    bottom = [0.0] * len(models)
    for c in comps:
        vals = [d["models"][m].get("latency_ms", {}).get(c, {}).get("p50", 0.0) for m in models]
        ax.bar(models, vals, bottom=bottom, label=c)
        bottom = [b + v for b, v in zip(bottom, vals, strict=True)]
    fwd = [d["models"][m].get("latency_ms", {}).get("forward", {}).get("p50") for m in models]
    for i, f in enumerate(fwd):
        if f is not None:
            ax.plot([i - 0.4, i + 0.4], [f, f], "k--", lw=1)
    ax.set_ylabel("p50 latency [ms] (dashed: whole forward)")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(kind: str, d: dict, out_dir: str | Path) -> dict[str, Path]:
    """Write the `kind` ("energy" | "latency") table, CSV and figure, and the profile; the paths."""
    from idvs.fsio import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / f"{kind}.md", "csv": out / f"{kind}.csv", "png": out / f"{kind}.png",
             "profile": out / "profile.json"}
    if kind == "energy":
        atomic_write_text(paths["md"], energy_markdown(d))
        atomic_write_text(paths["csv"], _csv(energy_rows(d)))
        energy_figure(d, paths["png"])
    elif kind == "latency":
        atomic_write_text(paths["md"], latency_markdown(d))
        atomic_write_text(paths["csv"], _csv(latency_rows(d)))
        latency_figure(d, paths["png"])
    else:
        raise ValueError(f"kind must be energy or latency, got {kind!r}")
    atomic_write_text(paths["profile"], json.dumps(d, indent=1, default=str) + "\n")
    return paths

"""The ablation's models, trained by one recipe on one dataset: ``idvs repro models`` (issue 15).

    idvs repro models --data data/breadth_approach_focus [--config configs/train/ablation_models.yaml]
                      [--out runs/repro/models] [--only with_dvs,...] [--max-steps N]

Runs the recipe's stages in order (configs/train/ablation_models.yaml: stage 1 from scratch, stage 2 from a
stage-1 run named by ``init_from``), each in its own run directory ``OUT/<name>`` through the same trainer as
``idvs train``. Rerunning the same command resumes: a finished stage is skipped, an interrupted one continues
from its last checkpoint (``resume=True``: the same schedule), a stage whose parent is not finished waits.
``--max-steps N`` stops every stage after N optimizer steps (smoke tests; such a stage is not "finished" and
is neither a parent nor exported). Finished stages are exported as ``OUT/export/<name>.safetensors`` (+ the
record ``idvs export`` writes); ``recipe.json`` lists every stage with its status, command, wall time and
validation loss. The ablation drives them with ``idvs repro ablation --config configs/eval/ablation_models.yaml``
once they are copied to ``checkpoints/ablation/`` (the README's commands).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from idvs import fsio
from idvs.configio import CONFIG_DIR, ConfigError, load, require

DEFAULT_RECIPE = CONFIG_DIR / "train" / "ablation_models.yaml"


@dataclass(frozen=True)
class Stage:
    """One training run of the recipe: `model` (configs/model/) by train config `config` (configs/train/),
    initialised from the finished stage `init_from` (None: from scratch)."""

    name: str
    model: str
    config: str
    init_from: str | None = None


@dataclass(frozen=True)
class Recipe:
    stages: list[Stage] = field(default_factory=list)

    def __post_init__(self) -> None:
        require(bool(self.stages), "ablation_models: no stage")
        seen: set[str] = set()
        for s in self.stages:
            require(s.name not in seen, f"ablation_models: stage {s.name!r} listed twice")
            require(s.init_from is None or s.init_from in seen,
                    f"ablation_models: stage {s.name!r} starts from {s.init_from!r}, which is not an earlier stage")
            seen.add(s.name)


def load_recipe(path: str | Path | None = None) -> Recipe:
    """The ``ablation_models:`` section of `path` (default configs/train/ablation_models.yaml), every stage's model
    and train config loaded to check them (ConfigError, one line)."""
    from idvs.models.config import load_model_config
    from idvs.train.config import load_train_config

    recipe = load(Recipe, Path(path) if path else DEFAULT_RECIPE, "ablation_models")
    for s in recipe.stages:
        load_model_config(s.model)
        load_train_config(s.config)
    return recipe


def stage_status(run: Path) -> str:
    """``finished`` / ``stopped at max_steps`` (the summary's), ``interrupted`` (a checkpoint, no summary) or
    ``not run``."""
    from idvs.train.trainer import STATE, SUMMARY

    summary = run / SUMMARY
    if summary.is_file():
        return str(json.loads(summary.read_text()).get("status"))
    return "interrupted" if (run / STATE).is_file() else "not run"


def train_models(data: str | Path, recipe_path: str | Path | None = None, out_dir: str | Path = "runs/repro/models",
                 only: Sequence[str] | None = None, max_steps: int | None = None, progress: bool = True,
                 say=print) -> dict:
    """Train (or resume, or skip) every stage (module doc); returns the ``recipe.json`` record."""
    from idvs.train.export import export_checkpoint
    from idvs.train.trainer import STATE, SUMMARY, train

    recipe = load_recipe(recipe_path)
    names = [s.name for s in recipe.stages]
    for n in only or ():
        require(n in names, f"repro models: --only {n!r} is not a stage of the recipe ({', '.join(names)})")
    out = Path(out_dir)
    if not Path(data).is_dir():
        raise ConfigError(f"{data}: data directory not found")
    record: dict = {"recipe": str(Path(recipe_path) if recipe_path else DEFAULT_RECIPE), "data": str(data),
                    "stages": []}
    for s in recipe.stages:
        run = out / s.name
        entry = {**vars(s), "run": str(run)}
        wanted = not only or s.name in only
        status = stage_status(run)
        parent = None if s.init_from is None else out / s.init_from
        if wanted and status != "finished":
            parent_status = None if parent is None else stage_status(parent)
            if parent_status not in (None, "finished"):
                say(f"{s.name}: waits for {s.init_from} ({parent_status})")
                entry["status"] = f"waits for {s.init_from}"
                record["stages"].append(entry)
                continue
            resume = (run / STATE).is_file()
            cmd = (f"idvs train --model {s.model} --config {s.config} --data {data} --out {run}"
                   + (f" --init-from {parent}" if parent is not None and not resume else "")
                   + (f" --max-steps {max_steps}" if max_steps else "") + (" --resume" if resume else ""))
            say(f"{s.name}: {cmd}")
            t0 = time.perf_counter()
            train(s.model, s.config, data, run, resume=resume, max_steps=max_steps,
                  init_from=None if resume else parent, progress=progress, command=cmd)
            entry["session_wall_s"] = round(time.perf_counter() - t0, 1)
            status = stage_status(run)
        entry["status"] = status
        if status in ("finished", "stopped at max_steps"):
            summary = json.loads((run / SUMMARY).read_text())
            entry.update({k: summary.get(k) for k in ("command", "steps", "epochs", "train_s", "wall_s",
                                                      "samples_per_s")})
            entry["val_loss"] = (summary.get("val") or {}).get("loss")
        if status == "finished":
            rec_path = out / "export" / f"{s.name}.json"  # exported by an earlier call unless this one trained it
            rec = json.loads(rec_path.read_text()) if rec_path.is_file() and "session_wall_s" not in entry \
                else export_checkpoint(run, s.name, out / "export")
            entry["export"] = {"file": str(out / "export" / rec["file"]), "sha256": rec["sha256"]}
        record["stages"].append(entry)
    out.mkdir(parents=True, exist_ok=True)
    fsio.atomic_write_text(out / "recipe.json", json.dumps(record, indent=1))
    for e in record["stages"]:
        loss = e.get("val_loss")
        say(f"  {e['name']:14s} {e['status']:22s} "
            + (f"val loss {loss:.3f}, {e['train_s'] / 60:.1f} min" if loss is not None and e.get("train_s") else ""))
    return record


__all__ = ["Recipe", "Stage", "load_recipe", "stage_status", "train_models"]

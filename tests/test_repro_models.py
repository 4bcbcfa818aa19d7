"""``idvs repro models`` (paper_repro/ablation_models.py): the ablation's models trained stage by stage, resumable,
a stage-2 run initialised from its finished stage-1 run, finished stages exported."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from idvs.configio import ConfigError
from paper_repro.ablation_models import load_recipe, stage_status, train_models

TRAIN = """train:
  batch_size: 2
  epochs: 1
  warmup_epochs: 0.5
  num_workers: 0
  log_every: 2
  checkpoint_every: 3
  amp: "off"
  split: {val_fraction: 0.34}
  light_label: range
"""


@pytest.fixture(scope="module")
def focus_data(tmp_path_factory):
    """3 short train-recipe episodes x 4 frames on the tiny_focus rig (the ablation models' rig)."""
    from idvs.data.collect import load_collect_config
    from idvs.eval.collect_runner import collect

    root = tmp_path_factory.mktemp("focus_ds") / "ds"
    cfg = replace(load_collect_config(), rig="tiny_focus", max_frames_per_route=4)
    collect(root, cfg, workers=1, frames=12, max_routes=3, progress=False)
    return root


def _recipe(tmp_path, stages: str):
    (tmp_path / "t.yaml").write_text(TRAIN)
    p = tmp_path / "recipe.yaml"
    p.write_text("ablation_models:\n  stages:\n" + stages.format(t=tmp_path / "t.yaml"))
    return p


def test_recipe_refusals(tmp_path):
    assert [s.name for s in load_recipe().stages] == ["rgb_lidar_s1", "rgb_s1", "without_dvs", "with_dvs",
                                                      "dvs_scratch", "rgb", "rgb_dvs"]
    with pytest.raises(ConfigError, match="not an earlier stage"):
        load_recipe(_recipe(tmp_path, "    - {{name: b, model: rgb_tiny_focus_light, config: {t}, init_from: a}}\n"
                                      "    - {{name: a, model: rgb_tiny_focus_light, config: {t}}}\n"))
    with pytest.raises(ConfigError, match="listed twice"):
        load_recipe(_recipe(tmp_path, "    - {{name: a, model: rgb_tiny_focus_light, config: {t}}}\n" * 2))
    with pytest.raises(ConfigError, match="no_such_model"):
        load_recipe(_recipe(tmp_path, "    - {{name: a, model: no_such_model, config: {t}}}\n"))
    with pytest.raises(ConfigError, match="not a stage"):
        train_models(tmp_path, _recipe(tmp_path, "    - {{name: a, model: rgb_tiny_focus_light, config: {t}}}\n"),
                     tmp_path / "out", only=["b"])


def test_stages_resume_wait_for_their_parent_and_export(focus_data, tmp_path):
    import torch

    from idvs.train.trainer import load_checkpoint

    recipe = _recipe(tmp_path, "    - {{name: s1, model: rgb_tiny_focus_light, config: {t}}}\n"
                               "    - {{name: s2, model: rgb_dvs_tiny_focus_light, config: {t}, init_from: s1}}\n")
    out = tmp_path / "models"
    torch.set_num_threads(1)
    rec = train_models(focus_data, recipe, out, max_steps=1, progress=False, say=lambda *a: None)
    assert [e["status"] for e in rec["stages"]] == ["stopped at max_steps", "waits for s1"]
    assert stage_status(out / "s2") == "not run" and "export" not in rec["stages"][0]
    rec = train_models(focus_data, recipe, out, progress=False, say=lambda *a: None)  # s1 resumes, s2 from it
    s1, s2 = rec["stages"]
    assert s1["status"] == s2["status"] == "finished" and s1["steps"] == s2["steps"] == 4
    assert s1["command"].endswith("--resume") and f"--init-from {out / 's1'}" in s2["command"]
    init = json.loads((out / "s2" / "summary.json").read_text())["init_from"]
    assert init["path"] == str(out / "s1") and init["report"]["transferred"]  # §3.7: the DVS from the RGB backbone
    for e in (s1, s2):
        model, _, _ = load_checkpoint(e["export"]["file"])
        assert not model.cfg.lidar and bool(model.cfg.dvs_views) == (e["name"] == "s2")
    exported = sorted((out / "export").iterdir())
    mtimes = [f.stat().st_mtime_ns for f in exported]
    again = train_models(focus_data, recipe, out, progress=False, say=lambda *a: None)  # all finished: nothing runs
    assert all("session_wall_s" not in e for e in again["stages"])
    assert [f.stat().st_mtime_ns for f in exported] == mtimes  # nor is anything exported again
    assert json.loads((out / "recipe.json").read_text())["stages"][1]["export"] == s2["export"]

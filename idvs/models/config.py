"""Typed configuration of the InterFuser / InterFuserDVS model and its loss (``configs/model/*.yaml``).

One code path builds both models: ``interfuser`` (RGB x4 + LiDAR) and ``interfuser_dvs`` (+ DVS x3) differ
only in ``ModelConfig.dvs_views``. Each YAML file under ``configs/model/`` has the top-level sections
``model:`` (``ModelConfig``) and ``loss:`` (``LossConfig``); other sections (the trainer's ``train:``) are
ignored here: ``load_model_config(name_or_path)`` loads exactly these two, each with ``section=``, and
returns them as a ``ModelSpec`` (``.model``, ``.loss``).

Sources of the numbers: "§x.y" = the paper's sections (§3.7 Feature Extraction and Fusion, §3.8 Safety
Controllers and Decoding, §3.10 Loss Functions, §4.2 Implementation Details, App. A Loss Function Design);
"InterFuser" = InterFuser's code (``interfuser/timm/models/interfuser.py``, ``train.py``); "ours" =
choices of this reimplementation where both are silent.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import timm

from idvs.configio import (
    CONFIG_DIR,
    REPO_ROOT,
    ConfigError,
    from_dict,
    named_config,
    read_extends,
    require,
)
from idvs.data.density import DENSITY_R
from idvs.models.registry import config_class
from idvs.sensors.rig import rig_path

MODEL_CONFIG_DIR = CONFIG_DIR / "model"
RGB_VIEWS = ("front", "left", "right", "focus")  # §3.2: three cameras + the front focus crop
DVS_VIEWS = ("front", "left", "right")  # one DVS per RGB camera (§3.7)
MAX_STAGE = 4  # timm ResNet feature levels 0..4 (strides 2, 4, 8, 16, 32)


def resolve_local_file(path: str) -> Path | None:
    """`path` as an existing local file: absolute, relative to the working directory or to the repository."""
    p = Path(path).expanduser()
    for cand in (p, REPO_ROOT / p):
        if cand.is_file():
            return cand
    return None


def _looks_remote(path: str) -> bool:
    return "://" in path or path.startswith(("hf-hub:", "hf_hub:", "timm/"))


@dataclass(frozen=True)
class ModelConfig:
    """Architecture of InterFuser(DVS): which sensors, which backbones, the transformer and the heads.

    Token layout, positional encodings and query indices are derived from these fields and the real
    feature-map sizes (``idvs.models.tokens``), never hard-coded.
    """

    name: str = "interfuser"  # label saved with checkpoints and results
    rig: str = "tiny"  # sensor rig (configs/sensors/rig_<rig>.yaml) giving the nominal input sizes (profiling)
    rgb_views: tuple[str, ...] = RGB_VIEWS  # subset of RGB_VIEWS, all through ONE shared RGB backbone (§3.7)
    lidar: bool = True  # LiDAR BEV histogram branch (§3.2)
    dvs_views: tuple[str, ...] = ()  # subset of DVS_VIEWS; () = InterFuser, all three = InterFuserDVS
    rgb_backbone: str = "resnet50d"  # timm model name (InterFuser: resnet50d; §3.7: ResNet-26 / -50)
    lidar_backbone: str = "resnet18d"  # timm model name, 2 input channels (InterFuser: resnet18d)
    dvs_backbone: str = "resnet50d"  # timm model name, 2 input channels; = rgb_backbone for dvs_init "rgb"
    rgb_stage: int = 4  # timm feature level whose map becomes tokens (4 = stride 32, InterFuser)
    lidar_stage: int = 4
    dvs_stage: int = 4
    backbone_stem_width: int | None = None  # timm ResNet ``stem_width`` for every backbone (None: the model's own)
    backbone_channels: tuple[int, int, int, int] | None = None  # timm ResNet ``channels`` per stage (None: own)
    dvs_init: Literal["rgb", "scratch"] = "rgb"  # §3.7 Cross-Modal Transfer Initialization, or random
    # DVS event frames into the backbone at the sensor's resolution ("sensor"), or mapped onto the matching
    # RGB view's square (short side to the view size, centre crop; ``idvs.models.interfuser.square_view``)
    dvs_geometry: Literal["sensor", "view"] = "sensor"
    pretrained: str | None = None  # LOCAL .safetensors of the RGB backbone's timm state dict (absolute, or
    # relative to the working directory or the repository); never downloaded
    embed_dim: int = 256  # D, §4.2
    heads: int = 8  # §3.3 / §4.2
    enc_layers: int = 6  # §3.7 / §4.2
    dec_layers: int = 6  # InterFuser (the paper gives only the encoder's depth)
    ffn_mult: int = 4  # FFN expansion, §4.2
    dropout: float = 0.1  # InterFuser
    density_grid: int = DENSITY_R  # Q: Q x Q density queries, each owning an (R/Q) x (R/Q) patch of cells
    density_hidden: int = 64  # hidden width of the per-cell density MLP (InterFuser: 64)
    density_cell_dim: int = 0  # learned per-cell embedding fed to that MLP (0 = none, InterFuser)
    density_decoder: Literal["cell_mlp", "patch_linear"] = "cell_mlp"  # heads.py: shared per-cell MLP | per-query
    # linear layer emitting its whole patch (ours)
    # channels of the LiDAR-BEV density path added to the query head's map (heads.BevDensityHead; 0 = none,
    # InterFuser). Ours: the tiny models' 5 x 5 queries over 6 x 6 LiDAR tokens did not learn to localise
    density_bev: int = 0
    # channels of the focus-view light path added to the traffic query's light logits (heads.FocusLightHead;
    # 0 = none, InterFuser). Ours: issue 13, the query head did not read a ~2 px lamp through stride-16 tokens
    light_focus: int = 0
    # False: the light logits are the focus path's alone, the traffic query gives none (ours; needs light_focus): the
    # query sees the whole scene and learns "standing at a line -> red" from the data (issue 13, session 20)
    light_query: bool = True
    # (row0, row1, col0, col1) of the focus view the light path reads (None: all of it), and its pooling: "max" or
    # "max_mean" (the window's mean features beside the max; heads.FocusLightHead). Ours: issue 13, session 23 --
    # over the whole view a red tail light reads as a red lamp (configs/model/interfuser_dvs_tiny_focus_window.yaml)
    light_focus_window: tuple[int, int, int, int] | None = None
    light_focus_pool: Literal["max", "max_mean"] = "max"
    # the light path also reads two colour-opponent channels of the de-normalised view, R - max(G, B) and G - R
    # (heads.FocusLightHead; ours, issue 13 session 23)
    light_focus_opponent: bool = False
    gru_hidden: int = 64  # waypoint GRU hidden size (InterFuser: 64)
    channels_last: bool = True  # feed backbones NHWC tensors (ours: ~25 % faster CPU convolutions)

    def __post_init__(self) -> None:
        for views, known, what in ((self.rgb_views, RGB_VIEWS, "rgb_views"), (self.dvs_views, DVS_VIEWS, "dvs_views")):
            bad = [v for v in views if v not in known]
            require(not bad, f"{what}: unknown view(s) {bad}; known: {list(known)}")
            require(len(set(views)) == len(views), f"{what}: duplicate views in {list(views)}")
        require(bool(self.rgb_views) or self.lidar or bool(self.dvs_views), "model: no sensor configured")
        require(self.dvs_geometry in ("sensor", "view"), f"dvs_geometry: 'sensor' or 'view', got {self.dvs_geometry!r}")
        used = [("rgb_backbone", self.rgb_backbone, bool(self.rgb_views)), ("lidar_backbone", self.lidar_backbone,
                self.lidar), ("dvs_backbone", self.dvs_backbone, bool(self.dvs_views))]
        for field_name, model_name, on in used:
            require(not on or timm.is_model(model_name),
                    f"{field_name}: unknown timm model '{model_name}' (see timm.list_models())")
        if self.backbone_stem_width is not None or self.backbone_channels is not None:
            for field_name, model_name, on in used:
                require(not on or timm.models.is_model_in_modules(model_name, ["resnet"]),
                        f"{field_name}: backbone_stem_width / backbone_channels need a timm ResNet, got '{model_name}'")
            require(self.backbone_stem_width is None or self.backbone_stem_width >= 1, "backbone_stem_width: need >= 1")
            require(self.backbone_channels is None or min(self.backbone_channels) >= 1, "backbone_channels: need >= 1")
        for field_name in ("rgb_stage", "lidar_stage", "dvs_stage"):
            s = getattr(self, field_name)
            require(1 <= s <= MAX_STAGE, f"{field_name}: feature level must lie in [1, {MAX_STAGE}], got {s}")
        if self.dvs_views and self.dvs_init == "rgb":
            require(bool(self.rgb_views), "dvs_init 'rgb' needs an RGB backbone to copy (rgb_views empty); "
                    "use dvs_init: scratch")
            require(self.dvs_backbone == self.rgb_backbone, f"dvs_init 'rgb' needs dvs_backbone == rgb_backbone, "
                    f"got '{self.dvs_backbone}' vs '{self.rgb_backbone}'")
            require(self.dvs_stage <= self.rgb_stage, "dvs_init 'rgb' needs dvs_stage <= rgb_stage")
        if self.pretrained is not None:
            require(not _looks_remote(self.pretrained),
                    f"pretrained: '{self.pretrained}' is not a local file (weights are never downloaded)")
            require(self.pretrained.endswith(".safetensors"),
                    f"pretrained: '{self.pretrained}' must be a .safetensors state dict")
            require(resolve_local_file(self.pretrained) is not None, f"pretrained: file not found: '{self.pretrained}'")
            require(bool(self.rgb_views), "pretrained: weights for the RGB backbone, but rgb_views is empty")
        require(rig_path(self.rig).is_file(), f"rig: no rig file {rig_path(self.rig)}")
        require(self.embed_dim > 0 and self.embed_dim % 4 == 0, "embed_dim: must be a positive multiple of 4 "
                "(2-D sinusoidal encoding: D/2 per axis, sin/cos pairs)")
        require(self.heads > 0 and self.embed_dim % self.heads == 0, "heads: must divide embed_dim")
        require(self.enc_layers >= 1 and self.dec_layers >= 1, "enc_layers / dec_layers: need >= 1")
        require(self.ffn_mult >= 1, "ffn_mult: need >= 1")
        require(0.0 <= self.dropout < 1.0, "dropout: must lie in [0, 1)")
        require(self.density_grid >= 1 and DENSITY_R % self.density_grid == 0,
                f"density_grid: must divide R = {DENSITY_R}, got {self.density_grid}")
        require(self.density_hidden >= 1 and self.gru_hidden >= 1, "density_hidden / gru_hidden: need >= 1")
        require(self.density_cell_dim >= 0, "density_cell_dim: need >= 0")
        require(self.density_decoder in ("cell_mlp", "patch_linear"),
                f"density_decoder: 'cell_mlp' or 'patch_linear', got {self.density_decoder!r}")
        require(self.density_bev >= 0, "density_bev: need >= 0 channels")
        require(self.density_bev == 0 or self.lidar, "density_bev: needs the LiDAR (lidar: true)")
        require(self.light_focus >= 0, "light_focus: need >= 0 channels")
        require(self.light_focus == 0 or "focus" in self.rgb_views, "light_focus: needs the focus view (rgb_views)")
        require(self.light_query or self.light_focus > 0, "light_query: false needs the focus light path (light_focus)")
        w = self.light_focus_window
        require(w is None or (len(w) == 4 and 0 <= w[0] < w[1] and 0 <= w[2] < w[3]),
                "light_focus_window: (row0, row1, col0, col1) with row0 < row1, col0 < col1, all >= 0")
        require(w is None or self.light_focus > 0, "light_focus_window: needs the focus light path (light_focus)")
        require(not self.light_focus_opponent or self.light_focus > 0,
                "light_focus_opponent: needs the focus light path (light_focus)")

    @property
    def uses_events(self) -> bool:
        """The model reads raw DVS events (``Sample.events``), not only event frames (idvs.models.registry)."""
        return False

    @property
    def sources(self) -> tuple[str, ...]:
        """Sample field names of the configured sensors, in token order (RGB, LiDAR, DVS)."""
        return (tuple(f"rgb_{v}" for v in self.rgb_views) + (("lidar",) if self.lidar else ())
                + tuple(f"dvs_{v}" for v in self.dvs_views))

    @property
    def density_patch(self) -> int:
        """P = R / Q: density cells decoded by one query along each axis."""
        return DENSITY_R // self.density_grid


@dataclass(frozen=True)
class LossConfig:
    """Weights and forms of the training loss (``idvs.models.losses`` has the equations).

    L = lambda_wp L_wp + lambda_traffic L_map + lambda_cls (w_l L_light + w_s L_stop + w_j L_junction)
    (§3.10 Loss Functions / App. A, with App. A's L_tf written out).
    """

    lambda_wp: float = 0.2  # §3.10 / §4.2
    lambda_traffic: float = 0.5  # §3.10 / §4.2 (the density map, App. A's L_map)
    lambda_cls: float = 0.1  # §4.2
    light_weight: float = 1.0  # App. A lambda_l (value not given: ours; InterFuser's total uses 0.1)
    stop_weight: float = 1.0  # App. A lambda_s (ours; InterFuser 0.01)
    junction_weight: float = 1.0  # App. A lambda_j (ours; InterFuser 0.05)
    waypoint_form: Literal["paper", "interfuser"] = "paper"  # App. A plain sum | InterFuser's WaypointL1Loss
    density_form: Literal["paper", "interfuser"] = "paper"  # App. A per map | InterFuser's MVTL1Loss
    density_pos_threshold: float = 0.5  # label prob > this = positive cell (App. A: labels 0/1; InterFuser 0.01)
    speed_weight: float = 0.05  # density_form "interfuser" only: its separate speed-channel L1 (InterFuser)
    # the per-cell existence error inside the balanced L_prob: App. A's |M - M^| ("l1"), or binary cross-entropy
    # on the logit ("bce", ours: L1 drives cells to 0 / 1, so a balanced L1 map saturates wide areas at 1)
    density_prob: Literal["l1", "bce"] = "l1"
    # how positive and negative cells are weighed in L_prob. "per_map" (App. A): L^0 and L^1 are each a mean,
    # so one positive cell weighs C_0 / C_1 (~130) negatives and the Bayes-optimal map says "object" wherever
    # P(object) > C_1 / (C_0 + C_1) (< 1 %): a recall-only map. "pos_weight" (ours): one mean over all cells,
    # a positive weighted density_pos_weight (w), times density_prob_weight (k), so the optimum is
    # p = w P / (w P + 1 - P): calibrated up to w (idvs.models.losses.density_loss)
    density_balance: Literal["per_map", "pos_weight"] = "per_map"
    density_pos_weight: float = 4.0  # w, density_balance "pos_weight" only (ours)
    density_prob_weight: float = 20.0  # k, density_balance "pos_weight" only (ours)
    # what the heading channel learns. "direction" (App. A): the heading, error = the angle between two headings
    # (period 2 pi). "axis" (ours): the box's axis, error = the angle between two axes (period pi): a car and an
    # oncoming one (0 vs pi) are one target, where "direction" leaves the model a circular median between
    # the two -- boxes turned ~90 deg across the lane for 13-23 % of vehicle detections (measured, issue 13).
    # An axis model says nothing about the direction of travel: its agent takes velocity from the tracker.
    density_heading: Literal["direction", "axis"] = "direction"
    # L_light's weight per frame standing (speed < light_standing_speed) by its label's class (red, yellow, green,
    # none; ours, all 1 = App. A's plain mean). Measured, issue 13 session 20: within 25 m of a line a car stands at
    # red / yellow 4.65x as often as at green in the DAgger union (10 656 vs 2 290 frames), and the traffic query
    # learns that context -- +2.04 on red at a standing green. Weighing standing greens 4.65x gives the standing
    # frames an even prior, so only the lamp itself can tell them apart. L_light is then sum(w CE) / sum(w).
    light_standing_class_weight: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    light_standing_speed: float = 0.5  # [m/s]

    def __post_init__(self) -> None:
        for name in ("lambda_wp", "lambda_traffic", "lambda_cls", "light_weight", "stop_weight", "junction_weight",
                     "speed_weight"):
            require(getattr(self, name) >= 0.0, f"{name}: must be >= 0")
        require(len(self.light_standing_class_weight) == 4 and all(w > 0 for w in self.light_standing_class_weight)
                and self.light_standing_speed >= 0.0,
                "light_standing_class_weight: four weights > 0 (red, yellow, green, none); light_standing_speed >= 0")
        require(0.0 <= self.density_pos_threshold < 1.0, "density_pos_threshold: must lie in [0, 1)")
        require(self.density_prob in ("l1", "bce"), f"density_prob: 'l1' or 'bce', got {self.density_prob!r}")
        require(self.density_balance in ("per_map", "pos_weight"),
                f"density_balance: 'per_map' or 'pos_weight', got {self.density_balance!r}")
        require(self.density_pos_weight > 0.0 and self.density_prob_weight > 0.0,
                "density_pos_weight, density_prob_weight: must be > 0")
        require(self.density_heading in ("direction", "axis"),
                f"density_heading: 'direction' or 'axis', got {self.density_heading!r}")


def model_config_path(name_or_path: str | Path) -> Path:
    """``interfuser_dvs_tiny`` -> ``configs/model/interfuser_dvs_tiny.yaml``; a ``.yaml`` path is used as is."""
    return named_config(name_or_path, MODEL_CONFIG_DIR, "model config")


def model_config_from_json(text: str, where: str) -> ModelConfig:
    """The ``model`` section of a checkpoint's ``model_config`` metadata (JSON of the resolved config, as the
    trainer writes it) -> ModelConfig; ConfigError naming `where` when it is unreadable."""
    try:
        d = json.loads(text)["model"]
        cls = config_class(d.get("name"))
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})
    except (ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{where}: unreadable model config in its metadata ({type(e).__name__}: {e})") from None


def resolve_model_name(model: str, size: str | None) -> str:
    """The model config a CLI names: ``--model interfuser_dvs --config tiny`` -> ``interfuser_dvs_tiny``; a
    full config name (``interfuser_dvs_tiny``) or a ``.yaml`` path is used as is."""
    if Path(model).suffix in (".yaml", ".yml") or (MODEL_CONFIG_DIR / f"{model}.yaml").is_file():
        return model
    if size and Path(size).suffix not in (".yaml", ".yml") and (MODEL_CONFIG_DIR / f"{model}_{size}.yaml").is_file():
        return f"{model}_{size}"
    known = sorted(q.stem for q in MODEL_CONFIG_DIR.glob("*.yaml"))
    if size and Path(size).suffix in (".yaml", ".yml"):
        raise ConfigError(f"model '{model}': with a config file ({size}) name the model config in full, one of {known}")
    raise ConfigError(f"unknown model '{model}'{f' at size {size!r}' if size else ''}; known model configs: {known}")


@dataclass(frozen=True)
class ModelSpec:
    """The ``model:`` and ``loss:`` sections of one ``configs/model/*.yaml`` (other sections, e.g. the
    trainer's ``train:``, are not read here)."""

    model: ModelConfig
    loss: LossConfig


def read_model_yaml(name_or_path: str | Path) -> tuple[dict, str]:
    """A model YAML as plain data with its ``extends: NAME`` resolved: the named config (itself possibly
    extending another) with this file's keys laid over it (``configio.deep_merge``). Returns (data, where)."""
    path = model_config_path(name_or_path)
    data, where = read_extends(path, model_config_path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with model: and loss: sections")
    return data, where


def load_model_config(name_or_path: str | Path) -> ModelSpec:
    """A model YAML (by name or path, ``extends`` resolved) -> its ``model:`` (ModelConfig) and ``loss:``
    (LossConfig) sections."""
    data, where = read_model_yaml(name_or_path)
    for section in ("model", "loss"):
        if section not in data:
            raise ConfigError(f"{where}: missing section '{section}'")
    name = data["model"].get("name") if isinstance(data["model"], dict) else None
    return ModelSpec(model=from_dict(config_class(name), data["model"], where=f"{where}:model"),
                     loss=from_dict(LossConfig, data["loss"], where=f"{where}:loss"))

"""Typed training configuration (``configs/train/{tiny,paper}.yaml``, section ``train``).

The dataclass defaults are the paper's protocol (§4.2 "Implementation Details and Training Protocol":
AdamW, weight decay 0.01, gradient clip norm 0.1, lr 5e-4, cosine decay with a 5-epoch linear warm-up,
50 epochs, batch size 32 over 4 GPUs; §4.2 "Data Augmentation": flips p = 0.5, scaling 0.9-1.1,
rotations +-10 deg, colour jitter on RGB, polarity-channel masking on DVS). ``configs/train/paper.yaml``
equals the defaults (a test checks that); ``tiny.yaml`` is the CPU-sized variant. Values the paper does
not give are marked "ours" (or "timm": InterFuser trains with timm's ``train.py``).

    cfg = load_train_config("tiny")            # configs/train/tiny.yaml
    cfg = load_train_config("runs/x.yaml")     # any YAML with a `train` section
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from idvs.configio import CONFIG_DIR, ConfigError, from_dict, named_config, read_extends, require

TRAIN_CONFIG_DIR = CONFIG_DIR / "train"


@dataclass(frozen=True)
class AugmentConfig:
    """Training-time augmentation (``idvs.train.augment`` documents what each one does to which field)."""

    enabled: bool = True
    flip_p: float = 0.5  # P(horizontal mirror of the whole scene), §4.2
    scale: tuple[float, float] = (0.9, 1.1)  # camera zoom factor range (focal length), §4.2
    rotation_deg: float = 10.0  # [deg] ego-yaw perturbation U(-r, r), §4.2
    brightness: float = 0.4  # RGB brightness factor U(1 - b, 1 + b) (timm --color-jitter 0.4; paper silent)
    contrast: float = 0.4  # RGB contrast factor U(1 - c, 1 + c) (timm)
    saturation: float = 0.4  # RGB saturation factor U(1 - s, 1 + s) (timm)
    polarity_mask_p: float = 0.2  # P(one DVS view loses its OFF or ON channel), §4.2 (p ours)

    def __post_init__(self) -> None:
        require(0.0 <= self.flip_p <= 1.0 and 0.0 <= self.polarity_mask_p <= 1.0,
                "augment: flip_p and polarity_mask_p must lie in [0, 1]")
        require(0.0 < self.scale[0] <= self.scale[1], "augment: need 0 < scale[0] <= scale[1]")
        require(0.0 <= self.rotation_deg < 45.0, "augment: rotation_deg must lie in [0, 45)")
        require(all(0.0 <= v < 1.0 for v in (self.brightness, self.contrast, self.saturation)),
                "augment: brightness, contrast and saturation must lie in [0, 1)")


@dataclass(frozen=True)
class SplitConfig:
    """Validation on whole held-out routes (``idvs.train.split``): explicit ids, else a seeded fraction."""

    val_fraction: float = 0.1  # of the routes (at least one when > 0, never all) (ours)
    val_routes: tuple[str, ...] = ()  # explicit route ids; when set, val_fraction is ignored
    seed: int = 0  # selection seed (independent of the training seed, so the split stays put) (ours)

    def __post_init__(self) -> None:
        require(0.0 <= self.val_fraction < 1.0, "split: val_fraction must lie in [0, 1)")
        require(len(set(self.val_routes)) == len(self.val_routes), "split: val_routes has duplicates")


@dataclass(frozen=True)
class TrainConfig:
    """Optimiser, schedule, data loading, logging and checkpointing of one training run."""

    batch_size: int = 32  # global: summed over all DDP processes, §4.2 (32 over 4 GPUs)
    epochs: int = 50  # §4.2
    lr: float = 5e-4  # peak learning rate, §4.2
    min_lr: float = 0.0  # cosine floor (ours; paper silent)
    warmup_epochs: float = 5.0  # linear warm-up from 0, per step, §4.2
    weight_decay: float = 0.01  # AdamW, §4.2
    betas: tuple[float, float] = (0.9, 0.999)  # AdamW (torch / timm default)
    eps: float = 1e-8  # AdamW (timm default)
    no_decay_1d: bool = True  # no weight decay on biases and norm scales (timm filter_bias_and_bn)
    grad_clip: float = 0.1  # max global L2 norm of the gradients, §4.2 (0 = off)
    num_workers: int = 4  # DataLoader worker processes per DDP process (ours)
    seed: int = 0  # weights init, data order, augmentation, dropout
    amp: Literal["auto", "on", "off"] = "auto"  # bf16 autocast; auto: only on CUDA with bf16 support
    log_every: int = 50  # [steps] a metrics.csv / TensorBoard row (ours)
    checkpoint_every: int = 1000  # [steps] also at every epoch end and at the end; 0 = only those (ours)
    ddp_find_unused: bool = False  # DistributedDataParallel(find_unused_parameters=...)
    split: SplitConfig = field(default_factory=SplitConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    # the traffic-light head's target (ours; idvs.data.dataset.DrivingDataset): "line" = the stored 6 m label the
    # oracle uses, "braking" = the next signal's state within 6 m + v^2 / (2 light_brake_decel) of its line
    # (idvs.data.labels.braking_light_label), "range" = its state within light_range_m of the line
    # (range_light_label); both need a dataset with light_ahead / light_dist
    light_label: Literal["line", "braking", "range"] = "line"
    light_brake_decel: float = 2.5  # [m/s2] the expert's comfortable deceleration (configs/control/expert.yaml a_dec)
    # [m] idvs.data.labels.JUNCTION_RANGE_M, the junction head's range (>= its LIGHT_RANGE_M; not imported here:
    # labels pulls in the town and highway-env; tests/train/test_config.py ties the two)
    light_range_m: float = 25.0
    # parameter-name prefixes that train (ours; empty = every parameter): the rest is frozen (requires_grad off,
    # and a module holding only frozen parameters stays in eval mode, so its BatchNorm statistics do not move) --
    # a head fine-tuned alone on a trained model (``idvs.train.trainer.freeze_except``)
    trainable: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        require(self.light_brake_decel > 0.0, "train: need light_brake_decel > 0")
        require(self.light_range_m >= 6.0, "train: need light_range_m >= 6 (the line label's zone)")
        require(self.batch_size >= 1 and self.epochs >= 1, "train: need batch_size >= 1 and epochs >= 1")
        require(self.lr > 0.0 and 0.0 <= self.min_lr <= self.lr, "train: need lr > 0 and 0 <= min_lr <= lr")
        require(0.0 <= self.warmup_epochs <= self.epochs, "train: need 0 <= warmup_epochs <= epochs")
        require(self.weight_decay >= 0.0 and self.grad_clip >= 0.0, "train: need weight_decay, grad_clip >= 0")
        require(self.eps > 0.0 and all(0.0 <= b < 1.0 for b in self.betas), "train: need eps > 0, betas in [0, 1)")
        require(self.num_workers >= 0 and self.log_every >= 1 and self.checkpoint_every >= 0,
                "train: need num_workers >= 0, log_every >= 1, checkpoint_every >= 0")


def train_config_path(name_or_path: str | Path) -> Path:
    """``tiny`` -> configs/train/tiny.yaml; anything ending in .yaml / .yml is a path."""
    return named_config(name_or_path, TRAIN_CONFIG_DIR, "train config")


def load_train_config(name_or_path: str | Path = "tiny") -> TrainConfig:
    """Load a TrainConfig (a top-level ``extends: NAME`` lays the file over another train config); unknown keys
    or wrong types raise ConfigError naming the file and field."""
    data, where = read_extends(train_config_path(name_or_path), train_config_path)
    if not isinstance(data, dict) or "train" not in data:
        raise ConfigError(f"{where}: missing section 'train'")
    return from_dict(TrainConfig, data["train"], where=f"{where}:train")

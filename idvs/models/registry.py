"""Model families by the name in a model config's ``model.name``: which config class parses the section and
which function builds the model. ``idvs`` reaches families outside it (``idvs_snn``) only by these module
names, so it never imports them unless such a config is loaded.

    cls = config_class("snn_aft")              # -> idvs_snn.config.SnnAftConfig (a ModelConfig subclass)
    model = build_model(cfg)                   # the family's builder, InterFuser for every other name

Every family's config is a ``ModelConfig`` (subclass) and its model follows the InterFuser contract
(``forward(batch: Sample) -> ModelOutput``); a model that reads raw DVS events says so with the config's
``uses_events`` (the trainer then loads events and calls the model's ``prepare_batch`` before augmenting).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from idvs.configio import ConfigError

if TYPE_CHECKING:
    from torch import nn

    from idvs.models.config import ModelConfig

# model.name -> "module" providing CONFIG_CLASS (a ModelConfig subclass) and build_model(cfg)
FAMILIES: dict[str, str] = {
    "snn_aft": "idvs_snn.model",  # §5 future architecture: SNN event backbone + discretizer + AFT
}


def _family(name: str):
    mod = FAMILIES.get(name)
    if mod is None:
        return None
    try:
        return importlib.import_module(mod)
    except ImportError as e:
        raise ConfigError(f"model '{name}': its package '{mod}' cannot be imported ({e})") from None


def config_class(name: str | None) -> type[ModelConfig]:
    """The dataclass that parses a ``model:`` section whose ``name`` is `name` (ModelConfig by default)."""
    fam = _family(name) if name else None
    if fam is None:
        from idvs.models.config import ModelConfig

        return ModelConfig
    return fam.CONFIG_CLASS


def build_model(cfg: ModelConfig) -> nn.Module:
    """The model for `cfg`: its family's builder, else ``idvs.models.interfuser.build_model``."""
    fam = _family(cfg.name)
    if fam is None:
        from idvs.models.interfuser import build_model as build_interfuser

        return build_interfuser(cfg)
    if not isinstance(cfg, fam.CONFIG_CLASS):
        raise ConfigError(f"model '{cfg.name}': needs a {fam.CONFIG_CLASS.__name__}, got {type(cfg).__name__}")
    return fam.build_model(cfg)

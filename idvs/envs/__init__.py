"""Gymnasium environments over the idvs world.

Importing this package registers ``idvs/Town-v0`` (``idvs.envs.town_env.TownEnv``)::

    import gymnasium
    import idvs.envs  # noqa: F401  (registers the id)

    env = gymnasium.make("idvs/Town-v0", suite="town_short", route=0, rig="tiny", seed=7)

``gymnasium.make("idvs.envs:idvs/Town-v0", ...)`` imports this package itself (gymnasium's
``module:id`` form). gymnasium 1.x has no plugin entry-point group, so there is no registration
without one of those two imports. Importing the package is cheap: ``TownEnv`` (and the simulator
behind it) loads on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium

if TYPE_CHECKING:
    from idvs.envs.town_env import TownEnv, TownEnvConfig

TOWN_ENV_ID = "idvs/Town-v0"
TOWN_ENTRY_POINT = "idvs.envs.town_env:TownEnv"

__all__ = ["TOWN_ENV_ID", "TOWN_ENTRY_POINT", "TownEnv", "TownEnvConfig", "register_envs"]


def register_envs() -> None:
    """Register ``idvs/Town-v0`` with gymnasium (a no-op when it is registered already)."""
    if TOWN_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=TOWN_ENV_ID, entry_point=TOWN_ENTRY_POINT)


def __getattr__(name: str) -> Any:
    if name in ("TownEnv", "TownEnvConfig"):
        from idvs.envs import town_env

        return getattr(town_env, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


register_envs()

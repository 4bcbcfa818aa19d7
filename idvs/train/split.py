"""Train / validation split on whole ROUTES (never a random frame split).

Consecutive frames of one route are nearly identical, so a frame split would validate on the training
data. Every episode of the manifest names its route (``episodes[id]["route"]["route_id"]``); all
episodes of a route (other lighting presets, traffic seeds) go to the same side.

Selection (``SplitConfig``): explicit ``val_routes`` ids (each must exist), else
``k = max(1, round(val_fraction * n_routes))`` routes (0 when the fraction is 0, at most n - 1): the k
smallest ``sha256(f"{seed}:{route_id}")``. The choice depends only on the route ids and the seed (not
on the manifest order or the collection order), and grows stably: a route added later does not move
the others unless it lands among the k smallest hashes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from idvs.configio import ConfigError
from idvs.train.config import SplitConfig


@dataclass(frozen=True)
class RouteSplit:
    """Which routes and episodes (manifest ids) went where; frame indices into the DrivingDataset."""

    train_routes: tuple[str, ...]
    val_routes: tuple[str, ...]
    train_episodes: tuple[str, ...]
    val_episodes: tuple[str, ...]
    train_indices: np.ndarray  # (N_train,) int64, dataset order
    val_indices: np.ndarray  # (N_val,) int64

    def to_dict(self) -> dict:
        """JSON-able record (summary.json, split.json): routes, episodes and frame counts."""
        return {"train_routes": list(self.train_routes), "val_routes": list(self.val_routes),
                "train_episodes": list(self.train_episodes), "val_episodes": list(self.val_episodes),
                "train_frames": int(len(self.train_indices)), "val_frames": int(len(self.val_indices))}


def episode_routes(manifest: dict, where: str = "manifest") -> dict[str, str]:
    """{episode id: route id} in manifest order; ConfigError when an episode names no route."""
    out = {}
    for ep_id, ep in manifest["episodes"].items():
        route = ep.get("route") if isinstance(ep, dict) else None
        rid = route.get("route_id") if isinstance(route, dict) else None
        if not isinstance(rid, str) or not rid:
            raise ConfigError(f"{where}: episode '{ep_id}' has no route.route_id (cannot split by route)")
        out[ep_id] = rid
    return out


def episode_frame_ranges(manifest: dict, starts: np.ndarray) -> dict[str, tuple[int, int]]:
    """{episode id: (first, end) dataset index}: the Dataset concatenates the episodes' shards in manifest
    order, so episode e owns shards [k_e, k_e + n_e) and frames [starts[k_e], starts[k_e + n_e])."""
    out, k = {}, 0
    for ep_id, ep in manifest["episodes"].items():
        n = len(ep["shards"])
        out[ep_id] = (int(starts[k]), int(starts[k + n]))
        k += n
    return out


def _route_key(seed: int, route_id: str) -> str:
    return hashlib.sha256(f"{seed}:{route_id}".encode()).hexdigest()


def select_val_routes(routes: list[str], cfg: SplitConfig, where: str = "split") -> list[str]:
    """The validation route ids (sorted) among the distinct `routes` (module docstring: the rule)."""
    routes = sorted(set(routes))
    if cfg.val_routes:
        unknown = sorted(set(cfg.val_routes) - set(routes))
        if unknown:
            raise ConfigError(f"{where}: val_routes {unknown} are not in the data; routes are {routes}")
        if len(cfg.val_routes) >= len(routes):
            raise ConfigError(f"{where}: val_routes holds every route of the data; nothing left to train on")
        return sorted(cfg.val_routes)
    if cfg.val_fraction <= 0.0 or len(routes) < 2:
        return []
    k = min(len(routes) - 1, max(1, round(cfg.val_fraction * len(routes))))
    return sorted(sorted(routes, key=lambda r: _route_key(cfg.seed, r))[:k])


def split_by_route(manifest: dict, starts: np.ndarray, cfg: SplitConfig, where: str = "manifest") -> RouteSplit:
    """The route split of a dataset (its manifest and `DrivingDataset.starts`)."""
    ep_route = episode_routes(manifest, where)
    val = set(select_val_routes(list(ep_route.values()), cfg, where))
    ranges = episode_frame_ranges(manifest, starts)
    tr_eps = [e for e, r in ep_route.items() if r not in val]
    va_eps = [e for e, r in ep_route.items() if r in val]

    def idx(eps: list[str]) -> np.ndarray:
        parts = [np.arange(*ranges[e], dtype=np.int64) for e in eps]
        return np.concatenate(parts) if parts else np.zeros(0, np.int64)

    return RouteSplit(tuple(sorted({ep_route[e] for e in tr_eps})), tuple(sorted(val)), tuple(tr_eps),
                      tuple(va_eps), idx(tr_eps), idx(va_eps))


def split_dataset(ds, cfg: SplitConfig) -> RouteSplit:
    """`split_by_route` of a ``DrivingDataset`` (its ``manifest``, ``starts`` and ``root``)."""
    return split_by_route(ds.manifest, ds.starts, cfg, where=str(ds.root))

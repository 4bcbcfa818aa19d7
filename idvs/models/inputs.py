"""Nominal model input shapes (from a sensor rig's shard schema) and random `Sample` batches of those shapes
for profiling, benchmarks and tests. The model itself accepts any spatial size.
"""

from __future__ import annotations

import numpy as np
import torch

from idvs.data.dataset import Sample
from idvs.data.density import objects_to_density
from idvs.data.labels import N_WAYPOINTS, WAYPOINT_DT
from idvs.data.shards import shard_schema
from idvs.models.heads import N_COMMANDS, N_LIGHT_CLASSES
from idvs.sensors.rig import RigConfig, load_rig
from idvs.sim.types import RoadOption

IMAGE_FIELDS = ("rgb_front", "rgb_left", "rgb_right", "rgb_focus", "dvs_front", "dvs_left", "dvs_right", "lidar")


def input_shapes(rig: str | RigConfig = "tiny") -> dict[str, tuple[int, int, int]]:
    """Sample field -> (C, H, W) of the image-like inputs that `rig` produces (DVS event frames at each
    sensor's resolution, as the dataset stores them; the model may map them to view squares itself)."""
    r = load_rig(rig) if isinstance(rig, str) else rig
    sch = shard_schema(r)
    out: dict[str, tuple[int, int, int]] = {}
    for v in ("front", "left", "right", "focus"):
        h, w, c = sch[f"rgb_{v}"].shape
        out[f"rgb_{v}"] = (c, h, w)
    for v in ("front", "left", "right"):
        out[f"dvs_{v}"] = tuple(sch[f"evframe_{v}"].shape)
    out["lidar"] = tuple(sch["lidar_bev"].shape)
    return out


def shapes_of(batch: Sample) -> dict[str, tuple[int, int, int]]:
    """The (C, H, W) of every image-like field of a collated batch."""
    return {k: tuple(getattr(batch, k).shape[1:]) for k in IMAGE_FIELDS}


def random_batch(shapes: dict[str, tuple[int, int, int]], batch_size: int, seed: int = 0,
                 n_objects: int = 4) -> Sample:
    """A collated `Sample` of random inputs with plausible labels (forward paths, one-hot lights, a density
    map with `n_objects` objects per frame)."""
    g = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    b = batch_size
    img = {}
    for k, shp in shapes.items():
        if k.startswith("rgb"):
            img[k] = torch.randn(b, *shp, generator=g)  # normalised RGB
        else:  # event counts / LiDAR histograms in [0, 1], mostly empty
            x = torch.rand(b, *shp, generator=g)
            img[k] = x * (torch.rand(b, *shp, generator=g) < 0.15)
    speed = torch.rand(b, generator=g) * 8.0
    t = torch.arange(1, N_WAYPOINTS + 1) * WAYPOINT_DT  # [s]
    curv = (torch.rand(b, 1, generator=g) - 0.5) * 0.04  # [1/m] path curvature in [-0.02, 0.02]
    wx = speed[:, None] * t + 1.0
    waypoints = torch.stack([wx, 0.5 * curv * wx ** 2], dim=-1)  # (B, L, 2) [m], y ~ kappa x^2 / 2
    light = torch.nn.functional.one_hot(torch.randint(0, N_LIGHT_CLASSES, (b,), generator=g), N_LIGHT_CLASSES)
    dens = []
    for _ in range(b):
        obj = np.stack([rng.uniform(0, 20, n_objects), rng.uniform(-10, 10, n_objects),
                        rng.uniform(-np.pi, np.pi, n_objects), rng.uniform(0.8, 5.0, n_objects),
                        rng.uniform(0.8, 2.2, n_objects), rng.uniform(0, 8, n_objects), np.ones(n_objects)], 1)
        dens.append(torch.from_numpy(objects_to_density(obj)))
    return Sample(
        **img, speed=speed, command=torch.randint(RoadOption.LEFT, RoadOption.LEFT + N_COMMANDS, (b,), generator=g),
        target_point=torch.stack([torch.rand(b, generator=g) * 40 + 4, (torch.rand(b, generator=g) - 0.5) * 20], 1),
        lighting=torch.zeros(b, dtype=torch.int64), noise_active=torch.zeros(b, dtype=torch.bool),
        waypoints=waypoints.float(), traffic_light=light.float(),
        stop_sign=(torch.rand(b, generator=g) < 0.3).float(), junction=(torch.rand(b, generator=g) < 0.5).float(),
        density=torch.stack(dens), index=torch.arange(b))

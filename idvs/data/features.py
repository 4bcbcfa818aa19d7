"""One preprocessing for training and driving: a step's raw sensor readings -> the arrays a model sees.

The collector (``idvs.eval.collect_runner``, storing frames) and a learned agent at run time (feeding its
model) both call `frame_features` on the Leaderboard-style ``input_data`` of the step, so a model never
sees at run time what it did not see in training:

- RGB: InterFuser's four views (``idvs.sensors.views.make_views``: front / left / right squares and the
  focus crop of the raw front camera), (S, S, 3) uint8;
- LiDAR: the BEV histogram (``idvs.sensors.lidar.bev_from_config``) as uint8 counts, (2, B, B)
  (count = rint(bev * bev_max_per_cell); the Dataset's Normalizer divides by bev_max_per_cell again);
- DVS: each camera's events over the event window (`EventWindow`), concatenated, and their (OFF, ON)
  polarity histogram capped at 255, (2, H, W) uint8 at sensor resolution.

The event window is the reads of the last ``event_window_steps`` control steps
(``configs/data/collect.yaml``, 2 steps = 0.1 s), a ring that the collector and an agent both push every
step, whatever the save rate, so an agent's event frames span the same time as the stored ones. At the
start of a route the ring holds fewer reads (the frame of step 0 has one).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from idvs.configio import require
from idvs.data.shards import EVENT_DTYPE, VIEWS, camera_roles
from idvs.sensors.event_frames import polarity_histogram
from idvs.sensors.lidar import bev_from_config
from idvs.sensors.rig import DVS, RGB, RigConfig
from idvs.sensors.views import make_views

RGB_VIEWS = ("front", "left", "right", "focus")  # InterFuser's image views (make_views)
EVENT_CAP = 255  # polarity histogram counts saturate here (uint8)


@dataclass(frozen=True)
class FrameFeatures:
    """What a model sees of one step (stored as is by the collector; normalised by the Dataset's Normalizer)."""

    rgb: dict[str, np.ndarray]  # RGB_VIEWS -> (S, S, 3) uint8
    lidar_bev: np.ndarray  # (2, B, B) uint8 counts, below / above split_z
    dvs: dict[str, np.ndarray]  # VIEWS -> (2, H, W) uint8 (OFF, ON) counts over the event window, <= 255
    events: dict[str, np.ndarray]  # VIEWS -> (N,) EVENT_DTYPE, the window's raw events in time order

    def arrays(self) -> dict[str, np.ndarray]:
        """The image-like arrays under their shard keys (``rgb_<view>``, ``evframe_<view>``, ``lidar_bev``): what
        the collector stores of them and what ``idvs.data.dataset.frame_sample`` reads."""
        out = {f"rgb_{v}": self.rgb[v] for v in RGB_VIEWS}
        out.update({f"evframe_{v}": self.dvs[v] for v in self.dvs})
        out["lidar_bev"] = self.lidar_bev
        return out


class EventWindow:
    """The DVS reads of the last `steps` control steps, per camera role (see the module docstring)."""

    def __init__(self, rig: RigConfig, steps: int) -> None:
        require(isinstance(steps, int) and steps >= 1, f"event window: steps must be an integer >= 1, got {steps!r}")
        self.ids = {role: s.id for role, s in camera_roles(rig, DVS).items()}
        self.steps = steps
        self._reads: dict[str, deque[np.ndarray]] = {r: deque(maxlen=steps) for r in self.ids}

    def push(self, input_data: dict[str, tuple[int, Any]]) -> None:
        """Add this step's reads (call once per control step, before `frame_features`)."""
        for role, sid in self.ids.items():
            if sid not in input_data:
                raise KeyError(f"event window: no reading of DVS sensor '{sid}' in input_data")
            self._reads[role].append(input_data[sid][1])

    def reads(self) -> dict[str, list[np.ndarray]]:
        return {r: list(q) for r, q in self._reads.items()}



def frame_features(input_data: dict[str, tuple[int, Any]], rig: RigConfig,
                   event_reads: dict[str, list[np.ndarray]]) -> FrameFeatures:
    """The model's view of one step: `input_data` as `SensorSuite.read` gives it (sensor id -> (frame,
    reading)), `event_reads` each DVS role's reads over the window (`EventWindow.reads`)."""
    rgb_ids = {role: s.id for role, s in camera_roles(rig, RGB).items()}
    fc = rig.views.focus_camera
    for sid in [*rgb_ids.values(), *([fc] if fc else []), "lidar"]:
        if sid not in input_data:
            raise KeyError(f"frame features: no reading of sensor '{sid}' in input_data (rig {rig.name})")
    v = rig.views
    views = make_views(input_data[rgb_ids["front"]][1], input_data[rgb_ids["left"]][1],
                       input_data[rgb_ids["right"]][1], v.front, v.side, v.focus_crop, v.focus,
                       input_data[fc][1] if fc else None)
    bev = bev_from_config(input_data["lidar"][1], rig.lidar)  # (2, B, B) in [0, 1] = count / max_per_cell
    lidar_bev = np.rint(bev * rig.lidar.bev_max_per_cell).astype(np.uint8)
    dvs, events = {}, {}
    for role, s in camera_roles(rig, DVS).items():
        reads = event_reads.get(role, [])
        ev = np.concatenate(reads).astype(EVENT_DTYPE, copy=False) if reads else np.zeros(0, EVENT_DTYPE)
        events[role] = ev
        dvs[role] = np.minimum(polarity_histogram(ev, s.height, s.width), EVENT_CAP).astype(np.uint8)
    require(set(dvs) == set(VIEWS), f"rig {rig.name}: DVS views {sorted(dvs)} != {list(VIEWS)}")
    return FrameFeatures({r: views[r] for r in RGB_VIEWS}, lidar_bev, dvs, events)

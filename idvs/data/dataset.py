"""The torch Dataset over collected shards: one item = one saved frame as a typed `Sample`.

    ds = DrivingDataset("data/train")                    # reads manifest.json, opens shards lazily
    dl = DataLoader(ds, batch_size=8, num_workers=2, collate_fn=collate, persistent_workers=True)
    for batch in dl: batch.rgb_front  # (B, 3, H, W) float32, normalised

Every shard is validated the first time a process opens it (size, sha256, keys, dtypes, shapes, frame
count; ``idvs.data.shards.open_shard``): a damaged shard raises ``ShardError`` naming the file, never a
substituted frame. Each ``.npy`` array is memory-mapped (``np.load(mmap_mode="r")``), so an item reads only
its own bytes (``compress: true`` shards are read whole).

Normalisation lives here and only here (``Normalizer``, constants in ``configs/data/collect.yaml``,
section ``dataset``); an agent feeding a model at run time uses the same ``Normalizer``:

    rgb    x = (rgb / 255 - mean) / std                      (3, H, W) per channel, ImageNet constants
    dvs    x = clip(count, 0, m) / m                         (2, H, W) (OFF, ON), m = event_clip
    lidar  x = count / max_per_cell                          (2, B, B) equals lidar.bev_from_config
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset
from tqdm import tqdm

from idvs.configio import CONFIG_DIR, ConfigError, load, require
from idvs.data import shards as sh
from idvs.data.density import DENSITY_CHANNELS, DENSITY_R
from idvs.data.labels import (
    JUNCTION_RANGE_M,
    LIGHT_RANGE_M,
    LIGHT_STATES,
    N_WAYPOINTS,
    derived_light_label,
)
from idvs.sensors.provenance import check_sensor_hash
from idvs.sensors.rig import RigConfig
from idvs.sim.config import DT

LIGHT_LABELS = ("line", "braking", "range")  # DrivingDataset(light_label=...): the traffic-light head's target


@dataclass(frozen=True)
class NormConfig:
    rgb_mean: tuple[float, float, float] = (0.485, 0.456, 0.406)  # ImageNet (timm backbones)
    rgb_std: tuple[float, float, float] = (0.229, 0.224, 0.225)
    event_clip: float = 4.0  # [events] per pixel and polarity

    def __post_init__(self) -> None:
        require(self.event_clip > 0 and all(s > 0 for s in self.rgb_std), "norm: need event_clip > 0 and rgb_std > 0")


def load_norm_config(path: str | Path | None = None) -> NormConfig:
    return load(NormConfig, path or CONFIG_DIR / "data" / "collect.yaml", section="dataset")


class Normalizer:
    """uint8 sensor arrays -> float32 model inputs (the module docstring gives the equations)."""

    def __init__(self, cfg: NormConfig, lidar_max_per_cell: int) -> None:
        self.cfg = cfg
        self.mean = torch.tensor(cfg.rgb_mean, dtype=torch.float32).view(3, 1, 1)
        self.std = torch.tensor(cfg.rgb_std, dtype=torch.float32).view(3, 1, 1)
        self.lidar_scale = 1.0 / lidar_max_per_cell

    def rgb(self, img: np.ndarray) -> torch.Tensor:
        """(H, W, 3) uint8 -> (3, H, W) float32."""
        x = torch.from_numpy(np.array(img)).permute(2, 0, 1).float().div_(255.0)
        return x.sub_(self.mean).div_(self.std)

    def rgb_inverse(self, x: torch.Tensor) -> np.ndarray:
        """(3, H, W) normalised -> (H, W, 3) uint8 (pictures)."""
        y = (x * self.std + self.mean).clamp(0, 1).mul(255).round().to(torch.uint8)
        return y.permute(1, 2, 0).numpy()

    def dvs(self, frame: np.ndarray) -> torch.Tensor:
        """(2, H, W) uint8 counts -> (2, H, W) float32 in [0, 1]."""
        m = self.cfg.event_clip
        return torch.from_numpy(np.array(frame)).float().clamp_(0, m).div_(m)

    def lidar(self, counts: np.ndarray) -> torch.Tensor:
        """(2, B, B) uint8 counts -> (2, B, B) float32 in [0, 1]."""
        return torch.from_numpy(np.array(counts)).float().mul_(self.lidar_scale)


@dataclass
class Sample:
    """One frame (or a batch after `collate`: every tensor gains a leading B). Ego frame, SI units."""

    rgb_front: torch.Tensor  # (3, Hf, Hf) float32 normalised
    rgb_left: torch.Tensor  # (3, S, S)
    rgb_right: torch.Tensor  # (3, S, S)
    rgb_focus: torch.Tensor  # (3, Fo, Fo)
    dvs_front: torch.Tensor  # (2, H, W) float32 (OFF, ON) in [0, 1], sensor resolution
    dvs_left: torch.Tensor  # (2, Hs, Ws)
    dvs_right: torch.Tensor  # (2, Hs, Ws)
    lidar: torch.Tensor  # (2, B, B) float32 in [0, 1], below / above split_z
    speed: torch.Tensor  # () float32 [m/s]
    command: torch.Tensor  # () int64 RoadOption
    target_point: torch.Tensor  # (2,) float32 [m] ego frame
    lighting: torch.Tensor  # () int64 index into shards.LIGHTING_NAMES
    noise_active: torch.Tensor  # () bool: the executed steer was disturbed (labels are clean)
    waypoints: torch.Tensor  # (10, 2) float32 [m] ego frame
    traffic_light: torch.Tensor  # (4,) float32 one-hot red, yellow, green, none
    stop_sign: torch.Tensor  # () float32
    junction: torch.Tensor  # () float32
    density: torch.Tensor  # (20, 20, 7) float32 (idvs.data.density layout)
    index: torch.Tensor  # () int64 dataset index
    events: dict[str, torch.Tensor] | None = None  # view -> (N, 4) int64 x, y, t [us], p (with_events)
    time_us: torch.Tensor | None = None  # () int64 [us] the frame's sensor time on the control-step grid (the
    # end of its event window), when the frame has a time ("t")
    dvs_bins: dict[str, torch.Tensor] | None = None  # view -> (T, 2, H, W) float32 events binned in time (set by
    # an event-based model's prepare_batch, e.g. idvs_snn's discretizer; augmented like the event frames)

    def to(self, device: torch.device | str) -> Sample:
        def move(v: Any) -> Any:
            if isinstance(v, torch.Tensor):
                return v.to(device, non_blocking=True)
            if isinstance(v, dict):
                return {k: move(x) for k, x in v.items()}
            if isinstance(v, list):
                return [move(x) for x in v]
            return v

        return Sample(**{f.name: move(getattr(self, f.name)) for f in fields(self)})


_OPTIONAL_FIELDS = ("events", "time_us", "dvs_bins")
_TENSOR_FIELDS = [f.name for f in fields(Sample) if f.name not in _OPTIONAL_FIELDS]


def collate(items: list[Sample]) -> Sample:
    """Stack every tensor field; events (variable length) become per-view lists of (N_i, 4) tensors; the
    optional `time_us` / `dvs_bins` are stacked when every item has them."""
    kw = {k: torch.stack([getattr(s, k) for s in items]) for k in _TENSOR_FIELDS}
    ev = None
    if items[0].events is not None:
        ev = {v: [s.events[v] for s in items] for v in items[0].events}
    t = torch.stack([s.time_us for s in items]) if all(s.time_us is not None for s in items) else None
    bins = None
    if all(s.dvs_bins is not None for s in items):
        bins = {v: torch.stack([s.dvs_bins[v] for s in items]) for v in items[0].dvs_bins}
    return Sample(**kw, events=ev, time_us=t, dvs_bins=bins)


def frame_time_us(t_s: float) -> int:
    """A frame's time [s] (float32 in the shards) -> [us] on the control-step grid: the sensors stamp a step
    ``round(t * 1e6)`` with t a multiple of DT, which float32 seconds no longer resolve to the microsecond."""
    step_us = round(DT * 1e6)
    return round(float(t_s) / DT) * step_us


def events_tensor(ev: np.ndarray) -> torch.Tensor:
    """(N,) EVENT_DTYPE -> (N, 4) int64 x, y, t [us], p."""
    out = np.empty((len(ev), 4), np.int64)
    out[:, 0], out[:, 1], out[:, 2], out[:, 3] = ev["x"], ev["y"], ev["t"], ev["p"]
    return torch.from_numpy(out)


class DrivingDataset(Dataset):
    """Frames of every shard the manifest of `root` lists, in manifest order."""

    def __init__(self, root: str | Path, verify: bool = True, with_events: bool = False,
                 norm: NormConfig | None = None, max_open: int = 256, rig: str | RigConfig | None = None,
                 check_sensors: bool = True, light_label: str = "line", light_brake_decel: float = 2.5,
                 light_range_m: float = JUNCTION_RANGE_M) -> None:
        """`rig`: the rig the data must match (default: the manifest's rig name, resolved with today's
        configs); a dataset whose recorded sensor hash differs is refused unless `check_sensors` is False.
        `light_label`: the traffic-light target, "line" (the stored 6 m label, the oracle's), "braking"
        (idvs.data.labels.braking_light_label at `light_brake_decel` m/s^2) or "range" (range_light_label within
        `light_range_m`), both from the stored light_ahead / light_dist: datasets collected before those keys
        existed are refused for them."""
        self.root = Path(root)
        self.manifest = sh.read_manifest(self.root)
        if check_sensors:
            check_sensor_hash(self.manifest.get("sensor_hash"), rig or self.manifest["rig"]["name"],
                              str(self.root / sh.MANIFEST))
        self.schema = sh.manifest_schema(self.manifest)
        self.shards = sh.manifest_shards(self.manifest)
        self.verify, self.with_events = verify, with_events
        if light_label not in LIGHT_LABELS:
            raise ConfigError(f"light_label must be one of {LIGHT_LABELS}, got {light_label!r}")
        missing = [k for k in ("light_ahead", "light_dist") if k not in self.schema]
        if light_label != "line" and missing:
            raise ConfigError(f"{self.root}: light_label {light_label!r} needs the stored {missing}; this dataset "
                              "predates them (collect it again)")
        require(light_brake_decel > 0.0, f"light_brake_decel must be > 0, got {light_brake_decel}")
        require(light_range_m >= LIGHT_RANGE_M, f"light_range_m must be >= {LIGHT_RANGE_M} m (the line label's zone), "
                                                f"got {light_range_m}")
        self.light_label, self.light_brake_decel = light_label, float(light_brake_decel)
        self.light_range_m = float(light_range_m)
        self.norm = Normalizer(norm or load_norm_config(), int(self.manifest["rig"]["lidar"]["bev_max_per_cell"]))
        self.starts = np.concatenate([[0], np.cumsum([s.frames for s in self.shards])]).astype(np.int64)
        self.max_open = max_open  # LRU of open shards (memory-mapped: cheap; deflated shards sit in RAM)
        self._open: OrderedDict[int, dict[str, np.ndarray]] = OrderedDict()
        # shards whose sha256 passed (in this process, or before it was pickled into a loader worker): a
        # shard evicted from the LRU and opened again is checked for sizes and shapes, not hashed again
        self._verified: set[int] = set()

    def __len__(self) -> int:
        return int(self.starts[-1])

    def __getstate__(self) -> dict:  # workers re-open shards themselves (never copy memmaps), keep `_verified`
        return {**self.__dict__, "_open": OrderedDict()}

    def locate(self, index: int) -> tuple[int, int]:
        """Dataset index -> (shard number, frame within the shard)."""
        if not 0 <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} frames in {self.root}")
        k = int(np.searchsorted(self.starts, index, side="right") - 1)
        return k, int(index - self.starts[k])

    def shard(self, k: int) -> dict[str, np.ndarray]:
        if k in self._open:
            self._open.move_to_end(k)
            return self._open[k]
        s = self.shards[k]
        verify = self.verify and k not in self._verified
        self._open[k] = sh.open_shard(self.root / s.file, self.schema, s, verify=verify)
        self._verified.add(k)
        while len(self._open) > self.max_open:
            self._open.popitem(last=False)
        return self._open[k]

    def verify_all(self, progress: bool = False) -> None:
        """Open (and, with `verify`, hash) every shard now, so that loader workers made afterwards start with
        every shard checked instead of hashing each one on first touch (~0.1 s per 50 MB shard)."""
        for k in tqdm(range(len(self.shards)), desc="verify shards", unit="shard", disable=not progress):
            self.shard(k)

    def raw(self, index: int) -> dict[str, np.ndarray]:
        """The stored arrays of one frame (uint8 images, counts, events), unnormalised (pictures, debugging)."""
        k, j = self.locate(index)
        a = self.shard(k)
        out = {}
        for key, spec in self.schema.items():
            if spec.kind == "frame":
                out[key] = np.asarray(a[key][j])
            elif spec.kind == "events":
                off = a[f"{key}_offsets"]
                out[key] = np.asarray(a[key][off[j]:off[j + 1]])
        out["episode"] = np.array(self.shards[k].file)
        return out

    def __getitem__(self, index: int) -> Sample:
        k, j = self.locate(int(index))
        a = self.shard(k)
        events = None
        if self.with_events:
            events = {}
            for v in sh.VIEWS:
                off = a[f"events_{v}_offsets"]
                events[v] = events_tensor(a[f"events_{v}"][off[j]:off[j + 1]])
        sample = frame_sample(_FrameView(a, j), self.norm, index=int(index), events=events)
        if self.light_label != "line":
            sample.traffic_light = torch.from_numpy(derived_light_label(
                self.light_label, a["light_ahead"][j], a["light_dist"][j], a["speed"][j], self.light_brake_decel,
                self.light_range_m))
        return sample


class _FrameView(Mapping):
    """Frame `j` of a shard's arrays, read lazily key by key (a memory-mapped item reads only its bytes)."""

    def __init__(self, arrays: dict[str, np.ndarray], j: int) -> None:
        self.arrays, self.j = arrays, j

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key][self.j]

    def __iter__(self) -> Iterator[str]:
        return iter(self.arrays)

    def __len__(self) -> int:
        return len(self.arrays)


# label fields a frame may lack (a driving agent has no labels): zeros of the Sample's shape
_NO_LABEL = {"lighting": (), "noise_active": (), "waypoints": (N_WAYPOINTS, 2), "traffic_light": (len(LIGHT_STATES),),
             "stop_sign": (), "junction": (), "density": (DENSITY_R, DENSITY_R, DENSITY_CHANNELS)}


def frame_sample(a: Mapping[str, Any], norm: Normalizer, index: int = 0,
                 events: dict[str, torch.Tensor] | None = None) -> Sample:
    """One frame's arrays under their shard keys (``rgb_<view>``, ``evframe_<view>``, ``lidar_bev``, ``speed``,
    ``command``, ``target_point`` and, for training, the labels) -> the model's `Sample`. The Dataset and a
    driving agent (``FrameFeatures.arrays()`` plus its measurements) both build samples here, so both apply
    the same normalisation; absent labels are zeros."""

    def f32(key: str) -> torch.Tensor:
        if key not in a:
            return torch.zeros(_NO_LABEL[key], dtype=torch.float32)
        return torch.from_numpy(np.array(a[key], dtype=np.float32))

    def i64(key: str) -> torch.Tensor:
        return torch.tensor(int(a[key]) if key in a else 0, dtype=torch.int64)

    return Sample(
        rgb_front=norm.rgb(a["rgb_front"]), rgb_left=norm.rgb(a["rgb_left"]), rgb_right=norm.rgb(a["rgb_right"]),
        rgb_focus=norm.rgb(a["rgb_focus"]), dvs_front=norm.dvs(a["evframe_front"]),
        dvs_left=norm.dvs(a["evframe_left"]), dvs_right=norm.dvs(a["evframe_right"]),
        lidar=norm.lidar(a["lidar_bev"]), speed=f32("speed"), command=i64("command"),
        target_point=f32("target_point"), lighting=i64("lighting"),
        noise_active=torch.tensor(bool(a["noise_active"]) if "noise_active" in a else False),
        waypoints=f32("waypoints"), traffic_light=f32("traffic_light"), stop_sign=f32("stop_sign"),
        junction=f32("junction"), density=f32("density"), index=torch.tensor(index, dtype=torch.int64),
        events=events, time_us=torch.tensor(frame_time_us(a["t"]), dtype=torch.int64) if "t" in a else None)

"""Dataset shards and the manifest: atomic writes, validation that names the file and what is wrong.

Layout of a dataset directory::

    DIR/manifest.json                          schema version, rig, config, episodes -> shards (frames, bytes, sha256)
    DIR/<episode>.p000.npz                     one shard per route episode (split into parts of <= frames_per_part)

A shard is a zip archive in numpy's ``.npz`` layout: ``header.json`` (schema version, episode, frames) and
one ``<key>.npy`` member per array. Members are stored uncompressed by default so that ``open_shard``
memory-maps every array in place (random frame access without reading the file); ``compress: true`` in
``configs/data/collect.yaml`` deflates them (smaller, then each array is read whole on open).
Per-frame arrays have the frame count F as their leading dimension; the variable-length raw events of each
DVS camera are one ``events_<view>`` array of ``EVENT_DTYPE`` plus ``events_<view>_offsets`` (F + 1,) int64,
frame i owning ``events[offsets[i]:offsets[i + 1]]``. ``shard_schema(rig)`` lists every key, its per-frame
shape and dtype.

Writes are atomic: a temporary file in the same directory, fsync, ``os.replace``, fsync of the directory;
the manifest is rewritten the same way after each finished episode, so a killed run leaves at most an
unlisted temporary file (removed on resume), never a half shard that the manifest points at.
Validation (``open_shard``, ``check_dataset``) raises ``ShardError`` naming the file and the problem:
size or sha256 mismatch, unreadable archive, missing / unexpected key, wrong dtype or shape, wrong frame
count, inconsistent event offsets.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from idvs.data.density import DENSITY_CHANNELS, DENSITY_R
from idvs.data.labels import N_WAYPOINTS
from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.rig import DVS, RGB, RigConfig

SCHEMA_VERSION = 1
FORMAT = "idvs-shard-npz"
MANIFEST = "manifest.json"
SHARD_SUFFIX = ".npz"
HEADER_MEMBER = "header.json"
TMP_PREFIX = ".tmp-"
VIEWS = ("front", "left", "right")  # camera roles, from the sensor yaw (0, > 0, < 0)
LIGHTING_NAMES = ("noon", "dusk", "night", "glare", "tunnel")  # `lighting` measurement index
_ZIP_LOCAL_HEADER = struct.Struct("<4s5H3L2H")  # PKZIP local file header (30 bytes)


class ShardError(ValueError):
    """A shard or the manifest is damaged or does not match the schema. The message names the file."""


@dataclass(frozen=True)
class ArraySpec:
    """One shard key: per-frame shape (without F) and dtype; `kind` frame | events | offsets."""

    shape: tuple[int, ...]
    dtype: str
    kind: str = "frame"

    def to_dict(self) -> dict:
        return {"shape": list(self.shape), "dtype": self.dtype, "kind": self.kind}


@dataclass(frozen=True)
class ShardInfo:
    """A written shard as the manifest lists it."""

    file: str  # name inside the dataset directory
    frames: int
    bytes: int
    sha256: str

    def to_dict(self) -> dict:
        return {"file": self.file, "frames": self.frames, "bytes": self.bytes, "sha256": self.sha256}


# ------------------------------------------------------------------------------------------- schema
def camera_roles(rig: RigConfig, sensor_type: str) -> dict[str, Any]:
    """{"front" | "left" | "right": SensorSpec} of the rig's cameras of `sensor_type`, by yaw sign."""
    out: dict[str, Any] = {}
    for s in rig.sensors:
        if s.type != sensor_type:
            continue
        role = "front" if abs(s.yaw) < 1e-6 else ("left" if s.yaw > 0 else "right")
        if role in out:
            raise ShardError(f"rig {rig.name}: two {sensor_type} cameras face {role} ({out[role].id}, {s.id})")
        out[role] = s
    missing = [r for r in VIEWS if r not in out]
    if missing:
        raise ShardError(f"rig {rig.name}: no {sensor_type} camera for view(s) {missing}")
    return out


def shard_schema(rig: RigConfig) -> dict[str, ArraySpec]:
    """Every key of a shard collected with `rig`, its per-frame shape and dtype."""
    v, b = rig.views, rig.lidar.bev_size
    dvs = camera_roles(rig, DVS)
    camera_roles(rig, RGB)  # the rig must have the three RGB views
    sch: dict[str, ArraySpec] = {
        "rgb_front": ArraySpec((v.front, v.front, 3), "uint8"),  # (F, H, W, 3) RGB
        "rgb_left": ArraySpec((v.side, v.side, 3), "uint8"),
        "rgb_right": ArraySpec((v.side, v.side, 3), "uint8"),
        "rgb_focus": ArraySpec((v.focus, v.focus, 3), "uint8"),
        "lidar_bev": ArraySpec((2, b, b), "uint8"),  # (F, 2, B, B) points per cell, clipped at max_per_cell
    }
    for role, s in dvs.items():  # (F, 2, H, W) (OFF, ON) counts of the window, saturated at 255
        sch[f"evframe_{role}"] = ArraySpec((2, s.height, s.width), "uint8")
        sch[f"events_{role}"] = ArraySpec((), "EVENT_DTYPE", "events")  # (E,) x, y, t [us], p
        sch[f"events_{role}_offsets"] = ArraySpec((), "int64", "offsets")
    sch.update({
        # measurements
        "speed": ArraySpec((), "float32"),  # [m/s] speedometer
        "command": ArraySpec((), "int8"),  # RoadOption of the route planner's target
        "target_point": ArraySpec((2,), "float32"),  # [m] ego frame (from GNSS + compass)
        "gps": ArraySpec((2,), "float64"),  # [m] world x, y (GNSS)
        "compass": ArraySpec((), "float32"),  # [rad] world yaw (IMU compass)
        "lighting": ArraySpec((), "int8"),  # index into LIGHTING_NAMES
        "t": ArraySpec((), "float32"),  # [s] simulation time
        "step": ArraySpec((), "int32"),  # world step of the frame
        "control_expert": ArraySpec((3,), "float32"),  # steer, throttle, brake the expert commanded
        "control_executed": ArraySpec((3,), "float32"),  # ... and what was applied (noise injected)
        "noise_active": ArraySpec((), "bool"),
        # labels (idvs.data.labels.Labels, clean expert labels)
        "waypoints": ArraySpec((N_WAYPOINTS, 2), "float32"),  # [m] ego frame
        "traffic_light": ArraySpec((4,), "float32"),  # one-hot red, yellow, green, none
        "stop_sign": ArraySpec((), "float32"),
        "junction": ArraySpec((), "float32"),
        "density": ArraySpec((DENSITY_R, DENSITY_R, DENSITY_CHANNELS), "float32"),
    })
    return sch


def _dtype_of(spec: ArraySpec) -> np.dtype:
    return EVENT_DTYPE if spec.kind == "events" else np.dtype(spec.dtype)


# ------------------------------------------------------------------------------------------- writing
def fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sha256_file(path: Path, chunk: int = 1 << 22) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{TMP_PREFIX}{os.getpid()}-{path.name}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def write_shard(path: Path, arrays: dict[str, np.ndarray], header: dict, compress: bool = False) -> ShardInfo:
    """Write `arrays` + `header` atomically to `path`; returns its manifest entry (frames = header['frames'])."""
    tmp = path.with_name(f"{TMP_PREFIX}{os.getpid()}-{path.name}")
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    try:
        with open(tmp, "wb") as raw:
            with zipfile.ZipFile(raw, "w", compression=method, compresslevel=1 if compress else None) as zf:
                zf.writestr(HEADER_MEMBER, json.dumps({**header, "schema_version": SCHEMA_VERSION}))
                for key, arr in arrays.items():
                    with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
                        np.lib.format.write_array(f, np.ascontiguousarray(arr), allow_pickle=False)
            raw.flush()
            os.fsync(raw.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    fsync_dir(path.parent)
    return ShardInfo(path.name, int(header["frames"]), path.stat().st_size, sha256_file(path))


def write_manifest(root: Path, manifest: dict) -> None:
    atomic_write_bytes(root / MANIFEST, json.dumps(manifest, indent=1).encode())


def remove_temporaries(root: Path) -> list[Path]:
    """Delete the temporary files a killed run left behind (they were never listed)."""
    gone = []
    for p in root.glob(f"{TMP_PREFIX}*"):
        p.unlink(missing_ok=True)
        gone.append(p)
    return gone


# ------------------------------------------------------------------------------------------- reading
def read_manifest(root: Path) -> dict:
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ShardError(f"{path}: no manifest (not a dataset directory, or collection never finished a route)")
    try:
        m = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ShardError(f"{path}: manifest is not valid JSON ({e})") from None
    for k in ("schema_version", "rig", "episodes", "keys"):
        if k not in m:
            raise ShardError(f"{path}: manifest lacks '{k}'")
    if m["schema_version"] != SCHEMA_VERSION:
        raise ShardError(f"{path}: schema_version {m['schema_version']}, this code reads {SCHEMA_VERSION}")
    return m


def manifest_schema(manifest: dict) -> dict[str, ArraySpec]:
    return {k: ArraySpec(tuple(v["shape"]), v["dtype"], v["kind"]) for k, v in manifest["keys"].items()}


def manifest_shards(manifest: dict) -> list[ShardInfo]:
    """Every shard of the manifest, in episode order."""
    return [ShardInfo(**s) for ep in manifest["episodes"].values() for s in ep["shards"]]


def _member_array(f, zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path, mmap: bool) -> np.ndarray:
    if info.compress_type != zipfile.ZIP_STORED or not mmap:
        with zf.open(info) as m:
            return np.lib.format.read_array(m, allow_pickle=False)
    f.seek(info.header_offset)
    sig, *_, n_name, n_extra = _ZIP_LOCAL_HEADER.unpack(f.read(_ZIP_LOCAL_HEADER.size))
    if sig != b"PK\x03\x04":
        raise ShardError(f"{path}: member {info.filename}: bad local header")
    f.seek(info.header_offset + _ZIP_LOCAL_HEADER.size + n_name + n_extra)
    version = np.lib.format.read_magic(f)
    if version not in ((1, 0), (2, 0)):
        with zf.open(info) as m:
            return np.lib.format.read_array(m, allow_pickle=False)
    read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    shape, fortran, dtype = read_header(f)
    offset = f.tell()
    n_bytes = int(np.prod(shape)) * dtype.itemsize
    if offset + n_bytes > path.stat().st_size:
        raise ShardError(f"{path}: member {info.filename} is truncated")
    if n_bytes == 0:
        return np.zeros(shape, dtype)
    return np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=shape, order="F" if fortran else "C")


def open_shard(path: Path, schema: dict[str, ArraySpec], expected: ShardInfo | None = None, verify: bool = True,
               mmap: bool = True) -> dict[str, np.ndarray]:
    """Validate and open one shard -> {key: (F, ...) array}; any problem raises ShardError naming `path`.

    `expected` (the manifest entry) adds the size, sha256 (when `verify`) and frame-count checks.
    """
    path = Path(path)
    if not path.is_file():
        raise ShardError(f"{path}: shard file missing")
    if expected is not None:
        size = path.stat().st_size
        if size != expected.bytes:
            raise ShardError(f"{path}: size {size} B, manifest says {expected.bytes} B (truncated or replaced)")
        if verify and (digest := sha256_file(path)) != expected.sha256:
            raise ShardError(f"{path}: sha256 {digest[:12]}.. does not match the manifest's {expected.sha256[:12]}..")
    try:
        with open(path, "rb") as f, zipfile.ZipFile(f) as zf:
            infos = {i.filename: i for i in zf.infolist()}
            if HEADER_MEMBER not in infos:
                raise ShardError(f"{path}: missing {HEADER_MEMBER}")
            header = json.loads(zf.read(HEADER_MEMBER))
            arrays = {n[:-4]: _member_array(f, zf, i, path, mmap) for n, i in infos.items() if n.endswith(".npy")}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, struct.error) as e:
        if isinstance(e, ShardError):
            raise
        raise ShardError(f"{path}: unreadable shard ({type(e).__name__}: {e})") from None
    frames = int(header.get("frames", -1))
    if expected is not None and frames != expected.frames:
        raise ShardError(f"{path}: header says {frames} frames, manifest says {expected.frames}")
    validate_arrays(arrays, schema, frames, str(path))
    return arrays


def validate_arrays(arrays: dict[str, np.ndarray], schema: dict[str, ArraySpec], frames: int, where: str) -> None:
    """Keys, dtypes, shapes, frame count and event offsets against the schema; raises ShardError."""
    missing = sorted(set(schema) - set(arrays))
    if missing:
        raise ShardError(f"{where}: missing key(s) {missing}")
    extra = sorted(set(arrays) - set(schema))
    if extra:
        raise ShardError(f"{where}: unexpected key(s) {extra}")
    for key, spec in schema.items():
        a = arrays[key]
        want = _dtype_of(spec)
        if a.dtype != want:
            raise ShardError(f"{where}: key '{key}' has dtype {a.dtype}, expected {want}")
        if spec.kind == "frame" and a.shape != (frames, *spec.shape):
            raise ShardError(f"{where}: key '{key}' has shape {a.shape}, expected {(frames, *spec.shape)}")
        if spec.kind == "events" and a.ndim != 1:
            raise ShardError(f"{where}: key '{key}' must be 1-D events, got shape {a.shape}")
        if spec.kind == "offsets":
            ev = arrays.get(key[: -len("_offsets")])
            if a.shape != (frames + 1,):
                raise ShardError(f"{where}: key '{key}' has shape {a.shape}, expected {(frames + 1,)}")
            if a[0] != 0 or (ev is not None and a[-1] != len(ev)) or np.any(np.diff(a) < 0):
                raise ShardError(f"{where}: key '{key}' offsets are inconsistent with {len(ev)} events")


def check_dataset(root: Path, verify: bool = True) -> tuple[int, list[str]]:
    """Validate every shard the manifest lists -> (frames checked, ['<file>: <problem>', ...])."""
    root = Path(root)
    try:
        m = read_manifest(root)
    except ShardError as e:
        return 0, [str(e)]
    schema = manifest_schema(m)
    problems, frames = [], 0
    for s in manifest_shards(m):
        try:
            open_shard(root / s.file, schema, s, verify=verify)
            frames += s.frames
        except ShardError as e:
            problems.append(str(e))
    return frames, problems

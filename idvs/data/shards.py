"""Dataset shards and the manifest: atomic writes, validation that names the file and what is wrong.

Layout of a dataset directory::

    DIR/manifest.json                      format + version, rig, config, episodes -> shards (frames, members)
    DIR/<episode>.p000.shard/              one shard per route episode (split into parts of <= frames_per_part)
        header.json                        format version, episode, part, frames, rig
        <key>.npy                          one standard numpy ``.npy`` file per array
    DIR/logs/<episode>.log                 a collection worker's output; a failed episode's traceback
    DIR/collect_config.yaml                the resolved collection config
    DIR/frozen/{expert,driver,world}.yaml  the agent / world configs its episodes read, resolved at its start

A shard is a directory of ``.npy`` files (``FORMAT``, ``SCHEMA_VERSION``): ``open_shard`` opens each
with ``np.load(path, mmap_mode="r")``, so random frame access reads only the bytes it touches. With
``compress: true`` in ``configs/data/collect.yaml`` each array is instead a one-array deflated
``<key>.npz`` (``np.savez_compressed``; smaller, then read whole on open).
Per-frame arrays have the frame count F as their leading dimension; the variable-length raw events of each
DVS camera are one ``events_<view>`` array of ``EVENT_DTYPE`` plus ``events_<view>_offsets`` (F + 1,) int64,
frame i owning ``events[offsets[i]:offsets[i + 1]]``. ``shard_schema(rig)`` lists every key, its per-frame
shape and dtype.

The manifest lists, per shard, every member file with its size and sha256 (``ShardInfo.members``) and a
digest of the whole part (``ShardInfo.sha256``: sha256 of the sorted "name size sha256" lines).
Writes are atomic (``idvs.fsio``): a shard is written into a temporary directory beside its final
name, every file fsync-ed, then renamed into place; the manifest is rewritten atomically after each
finished episode, so a killed run leaves at most an unlisted temporary (removed on resume), never a
half shard that the manifest points at. A manifest of another format or version is refused with the
command that regenerates the dataset.
Validation (``open_shard``, ``check_dataset``) raises ``ShardError`` naming the file and the problem:
missing / unexpected member file, size or sha256 mismatch (truncated, corrupted), unreadable ``.npy``,
missing / unexpected key, wrong dtype or shape, wrong frame count, inconsistent event offsets.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from idvs import fsio
from idvs.data.density import DENSITY_CHANNELS, DENSITY_R
from idvs.data.labels import N_WAYPOINTS
from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.rig import DVS, RGB, RigConfig

SCHEMA_VERSION = 2  # 1: one zip (.npz) file per shard, read by hand-parsed zip headers
FORMAT = "idvs-shard-npy-dir"
MANIFEST = "manifest.json"
SHARD_SUFFIX = ".shard"  # a shard part is a directory <episode>.p<NNN>.shard
HEADER_MEMBER = "header.json"
ARRAY_SUFFIX = ".npy"  # one memory-mappable array per file
DEFLATED_SUFFIX = ".npz"  # compress: one deflated array per file (member NPZ_ARRAY)
NPZ_ARRAY = "array"
TMP_PREFIX = fsio.TMP_PREFIX
VIEWS = ("front", "left", "right")  # camera roles, from the sensor yaw (0, > 0, < 0)
LIGHTING_NAMES = ("noon", "dusk", "night", "glare", "tunnel")  # `lighting` measurement index


class ShardError(ValueError):
    """A shard or the manifest is damaged or does not match the schema. The message names the file;
    `problems` lists one '<file>: <problem>' per damaged file (several members of one shard can be)."""

    def __init__(self, message: str, problems: list[str] | None = None) -> None:
        super().__init__(message)
        self.problems = list(problems) if problems else [message]


@dataclass(frozen=True)
class ArraySpec:
    """One shard key: per-frame shape (without F) and dtype; `kind` frame | events | offsets."""

    shape: tuple[int, ...]
    dtype: str
    kind: str = "frame"

    def to_dict(self) -> dict:
        return {"shape": list(self.shape), "dtype": self.dtype, "kind": self.kind}


@dataclass(frozen=True)
class MemberInfo:
    """One file of a shard directory: size [B] and sha256 (hex)."""

    bytes: int
    sha256: str

    def to_dict(self) -> dict:
        return {"bytes": self.bytes, "sha256": self.sha256}


@dataclass(frozen=True)
class ShardInfo:
    """A written shard as the manifest lists it."""

    file: str  # directory name inside the dataset directory
    frames: int
    bytes: int  # [B] sum over the member files
    sha256: str  # part digest: sha256 of the sorted "name size sha256" lines of the members
    members: dict[str, MemberInfo] = field(default_factory=dict)  # file name in the shard -> size, sha256

    def to_dict(self) -> dict:
        return {"file": self.file, "frames": self.frames, "bytes": self.bytes, "sha256": self.sha256,
                "members": {n: m.to_dict() for n, m in self.members.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> ShardInfo:
        return cls(d["file"], int(d["frames"]), int(d["bytes"]), d["sha256"],
                   {n: MemberInfo(int(m["bytes"]), m["sha256"]) for n, m in d.get("members", {}).items()})


# ------------------------------------------------------------------------------------------- schema
def camera_roles(rig: RigConfig, sensor_type: str) -> dict[str, Any]:
    """{"front" | "left" | "right": SensorSpec} of the rig's cameras of `sensor_type`, by yaw sign (the
    focus camera, ``rig.views.focus_camera``, is not one of them: ``focus_camera``)."""
    out: dict[str, Any] = {}
    for s in rig.sensors:
        if s.type != sensor_type or s.id == rig.views.focus_camera:
            continue
        role = "front" if abs(s.yaw) < 1e-6 else ("left" if s.yaw > 0 else "right")
        if role in out:
            raise ShardError(f"rig {rig.name}: two {sensor_type} cameras face {role} ({out[role].id}, {s.id})")
        out[role] = s
    missing = [r for r in VIEWS if r not in out]
    if missing:
        raise ShardError(f"rig {rig.name}: no {sensor_type} camera for view(s) {missing}")
    return out


def focus_camera(rig: RigConfig) -> Any:
    """The SensorSpec of the rig's focus camera, or None when the focus view is a crop of the front."""
    return next((s for s in rig.sensors if s.id == rig.views.focus_camera), None) if rig.views.focus_camera else None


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
        # the next signal on the route at any distance (idvs.data.labels: light_ahead, light_dist_m)
        "light_ahead": ArraySpec((), "int8"),  # RED / YELLOW / GREEN, 3 = none
        "light_dist": ArraySpec((), "float32"),  # [m] ego centre to its stop line (inf: none)
    })
    return sch


def _dtype_of(spec: ArraySpec) -> np.dtype:
    return EVENT_DTYPE if spec.kind == "events" else np.dtype(spec.dtype)


# ------------------------------------------------------------------------------------------- writing
def sha256_file(path: Path, chunk: int = 1 << 22) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def part_digest(members: dict[str, MemberInfo]) -> str:
    """The digest of a whole shard part from its members' sizes and sha256s."""
    lines = "".join(f"{n} {m.bytes} {m.sha256}\n" for n, m in sorted(members.items()))
    return hashlib.sha256(lines.encode()).hexdigest()


def write_shard(path: Path, arrays: dict[str, np.ndarray], header: dict, compress: bool = False) -> ShardInfo:
    """Write `arrays` + `header` atomically as the shard directory `path`; returns its manifest entry
    (frames = header['frames']). An existing shard at `path` is replaced; on error it stays as it was."""
    path = Path(path)
    with fsio.atomic_directory(path) as tmp:
        with fsio.synced_file(tmp / HEADER_MEMBER) as f:
            f.write(json.dumps({**header, "format": FORMAT, "schema_version": SCHEMA_VERSION}).encode())
        for key, arr in arrays.items():
            arr = np.ascontiguousarray(arr)
            if compress:
                with fsio.synced_file(tmp / f"{key}{DEFLATED_SUFFIX}") as f:
                    np.savez_compressed(f, allow_pickle=False, **{NPZ_ARRAY: arr})
            else:
                with fsio.synced_file(tmp / f"{key}{ARRAY_SUFFIX}") as f:
                    np.lib.format.write_array(f, arr, allow_pickle=False)
        members = {p.name: MemberInfo(p.stat().st_size, sha256_file(p)) for p in sorted(tmp.iterdir())}
    return ShardInfo(path.name, int(header["frames"]), sum(m.bytes for m in members.values()),
                     part_digest(members), members)


def write_manifest(root: Path, manifest: dict) -> None:
    fsio.atomic_write_bytes(Path(root) / MANIFEST, json.dumps(manifest, indent=1).encode())


def remove_shard(path: Path) -> None:
    """Delete one shard part (a directory; a missing one is fine)."""
    fsio.remove_path(path)


def remove_temporaries(root: Path) -> list[Path]:
    """Delete the temporary files and directories a killed run left behind (they were never listed)."""
    return fsio.remove_temporaries(root)


# ------------------------------------------------------------------------------------------- reading
def read_manifest(root: Path) -> dict:
    """The parsed manifest of dataset `root`; ShardError if missing, malformed or of another format."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ShardError(f"{path}: no manifest (not a dataset directory, or collection never finished a route)")
    try:
        m = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ShardError(f"{path}: manifest is not valid JSON ({e})") from None
    if not isinstance(m, dict) or "schema_version" not in m:
        raise ShardError(f"{path}: manifest lacks 'schema_version'")
    if m["schema_version"] != SCHEMA_VERSION or m.get("format") != FORMAT:
        raise ShardError(f"{path}: shard format {m.get('format')!r} version {m['schema_version']}, this code reads "
                         f"{FORMAT!r} version {SCHEMA_VERSION}; regenerate the dataset with "
                         f"`{regenerate_command(m)}` (a new --out, or delete this directory first)")
    for k in ("rig", "episodes", "keys"):
        if k not in m:
            raise ShardError(f"{path}: manifest lacks '{k}'")
    return m


def regenerate_command(manifest: dict) -> str:
    """The ``idvs collect`` command line that collects a dataset like `manifest`'s (its recipe and rig)."""
    cfg = manifest.get("config") if isinstance(manifest.get("config"), dict) else {}
    rig = manifest.get("rig") if isinstance(manifest.get("rig"), dict) else {}
    cmd = f"idvs collect --recipe {cfg.get('recipe', 'train')} --rig {rig.get('name', 'tiny')} --out DIR"
    if rig.get("faults"):
        cmd += " --fault ... (the faults in the manifest's rig.faults that the rig does not have)"
    return cmd


def write_subset(src: Path, dst: Path, episodes: list[str]) -> dict:
    """A dataset at `dst` made of the listed episodes of dataset `src`, in `src`'s order: a manifest naming
    only them (frame and byte counts recomputed, ``subset_of`` recording the source) and a symbolic link per
    shard directory (no array is copied). `dst` must not exist or be empty. Returns the new manifest."""
    src, dst = Path(src).resolve(), Path(dst)
    m = read_manifest(src)
    unknown = sorted(set(episodes) - set(m["episodes"]))
    if unknown:
        raise ShardError(f"{src / MANIFEST}: no episode(s) {unknown[:3]}{' ...' if len(unknown) > 3 else ''}")
    if dst.exists() and any(dst.iterdir()):
        raise ShardError(f"{dst}: exists and is not empty; choose a new directory for the subset")
    keep = {e: m["episodes"][e] for e in m["episodes"] if e in set(episodes)}
    shards = [sh for ep in keep.values() for sh in ep["shards"]]
    dst.mkdir(parents=True, exist_ok=True)
    for sh in shards:
        (dst / sh["file"]).symlink_to(src / sh["file"], target_is_directory=True)
    sub = {**m, "episodes": keep, "failed": {}, "frames": sum(int(sh["frames"]) for sh in shards),
           "bytes": sum(int(sh["bytes"]) for sh in shards), "subset_of": {"root": str(src), "episodes": len(keep)}}
    write_manifest(dst, sub)
    return sub


UNION_CHECKED = ("schema_version", "format", "keys", "save_hz", "sensor_hash")  # what every part of a union shares


def write_union(dst: Path, sources: list[Path]) -> dict:
    """A dataset at `dst` made of every episode of the datasets `sources` (e.g. expert data + a DAgger
    collection), by symbolic links per shard directory like ``write_subset``. The sources must agree on
    format, shard keys, save rate and sensor hash, and no episode id may appear twice; the manifest is the
    first source's with all episodes (in source order) and ``union_of`` listing each source (root, frames,
    run identity). `dst` must not exist or be empty. Returns the new manifest."""
    dst = Path(dst)
    if len(sources) < 2:
        raise ShardError(f"{dst}: a union needs at least two source datasets, got {len(sources)}")
    if dst.exists() and any(dst.iterdir()):
        raise ShardError(f"{dst}: exists and is not empty; choose a new directory for the union")
    roots = [Path(r).resolve() for r in sources]
    ms = [read_manifest(r) for r in roots]
    first = ms[0]
    for r, m in zip(roots[1:], ms[1:], strict=True):
        for key in UNION_CHECKED:
            if m.get(key) != first.get(key):
                raise ShardError(f"{r / MANIFEST}: {key} differs from {roots[0] / MANIFEST}; only data of the same "
                                 "rig and format can be joined")
    episodes: dict[str, dict] = {}
    owner: dict[str, Path] = {}
    for r, m in zip(roots, ms, strict=True):
        for eid, ep in m["episodes"].items():
            if eid in episodes:
                raise ShardError(f"{r / MANIFEST}: episode {eid} is also in {owner[eid]}; a union takes each once")
            episodes[eid], owner[eid] = ep, r
    dst.mkdir(parents=True, exist_ok=True)
    for eid, ep in episodes.items():
        for sh in ep["shards"]:
            (dst / sh["file"]).symlink_to(owner[eid] / sh["file"], target_is_directory=True)
    shards = [sh for ep in episodes.values() for sh in ep["shards"]]
    union = {**first, "episodes": episodes, "failed": {}, "frames": sum(int(sh["frames"]) for sh in shards),
             "bytes": sum(int(sh["bytes"]) for sh in shards),
             "union_of": [{"root": str(r), "frames": int(m["frames"]), "episodes": len(m["episodes"]),
                           "config": m.get("config"), "run": (m.get("run") or {}).get("identity")}
                          for r, m in zip(roots, ms, strict=True)]}
    union.pop("subset_of", None)
    write_manifest(dst, union)
    return union


def manifest_schema(manifest: dict) -> dict[str, ArraySpec]:
    return {k: ArraySpec(tuple(v["shape"]), v["dtype"], v["kind"]) for k, v in manifest["keys"].items()}


def manifest_shards(manifest: dict) -> list[ShardInfo]:
    """Every shard of the manifest, in episode order."""
    return [ShardInfo.from_dict(s) for ep in manifest["episodes"].values() for s in ep["shards"]]


def _load_member(p: Path, mmap: bool) -> np.ndarray:
    """One array file of a shard: ``.npy`` memory-mapped (or read whole), ``.npz`` (deflated) read whole."""
    try:
        if p.suffix == ARRAY_SUFFIX:
            return np.load(p, mmap_mode="r" if mmap else None, allow_pickle=False)
        with np.load(p, allow_pickle=False) as z:
            return z[NPZ_ARRAY]
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise ShardError(f"{p}: unreadable array file, truncated or corrupted ({type(e).__name__}: {e})") from None


def _check_members(path: Path, expected: ShardInfo, names: set[str], verify: bool) -> None:
    """The files of shard directory `path` against its manifest entry: names, sizes, sha256 (`verify`)."""
    if not expected.members:
        raise ShardError(f"{path}: the manifest lists no member files for this shard")
    missing = sorted(set(expected.members) - names)
    if missing:
        raise ShardError(f"{path}: member file(s) {missing} missing")
    extra = sorted(names - set(expected.members))
    if extra:
        raise ShardError(f"{path}: unexpected file(s) {extra} (not in the manifest)")
    problems = []  # every damaged member of the shard, each naming its file
    for name, want in sorted(expected.members.items()):
        p = path / name
        size = p.stat().st_size
        if size != want.bytes:
            problems.append(f"{p}: size {size} B, manifest says {want.bytes} B (truncated or replaced)")
        elif verify and (digest := sha256_file(p)) != want.sha256:
            problems.append(f"{p}: sha256 {digest[:12]}.. does not match the manifest's {want.sha256[:12]}.. "
                            "(corrupted)")
    if problems:
        raise ShardError("; ".join(problems), problems)


def open_shard(path: Path, schema: dict[str, ArraySpec], expected: ShardInfo | None = None, verify: bool = True,
               mmap: bool = True) -> dict[str, np.ndarray]:
    """Validate and open one shard directory -> {key: (F, ...) array}; any problem raises ShardError naming
    the file. ``.npy`` arrays are memory-mapped read-only when `mmap`.

    `expected` (the manifest entry) adds the member names, sizes, sha256 (when `verify`) and frame-count checks.
    """
    path = Path(path)
    if not path.is_dir():
        raise ShardError(f"{path}: shard {'is not a directory' if path.exists() else 'directory missing'}")
    names = {p.name for p in path.iterdir()}
    if expected is not None:
        _check_members(path, expected, names, verify)
    if HEADER_MEMBER not in names:
        raise ShardError(f"{path}: missing {HEADER_MEMBER}")
    try:
        header = json.loads((path / HEADER_MEMBER).read_text())
        frames = int(header.get("frames", -1))
    except (OSError, ValueError, UnicodeDecodeError, AttributeError, TypeError) as e:
        raise ShardError(f"{path / HEADER_MEMBER}: unreadable header ({type(e).__name__}: {e})") from None
    if header.get("schema_version") != SCHEMA_VERSION:
        raise ShardError(f"{path / HEADER_MEMBER}: schema_version {header.get('schema_version')}, this code "
                         f"reads {SCHEMA_VERSION}")
    stray = sorted(n for n in names - {HEADER_MEMBER} if not n.endswith((ARRAY_SUFFIX, DEFLATED_SUFFIX)))
    if stray:
        raise ShardError(f"{path}: unexpected file(s) {stray}")
    arrays = {}
    for n in sorted(names - {HEADER_MEMBER}):
        key = n.rsplit(".", 1)[0]
        if key in arrays:
            raise ShardError(f"{path}: key '{key}' stored twice ({key}{ARRAY_SUFFIX} and {key}{DEFLATED_SUFFIX})")
        arrays[key] = _load_member(path / n, mmap)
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
    """Validate every shard the manifest lists -> (frames checked, ['<file>: <problem>', ...], one per damaged
    file)."""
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
            problems.extend(e.problems)
    return frames, problems


FROZEN_DIR = "frozen"  # a run's configs, resolved once at its start (idvs.eval.run_manifest.freeze_agent_config)
KNOWN_ENTRIES = (MANIFEST, "logs", "collect_config.yaml", FROZEN_DIR)  # what a dataset root holds besides its shards


def unlisted_entries(root: Path, manifest: dict | None = None) -> list[str]:
    """'<path>: <why>' for every entry of dataset `root` that its manifest does not account for: a shard
    part (or any other file or folder) the manifest does not list, a temporary a killed run left behind.
    A loader never reads them; ``idvs collect`` removes an unlisted part of an episode it reruns."""
    root = Path(root)
    m = manifest if manifest is not None else read_manifest(root)
    listed = {s.file for s in manifest_shards(m)} | set(KNOWN_ENTRIES)
    out = []
    for p in sorted(root.iterdir()):
        if p.name in listed:
            continue
        if p.name.startswith(TMP_PREFIX):
            why = "a temporary a killed run left behind (the next `idvs collect` on this --out removes it)"
        elif p.name.endswith(SHARD_SUFFIX):
            why = "a shard part the manifest does not list (a failed or cut-short episode's, or copied in)"
        else:
            why = "not part of the dataset (the manifest does not list it)"
        out.append(f"{p}: {why}")
    return out

"""What produced a sensor reading: the resolved sensor configs, their hash, and the code's commit.

``sensor_hash(rig)`` is the sha256 (first 16 hex digits) of the canonical JSON of every config that
changes what the sensors output: the rig (poses, sizes, views, LiDAR, DVS sub-steps; not its faults,
which are recorded on their own), the resolved camera and DVS presets, and the world's lighting
presets. A field added later at a default that changes no output is left out of the hash while it has that
default (``NOOP_DEFAULTS``), so data and checkpoints recorded before it existed stay valid. A dataset records
it in its manifest; a loader asked to serve a rig refuses data whose hash
differs (``check_sensor_hash``), so a model never trains on sensors it will not drive with.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

from idvs.configio import REPO_ROOT, ConfigError, to_dict
from idvs.sensors.camera import load_camera_config
from idvs.sensors.dvs import load_dvs_config
from idvs.sensors.rig import RigConfig, load_rig
from idvs.sim.lighting import load_lighting_config

# (section, field) -> the default at which a later-added rig field changes nothing (left out of the hash then)
NOOP_DEFAULTS = {("views", "focus_camera"): ""}  # session 19: the focus view from a crop of the front
# the same for the camera config: (section, field) -> default
CAMERA_NOOP_DEFAULTS = {("render", "lamp_face_only"): False}  # session 23: signal lamps emit from every face


def resolved_sensor_configs(rig: RigConfig | str | Path, lighting_path: str | Path | None = None) -> dict:
    """Plain dict of every sensor-relevant config, resolved (presets laid over their defaults)."""
    rig = load_rig(rig) if isinstance(rig, str | Path) else rig
    r = to_dict(rig)
    r.pop("faults", None)
    for (section, name), default in NOOP_DEFAULTS.items():
        if r.get(section, {}).get(name) == default:
            del r[section][name]
    cam = to_dict(load_camera_config(rig.camera))
    for (section, name), default in CAMERA_NOOP_DEFAULTS.items():
        if cam.get(section, {}).get(name) == default:
            del cam[section][name]
    return {"rig": r, "camera": cam, "dvs": to_dict(load_dvs_config(rig.dvs)),
            "lighting": to_dict(load_lighting_config(lighting_path))}


def sensor_hash(rig: RigConfig | str | Path, lighting_path: str | Path | None = None) -> str:
    blob = json.dumps(resolved_sensor_configs(rig, lighting_path), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_sensor_hash(recorded: str | None, rig: RigConfig | str | Path, where: str) -> None:
    """Raise ConfigError (one line) when data recorded with `recorded` is served as `rig`."""
    want = sensor_hash(rig)
    name = rig if isinstance(rig, str | Path) else rig.name
    if recorded is None:
        raise ConfigError(f"{where}: no sensor hash recorded (collected before sensor hashes existed); "
                          f"recollect it for rig '{name}' (sensor hash {want})")
    if recorded != want:
        raise ConfigError(f"{where}: collected with sensor hash {recorded}, but rig '{name}' now has {want} "
                          f"(camera / DVS / lighting configs changed); recollect it or serve the rig it was made with")


def git_commit(root: Path = REPO_ROOT) -> str:
    """Short hash of HEAD, with ``+dirty`` when tracked files differ from it; ``unknown`` outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")

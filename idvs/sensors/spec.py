"""Sensor requests (what an agent's `sensors()` returns)."""

from __future__ import annotations

from dataclasses import dataclass

RGB, DVS, LIDAR = "sensor.camera.rgb", "sensor.camera.dvs", "sensor.lidar.ray_cast"  # scene sensor types


@dataclass(frozen=True)
class SensorSpec:
    """A sensor request in the Leaderboard's dict style, typed. Pose in the ego frame (x fwd, y left, z up)."""

    type: str  # "sensor.other.gnss" | "sensor.other.imu" | "sensor.speedometer" | "sensor.camera.rgb" | ...
    id: str
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0  # [deg]
    pitch: float = 0.0
    yaw: float = 0.0  # [deg], + = left
    width: int = 0
    height: int = 0
    fov: float = 0.0  # [deg]

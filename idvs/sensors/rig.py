"""Reading an agent's requested sensors from the world state (the only door from world to agent).

``SensorSuite.read()`` returns ``input_data = {id: (frame, reading)}`` (the Leaderboard's layout):

* ``sensor.other.gnss``: (2,) float64 world-frame x, y [m] (instead of CARLA's lat/lon)
* ``sensor.other.imu``: (7,) accelerometer x, y, z [m/s2], gyroscope x, y, z [rad/s], compass = world yaw [rad]
* ``sensor.speedometer``: float [m/s]
* ``sensor.camera.rgb``: (H, W, 3) uint8 RGB (``idvs.sensors.camera``)
* ``sensor.camera.dvs``: (N,) ``EVENT_DTYPE`` events of the interval since the previous read, computed on
  the log luminance of the same render as an RGB camera with the same pose / size / fov; with
  ``dvs_substeps = n`` the camera also renders n intermediate instants (ego pose interpolated linearly,
  other actors held at the current step) so timestamps interpolate between closer renders
* ``sensor.lidar.ray_cast``: (N, 4) float32 x, y, z [m] ego frame, intensity (``idvs.sensors.lidar``;
  the BEV histogram is ``lidar.bev_from_config(points, rig.lidar)``, called on the model side)
* ``camera_exposure`` (key ``EXPOSURE_KEY``, present with any RGB camera): {RGB sensor id: its auto-exposure's
  X = t g [s x gain] for the frame} -- the metadata a real camera reports beside its image (not in CARLA's
  layout): noon ~1e-4, dusk ~1e-3, night ~0.5 at town_long's signal lines (issue 13, session 26)

The sensor models read the world's ground truth internally to build the scene; nothing else of it
reaches the agent. Rigs live in ``configs/sensors/rig_<name>.yaml`` (``load_rig``). The rig's ``faults``
(``idvs.sensors.faults``) are applied to the returned dict last.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, load
from idvs.sensors.camera import CameraConfig, RGBCamera, load_camera_config
from idvs.sensors.dvs import EVENT_DTYPE, DVSConfig, EventSimulator, load_dvs_config
from idvs.sensors.faults import FaultInjector, FaultSpec
from idvs.sensors.lidar import Lidar, LidarConfig
from idvs.sensors.render import assemble_scene
from idvs.sensors.spec import DVS, LIDAR, RGB, SensorSpec
from idvs.sim.config import DT
from idvs.sim.geometry import wrap_angle

SUPPORTED = ("sensor.other.gnss", "sensor.other.imu", "sensor.speedometer", RGB, DVS, LIDAR)
CAMERAS = (RGB, DVS)
EXPOSURE_KEY = "camera_exposure"  # input_data key of the RGB cameras' exposures (module docstring)


class SensorError(ValueError):
    pass


@dataclass(frozen=True)
class ViewConfig:
    """InterFuser's image views (``views.make_views``): sizes in px."""

    front: int = 224  # front camera: shorter side resized to this, centre square crop
    side: int = 128  # left / right cameras, same recipe
    focus_crop: int = 128  # centre crop of the raw front image ...
    focus: int = 128  # ... resized to this (InterFuser: 128 crop, no resize)
    focus_camera: str = ""  # id of an RGB camera rendered for the focus view instead of the crop ("" = crop)


@dataclass(frozen=True)
class RigConfig:
    name: str
    sensors: list[SensorSpec]
    views: ViewConfig = field(default_factory=ViewConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    dvs_substeps: int = 0  # extra renders per control step for DVS timestamp fidelity
    scene_radius_m: float = 150.0  # actors and static boxes farther than this are not rendered
    camera: str = "realistic"  # camera preset (configs/sensors/camera[_<preset>].yaml) or a YAML path
    dvs: str = "realistic"  # DVS preset (configs/sensors/dvs[_<preset>].yaml) or a YAML path
    faults: list[FaultSpec] = field(default_factory=list)  # injected sensor faults (idvs.sensors.faults)


def check_rig(specs: list[SensorSpec], where: str = "rig") -> None:
    """Reject duplicate ids, unknown types and cameras without a size / fov (the message names the field)."""
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        raise SensorError(f"{where}: duplicate sensor ids in rig: {ids}")
    for i, s in enumerate(specs):
        if s.type not in SUPPORTED:
            raise SensorError(f"{where}: sensors[{i}].type: sensor type '{s.type}' (id '{s.id}') is not implemented; "
                              f"available: {SUPPORTED}")
        if s.type in CAMERAS:
            for name in ("width", "height", "fov"):
                if not getattr(s, name) > 0:
                    raise SensorError(f"{where}: sensors[{i}].{name} (id '{s.id}') must be > 0 for {s.type}, "
                                      f"got {getattr(s, name)}")
            if s.fov >= 180:
                raise SensorError(f"{where}: sensors[{i}].fov (id '{s.id}') must be < 180 deg, got {s.fov}")


def rig_path(name: str | Path) -> Path:
    p = Path(name)
    return p if p.suffix in (".yaml", ".yml") else CONFIG_DIR / "sensors" / f"rig_{name}.yaml"


def load_rig(name: str | Path) -> RigConfig:
    """`paper`, `tiny` or a YAML path -> RigConfig; bad fields raise ConfigError naming file and field."""
    path = rig_path(name)
    rig = load(RigConfig, path)
    try:
        check_rig(rig.sensors, str(path))
    except SensorError as e:
        raise ConfigError(str(e)) from None
    fc = rig.views.focus_camera
    if fc and not any(s.id == fc and s.type == RGB for s in rig.sensors):
        raise ConfigError(f"{path}: views.focus_camera '{fc}' is not the id of an RGB camera of the rig "
                          f"(RGB ids: {[s.id for s in rig.sensors if s.type == RGB]})")
    if rig.dvs_substeps < 0:
        raise ConfigError(f"{path}: dvs_substeps must be >= 0, got {rig.dvs_substeps}")
    return rig


def _pose_key(s: SensorSpec) -> tuple:
    return (s.x, s.y, s.z, s.roll, s.pitch, s.yaw, s.width, s.height, s.fov)


class SensorSuite:
    """Produces `input_data` = {id: (frame, reading)} for one agent, every step."""

    def __init__(self, specs: list[SensorSpec], world, lidar: LidarConfig | None = None,
                 camera: CameraConfig | None = None, dvs: DVSConfig | None = None, dvs_substeps: int = 0,
                 scene_radius_m: float = 150.0, faults: Sequence[FaultSpec] = (), fault_seed: int = 0) -> None:
        check_rig(specs)
        self.faults = FaultInjector(faults, specs, fault_seed)  # checks the faults' sensors up front
        self.specs = specs
        self.world = world
        self.dvs_substeps = int(dvs_substeps)
        self.scene_radius_m = scene_radius_m
        self._prev_v = 0.0
        self._prev_yaw = float(world.ego.heading)
        cam_specs = [s for s in specs if s.type in CAMERAS]
        self.camera_cfg = camera or (load_camera_config() if cam_specs else CameraConfig())
        self.dvs_cfg = dvs or load_dvs_config()
        self.lidar_cfg = lidar or LidarConfig()
        # one render per distinct camera pose / size: {key: (RGBCamera, rgb spec | None, [dvs specs])}
        self._groups: dict[tuple, list] = {}
        for k, s in enumerate(cam_specs):
            g = self._groups.setdefault(_pose_key(s), [RGBCamera(s, self.camera_cfg, self.camera_cfg.model.seed + k,
                                                                 self.dvs_cfg.log_eps), [], []])
            g[1 if s.type == RGB else 2].append(s)
        self._dvs: dict[str, EventSimulator] = {}
        c = self.dvs_cfg
        for j, s in enumerate(specs):
            if s.type == DVS:  # each DVS its own mismatch / noise seed
                self._dvs[s.id] = EventSimulator.from_config(c, s.height, s.width, seed=c.seed + 7919 * (j + 1))
        self._lidars = {s.id: Lidar(s, self.lidar_cfg) for s in specs if s.type == LIDAR}
        self._prev_pose: tuple[float, float, float] | None = None
        self._prev_t_us: int | None = None

    @classmethod
    def from_rig(cls, rig: RigConfig | str, world, camera: CameraConfig | None = None,
                 dvs: DVSConfig | None = None, fault_seed: int = 0) -> SensorSuite:
        rig = load_rig(rig) if isinstance(rig, str | Path) else rig
        camera = camera or load_camera_config(rig.camera)
        dvs = dvs or load_dvs_config(rig.dvs)
        return cls(list(rig.sensors), world, rig.lidar, camera, dvs, rig.dvs_substeps, rig.scene_radius_m,
                   rig.faults, fault_seed)

    def exposure(self, sensor_id: str) -> float:
        """Current exposure E of the camera serving `sensor_id` (diagnostics; nan before the first read)."""
        for cam, rgbs, dvss in self._groups.values():
            if any(s.id == sensor_id for s in rgbs + dvss):
                return cam.model.exposure
        raise KeyError(sensor_id)

    def resample(self, sensor_id: str) -> np.ndarray:
        """An independent noise draw of RGB camera `sensor_id`'s last frame (``RGBCamera.resample``); for
        noise measurements only: it draws from the camera's noise stream, so later frames differ."""
        for cam, rgbs, _ in self._groups.values():
            if any(s.id == sensor_id for s in rgbs):
                return cam.resample()
        raise KeyError(f"no RGB camera '{sensor_id}' in this suite")

    def read(self) -> dict[str, tuple[int, Any]]:
        w = self.world
        e = w.ego
        frame = w.steps
        out: dict[str, tuple[int, Any]] = {}
        acc = (e.speed - self._prev_v) / DT
        yaw_rate = float(wrap_angle(e.heading - self._prev_yaw)) / DT
        for s in self.specs:
            if s.type == "sensor.other.gnss":
                out[s.id] = (frame, np.array([e.position[0], e.position[1]], dtype=np.float64))
            elif s.type == "sensor.other.imu":
                out[s.id] = (frame, np.array([acc, e.speed * yaw_rate, 9.81, 0.0, 0.0, yaw_rate, e.heading]))
            elif s.type == "sensor.speedometer":
                out[s.id] = (frame, float(e.speed))
        self._prev_v, self._prev_yaw = float(e.speed), float(e.heading)
        if self._groups or self._lidars:
            out.update(self._read_scene_sensors(frame))
        return self.faults.apply(out, w.t)

    def _read_scene_sensors(self, frame: int) -> dict[str, tuple[int, Any]]:
        w = self.world
        rc = self.camera_cfg.render
        gt = w.ground_truth(self.scene_radius_m)  # sensor-internal: only rendered pixels / points leave
        scene = assemble_scene(w.town, gt, rc.lamp_radiance, rc.tunnel_lamp_radiance, rc.tunnel_lamp_spacing_m,
                               self.scene_radius_m, rc.lamp_face_only)
        t_us = int(round(w.t * 1e6))
        pose = scene.ego_pose
        fresh = self._prev_t_us is None
        same = not fresh and t_us <= self._prev_t_us  # read twice without a world step: no new events
        dt = DT if fresh or same else (t_us - self._prev_t_us) / 1e6
        out: dict[str, tuple[int, Any]] = {}
        exposures: dict[str, float] = {}
        for cam, rgbs, dvss in self._groups.values():
            r = cam.render(scene)
            rad = r.radiance
            if rgbs:
                img = cam.expose(r, dt)
                for s in rgbs:
                    out[s.id] = (frame, img)
                    exposures[s.id] = cam.model.exposure
            if not dvss:
                continue
            log_l = cam.log_luminance(rad)
            subs = []  # (t_us, log image) of the intermediate renders
            if not fresh and not same and self.dvs_substeps > 0:
                for k in range(1, self.dvs_substeps + 1):
                    a = k / (self.dvs_substeps + 1)
                    p0 = self._prev_pose
                    dyaw = float(wrap_angle(pose[2] - p0[2]))
                    pk = (p0[0] + a * (pose[0] - p0[0]), p0[1] + a * (pose[1] - p0[1]), p0[2] + a * dyaw)
                    tk = self._prev_t_us + int(round(a * (t_us - self._prev_t_us)))
                    subs.append((tk, cam.log_luminance(cam.radiance(scene, pk))))
            for s in dvss:
                sim = self._dvs[s.id]
                if fresh or same:
                    if fresh:
                        sim.reset(log_l, t_us)
                    ev = np.zeros(0, EVENT_DTYPE)
                else:
                    parts = [sim.step(li, tk) for tk, li in subs] + [sim.step(log_l, t_us)]
                    ev = np.concatenate(parts) if len(parts) > 1 else parts[0]
                out[s.id] = (frame, ev)
        if exposures:
            out[EXPOSURE_KEY] = (frame, exposures)
        for sid, lid in self._lidars.items():
            out[sid] = (frame, lid.sweep(scene))
        if not same:
            self._prev_t_us, self._prev_pose = t_us, pose
        return out

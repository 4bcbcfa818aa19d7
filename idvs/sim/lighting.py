"""Lighting presets (noon, dusk, night, glare) and the tunnel, as linear radiance levels for the sensors.

Units are relative linear radiance (noon diffuse sky = 1.0). A sensor renders HDR radiance from these and
its own camera model decides what saturates. Tunnel interiors are lit only by lamps, >= 100x darker than
daylight outside, so the exit is a sudden >= 100x radiance step (SPEC §2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from idvs.configio import CONFIG_DIR, load


@dataclass(frozen=True)
class LightingPreset:
    sun_elevation_deg: float
    sun_azimuth_deg: float  # world frame, CCW from +x (east)
    sun: float  # direct sun radiance scale
    sky: float  # diffuse sky / ambient
    street_lights: bool
    headlights: bool


@dataclass(frozen=True)
class LightingConfig:
    presets: dict[str, LightingPreset] = field(default_factory=lambda: {
        "noon": LightingPreset(65.0, 200.0, 4.0, 1.0, False, False),
        "dusk": LightingPreset(8.0, 260.0, 0.6, 0.15, True, True),
        "night": LightingPreset(-20.0, 0.0, 0.0, 2.5e-6, True, True),
        "glare": LightingPreset(4.0, 0.0, 6.0, 0.5, False, False),
    })
    tunnel_interior: float = 0.008  # tunnel lamps, relative to noon sky (125x darker)
    tunnel_lamp_spacing_m: float = 12.0


@dataclass(frozen=True)
class LightingState:
    """Lighting at the ego this step (world state; sensors read it, the agent never does)."""

    preset: str  # "noon" | "dusk" | "night" | "glare" | "tunnel" (inside a tunnel)
    base_preset: str  # the route segment's outdoor preset
    params: LightingPreset
    in_tunnel: bool
    tunnel_interior: float
    dist_to_tunnel_exit: float  # [m] along the route, inf when not in a tunnel
    dist_to_tunnel_entry: float  # [m] along the route to the next tunnel, inf if none ahead


def load_lighting_config(path: str | Path | None = None) -> LightingConfig:
    p = Path(path) if path else CONFIG_DIR / "town" / "lighting.yaml"
    return load(LightingConfig, p) if p.is_file() else LightingConfig()

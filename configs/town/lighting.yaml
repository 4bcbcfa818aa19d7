# Lighting presets (idvs.sim.lighting.LightingConfig); relative linear radiance, noon sky = 1.0.
presets:
  noon:  {sun_elevation_deg: 65.0, sun_azimuth_deg: 200.0, sun: 4.0, sky: 1.0, street_lights: false, headlights: false}
  dusk:  {sun_elevation_deg: 8.0, sun_azimuth_deg: 260.0, sun: 0.6, sky: 0.15, street_lights: true, headlights: true}
  night: {sun_elevation_deg: -20.0, sun_azimuth_deg: 0.0, sun: 0.0, sky: 0.002, street_lights: true, headlights: true}
  # low sun straight down the east-west streets: cameras facing east are blinded
  glare: {sun_elevation_deg: 4.0, sun_azimuth_deg: 0.0, sun: 6.0, sky: 0.5, street_lights: false, headlights: false}
tunnel_interior: 0.008   # >= 100x darker than outside (SPEC §2: sudden 100x radiance change at the exit)
tunnel_lamp_spacing_m: 12.0

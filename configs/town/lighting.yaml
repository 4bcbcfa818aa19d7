# Lighting presets (idvs.sim.lighting.LightingConfig); relative linear radiance, noon sky = 1.0 ~ 8000 cd/m^2
# (an irradiance of 1.0 ~ 25 000 lux: noon sun 4.0 = 100 klux direct, as measured at ~65 deg elevation).
presets:
  noon:  {sun_elevation_deg: 65.0, sun_azimuth_deg: 200.0, sun: 4.0, sky: 1.0, street_lights: false, headlights: false}
  dusk:  {sun_elevation_deg: 8.0, sun_azimuth_deg: 260.0, sun: 0.6, sky: 0.15, street_lights: true, headlights: true}
  # night sky 2.5e-6 = 0.02 cd/m^2, a light-polluted city sky (~17 mag/arcsec^2; Falchi et al. 2016 atlas):
  # 0.06 lux on the ground. Street lights and headlights (configs/sensors/camera.yaml) light the rest.
  night: {sun_elevation_deg: -20.0, sun_azimuth_deg: 0.0, sun: 0.0, sky: 2.5e-6, street_lights: true, headlights: true}
  # low sun straight down the east-west streets: cameras facing east are blinded
  glare: {sun_elevation_deg: 4.0, sun_azimuth_deg: 0.0, sun: 6.0, sky: 0.5, street_lights: false, headlights: false}
tunnel_interior: 0.008   # 200 lux: CIE 88:2004 interior-zone luminance 2-10 cd/m^2 on a ~0.1 albedo road;
                         # >= 100x darker than outside (SPEC §2: sudden 100x radiance change at the exit)
tunnel_lamp_spacing_m: 12.0

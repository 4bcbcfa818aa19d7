# RGB camera: scene lighting constants and the camera model (idvs.sensors.camera.CameraConfig).
# Radiance is relative linear radiance, noon diffuse sky = 1.0 (idvs/sim/lighting.py); the world's
# lighting presets (configs/town/lighting.yaml) give sun / sky / tunnel levels, these add the rest.
render:
  max_ground_m: 400.0             # [m] ground rays beyond this distance see the horizon sky instead
  scene_radius_m: 150.0           # [m] static boxes (buildings, tunnels) farther than this are not rendered
  street_light_irradiance: 0.02   # [rel] night street-light irradiance at a lamp foot (~10x the night sky 0.002)
  street_light_spacing_m: 25.0    # [m] lamp lattice pitch (pools on a square lattice; an approximation of lamps along kerbs)
  street_light_sigma_m: 6.0       # [m] Gaussian radius of one lamp's pool
  headlight_irradiance: 40.0      # [rel m^2] ego low beam: E = I cos / (d^2 + d0^2) -> 0.8 at 5 m, 0.3 at 10 m, 0.1 at 20 m
  headlight_d0_m: 5.0             # [m] softens the 1/d^2 fall-off near the lamps (the beam is aimed ahead, not down)
  headlight_half_angle_deg: 30.0  # [deg] low-beam cone half angle (linear fall-off to the edge)
  lamp_radiance: 6.0              # [rel] lit signal lamps, head- and tail-lights (visible against a noon sky = 1)
  tunnel_lamp_radiance: 0.4       # [rel] tunnel ceiling lamp fixtures (50x the 0.008 tunnel ambient)
  tunnel_mouth_ramp_m: 4.0        # [m] daylight penetrates a tunnel mouth as exp(-d / ramp)
  tunnel_lamp_spacing_m: 12.0     # [m] = configs/town/lighting.yaml tunnel_lamp_spacing_m
  window_radiance_night: 0.02     # [rel] lit windows at night / dusk (1 in 4 windows)
  sun_halo_gain: 0.5              # [-] sky halo around the sun: L = sun g exp(-angle / w)
  sun_halo_width_deg: 6.0         # [deg] w of the halo (forward-scattering aureole)
  sun_disk_radiance: 2000.0       # [-] sun disk radiance / preset.sun (real sun ~1e5x sky; kept below float32 noise)
  sun_disk_radius_deg: 1.0        # [deg] enlarged from the true 0.27 deg so the disk covers >= 1 px at tiny sizes
  veiling_glare: 0.02             # [-] lens veiling glare: 2 % of the mean image flux added to every pixel (ISO 9358 ~1-3 %)
  sky_zenith_rgb: [0.45, 0.6, 1.0]   # [-] sky colour at the zenith, times preset.sky
  sky_horizon_rgb: [0.9, 0.92, 1.0]  # [-] sky colour at the horizon, times preset.sky
model:
  key: 0.18                 # [-] auto-exposure target: the log-average luminance maps to 18 % of full scale (mid grey)
  meter_eps: 1.0e-6         # [rel] added before the log in metering (keeps black pixels finite)
  tau_s: 0.8                # [s] auto-exposure time constant (first-order lag in log exposure; 1.8 s to settle 90 %:
                            #     an automotive AE takes seconds at a tunnel exit; ours, not from the paper)
  exposure_min: 0.02        # [1/rel] fastest exposure: a surface 50x brighter than the noon sky saturates
  exposure_max: 2000.0      # [1/rel] slowest exposure (night, tunnel)
  read_noise: 1.0e-3        # [full scale] read-noise floor; dynamic range = 20 log10(1 / 1e-3) = 60 dB (SPEC §3)
  full_well_e: 10000.0      # [e-] full-well capacity: shot noise sigma = sqrt(s / N_fw) (1 % at full scale)
  gamma: 2.2                # [-] display gamma: I = 255 s^(1 / 2.2)
  motion_blur: 0.0          # [-] 0 = off; b blends b of the previous frame's radiance (a cheap shutter-blur proxy)
  dvs_radiance_scale: 1000.0  # [-] radiance -> DVS photocurrent units so log_eps 1e-3 sits below the darkest lit scene
  seed: 0                   # noise seed (each camera adds its index)

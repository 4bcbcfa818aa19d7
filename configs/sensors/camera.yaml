# RGB camera: scene lighting constants, optics and the sensor model (idvs.sensors.camera.CameraConfig).
# preset `realistic` (this file, the default); `ideal` = camera_ideal.yaml laid over it (the camera before
# issue 9: one normalised exposure spanning 100 000x, no motion blur, a uniform veil).
# Units: relative linear radiance, noon diffuse sky = 1.0 ~ 8000 cd/m^2 (a clear sky near the horizon);
# an irradiance of 1.0 is what makes a white Lambertian surface that bright: pi x 8000 ~ 25 000 lux.
# The world's lighting presets (configs/town/lighting.yaml) give sun / sky / tunnel levels; these add the rest.
preset: realistic
render:
  max_ground_m: 400.0             # [m] ground rays beyond this distance see the horizon sky instead
  scene_radius_m: 150.0           # [m] static boxes (buildings, tunnels) farther than this are not rendered
  street_light_irradiance: 1.5e-3 # [rel] at a lamp foot = 38 lux; the lattice mean 0.36 x that = 14 lux, which on
                                  #   asphalt (albedo 0.09) gives ~1.1 cd/m^2: EN 13201-2 class M3 (1.0 cd/m^2)
  street_light_spacing_m: 25.0    # [m] lamp lattice pitch (pools on a square lattice; an approximation of lamps along kerbs)
  street_light_sigma_m: 6.0       # [m] Gaussian radius of one lamp's pool
  headlight_irradiance: 1.2       # [rel m^2] both low beams: E = I cos / (d^2 + d0^2); 1.2 = 30 000 cd (2 x 15 000 cd,
                                  #   UN ECE R112 class B low beam: >= 10 100 cd at its 75R point) -> 240 lux at 10 m
  headlight_d0_m: 5.0             # [m] softens the 1/d^2 fall-off near the lamps (the beam is aimed ahead, not down)
  headlight_half_angle_deg: 30.0  # [deg] low-beam cone half angle (linear fall-off to the edge)
  lamp_radiance: 6.0              # [rel] lit signal lamps, head- and tail-lights: 48 000 cd/m^2 (~2 000 cd from a
                                  #   0.045 m^2 lamp face; signal heads EN 12368 200-800 cd: same order)
  tunnel_lamp_radiance: 0.4       # [rel] tunnel ceiling lamp fixtures (50x the 0.008 tunnel ambient)
  tunnel_mouth_ramp_m: 4.0        # [m] daylight penetrates a tunnel mouth as exp(-d / ramp)
  tunnel_lamp_spacing_m: 12.0     # [m] = configs/town/lighting.yaml tunnel_lamp_spacing_m
  window_radiance_night: 0.002    # [rel] lit windows at night / dusk (1 in 4 windows): 16 cd/m^2
  sun_halo_gain: 0.5              # [-] sky halo around the sun: L = sun g exp(-angle / w)
  sun_halo_width_deg: 6.0         # [deg] w of the halo (forward-scattering aureole)
  sun_disk_radiance: 3283.0       # [-] disk radiance per unit of preset.sun: L = E_sun / Omega_disk, so the disk sends
                                  #   the flux of the direct-sun irradiance the shading uses (25 133 lux / (8000 cd/m^2
                                  #   x pi (1 deg)^2)); noon (sun 4 = 100 klux) -> 1.05e8 cd/m^2 over the enlarged disk
  sun_disk_radius_deg: 1.0        # [deg] enlarged from the true 0.27 deg so the disk covers >= 1 px at tiny sizes
  sky_zenith_rgb: [0.45, 0.6, 1.0]   # [-] sky colour at the zenith, times preset.sky
  sky_horizon_rgb: [0.9, 0.92, 1.0]  # [-] sky colour at the horizon, times preset.sky
flare:                    # idvs.sensors.optics: PSF = (1 - eta) delta + eta k, k ~ 1 / (theta^2 + theta_0^2), sum 1
  mode: psf               # psf (realistic) | uniform (eta x the mean flux on every pixel) | off
  fraction: 0.02          # [-] eta: ISO 9358 veiling glare index of a good lens, 1-3 % (windscreen not added)
  theta_max_deg: 100.0    # [deg] support of the 1/theta^2 tail (Stiles-Holladay; CIE 146:2002 states it to 100 deg)
  grid_px: 96             # [px] the halo is convolved on an image whose long side is <= this (it is smooth)
model:
  # Auto-exposure: log-average metering, first-order lag, time first then gain.
  key: 0.18                 # [-] the log-average luminance maps to 18 % of full scale (mid grey)
  meter_eps: 1.0e-7         # [rel] added before the log in metering (~1 mcd/m^2, below the darkest night sky)
  tau_s: 0.8                # [s] auto-exposure time constant (first-order lag in log exposure; 1.8 s to settle 90 %:
                            #     an automotive AE takes seconds at a tunnel exit; ours, not from the paper)
  t_min_s: 1.0e-5           # [s] shortest exposure: ~ one row time of a rolling-shutter CMOS (datasheet class)
  t_max_s: 0.05             # [s] longest exposure = the 50 ms frame period at 20 Hz (SPEC §2)
  gain_max: 16.0            # [-] analog gain range 1-16x (automotive CMOS datasheet class, e.g. 1x-8x analog x 2x
                            #     conversion gain); digital gain beyond it adds nothing a model cannot do itself
  # Sensor, in electrons. K = (pi T / (4 N^2)) L_v x 4.1e15 photons / (s m^2 lux) x A_pix x QE at f/2.0, lens
  # transmission T 0.9, 3.0 um pixels, QE 0.5 (behind the colour filter): for L = 1 rel = 8000 cd/m^2 the sensor
  # plane gets 1414 lux -> 2.6e+7 e- / s per pixel.
  sensitivity_e: 2.6e+7     # [e- / s] K per unit relative radiance
  full_well_e: 10000.0      # [e-] full-well capacity (3 um pixel, datasheet class)
  read_noise_e: 10.0        # [e- rms] read noise before the gain: DR = 20 log10(10000 / 10) = 60 dB (SPEC §3)
  adc_bits: 12              # [bit] ADC resolution over full scale, quantised before the gamma
  gamma: 2.2                # [-] display gamma: I = 255 (DN / 2^b)^(1 / 2.2)
  motion_blur: true         # integrate the ego's and the actors' motion over the exposure time (idvs.sensors.optics)
  blur_max_taps: 8          # [-] at most this many samples per pixel along its motion (longer smears are sub-sampled;
                            #     8 keeps the paper rig at night under its 150 ms RGB budget)
  dvs_radiance_scale: 1000.0  # [-] radiance -> DVS photocurrent units so log_eps 1e-3 = 1e-6 rel (~8 mcd/m^2)
  seed: 0                   # noise seed (each camera adds its index)

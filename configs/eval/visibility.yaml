# The visibility measurement (idvs.eval.visibility.VisibilityConfig; `idvs profile visibility`).
max_range_m: 30.0          # issue 9: objects within 30 m of the camera
cnr_visible: 3.0           # issue 9: RGB visible when CNR > 3 (Rose's detectability criterion, k ~ 3-5)
dvs_min_events: 5          # issue 9: DVS visible with >= 5 events on the object in the step ...
dvs_density_ratio: 3.0     # issue 9: ... and >= 3x the surround ring's events per pixel
min_pixels: 12             # ours: visible (unoccluded) pixels for an object to be "in view" (tiny rig)
ring_px: 3                 # ours: width of the surround ring around the object's bounding rectangle [px]
glare_deg: 30.0            # issue 9: sun within 30 deg of the camera's view axis
tunnel_exit_s: 2.0         # issue 9: the 2 s after the camera leaves a tunnel
headlight_range_m: 50.0    # ours: an oncoming vehicle's lamps count within 50 m of the camera
oncoming_cone_deg: 60.0    # ours: ... when the camera lies within 60 deg of that vehicle's heading
occluder_margin_m: 10.0    # ours: boxes within max_range_m + 10 m of the ego are ray cast as occluders
dvs_guard_px: 4            # ours: the guarded DVS surround starts 4 px outside the object's rectangle (a near
                           #   object's image motion in one step), so its own edge events are not "surround"

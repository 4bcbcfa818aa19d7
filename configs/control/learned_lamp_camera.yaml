# An arm of issue 13 (session 25): learned.yaml whose lamp check reads the focus camera's own 96 px render instead of
# the 64 px focus view the model sees (LampCheckConfig.source; the window scaled 96 / 64). The view is that render
# area-resized, which averages a 1-2 px lamp 19-38 m away into its surround: standing at town_long's signal lines at
# noon (`python -m paper_repro.lamp_reach --suite town_long`, the car 3.5 / 7 m before each line through a whole
# cycle), the view read a lit green at about half of the green seconds and never at several lines, the render at
# every green second, with no false green at a red or yellow in either. Town_long's red lights are forced
# crossovers after the car stood through a green its light head read as red (session 24: 6 of 7).
extends: learned_session24
lamp_check:
  source: camera
  # a lit green in the render reads 112-151 (G - R) at noon at every line measured; at dusk a cross street's green
  # lamp (the opposite phase) reads 88-92 at a red (town_long route 3, junction 11), the view's margin of 90
  green_margin: 105

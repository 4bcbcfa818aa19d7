# The Town05-Long analogue: >= 10 routes of >= 1 km, every route passes >= 4 signalised junctions and a
# tunnel and contains scenarios A (unprotected left), B (double-parked vehicle) and C (pedestrian
# stepping out from behind a parked truck). Generated from the seeds by idvs.sim.routegen.
suite: town_long
recipe:
  length_m: [1000, 1600]
  min_signalised: 4
  scenarios: [A, B, C]
  require_tunnel: true
  lighting: [noon, dusk]
seeds: [1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010]

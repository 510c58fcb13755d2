# A bus stop in the slow lane (0), 330..350 m: every slow vehicle (bus) stands there for
# 15 s, and the vehicles behind it wait or change into the CAV's lane.  Everything else is
# the paper's world (scenarios/default.yaml).
version: 1
name: bus_stop
bus_stop:
  lane: 0
  start_m: 330.0
  length_m: 20.0
  dwell_s: 15.0
  vehicle_type: slow

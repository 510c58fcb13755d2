# A one-lane on-ramp (150 m, 500 veh/h) that joins the slow lane (0) at 300 m, 200 m
# before the signal; the ramp yields to the main road.  Its vehicles are connected with
# the corridor's MPR.  Everything else is the paper's world (scenarios/default.yaml).
version: 1
name: on_ramp
on_ramp:
  merge_m: 300.0
  length_m: 150.0
  volume_vph: 500.0
  slow_share: 0.0
  speed_limit_mps: 15.0

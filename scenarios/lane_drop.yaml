# The slow lane (0) ends 150 m before the signal: its vehicles must merge into the CAV's
# lane (LC2013 strategic changes) before 350 m.  Everything else is the paper's world
# (scenarios/default.yaml); lane 0 stays closed to the corridor's end.
version: 1
name: lane_drop
lane_drop:
  lane: 0
  end_m: 350.0                  # corridor metres; the signal is at 500 m

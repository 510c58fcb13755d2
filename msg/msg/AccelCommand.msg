# Acceleration command for the CAV.
uint8 MODE_OPTIMAL = 0            # MPC plan applied
uint8 MODE_FALLBACK = 1           # documented safe law applied (solver failed, stale inputs, ...)
uint8 MODE_HOLD = 2               # previous plan held (no new plan this step)
uint8 MODE_FILTERED = 3           # the plan (or held step) lowered by the safety filter

std_msgs/Header header            # stamp = the EgoState stamp this command answers (lockstep)
float64 accel_mps2                # acceleration to apply now [m/s^2]
float64 plan_dt_s                 # step of the planned sequence [s]
float64[] planned_accel_mps2      # the whole plan, first entry = accel_mps2
uint8 mode
string reason                     # why this mode (empty when optimal)
string cause                      # machine-readable class of reason (empty when optimal/hold):
                                  # engagement, stopping_room, leader_gap, red_crossing, solver,
                                  # prediction_stale, spat_stale, hold_leader, hold_stop_line, ...
float64 solve_time_s              # wall time of the last solve [s]
# Authentication (ecolc_common.msg_auth): the sender's sequence number, strictly rising,
# and HMAC-SHA256 over every other field with the per-launch key; empty tag = unsigned.
uint64 sequence
uint8[] tag

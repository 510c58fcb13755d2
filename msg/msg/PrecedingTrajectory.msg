# Predicted trajectory of the vehicle the CAV will follow.
uint8 SOURCE_NONE = 0             # no preceding vehicle at that time
uint8 SOURCE_MEASURED_LEADER = 1  # the leader measured by the CAV's own sensor
uint8 SOURCE_PREDICTED_CUT_IN = 2 # a vehicle predicted to change into the gap ahead

float64[] time_s                  # ROS time [s]
float64[] position_m              # rear bumper of the preceding vehicle along the corridor [m] (the CAV's gap ends here)
float64[] speed_mps               # [m/s]
float64[] sigma_m                 # standard deviation of position [m]
uint8[] source                    # one of SOURCE_* per sample

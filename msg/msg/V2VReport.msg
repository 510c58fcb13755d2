# What one connected vehicle (CV) sends over V2V in one step: its own state and
# what its own sensors see of its leader, so each report describes two vehicles
# (paper, "Framework"). Positions are metres along the corridor from its entrance.

string vehicle_id                 # sender id (SUMO vehicle id in simulation)
uint8 lane                        # lane index, 0 = rightmost (SUMO convention)
float64 position_m                # front-bumper position along the corridor [m]
float64 speed_mps                 # speed [m/s]
float64 accel_mps2                # longitudinal acceleration [m/s^2]
builtin_interfaces/Time stamp     # measurement time (sim time under use_sim_time)
bool has_leader                   # its sensors see a leader in its lane
float64 gap_m                     # bumper-to-bumper gap to that leader [m]; NaN if no leader
float64 leader_speed_mps          # leader speed [m/s]; NaN if no leader

# The controlled vehicle's (CAV) own state and what its sensors see of its leader.
std_msgs/Header header            # stamp = measurement time; the bridge's step time
string vehicle_id
uint8 lane                        # lane index, 0 = rightmost
float64 position_m                # front-bumper position along the corridor [m]
float64 speed_mps                 # [m/s]
float64 accel_mps2                # [m/s^2]
bool has_leader
float64 gap_m                     # bumper-to-bumper gap to the leader [m]; NaN if none
float64 leader_speed_mps          # [m/s]; NaN if none
string leader_id                  # empty when unknown or none

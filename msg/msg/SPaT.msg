# Signal phase and timing of one intersection as received over V2I.
std_msgs/Header header            # stamp = time the message describes
string intersection_id
float64 stop_line_position_m      # stop line along the corridor [m]
float64 distance_to_stop_line_m   # from the CAV's front bumper [m]; negative once past it
MovementState[] movements         # the corridor's movement is the first entry

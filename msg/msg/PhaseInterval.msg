# One known interval of a movement's signal plan (fixed-time plans are fully known).
uint8 event_state                 # SAE J2735 MovementPhaseState, see MovementState
float64 start_time_s              # ROS time [s] at which the interval starts
float64 end_time_s                # ROS time [s] at which it ends

# State of one signal group, aligned with SAE J2735 MovementState / MovementEvent.
uint8 UNAVAILABLE = 0
uint8 DARK = 1
uint8 STOP_THEN_PROCEED = 2
uint8 STOP_AND_REMAIN = 3         # red
uint8 PRE_MOVEMENT = 4            # red+amber
uint8 PERMISSIVE_MOVEMENT_ALLOWED = 5
uint8 PROTECTED_MOVEMENT_ALLOWED = 6   # green
uint8 PERMISSIVE_CLEARANCE = 7
uint8 PROTECTED_CLEARANCE = 8     # yellow

uint8 signal_group
uint8 event_state                 # current state, one of the constants above
float64 min_end_time_s            # ROS time [s]: earliest end of the current state
float64 max_end_time_s            # ROS time [s]: latest end of the current state
float64 likely_end_time_s         # ROS time [s]: most likely end of the current state
PhaseInterval[] upcoming          # current and following intervals, in time order

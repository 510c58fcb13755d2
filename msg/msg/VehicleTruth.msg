# Simulation ground truth of one vehicle (evaluation and recording only).
uint8 TYPE_HV = 0
uint8 TYPE_CV = 1
uint8 TYPE_SLOW = 2
uint8 TYPE_CAV = 3

string vehicle_id
uint8 vehicle_type                # TYPE_*
uint8 lane
float64 position_m                # front bumper along the corridor [m]
float64 speed_mps
float64 accel_mps2

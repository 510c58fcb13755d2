# Estimated traffic state of the cells ahead (UKF mean and variances).
# Arrays are row-major lanes x cells: index = lane * n_cells + cell.
std_msgs/Header header
float64 cell_length_m             # cell length [m] (15 m by default)
float64 origin_m                  # position of the upstream edge of cell 0 [m]
uint16 n_lanes
uint16 n_cells
float64[] density_veh_per_m       # [veh/m]
float64[] speed_mps               # [m/s]
float64[] density_var             # variance of density [(veh/m)^2]
float64[] speed_var               # variance of speed [(m/s)^2]
uint32 n_measurements             # measurements used in this update (0 = predict only)
uint32 n_reports_rejected         # V2V reports dropped by validation this update

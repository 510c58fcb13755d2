# Every vehicle in the simulation at one step. Never an input of the vehicle-side nodes.
std_msgs/Header header
VehicleTruth[] vehicles

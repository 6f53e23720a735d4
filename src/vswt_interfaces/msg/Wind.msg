# Hub-height wind at one simulation step (published by the wind node).
std_msgs/Header header     # stamp: simulation time of the step
float64 wind_speed         # hub-height free-stream wind speed v_w [m/s]

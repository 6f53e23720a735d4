# Longitudinal wind at one simulation step (published by the wind node).
std_msgs/Header header     # stamp: simulation time of the step
float64 wind_speed         # the wind the plant feels v_w [m/s]: rotor-effective (disk mean) or
                           # the hub point, as the scenario's wind.plant_wind says
float64 hub_wind_speed     # free-stream wind at the hub point [m/s] (what a nacelle
                           # anemometer sees, before the rotor's wake)

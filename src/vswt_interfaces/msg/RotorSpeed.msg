# The only measurement a real turbine gives the controller: y = h(x) = x1 (eq. 22).
std_msgs/Header header     # stamp: simulation time of the step
float64 rotor_speed        # measured rotor speed omega_r [rad/s]

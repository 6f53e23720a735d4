# Nonlinear friction and disturbance observer estimate T_Fd_hat = X + Gamma(x), eq. (41).
std_msgs/Header header              # stamp: simulation time of the step
float64[8] disturbance              # T_Fd_hat, one component per state of eq. (22), state-derivative units
float64 norm                        # ||T_Fd_hat||_2

# Sliding mode observer estimate x_hat of the 8 states of eq. (22) (SMO, eq. 25).
std_msgs/Header header              # stamp: simulation time of the step
float64 rotor_speed                 # x1_hat [rad/s]
float64 generator_speed             # x2_hat [rad/s]
float64 shaft_twist                 # x3_hat [rad]
float64 tower_displacement          # x4_hat [m]
float64 tower_velocity              # x5_hat [m/s]
float64 pitch_deg                   # x6_hat [deg]
float64 pitch_rate_deg              # x7_hat [deg/s]
float64 generator_torque            # x8_hat [N m]
float64 innovation                  # sigma1 = omega_r - omega_r_hat [rad/s]

# Ground truth of the plant (evaluation side only: no observer or controller may use it).
std_msgs/Header header              # stamp: simulation time of the step
# The 8 states of eq. (22)
float64 rotor_speed                 # x1 = omega_r [rad/s]
float64 generator_speed             # x2 = omega_g [rad/s]
float64 shaft_twist                 # x3 = delta [rad]
float64 tower_displacement          # x4 = xi, tower-top fore-aft displacement [m]
float64 tower_velocity              # x5 = d(xi)/dt [m/s]
float64 pitch_deg                   # x6 = theta, blade pitch [deg]
float64 pitch_rate_deg              # x7 = d(theta)/dt [deg/s]
float64 generator_torque            # x8 = T_g, generator torque [N m]
# Derived quantities at the same instant
float64 wind_speed                  # free-stream hub wind v_w [m/s]
float64 relative_wind_speed         # v_w^r = v_w - d(xi)/dt, eq. (14) [m/s]
float64 tip_speed_ratio             # lambda, eq. (4) [-]
float64 power_coefficient           # C_p(lambda, theta), eq. (3) [-]
float64 aerodynamic_torque          # T_r, eq. (1) [N m]
float64 aerodynamic_power           # P_r, eq. (2) [W]
float64 thrust_force                # F_t, eq. (5) [N]
float64 electrical_power            # P_e = T_g omega_g, eq. (16) [W]
float64 rotor_friction_torque       # F_r(omega_r), eq. (19a) [N m] (0 without uncertainty)
float64 generator_friction_torque   # F_g(omega_g), eq. (19b) [N m] (0 without uncertainty)
float64[8] disturbance              # T_Fd = F_N(x) + d(t), eq. (26), in state-derivative units
float64 pitch_ref_deg               # applied (saturated) pitch demand over the period ending at this stamp [deg]
float64 generator_torque_ref        # applied (saturated) torque demand over the period ending at this stamp [N m]
bool command_saturated              # true if that Command was outside the actuator limits (and was clipped)

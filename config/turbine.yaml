# Turbine parameters of the vswt testbed: the single source of every turbine number.
#
# Values are Table A1 of the paper, plus the actuator limits, the optimal operating point
# and a numerical guard stated in its text. Every value is written as a float with a
# decimal point (and a signed exponent where there is one) so that the ROS 2 parameter
# parser types it as a double and a plain YAML 1.1 loader reads it as a float.
#
# Load in a node with:  --ros-args --params-file config/turbine.yaml
/**:
  ros__parameters:
    turbine:
      # Aerodynamics, eqs (2)-(6)
      air_density: 1.225                  # rho [kg/m^3]
      rotor_radius: 63.0                  # R [m]
      hub_height: 90.0                    # H, height of tower [m]
      # Ratings, Region II/III, eq. (16)
      nominal_power: 5.0e+6               # P_e,nom [W]
      gear_ratio: 97.0                    # N_g [-]
      rated_rotor_speed: 1.26             # omega_r,nom [rad/s]
      rated_generator_speed: 122.91       # omega_g,nom [rad/s]
      min_generator_speed: 70.16          # omega_g,min [rad/s]
      # Drive train, eqs (7)-(12)
      rotor_inertia: 5.9154e+7            # J_r [kg m^2]
      generator_inertia: 500.0            # J_g [kg m^2]
      shaft_stiffness: 8.7354e+8          # K_s [N m/rad]
      shaft_damping: 8.3478e+7            # D_s [N m s/rad]
      # Tower fore-aft, eq. (13)
      tower_mass: 4.2278e+5               # M_t [kg]
      tower_stiffness: 1.6547e+6          # K_t [N/m] (Table A1 prints N m/rad)
      tower_damping: 2.0213e+3            # D_t of eq. (13) [N s/m]
      # Pitch actuator, eq. (17)
      pitch_natural_frequency: 0.88       # omega_n [rad/s]
      pitch_damping_ratio: 0.9            # zeta [-]
      # Generator, eq. (15)
      generator_time_constant: 0.1        # tau_T [s]
      # Actuator limits (simulation section: |T_g,ref| <= 7.12656e4 N m, 0 <= theta_ref <= 25 deg)
      max_generator_torque: 7.12656e+4    # |T_g,ref| bound [N m]
      min_pitch_deg: 0.0                  # theta_ref lower bound [deg]
      max_pitch_deg: 25.0                 # theta_ref upper bound [deg]
      # Optimal operating point as the paper states it (eq. 24 and Fig. 5)
      optimal_tip_speed_ratio: 9.5        # lambda_opt [-]
      max_power_coefficient: 0.55         # C_p,max [-]
      # Numerical guard: T_r = P_r / max(omega_r, guard), eq. (1) is singular at omega_r = 0
      min_rotor_speed_for_aero: 0.01      # [rad/s]

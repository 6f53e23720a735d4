# Actuator demands u = [theta_ref, T_g,ref] of eq. (22), held over one control period.
std_msgs/Header header         # stamp: simulation time of the step the command was computed for
float64 pitch_ref_deg          # u1 = theta_ref, collective blade pitch demand [deg]
float64 generator_torque_ref   # u2 = T_g,ref, generator-side torque demand [N m]
string controller              # name of the controller that sent the command

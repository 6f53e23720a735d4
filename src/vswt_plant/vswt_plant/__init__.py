"""The 8-state nonlinear 5 MW variable-speed wind turbine (eqs 1-19, 22) as a ROS 2 node.

It publishes the measured rotor speed and, on a separate evaluation topic, the ground truth.
"""

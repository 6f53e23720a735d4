"""Simulation clock (lockstep), rosbag2-compatible MCAP recorder and the `vswt` launcher and analysis command line."""

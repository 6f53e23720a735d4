"""Simulation clock, recorder, launcher and analysis command line of vswt.

The clock drives the lockstep; the recorder writes rosbag2-compatible MCAP; `vswt` launches
the runs and analyses them.
"""

"""Wind node of vswt.

Constant, step, ramp, sinusoid (the paper's profiles) and CSV time series of hub-height
wind speed.
"""

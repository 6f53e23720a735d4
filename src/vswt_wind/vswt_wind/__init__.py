"""Wind node of vswt: constant, step, ramp, sinusoid (the paper's profiles) and CSV time series of hub-height wind speed."""

"""Wind node of vswt.

The paper's profiles (constant, step, ramp, sinusoid), CSV time series, IEC 61400-1
turbulence and gusts, wind files (``.hh``, ``.bts``), and the rotor-effective wind that
the plant feels, the mean over the rotor disk (:mod:`vswt_wind.rotor`).
"""

"""Everything computed from recorded bags, without ROS (importing it never imports rclpy).

Modules: :mod:`.series` (the one bag-to-series loader), :mod:`.metrics` (RMS, means,
largest values, time at the limits, tracking figures), :mod:`.loads` (structural loads,
DELs, actuator effort), :mod:`.report` (``vswt report``), :mod:`.table1` (the paper's
Table 1), :mod:`.table2` (Table 2 and the per-run tables of ``vswt compare``),
:mod:`.scenario_set` (``vswt compare --set``), :mod:`.cases`, :mod:`.tables` and
:mod:`.plots` (what the comparisons share), :mod:`.simulate` (in-process closed-loop runs of
the sliding-mode laws, a study harness).
"""

"""Launcher, simulation clock, recorder and replay nodes, and the ``vswt`` command line.

The clock drives the lockstep; the recorder writes rosbag2-compatible MCAP (:mod:`vswt_bag`);
:mod:`.launch` starts a run's graph, :mod:`.compare`, :mod:`.compare_set` and :mod:`.table1`
start the runs of the comparisons, and :mod:`.commands` holds one module per ``vswt``
subcommand. Everything computed from the bags is :mod:`vswt_analysis`.
"""

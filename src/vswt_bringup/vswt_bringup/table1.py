"""The two runs of ``vswt table1`` (without and with uncertainty) through the node graph.

The table, its plots and the reading of the bags are :mod:`vswt_analysis.table1`; the
command line is :mod:`vswt_bringup.commands.table1`.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from vswt_analysis.table1 import CASES
from vswt_common.config import ConfigError


def parse_settings(settings) -> dict:
    """``['smo.injection=interpolated', '/**.control_period=0.005']`` -> section -> values.

    The node name ends at the first dot (the rest may be dotted, e.g.
    ``wind.sinusoid.mean=7``); values are read as YAML (numbers, booleans, lists).
    """
    import yaml
    out: dict[str, dict] = {}
    for item in settings or ():
        key, sep, value = item.partition('=')
        node, dot, name = key.partition('.')
        if not sep or not dot or not node or not name:
            raise ConfigError(f'--set {item!r}: write NODE.PARAM=VALUE, e.g. '
                              f'smo.injection=interpolated')
        if node == '/**' and name == 'uncertainty':
            raise ConfigError('--set /**.uncertainty: vswt table1 sets it for each case')
        out.setdefault(node, {})[name] = yaml.safe_load(value)
    return out


def run_cases(scenario: str, out_dir: str, horizon: float | None, composed: bool,
              turbine: str | None = None, settings: dict | None = None) -> dict:
    """Run both cases through the graph; returns case -> RunResult."""
    from .launch import RunOptions, run_scenario

    def one(case, uncertainty):
        extra = {k: dict(v) for k, v in (settings or {}).items()}
        extra.setdefault('/**', {})['uncertainty'] = uncertainty
        options = RunOptions(scenario=scenario, out=os.path.join(out_dir, case),
                             composed=composed, turbine=turbine, horizon=horizon,
                             progress=False, extra_params=extra)
        return case, run_scenario(options)

    if composed:     # one rclpy context per process: one run after the other
        return dict(one(c, u) for c, u in CASES)
    with ThreadPoolExecutor(max_workers=len(CASES)) as pool:
        return dict(pool.map(lambda cu: one(*cu), CASES))

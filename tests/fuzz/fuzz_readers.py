"""The readers of outside input, called the way the command line calls them (no ROS).

``vswt run`` is followed up to the start of its nodes: the checks of ``run_scenario``
(every file read, every node's parameters validated), then the node steps built from their
setups as the core engine builds them (a wind file is read there, as the wind node reads
it) -- and no further: :class:`Ready` stands for the start.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace
from unittest import mock

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'


class Ready(Exception):
    """The command got past its checks to where it would start processes (success)."""


def _core_ready(options, graph, setups, out, steps_expected):
    from vswt_bringup.engine import CoreLoop
    CoreLoop(graph, setups)             # every node's step, built as in a run
    raise Ready


def _graph_ready(*_args, **_kwargs):
    raise Ready


@mock.patch('vswt_bringup.launch._run_core', _core_ready)
@mock.patch('vswt_bringup.launch._run_distributed', _graph_ready)
@mock.patch('vswt_bringup.launch._run_composed', _graph_ready)
def _run_scenario(options):
    from vswt_bringup import launch
    try:
        launch.run_scenario(options)
    except Ready:
        return 'ready'
    raise AssertionError('run_scenario returned without starting')


def prepare_run(out: Path, **options) -> str:
    """``vswt run`` with ``options`` (launch.RunOptions) up to its start, in the core engine."""
    import shutil

    from vswt_bringup.launch import RunOptions
    shutil.rmtree(out, ignore_errors=True)
    return _run_scenario(RunOptions(out=str(out), progress=False, engine='core', **options))


def load_turbine(path: Path):
    """``load_turbine_parameters`` (``vswt report --turbine``, campaigns) on ``path``."""
    from vswt_common.turbine import load_turbine_parameters
    return load_turbine_parameters(str(path))


def campaign_cases(path: Path):
    """``vswt campaign FILE`` up to its cases: the file loaded and expanded."""
    from vswt_bringup.campaign import expand, load_campaign
    from vswt_common.config import find_config
    from vswt_common.turbine import load_turbine_parameters
    campaign = load_campaign(str(path))
    return expand(campaign, load_turbine_parameters(find_config('turbine.yaml')))


def tuning_cases(path: Path):
    """``vswt tune FILE`` up to its first trial: the file loaded, a trial's cases expanded."""
    from vswt_bringup.campaign import expand
    from vswt_bringup.tune_spec import load_trial_campaign, load_tuning
    from vswt_common.config import find_config
    from vswt_common.turbine import load_turbine_parameters
    spec = load_tuning(str(path))
    return expand(load_trial_campaign(spec), load_turbine_parameters(find_config('turbine.yaml')))


def wind_profile(kind: str, path: Path, rotor_radius: float | None = None):
    """Return the wind node's profile of a ``kind`` (csv, hh, bts) file, sampled."""
    import numpy as np

    from vswt_wind.steps import profile_from_setup
    setup = SimpleNamespace(values={'profile': kind, f'{kind}.file': str(path)})
    profile = profile_from_setup(setup, rotor_radius=rotor_radius)
    times = np.asarray(profile.times, dtype=float)
    for t in (times[0] - 1.0, times[0], float(np.median(times)), times[-1], times[-1] + 1.0):
        value = profile(t)
        assert np.isfinite(value) and value >= 0.0, (t, value)
        if rotor_radius is not None and hasattr(profile, 'rotor_effective'):
            assert np.isfinite(profile.rotor_effective(t))
    return profile


def cli_parser():
    from vswt_bringup.cli import build_parser
    return build_parser()


def replay_args(bag: str, *extra: str):
    """Return the options of ``vswt replay BAG ...``, as the command builds them."""
    from vswt_bringup.commands.replay import replay_options
    args = cli_parser().parse_args(['replay', bag, *extra])
    rate = args.rate
    if rate is None:
        rate = 0.0 if (args.rerun or args.expect) else 1.0
    return replay_options(args, rate)


def replay_plan(args) -> int:
    """``vswt replay`` up to its player: the bag checked, planned and read as played."""
    from vswt_bringup.replay import build_plan
    plan = build_plan(args)
    return sum(len(group) for _t, group in plan.groups())


def in_dir(path: Path):
    """Context: the working directory ``path`` (made if missing)."""
    import contextlib

    @contextlib.contextmanager
    def cd():
        os.makedirs(path, exist_ok=True)
        old = os.getcwd()
        os.chdir(path)
        try:
            yield path
        finally:
            os.chdir(old)
    return cd()

"""``vswt compare``: Table 2 of the paper, reproduced through the distributed node graph.

Every controller of a region (Region II: SWTC, QFT, SMC, QSMC; Region III: PI, QFT, SMC,
QSMC) is run on the paper's scenario (``config/scenarios/region{2,3}.yaml``) with and
without uncertainty, once with each parameter variant:

* ``literal``: the paper's printed values (``config/variants/literal/<node>.yaml``);
* ``corrected``: the smallest documented changes that make the law work as the paper
  intends (``config/variants/corrected/<node>.yaml``, every key commented).

Beside them, NREL's ROSCO (``vswt-rosco``, tuned by ``vswt rosco-tune``) runs once per
region and uncertainty case: it controls torque and pitch together and has no variants.

A variant file of a node is ``<node>.yaml``, plus ``<node>_region<r>.yaml`` when that
exists; the files of the controller and of the observers it needs are passed to the run
after the scenario (later files win). Runs go through :func:`launch.run_scenario`, each in
its own process graph, ROS domain and run directory, ``--jobs`` at a time. Every number
is computed afterwards from the run's bag (:mod:`vswt_analysis.table2`):

* Table 2: RMS of omega_r - omega_ref over the whole run, three rows per case (the
  paper's, ours literal, ours corrected);
* a second table: RMS after the start-up transient (t > ``--transient``), the largest
  error there, the RMS against min(reference, rated speed) (the paper's Region II
  reference exceeds the rated speed, where ROSCO holds it), the largest rotor speed and
  electrical power, the time above rated power and at the actuator limits, and for
  Region III the RMS over the samples whose wind lets the rated torque be held at the
  rated speed within the pitch range (and over the others);
* a loads table (:mod:`vswt_analysis.loads`): DELs, pitch travel, torque rate, energy;
* ``--convergence``: every case again at half the control period, and the relative change
  of each RMS.

Outputs in ``--out``: ``runs/<case>/`` (bag, logs, summary of each run), ``compare.json``,
``compare.md`` and PNG plots equivalent to the paper's Figs 15-22 under ``plots/``.
Controllers whose node is not installed are listed as not available. A user's controller
gets a column too: ``--controller-cmd NAME=CMD`` (started by the run) or ``--controller
external`` (started by hand; each run waits for it). Several ``--wind-measurement`` values
give one column per (controller, control-side wind). ``--set NAME`` runs a scenario set
instead, a campaign file on the campaign engine (:mod:`vswt_bringup.compare_set`). This
module plans and starts the runs (:class:`CompareOptions`, built by the command line
:mod:`vswt_bringup.commands.compare`); one run is :func:`vswt_bringup.compare_run.execute`.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import threading
import time
from collections.abc import Mapping
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait
from dataclasses import dataclass, field

from vswt_analysis.cases import Case
from vswt_analysis.table2 import (
    REFERENCE_CONTROLLERS,
    REFERENCE_VARIANT,
    REGION_CONTROLLERS,
    nan_to_none,
)
from vswt_common.config import ConfigError, load_params_file

from . import children
from .compare_run import (  # noqa: F401  (the names of this module before the split)
    CHILD_STOP_GRACE_S,
    RETRY_EXIT_CODES,
    STOP_CODES,
    execute,
    run_child,
)

DEFAULT_HORIZON = 100.0


def parse_user_controllers(specs) -> dict[str, str]:
    """``--controller-cmd NAME=CMD ...`` as ``{name: command}`` (each a column)."""
    found: dict[str, str] = {}
    for spec in specs or ():
        name, sep, cmd = spec.partition('=')
        name = name.strip()
        if not sep or not name or not cmd.strip() or not name.isidentifier():
            raise ConfigError(f'--controller-cmd {spec!r}: write NAME="CMD ...", e.g. '
                              f'mine="python examples/swtc_controller.py"')
        found[name] = cmd
    return found


def region_controllers(user=(), external: bool = False) -> dict[int, tuple[str, ...]]:
    """Return the columns of each region: :data:`REGION_CONTROLLERS`, then ``user``'s.

    ``external`` adds the column ``external`` (``--controller external``): its runs start
    every node but the controller and wait, within the discovery timeout, for a node
    publishing ``/command`` that the user starts (like ``vswt run --controller
    external``; each run prints its ROS_DOMAIN_ID and parameter files on stderr).
    """
    from vswt_common.schemas import EXTERNAL
    extra = tuple(dict.fromkeys(list(user) + ([EXTERNAL] if external else [])))
    return {region: names + tuple(n for n in extra if n not in names)
            for region, names in REGION_CONTROLLERS.items()}


@dataclass(frozen=True)
class CompareOptions:
    """What ``vswt compare`` (Table 2) runs, built by :mod:`vswt_bringup.commands.compare`.

    ``columns`` maps a region to its controllers (:func:`region_controllers`),
    ``user_controllers`` a user's controller to its command, ``controllers`` is the
    ``--controllers`` subset (None: all), ``modes`` the control-side winds (None: the
    scenario's).
    """

    regions: tuple[int, ...]
    uncertainties: tuple[bool, ...]
    variants: tuple[str, ...]
    period: float                               # control period [s]
    columns: Mapping[int, tuple[str, ...]] = field(default_factory=region_controllers)
    user_controllers: Mapping[str, str] = field(default_factory=dict)
    controllers: tuple[str, ...] | None = None
    convergence: bool = False
    modes: tuple[str, ...] | None = None


# ----------------------------------------------------------------------------- the runs


def controller_availability(name: str) -> tuple[bool, str]:
    """Whether controller node ``name`` can run here, and if not, why (one line)."""
    from vswt_common import schemas

    from . import launch
    if name == schemas.EXTERNAL:
        return True, ''
    if name not in schemas.CONTROLLERS:
        return False, (f'no parameter schema declares node {name!r} '
                       f'(vswt_common.schemas.CONTROLLER_PARAMETERS)')
    target = launch.NODE_CLASSES.get(name)
    if target is None:
        return False, f'the launcher has no node class for {name!r}'
    module = target.partition(':')[0]
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        return False, f'module {module} is not installed'
    try:
        launch.program(name)
    except ConfigError:
        return False, f'console script vswt-{name} is not installed'
    return True, ''


def variant_files(variant: str, nodes, region: int) -> list[str]:
    """Return the parameter files of a variant for the given nodes (those that exist).

    A full-range law's file is composed from its sub-laws' files
    (:func:`full_range_variant_file`).
    """
    from vswt_controller.full_range import FULL_RANGE_LAWS

    from .launch import find_config
    files = []
    for node in nodes:
        if node in FULL_RANGE_LAWS:
            files.append(full_range_variant_file(variant, node))
            continue
        for name in (f'{node}.yaml', f'{node}_region{region}.yaml'):
            try:
                files.append(find_config(os.path.join('variants', variant, name)))
            except ConfigError:
                pass
    return files


def full_range_variant_file(variant: str, law: str, directory: str | None = None) -> str:
    """Write full-range ``law``'s parameters of ``variant`` as a parameter file; return it.

    The file (``<directory>/<variant>/<law>.yaml``, by default under the temporary
    directory) holds :func:`vswt_controller.full_range.variant_parameters`, written
    atomically, so parallel runs may ask for it at once.
    """
    import tempfile

    import yaml

    from vswt_controller.full_range import variant_parameters
    root = directory or os.path.join(tempfile.gettempdir(), f'vswt-variants-{os.getuid()}')
    folder = os.path.join(root, variant)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f'{law}.yaml')
    text = yaml.safe_dump({law: {'ros__parameters': variant_parameters(law, variant)}},
                          sort_keys=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f'.{law}-', suffix='.yaml')
    with os.fdopen(fd, 'w', encoding='utf-8') as f:
        f.write(text)
    os.replace(tmp, path)
    return path


def scenario_period(scenario: str) -> float:
    """Return the scenario's control period (its ``/**`` section, else the schema default)."""
    from vswt_common import schemas
    params = load_params_file(scenario)
    for section in ('/**', '**'):
        if 'control_period' in params.sections.get(section, {}):
            return float(params.sections[section]['control_period'])
    return next(p.default for p in schemas.COMMON if p.name == 'control_period')


# ----------------------------------------------------------------------------- driver
def plan_cases(options: CompareOptions) -> tuple[list[Case], dict[str, str]]:
    """Every case to run, and the unavailable controllers with their reasons.

    ``options.modes``: the control-side winds (None: the scenario's); with several, every
    case is made once per wind, in the column ``controller/wind``. A user's controller's
    case carries its command (``controller_cmd``).
    """
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
    o = options
    unavailable: dict[str, str] = {}
    cases = []
    winds = list(o.modes) if o.modes else [None]
    for region in o.regions:
        for ctrl in o.columns[region]:
            if o.controllers is not None and ctrl not in o.controllers:
                continue
            if ctrl not in unavailable and ctrl not in o.user_controllers:
                ok, why = controller_availability(ctrl)
                if not ok:
                    unavailable[ctrl] = why
            for wind in winds:
                column = f'{ctrl}/{wind}' if len(winds) > 1 else ctrl
                for unc in o.uncertainties:
                    for variant in ([REFERENCE_VARIANT] if ctrl in REFERENCE_CONTROLLERS
                                    else o.variants):
                        for half in ((False, True) if o.convergence else (False,)):
                            c = Case(region, unc, variant, ctrl,
                                     o.period / 2.0 if half else o.period, half=half,
                                     wind_measurement=wind, column=column,
                                     controller_cmd=o.user_controllers.get(ctrl))
                            if ctrl in unavailable:
                                c.status, c.reason = 'not available', unavailable[ctrl]
                            else:
                                nodes = [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                                c.files = variant_files(variant, nodes, region)
                            cases.append(c)
    return cases, unavailable


def run_cases(todo: list, jobs: int, run_one, describe, before_print=None) -> float:
    """Run ``run_one(case, progress)`` for every case, ``jobs`` at a time.

    Prints one progress line per finished case (``describe(case)`` adds its figures); returns the
    wall time [s]. ``before_print(case)`` runs first, outside the print lock.

    A stop signal (SIGINT, SIGTERM, SIGHUP) starts no further case: the runs in flight
    stop within their step timeout (each stops its processes and closes its bag), and
    every case that did not finish is marked ``interrupted``, never counted as done.
    """
    lock = threading.Lock()
    done = [0]

    def progress(case):
        if before_print is not None:
            before_print(case)
        with lock:
            done[0] += 1
            why = f': {case.reason}' if case.reason else ''
            print(f'  [{done[0]}/{len(todo)}] {case.label()} {case.status} in '
                  f'{case.wall_time_s:.1f} s{describe(case)}{why}', flush=True)

    def guarded(case):
        if children.stop_requested():
            return case                 # never started: marked below
        return run_one(case, progress)

    t0 = time.monotonic()
    pool = ThreadPoolExecutor(max_workers=jobs)
    with children.supervising():
        try:
            futures = {pool.submit(guarded, c): c for c in todo}
            pending = set(futures)
            while pending and not children.stop_requested():
                finished, pending = futures_wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in finished:
                    fut.result()
            if children.stop_requested():
                print(f'vswt compare: stopped by {children.signal_name(children.stop_signum())}'
                      f': no further run starts; stopping the runs in flight', flush=True)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    if children.stop_requested():
        for c in todo:
            if c.status in ('not run',) or c.exit_code in STOP_CODES:
                c.status = 'interrupted'
                c.reason = f'stopped by {children.signal_name(children.stop_signum())}'
    return time.monotonic() - t0




def extra_params_files(paths) -> list[str]:
    """Absolute paths of ``--params`` files, each checked now (not in every run)."""
    extra = []
    for path in paths:
        load_params_file(path)
        extra.append(os.path.abspath(path))
    return extra


def output_dir(out: str | None, name: str) -> str:
    """``out`` (``--out``) or ``runs/<name>-<time>``, created; refused when not empty."""
    out = out or os.path.join('runs', f'{name}-{time.strftime("%Y%m%d-%H%M%S")}')
    from .launch import check_not_a_file, make_output_dir
    check_not_a_file(out)
    if os.path.exists(out) and os.listdir(out):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out or remove it')
    make_output_dir(out)
    return out


def start_cases(cases: list, out: str, unavailable: dict, what: str) -> list:
    """Create ``out/runs`` and give every case its run directory.

    Names the unavailable controllers; returns the cases to run.
    """
    os.makedirs(os.path.join(out, 'runs'), exist_ok=True)
    for c in cases:
        c.out = os.path.join(out, 'runs', c.key)
    for name, why in unavailable.items():
        print(f'vswt compare: {name.upper()} not available ({why}); its {what} show n/a',
              flush=True)
    return [c for c in cases if c.status != 'not available']


def write_outputs(out: str, report: dict, md: list, plots: list, wall: float,
                  todo: list) -> int:
    """Write ``compare.json`` (NaN as null) and ``compare.md`` (with the plot list) into ``out``.

    Returns the exit code: 1 if a run failed, else 0.
    """
    with open(os.path.join(out, 'compare.json'), 'w', encoding='utf-8') as f:
        json.dump(nan_to_none(report), f, indent=2)
    if plots:
        md = md + ['## Plots', ''] + [f'- {os.path.relpath(p, out)}' for p in plots] + ['']
    with open(os.path.join(out, 'compare.md'), 'w', encoding='utf-8') as f:
        f.write('\n'.join(md))
    print(f'wrote {os.path.join(out, "compare.json")} and {os.path.join(out, "compare.md")} '
          f'({wall:.0f} s of runs)')
    if children.stop_requested():
        left = sum(c.status == 'interrupted' for c in todo)
        print(f'vswt compare: stopped by {children.signal_name(children.stop_signum())}; '
              f'{left} of {len(todo)} runs interrupted (status "interrupted" in compare.json)',
              file=sys.stderr, flush=True)
        return children.stop_exit_code()
    return 1 if any(c.status == 'failed' for c in todo) else 0

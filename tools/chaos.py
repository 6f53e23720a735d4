"""Chaos test: N seeded-random faults on running ``vswt run`` graphs, each checked.

Usage::

    python tools/chaos.py -n 100 --seed 1            # what ``make chaos N=100`` runs
    python tools/chaos.py --one 1042                 # re-run one fault alone (its seed)

Each fault is planned from a seed of its own (``seed * 1000 + i``; ``--one`` runs that plan
alone): a graph (the Region II SWTC graph, the Table 1 observer graph, the Region III QSMC
graph with its observers; distributed), a target (a node process of that graph, the clock,
the recorder or the launcher ``vswt run`` itself), a signal (SIGKILL, SIGTERM or SIGSTOP)
and a delay after the graph is up (the clock's progress file shows step 0 done and
``processes.json`` exists). Then it checks what docs/reliability.md promises:

- the run ends within ``bound_s`` (:func:`end_bound_s`: the launcher's watchdog limit,
  ``max(step_timeout, 5 s) + margin``, plus ``--end-slack`` for the orderly stop);
- its exit code is non-zero unless the fault came after the run's work was done (the bag
  then holds every step of the horizon);
- its last stderr line names the killed or frozen process (a killed launcher cannot:
  nothing is required of it);
- no process of the run is left: the pids of ``processes.json``, the launcher and every
  process carrying this fault's environment mark, checked before any clean-up (then
  killed, and the fault failed);
- the bag is readable by vswt_bag's reader and holds each step of every step topic once,
  without a gap, up to its last complete step; unless the recorder itself was killed, it
  holds every step the summary says was completed;
- ``summary.json`` never says ``completed`` for a run whose bag misses a step.

A SIGSTOPped launcher freezes only itself (docs/reliability.md, "A frozen launcher"):
nothing in the run watches it, so the run goes on to its horizon and its children end;
the launcher cannot report. The driver waits until the children are gone (or the bound
has passed), kills the launcher and reports the case as ``killed by the driver``; the
checks above then apply with no line and no summary required.

The table printed at the end gives, per (target kind, signal), the faults, the passes and
the seed of every failure. Exit code 0 when every fault passed, 1 otherwise, 2 for bad
arguments. Run directories of failed faults are kept (their path is printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

#: graph -> (scenario file, controller, observers, extra parameter files)
GRAPHS = {
    'region2-swtc': ('region2', 'swtc', (), ()),
    'table1': ('table1', 'openloop', ('smo', 'nfdo'), ()),
    'region3-qsmc': ('region3', 'qsmc', ('smo', 'nfdo'),
                     ('config/variants/corrected/qsmc_region3.yaml',)),
}
TARGET_KINDS = ('node', 'clock', 'recorder', 'launcher')
SIGNALS = {'SIGKILL': signal.SIGKILL, 'SIGTERM': signal.SIGTERM, 'SIGSTOP': signal.SIGSTOP}
#: The clock waits this long for the recorder to confirm a fault (progress.FAULT_CONFIRM_S).
FAULT_CONFIRM_S = 5.0
#: Wall seconds the processes of an ended run may take to be gone.
GONE_WITHIN_S = 10.0
#: Topics that are not one message per step (and every topic under /vswt/: events, the
#: run end, acknowledgements).
NON_STEP_TOPICS = ('/rosout', '/parameter_events')
#: Name of the environment variable that marks every process of one fault's run.
MARK_ENV = 'VSWT_CHAOS_MARK'


@dataclasses.dataclass
class Plan:
    """One fault: what is hit, how and when."""

    seed: int
    graph: str
    kind: str           # one of TARGET_KINDS
    target: str         # process name ('launcher' for the launcher)
    signal: str         # one of SIGNALS
    delay_s: float      # wall time after the graph is up


@dataclasses.dataclass
class Outcome:
    """What one fault did and which checks failed."""

    plan: Plan
    failures: list[str]
    exit_code: int | None = None
    last_line: str = ''
    ended_s: float | None = None        # from the fault to the launcher's exit
    phase: str = ''                     # 'during' the run, 'after' its work, or 'missed'
    steps_in_bag: int | None = None
    run_dir: str = ''


def plan_fault(seed: int, delay_max_s: float, kinds=TARGET_KINDS, signals=tuple(SIGNALS),
               graphs=tuple(GRAPHS)) -> Plan:
    """Return the fault of ``seed`` (the same seed and choices give the same plan).

    Parameters
    ----------
    seed : int
        The fault's own seed.
    delay_max_s : float
        Longest wall delay after the graph is up [s]; the delay is uniform in [0, this].
    kinds, signals, graphs : sequence of str
        What may be chosen.

    Returns
    -------
    Plan
        The fault.
    """
    rng = random.Random(seed)
    graph = rng.choice(list(graphs))
    kind = rng.choice(list(kinds))
    _scenario, controller, observers, _params = GRAPHS[graph]
    target = rng.choice(['wind', 'plant', controller, *observers]) if kind == 'node' else kind
    sig = rng.choice(list(signals))
    return Plan(seed, graph, kind, target, sig, round(rng.uniform(0.0, delay_max_s), 3))


def end_bound_s(step_timeout_s: float, margin_s: float, end_slack_s: float) -> float:
    """Return the wall time a run may take from a fault to the launcher's exit [s].

    The launcher's watchdog stops a run whose clock or recorder stands still beyond
    ``max(step_timeout, FAULT_CONFIRM_S) + margin`` (vswt_bringup.progress.progress_limits);
    the clock names a dead or frozen node within its step timeout. ``end_slack_s`` covers
    the orderly stop after that (the clock's run end, the launcher's stop sequence, the
    summary read from the bag).
    """
    return max(step_timeout_s, FAULT_CONFIRM_S) + margin_s + end_slack_s


def _scenario(plan: Plan, work: Path, horizon_s: float, step_timeout_s: float,
              margin_s: float) -> tuple[Path, list[str]]:
    scenario_name, controller, _observers, params = GRAPHS[plan.graph]
    with open(ROOT / 'config' / 'scenarios' / f'{scenario_name}.yaml') as f:
        data = yaml.safe_load(f)
    data['vswt']['ros__parameters']['controller'] = controller
    data['vswt']['ros__parameters']['progress_margin'] = margin_s
    data['clock']['ros__parameters'].update(horizon=horizon_s, step_timeout=step_timeout_s)
    path = work / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    extra = []
    for p in params:
        extra += ['--params', str(ROOT / p)]
    return path, extra


def _state(pid: int) -> str | None:
    """Scheduler state letter of ``pid``; None when it is gone (a zombie counts as gone)."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            letter = f.read().rsplit(b')', 1)[1].split()[0].decode()
    except (OSError, IndexError):
        return None
    return None if letter in ('Z', 'X') else letter


def marked_pids(mark: str) -> dict[int, str]:
    """Return pid -> command line of every live process whose environment holds ``mark``."""
    needle = f'{MARK_ENV}={mark}'.encode()
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        pid = int(entry)
        try:
            with open(f'/proc/{pid}/environ', 'rb') as f:
                if needle not in f.read().split(b'\0'):
                    continue
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace').strip()
        except OSError:
            continue
        if _state(pid) is not None:
            found[pid] = cmd
    return found


def _progress(run: Path, name: str) -> int | None:
    try:
        return int((run / 'progress' / f'{name}.txt').read_text())
    except (OSError, ValueError):
        return None


def _last_line(path: Path) -> str:
    try:
        lines = [ln.strip() for ln in path.read_text(errors='replace').splitlines()
                 if ln.strip()]
    except OSError:
        return ''
    return lines[-1] if lines else ''


def expected_words(plan: Plan) -> list[str] | None:
    """Return the words the launcher's last line must hold for ``plan`` (None: no line).

    A killed or frozen launcher prints nothing of the fault.
    """
    name, sig = plan.target, plan.signal
    if plan.kind == 'launcher':
        return None if sig in ('SIGKILL', 'SIGSTOP') else ['stopped by SIGTERM']
    if plan.kind == 'clock':
        return {'SIGKILL': ['clock killed by SIGKILL'],
                'SIGTERM': ['clock stopped by SIGTERM'],
                'SIGSTOP': ['clock made no progress', 'stopped']}[sig]
    if sig == 'SIGSTOP':
        if plan.kind == 'recorder':
            return ['recorder made no progress', 'stopped']
        return [f'{name} is frozen (state T, stopped)']
    what = 'died (killed by SIGKILL)' if sig == 'SIGKILL' else 'stopped by SIGTERM'
    return [f'node {name!r} {what}']


def bag_steps(bag_dir: Path, period_ns: int) -> tuple[dict[str, list[int]], bool]:
    """Return (step topic -> its steps in log-time order, truncated) read by vswt_bag.

    Raises whatever the reader raises on a bag it cannot read.
    """
    from vswt_bag import iter_messages, read_bag_summary
    summary = read_bag_summary(bag_dir)
    steps: dict[str, list[int]] = {}
    for topic, _type, log_ns, _data in iter_messages(bag_dir):
        if topic in NON_STEP_TOPICS or topic.startswith('/vswt/'):
            continue
        steps.setdefault(topic, []).append(log_ns // period_ns)
    return steps, bool(summary.truncated)


def check_bag(run: Path, plan: Plan, steps_expected: int, period_ns: int,
              summary: dict | None) -> tuple[list[str], int | None]:
    """Check the run's bag; return (failures, the steps every step topic holds)."""
    bag = run / 'bag'
    if not bag.is_dir() or not list(bag.glob('*.mcap')):
        return [f'no bag in {bag}'], None
    try:
        steps, truncated = bag_steps(bag, period_ns)
    except Exception as exc:     # any reader error is the finding
        return [f'bag not readable: {type(exc).__name__}: {exc}'], None
    failures = []
    if not steps or '/clock' not in steps:
        return ['the bag holds no /clock message'], 0
    for topic, got in steps.items():
        if sorted(got) != list(range(len(got))):
            dup = len(got) - len(set(got))
            failures.append(f'bag topic {topic}: steps not 0..{len(got) - 1} once each '
                            f'({dup} repeated, last {sorted(got)[-3:]})')
    complete = min(len(s) for s in steps.values())
    killed_recorder = plan.kind == 'recorder' and plan.signal == 'SIGKILL'
    if truncated and not killed_recorder and plan.kind != 'launcher':
        failures.append('the bag was left unclosed (truncated) though its recorder was not '
                        'killed')
    done = (summary or {}).get('steps_completed')
    if done is not None and not killed_recorder and complete < done:
        failures.append(f'the summary says {done} steps completed, the bag holds every '
                        f'step topic for {complete} only')
    return failures, complete


def run_fault(plan: Plan, args, work_root: Path) -> Outcome:
    """Run the graph of ``plan``, hit it, and check everything; return the outcome."""
    work = work_root / f'fault-{plan.seed}'
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    run = work / 'run'
    out = Outcome(plan, [], run_dir=str(run))
    scenario, extra = _scenario(plan, work, args.horizon, args.step_timeout, args.margin)
    mark = f'{plan.seed}-{uuid.uuid4().hex[:12]}'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env[MARK_ENV] = mark
    cmd = [str(BIN / 'vswt'), 'run', '--scenario', str(scenario), '--out', str(run),
           '--no-progress', *extra]
    stdout_path, stderr_path = work / 'stdout.txt', work / 'stderr.txt'
    bound = end_bound_s(args.step_timeout, args.margin, args.end_slack)
    with open(stdout_path, 'w') as so, open(stderr_path, 'w') as se:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=so, stderr=se,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                preexec_fn=_default_stop_signals)
    pids: dict[str, int] = {}
    try:
        up = _wait_up(proc, run, args.start_timeout)
        if up is None:
            code = proc.poll()
            what = (f'the run ended by itself before its first step (exit code {code})'
                    if code is not None else
                    f'the graph did not come up within {args.start_timeout:g} s')
            out.failures.append(f'{what}: {_last_line(stderr_path)}')
            out.exit_code, out.phase = code, 'no fault'
            return out
        pids = {**up, 'launcher': proc.pid}
        before = marked_pids(mark)            # every process of the run, before the fault
        time.sleep(plan.delay_s)
        at_fault = _progress(run, 'clock')
        victim = pids.get(plan.target)
        t_fault = time.monotonic()
        if victim is None:
            out.failures.append(f'no process {plan.target!r} in processes.json: {pids}')
            return out
        if _state(victim) is None:
            out.phase = 'missed'
        else:
            try:
                os.kill(victim, SIGNALS[plan.signal])
                out.phase = 'during'
            except ProcessLookupError:
                out.phase = 'missed'
        out.exit_code, driver_killed = _wait_end(proc, pids, plan, bound, t_fault)
        out.ended_s = round(time.monotonic() - t_fault, 2)
        if driver_killed:
            out.phase += ', launcher killed by the driver'
        elif out.exit_code is None:
            out.failures.append(f'the run did not end within {bound:g} s of the fault')
        # survivors, before any clean-up could kill them unseen
        survivors = _survivors(pids, before, mark)
        if survivors:
            out.failures.append('left running: ' + '; '.join(
                f'{p} {c[:80]}' for p, c in survivors.items()))
    finally:
        _clean_up(proc, pids, mark)
    out.last_line = _last_line(stderr_path)
    out.failures += _check_result(plan, out, run, at_fault, args)
    return out


def _default_stop_signals() -> None:
    """``preexec_fn``: SIGINT, SIGTERM, SIGHUP at their defaults (the driver may be nohup'd)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _wait_up(proc, run: Path, timeout_s: float) -> dict[str, int] | None:
    """Wait until step 0 is done and processes.json exists; return its pids (None: no)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        progress = _progress(run, 'clock')
        if progress is not None and progress >= 1 and (run / 'processes.json').exists():
            try:
                return json.loads((run / 'processes.json').read_text())
            except ValueError:
                pass
        time.sleep(0.05)
    return None


def _wait_end(proc, pids: dict, plan: Plan, bound_s: float, t_fault: float
              ) -> tuple[int | None, bool]:
    """Wait for the launcher within ``bound_s``; return (exit code, killed by the driver).

    A SIGSTOPped launcher is killed as soon as every child has ended (or at the bound).
    """
    frozen_launcher = plan.kind == 'launcher' and plan.signal == 'SIGSTOP'
    children = [p for n, p in pids.items() if n != 'launcher']
    while time.monotonic() - t_fault < bound_s:
        code = proc.poll()
        if code is not None:
            return code, False
        if frozen_launcher and all(_state(p) is None for p in children):
            break
        time.sleep(0.05)
    if not frozen_launcher:
        return None, False
    proc.kill()
    proc.wait()
    return proc.returncode, True


def _survivors(pids: dict, before: dict, mark: str) -> dict[int, str]:
    """Return the run's processes still alive :data:`GONE_WITHIN_S` from now."""
    watched = set(pids.values()) | set(before)
    deadline = time.monotonic() + GONE_WITHIN_S
    while time.monotonic() < deadline:
        alive = {p for p in watched if _state(p) is not None} | set(marked_pids(mark))
        if not alive:
            return {}
        time.sleep(0.1)
    left = marked_pids(mark)
    for p in watched:
        if _state(p) is not None and p not in left:
            left[p] = before.get(p, next((n for n, q in pids.items() if q == p), '?'))
    return left


def _clean_up(proc, pids: dict, mark: str) -> None:
    """Kill whatever of the run is left (after the checks counted it)."""
    for pid in set(pids.values()) | set(marked_pids(mark)):
        if _state(pid) is not None:
            for sig in (signal.SIGCONT, signal.SIGKILL):
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        pass


def _check_result(plan: Plan, out: Outcome, run: Path, at_fault: int | None, args
                  ) -> list[str]:
    """Return the failures of the checks after the run ended: exit code, line, summary, bag."""
    if out.exit_code is None:
        return []
    failures = []
    period_ns = 10_000_000
    steps_expected = int(round(args.horizon * 1e9 / period_ns))
    summary = None
    if (run / 'summary.json').exists():
        try:
            summary = json.loads((run / 'summary.json').read_text())
        except ValueError as exc:
            failures.append(f'summary.json not readable: {exc}')
    bag_failures, complete = check_bag(run, plan, steps_expected, period_ns, summary)
    failures += bag_failures
    out.steps_in_bag = complete
    full = complete is not None and complete >= steps_expected
    if out.exit_code == 0 and not full:
        failures.append(f'exit code 0 but the bag holds {complete} of {steps_expected} steps '
                        f'(progress at the fault: {at_fault})')
    status = (summary or {}).get('status', '')
    if status == 'completed' and (out.exit_code != 0 or not full):
        failures.append(f'summary says completed for a truncated run (exit code '
                        f'{out.exit_code}, {complete} of {steps_expected} steps in the bag)')
    if summary is not None and out.exit_code not in (0, None) \
            and summary.get('exit_code') != out.exit_code and plan.kind != 'launcher':
        failures.append(f"summary's exit code {summary.get('exit_code')} is not the "
                        f"launcher's {out.exit_code}")
    words = expected_words(plan)
    if out.exit_code != 0 and words is not None and out.phase == 'during':
        missing = [w for w in words if w not in out.last_line]
        if missing:
            failures.append(f'last stderr line does not say {missing}: {out.last_line!r}')
    return failures


def table(outcomes: list[Outcome]) -> str:
    """Return the per (target kind, signal) table: faults, passed, failed seeds."""
    rows = []
    header = f"{'target':<9} {'signal':<8} {'faults':>6} {'passed':>6} {'after':>5} " \
             f"{'max end s':>9}  failed seeds"
    rows.append(header)
    rows.append('-' * len(header))
    for kind in TARGET_KINDS:
        for sig in SIGNALS:
            cell = [o for o in outcomes if o.plan.kind == kind and o.plan.signal == sig]
            if not cell:
                continue
            passed = sum(not o.failures for o in cell)
            after = sum(o.phase.startswith('missed') or (o.exit_code == 0) for o in cell)
            ends = [o.ended_s for o in cell if o.ended_s is not None]
            failed = ' '.join(str(o.plan.seed) for o in cell if o.failures) or '-'
            rows.append(f'{kind:<9} {sig:<8} {len(cell):>6} {passed:>6} {after:>5} '
                        f'{max(ends) if ends else float("nan"):>9.1f}  {failed}')
    total = len(outcomes)
    passed = sum(not o.failures for o in outcomes)
    rows.append('-' * len(header))
    rows.append(f"{'all':<18} {total:>6} {passed:>6}")
    return '\n'.join(rows)


def _report(paths: list[Path]) -> int:
    """Print the table of the outcomes in ``paths`` (``--json`` files); return 1 on a failure."""
    outcomes = []
    for path in paths:
        try:
            records = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            _usage(f'--report {path}: cannot read it ({exc}); give a file written by --json')
        for r in records:
            outcomes.append(Outcome(**{**r, 'plan': Plan(**r['plan'])}))
    outcomes.sort(key=lambda o: o.plan.seed)
    for o in outcomes:
        if o.failures:
            print(f'seed {o.plan.seed} {o.plan.graph} {o.plan.target} {o.plan.signal} '
                  f'+{o.plan.delay_s:.2f} s: ' + ' | '.join(o.failures))
    print(table(outcomes))
    return 1 if any(o.failures for o in outcomes) else 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    p.add_argument('-n', type=int, default=100, help='faults to run (default 100)')
    p.add_argument('--seed', type=int, default=1, help='seed of the sequence (fault i: '
                   'seed * 1000 + i)')
    p.add_argument('--first', type=int, default=0, metavar='I',
                   help='start at fault I of the sequence (default 0): two drivers can '
                        'share one sequence')
    p.add_argument('--report', type=Path, nargs='+', default=None, metavar='JSON',
                   help='print the table of outcomes written by --json (one or more '
                        'files) and run nothing')
    p.add_argument('--one', type=int, default=None, metavar='FAULT_SEED',
                   help='run the fault of this seed alone (as printed for a failure)')
    p.add_argument('--horizon', type=float, default=8.0,
                   help='simulated horizon of each run [s] (default 8)')
    p.add_argument('--step-timeout', type=float, default=8.0,
                   help="the clock's step timeout [wall s] (default 8)")
    p.add_argument('--margin', type=float, default=3.0,
                   help="the launcher's progress_margin [wall s] (default 3)")
    p.add_argument('--end-slack', type=float, default=40.0,
                   help='wall s granted beyond the watchdog limit for the orderly stop '
                        '(default 40)')
    p.add_argument('--delay-max', type=float, default=6.0,
                   help='longest delay of a fault after the graph is up [wall s]; some '
                        'land after the run is done (default 6)')
    p.add_argument('--start-timeout', type=float, default=120.0,
                   help='wall s a graph may take to come up (default 120)')
    p.add_argument('--targets', default=','.join(TARGET_KINDS),
                   help=f'target kinds to choose from (default {",".join(TARGET_KINDS)})')
    p.add_argument('--signals', default=','.join(SIGNALS),
                   help=f'signals to choose from (default {",".join(SIGNALS)})')
    p.add_argument('--graphs', default=','.join(GRAPHS),
                   help=f'graphs to choose from (default {",".join(GRAPHS)})')
    p.add_argument('--out', type=Path, default=None,
                   help='directory of the runs (default: a temporary one); failed faults '
                        'are kept there, passed ones removed')
    p.add_argument('--json', type=Path, default=None, help='write every outcome here')
    return p


def _choices(text: str, allowed, what: str) -> tuple[str, ...]:
    chosen = tuple(t.strip() for t in text.split(',') if t.strip())
    bad = [t for t in chosen if t not in allowed]
    if bad or not chosen:
        _usage(f'--{what}: unknown {",".join(bad) or "(none given)"}; choose from '
               f'{",".join(allowed)}')
    return chosen


def _usage(message: str):
    print(f'chaos: {message}', file=sys.stderr)
    sys.exit(2)


def main(argv=None) -> int:
    """Run the faults, print one line each and the table; return the exit code."""
    args = _parser().parse_args(argv)
    if args.report:
        return _report(args.report)
    if args.n < 1:
        _usage(f'-n {args.n}: give at least 1 fault')
    for name in ('horizon', 'step_timeout', 'margin', 'end_slack', 'start_timeout'):
        if getattr(args, name) <= 0:
            _usage(f'--{name.replace("_", "-")} {getattr(args, name)}: give a positive '
                   f'number of seconds')
    if args.delay_max < 0:
        _usage(f'--delay-max {args.delay_max}: give 0 or more seconds')
    kinds = _choices(args.targets, TARGET_KINDS, 'targets')
    sigs = _choices(args.signals, tuple(SIGNALS), 'signals')
    graphs = _choices(args.graphs, tuple(GRAPHS), 'graphs')
    if not 0 <= args.first < args.n:
        _usage(f'--first {args.first}: give 0 .. {args.n - 1} (a fault of the -n sequence)')
    seeds = [args.one] if args.one is not None else \
        [args.seed * 1000 + i for i in range(args.first, args.n)]
    own_tmp = args.out is None
    work_root = Path(tempfile.mkdtemp(prefix='vswt-chaos-')) if own_tmp else args.out
    work_root.mkdir(parents=True, exist_ok=True)
    bound = end_bound_s(args.step_timeout, args.margin, args.end_slack)
    print(f'chaos: {len(seeds)} fault(s), seed {args.seed}, horizon {args.horizon:g} s, step '
          f'timeout {args.step_timeout:g} s, margin {args.margin:g} s, end bound {bound:g} s; '
          f'runs in {work_root}', flush=True)
    outcomes = []
    t0 = time.monotonic()
    for i, seed in enumerate(seeds):
        plan = plan_fault(seed, args.delay_max, kinds, sigs, graphs)
        outcome = run_fault(plan, args, work_root)
        outcomes.append(outcome)
        if args.json:                  # after each fault: a driver stopped keeps its record
            args.json.write_text(json.dumps([dataclasses.asdict(o) for o in outcomes],
                                            indent=1))
        verdict = 'ok' if not outcome.failures else 'FAIL: ' + ' | '.join(outcome.failures)
        print(f'[{i + 1}/{len(seeds)}] seed {seed} {plan.graph} {plan.target} {plan.signal} '
              f'+{plan.delay_s:.2f} s: exit {outcome.exit_code}, ended {outcome.ended_s} s, '
              f'{outcome.phase}, bag {outcome.steps_in_bag} steps; {verdict}', flush=True)
        if outcome.failures:
            print(f'    last line: {outcome.last_line}\n    kept: {outcome.run_dir}',
                  flush=True)
        else:
            shutil.rmtree(Path(outcome.run_dir).parent, ignore_errors=True)
    print(f'\nchaos: {len(seeds)} fault(s) in {time.monotonic() - t0:.0f} s\n'
          f'{table(outcomes)}', flush=True)
    failed = [o for o in outcomes if o.failures]
    if failed:
        print('re-run one alone: python tools/chaos.py --one SEED (same other arguments)')
    if own_tmp and not failed:
        shutil.rmtree(work_root, ignore_errors=True)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())

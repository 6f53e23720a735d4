"""``vswt replay --rerun NODE[,NODE]``: re-run observer/controller nodes on a recorded bag.

Fresh nodes (``vswt-NODE``) and a recorder start on a private ROS domain under a
:class:`~.supervisor.Supervisor`; the player feeds the nodes the recorded control-side
inputs in lockstep (never ``/truth/*``, never the nodes' own outputs), the recorder writes
a new run directory, and the new outputs are compared with the recorded ones, message by
message (:func:`compare_topics`).
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

import vswt_bag as bagmod
from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.nodes import NODES, names_of

from .graph import write_params_file
from .launch import prepare_out
from .replay_plan import (
    RECORDER_NAME,
    Plan,
    ReplayError,
    ReplayOptions,
    build_plan,
    finish,
    init_rclpy,
    make_player,
    print_notes,
)
from .supervisor import END_GRACE_S, DomainReservation, Supervisor, program, ros_environment


def same_cdr(x: bytes, y: bytes) -> bool:
    """Tell whether two payloads are equal, or equal up to trailing alignment padding.

    The padding: the <= 3 zero bytes that Fast DDS adds to a sample sent between processes (and not
    to one delivered within a process).
    """
    if x == y:
        return True
    short, long_ = sorted((x, y), key=len)
    tail = long_[len(short):]
    return long_.startswith(short) and len(tail) <= 3 and not any(tail)


def compare_topics(new_bag, old_bag, names, end_ns=None) -> dict:
    """Per topic: how many recorded messages the new bag reproduces, by log time.

    ``identical`` counts equal bytes, ``padding_only`` those equal up to trailing alignment
    padding, ``different`` the others; ``missing`` recorded messages (before ``end_ns``)
    the new bag lacks and ``extra`` new ones the recording lacks.
    """
    def load(path):
        out: dict[str, dict[int, list[bytes]]] = {n: {} for n in names}
        for topic, _t, log_ns, data in bagmod.iter_messages(path, list(names)):
            if end_ns is None or log_ns < end_ns:
                out[topic].setdefault(log_ns, []).append(data)
        return out

    new, old = load(new_bag), load(old_bag)
    result = {}
    for name in names:
        a, b = new[name], old[name]
        r: dict[str, Any] = {
            'recorded': sum(len(v) for v in b.values()),
            'rerun': sum(len(v) for v in a.values()),
            'identical': 0, 'padding_only': 0, 'different': 0, 'missing': 0, 'extra': 0}
        first_difference_s: float | None = None
        for stamp in sorted(set(a) | set(b)):
            xs, ys = a.get(stamp, []), b.get(stamp, [])
            for x, y in zip(xs, ys, strict=False):
                if x == y:
                    r['identical'] += 1
                elif same_cdr(x, y):
                    r['padding_only'] += 1
                else:
                    r['different'] += 1
                    if first_difference_s is None:
                        first_difference_s = stamp * 1e-9
            r['missing'] += max(0, len(ys) - len(xs))
            r['extra'] += max(0, len(xs) - len(ys))
        r['first_difference_s'] = first_difference_s
        r['reproduced'] = (r['different'] == 0 and r['missing'] == 0 and r['extra'] == 0
                           and r['recorded'] > 0)
        result[name] = r
    return result


def comparison_lines(cmp: dict) -> list[str]:
    """Return the comparison of re-run and recorded payloads as text lines."""
    lines = []
    for name, r in cmp.items():
        if r['reproduced']:
            how = 'bit for bit' if r['padding_only'] == 0 else (
                f'({r["identical"]} bit for bit, {r["padding_only"]} equal but for the trailing '
                'alignment padding a sample delivered within one process lacks)')
            lines.append(f'  {name}: {r["identical"] + r["padding_only"]} of {r["recorded"]} '
                         f'recorded messages reproduced {how}')
        else:
            first = (f', first difference at t = {r["first_difference_s"]:.3f} s'
                     if r['first_difference_s'] is not None else '')
            lines.append(f'  {name}: DIFFERS from the recording: {r["different"]} different, '
                         f'{r["missing"]} missing, {r["extra"]} extra of {r["recorded"]} '
                         f'recorded{first}')
    return lines


#: The kinds of nodes ``--rerun`` can step (the node table's ``kind``).
RERUN_KINDS = ('observer', 'controller')


def rerun_choices() -> list[str]:
    """Return the nodes ``--rerun`` accepts: the observers, then the controllers."""
    return [n for kind in RERUN_KINDS for n in names_of(kind)]


def outputs_of(name: str) -> tuple[str, ...]:
    """Return the step topics node ``name`` publishes when re-run (() if none).

    With the default parameters (:meth:`vswt_common.nodes.NodeSpec.endpoints`).
    """
    spec = NODES.get(name)
    if spec is None or spec.kind not in RERUN_KINDS:
        return ()
    return tuple(spec.endpoints()[0])


def _rerun_nodes(text: str) -> list[str]:
    names = [n for n in re.split(r'[,\s]+', text.strip()) if n]
    known = rerun_choices()
    if not names:
        raise ReplayError('--rerun needs a node name, e.g. --rerun smo')
    for n in names:
        if n not in known:
            raise ReplayError(f'--rerun {n}: not an observer or controller node; choose '
                              f'from {", ".join(known)}')
    if sum(1 for n in names if outputs_of(n) == (topics.COMMAND,)) > 1:
        raise ReplayError('--rerun: at most one controller (they all publish /command)')
    return list(dict.fromkeys(names))


def _run_dir_summary(bag_dir: Path) -> dict:
    from vswt_analysis.report import read_run_summary
    return read_run_summary(bag_dir)


def _find_file(given: str | None, recorded: str | None, what: str, flag: str,
               fallback: str | None = None) -> str:
    from vswt_common.config import find_config
    for candidate in (given, recorded):
        if candidate:
            if os.path.isfile(candidate):
                return os.path.abspath(candidate)
            if candidate is given:
                raise ReplayError(f'{flag} {given}: no such file')
    if fallback:
        try:
            return find_config(fallback)
        except ConfigError:
            pass
    raise ReplayError(f'no {what} for the re-run: the bag\'s run directory names none (or it '
                      f'was moved); pass {flag} FILE')


def _complete_steps(plan: Plan) -> list:
    """Return every step of the window.

    A truncated bag may end in a step whose inputs are only partly there: it is dropped (with a
    warning).
    """
    steps = list(plan.groups())
    wanted = set().union(*({t for t, _ in msgs} for _, msgs in steps)) if steps else set()
    dropped = 0
    while steps and {t for t, _ in steps[-1][1]} != wanted:
        steps.pop()
        dropped += 1
    if dropped:
        print(f'vswt replay: warning: dropped the last {dropped} step(s): they lack some of '
              f'the inputs (truncated bag)', file=sys.stderr)
    if not steps:
        raise ReplayError('no step of the bag holds all of its inputs')
    return steps


def _recorded_parameter_files(bag_dir: Path, recorded: dict) -> list[str]:
    """Return the parameter files of the recorded run after its scenario.

    The extra files its summary names (a re-run's summary: the files it was run with), if they still
    exist, and its launch.yaml (the launcher's overrides).
    """
    from vswt_analysis.report import run_dir_of
    files = []
    named = [*(recorded.get('extra_files') or []), *(recorded.get('recorded_params_files') or []),
             *(recorded.get('params_files') or [])]
    for f in dict.fromkeys(named):
        if not os.path.isfile(f):
            raise ReplayError(f'the recorded run used the parameter file {f}, which is gone; '
                              'restore it or pass the parameters with --params-file')
        files.append(os.path.abspath(f))
    rd = run_dir_of(bag_dir)
    if rd is not None and (rd / 'launch.yaml').is_file():
        files.append(str((rd / 'launch.yaml').resolve()))
    return files


def rerun(options: ReplayOptions) -> int:
    """Re-run nodes on the recorded inputs (``vswt replay --rerun``); return the exit code."""
    from vswt_common.config import load_params_file, params_from_data
    from vswt_common.lockstep import NodeSetup, period_to_ns


    nodes = _rerun_nodes(options.rerun or '')
    if options.start_offset:
        raise ReplayError('--start-offset cannot be combined with --rerun: a re-run starts '
                          'at the first step, where the node\'s initial state belongs')
    if options.loop:
        raise ReplayError('--loop cannot be combined with --rerun')
    if options.clock is not None and options.clock > 0:
        raise ReplayError('--clock HZ cannot be combined with --rerun: a re-run publishes '
                          '/clock at every recorded step')
    outputs = [t for n in nodes for t in outputs_of(n)]
    plan = build_plan(options, rerun_outputs=outputs)
    assert plan.period_ns is not None          # build_plan takes it from the bag for a re-run
    first = next(plan.groups(), None)
    if first is None:
        raise ReplayError(f'no input messages to re-run on in {plan.bag_dir}')
    if first[0] % plan.period_ns or first[0] // plan.period_ns != 0:
        raise ReplayError(f'the bag\'s inputs start at t = {first[0] * 1e-9:.3f} s, not at '
                          'step 0; a re-run needs the bag of a whole run')
    print_notes(plan)

    recorded = _run_dir_summary(plan.bag_dir)
    turbine_file = _find_file(options.turbine, recorded.get('turbine_file'), 'turbine file',
                              '--turbine', fallback='turbine.yaml')
    scenario_file = _find_file(options.scenario, recorded.get('scenario_file'), 'scenario',
                               '--scenario')
    extra = [os.path.abspath(p) for p in options.params_files]
    for p in extra:
        if not os.path.isfile(p):
            raise ReplayError(f'--params-file {p}: no such file')
    # The recorded run's own parameter files, in the order vswt run gave them: the scenario's
    # extra files and the launcher's overrides (launch.yaml: e.g. `/** uncertainty` of a
    # table1 case); the re-run's --params-file files come after them and win.
    recorded_files = _recorded_parameter_files(plan.bag_dir, recorded)
    out = options.out or os.path.join('runs', f'rerun-{"-".join(nodes)}-'
                                           f'{time.strftime("%Y%m%d-%H%M%S")}')
    out = os.path.abspath(out)
    bag_out = os.path.join(out, 'bag')
    required = list(dict.fromkeys([topics.CLOCK] + list(plan.types) + outputs))
    launch_params = {
        RECORDER_NAME: {'ros__parameters': {
            'bag_dir': bag_out, 'topics': required, 'step_topics': required}},
    }
    launch_file = os.path.join(out, 'launch.yaml')
    node_files = [turbine_file, scenario_file] + recorded_files + extra
    recorder_files = [turbine_file, scenario_file]
    launch_pf = params_from_data(launch_params, launch_file)
    loaded = {f: load_params_file(f) for f in node_files}
    setups = {n: NodeSetup(n, [loaded[f] for f in node_files] + [launch_pf]) for n in nodes}
    setups[RECORDER_NAME] = NodeSetup(RECORDER_NAME,
                                      [loaded[f] for f in recorder_files] + [launch_pf])
    for n in nodes + [RECORDER_NAME]:
        cp = setups[n].values['control_period']
        if period_to_ns(cp) != plan.period_ns:
            raise ReplayError(f'{n}: control_period {cp:g} s does not match the bag\'s step '
                              f'{plan.period_ns * 1e-9:g} s; pass the scenario of the recorded '
                              'run with --scenario')
    for n in nodes + [RECORDER_NAME]:
        program(n)                     # every console script is there before anything starts
    prepare_out(out)
    write_params_file(launch_file, launch_params)

    reservation = DomainReservation(options.domain_id)
    domain = reservation.domain_id
    env = ros_environment(domain)
    os.environ.update(env)
    sup = Supervisor(os.path.join(out, 'logs'), env, reservation.fds)
    result = None
    t0 = time.monotonic()
    rclpy = None
    player = None
    try:
        for name in [RECORDER_NAME] + nodes:
            files = (recorder_files if name == RECORDER_NAME else node_files) + [launch_file]
            sup.start(name, ['--ros-args'] + [a for f in files for a in ('--params-file', f)])
        steps = _complete_steps(plan)          # while the nodes start
        rclpy = init_rclpy()
        player = make_player(plan, options, expect=nodes, expect_topics=outputs,
                             recorder=RECORDER_NAME, watch=sup.exited)
        print(f'vswt replay: re-running {", ".join(nodes)} on {len(steps)} steps of '
              f'{plan.bag_dir} (inputs {", ".join(plan.types)}; ROS_DOMAIN_ID {domain})',
              file=sys.stderr, flush=True)
        result = player.play(lambda: iter(steps))
        player.end_run()
        sup.wait(END_GRACE_S)                  # the nodes end with the run by themselves
    finally:
        if player is not None:
            player.close()
        if rclpy is not None and rclpy.ok():
            rclpy.shutdown()
        sup.stop()
        reservation.release()
    wall = time.monotonic() - t0
    cmp = {}
    lines = []
    if os.path.isdir(bag_out) and result.steps:
        try:
            end_ns = (result.last_ns or 0) + 1
            cmp = compare_topics(bag_out, plan.bag_dir, outputs, end_ns=end_ns)
            lines = comparison_lines(cmp)
        except bagmod.BagError as exc:
            lines = [f'  the new bag is not readable: {exc}']
    region = setups[nodes[0]].values.get('region')
    summary = {
        'mode': 'rerun', 'rerun': nodes, 'source_bag': str(plan.bag_dir),
        'scenario_file': scenario_file, 'turbine_file': turbine_file,
        'recorded_params_files': recorded_files, 'params_files': extra,
        'region': region, 'control_period': plan.period_ns * 1e-9, 'domain_id': domain,
        'exit_code': result.exit_code,
        'status': 'completed' if result.exit_code == 0 else f'FAILED ({result.message})',
        'steps': result.steps, 'steps_total': len(steps), 'wall_time_s': wall,
        'stepping_time_s': result.wall_time,
        'steps_per_second': result.steps / result.wall_time if result.wall_time > 0 else 0.0,
        'inputs': list(plan.types), 'outputs': outputs, 'comparison': cmp,
        'bag': bag_out, 'logs': os.path.join(out, 'logs'),
    }
    with open(os.path.join(out, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2)
    lines.append(f'  bag {bag_out}   logs {os.path.join(out, "logs")}')
    lines.append(f'  compare with the ground truth: vswt report {out} --truth {plan.bag_dir}')
    code = finish(result, lines)
    if code == 0 and options.check_identical and not all(r['reproduced'] for r in cmp.values()):
        print('vswt replay: the re-run outputs differ from the recorded ones', file=sys.stderr)
        code = 1
    return code


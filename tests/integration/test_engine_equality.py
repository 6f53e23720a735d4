"""The core engine gives the graph's numbers bit for bit (`vswt run --engine core`).

Each case runs 20 s through the distributed graph, through the composed graph and in the
core engine; every step topic is compared message by message, every float64 field bit for
bit. The covering cases (tests/integration/engine_cases.py) cover every built-in law in
each of its regions, each control-side wind and both uncertainty settings; the laws with
the observers are in test_engine_equality_observers.py. ``python -m
vswt_bringup.engine_check`` runs all 66 cases.
"""

import json

import numpy as np
import pytest
from helpers import ROOT, assert_one_line_error, run_cli

from vswt_bringup.engine_check import CASES, Case, scenario_files

from engine_cases import COVERING, OBSERVED, assert_engine_equals_both_graphs


def test_the_covering_cases_are_cases():
    assert set(COVERING) <= set(CASES)
    assert {(c.controller, c.region) for c in COVERING} == {
        (c.controller, c.region) for c in CASES}
    assert {c.wind_measurement for c in COVERING} == {'true', 'anemometer', 'estimator'}
    assert {c.uncertainty for c in COVERING} == {False, True}


@pytest.mark.parametrize('case', [c for c in COVERING if c.controller not in OBSERVED],
                         ids=lambda c: c.name)
def test_engine_equals_both_graphs(tmp_path, case):
    assert_engine_equals_both_graphs(tmp_path, case)


def _summary(proc):
    assert proc.returncode in (0, 3), proc.stderr[-2000:]
    return json.loads(proc.stdout)


def test_core_run_writes_the_graph_summary_and_series(tmp_path):
    from vswt_analysis.series import read_series
    case = Case('qsmc', 2, True, 'true')
    scenario, extra = scenario_files(case, 12.0, str(tmp_path))
    common = ['run', '--scenario', scenario, '--controller', 'qsmc', '--no-progress',
              '--json'] + [a for f in extra for a in ('--params', f)]
    graph = _summary(run_cli(common + ['--out', tmp_path / 'graph',
                                       '--series', tmp_path / 'graph.npz']))
    core = _summary(run_cli(common + ['--engine', 'core', '--out', tmp_path / 'core',
                                      '--series', tmp_path / 'core.npz', '--bag', 'failed']))
    assert core['mode'] == 'core' and graph['mode'] == 'distributed'
    assert core['core_loop'] == 'compiled' and 'core_loop' not in graph
    assert core['status'] == graph['status'] == 'completed'
    assert core['metrics'] == graph['metrics']          # every figure, to the last bit
    assert core['steps_completed'] == graph['steps_completed'] == 1200
    a, b = read_series(tmp_path / 'core.npz'), read_series(tmp_path / 'graph.npz')
    assert set(a) == set(b)
    for topic in a:
        assert np.array_equal(a[topic].stamps, b[topic].stamps)
        assert np.array_equal(a[topic].time, b[topic].time)
        for name in b[topic].values:
            assert np.array_equal(a[topic][name], b[topic][name], equal_nan=True), \
                (topic, name)
    assert not (tmp_path / 'core' / 'bag').exists()        # --bag failed: a completed run
    assert core['bag'] == ''                                # writes none


def test_a_fault_stops_both_at_the_same_step_with_the_same_message(tmp_path):
    """The literal PI of eq. (85) runs away in Region III: the plant's overspeed fault."""
    out = {}
    for engine in ('graph', 'core'):
        proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'region3.yaml',
                        '--controller', 'pi', '--horizon', '12', '--params',
                        ROOT / 'config' / 'variants' / 'literal' / 'pi.yaml', '--engine', engine,
                        '--out', tmp_path / engine, '--no-progress', '--json']
                       + (['--bag', 'failed'] if engine == 'core' else []))
        assert proc.returncode == 3, proc.stderr[-2000:]
        out[engine] = json.loads(proc.stdout)
    graph, core = out['graph'], out['core']
    assert 'by plant: plant: rotor' in graph['stop_reason']
    assert core['stop_reason'] == graph['stop_reason']
    assert core['stopped_after_step'] == graph['stopped_after_step'] < 1200
    assert core['exit_code'] == graph['exit_code'] == 3
    assert core['metrics'] == graph['metrics']
    # --bag failed: the stopped run's bag holds the graph's payloads of every step up to the
    # faulted one (the graph's clock may have started the next step before the fault came)
    fault_ns = (core['stopped_after_step'] + 1) * 10_000_000
    graph_msgs, core_msgs = (_payloads(tmp_path / e / 'bag') for e in ('graph', 'core'))
    assert sorted(core_msgs) == sorted(graph_msgs)
    for topic, by_stamp in graph_msgs.items():
        assert core_msgs[topic] == {k: v for k, v in by_stamp.items() if k <= fault_ns}, topic
    assert max(core_msgs['/command']) == fault_ns      # the faulted step's command too


@pytest.mark.parametrize('args, text', [
    (['--controller-cmd', 'python3 -c pass'], 'runs only in the graph; use --engine graph'),
    (['--controller', 'external'], 'runs only in the graph; use --engine graph'),
    (['--composed'], '--composed is an option of the node graph'),
    (['--realtime'], '--realtime is an option of the node graph'),
])
def test_what_the_core_engine_cannot_run_is_one_line(tmp_path, args, text):
    out = tmp_path / 'run'
    proc = run_cli(['run', '--engine', 'core', '--horizon', '1', '--out', out] + args)
    assert_one_line_error(proc, text, out)


def _payloads(bag_dir):
    """Topic -> {stamp [ns]: CDR bytes} of a bag's step topics (vswt_bag's reader)."""
    from vswt_bag import iter_messages
    from vswt_bringup.engine_bag import TYPES
    from vswt_common.lockstep import leading_stamp_ns
    out = {}
    for topic, _, _, data in iter_messages(bag_dir):
        if topic in TYPES:
            out.setdefault(topic, {})[leading_stamp_ns(data)] = bytes(data)
    return out


def test_core_bag_holds_the_graph_payloads_byte_for_byte_and_replays(tmp_path):
    case = Case('qsmc', 3, True, 'estimator')
    scenario, extra = scenario_files(case, 5.0, str(tmp_path))
    common = ['run', '--scenario', scenario, '--controller', 'qsmc', '--wind-measurement',
              'estimator', '--no-progress', '--json'] + [a for f in extra
                                                         for a in ('--params', f)]
    _summary(run_cli(common + ['--out', tmp_path / 'graph']))
    core = _summary(run_cli(common + ['--engine', 'core', '--bag', '--out', tmp_path / 'core']))
    assert core['bag'] == str(tmp_path / 'core' / 'bag')
    graph_msgs, core_msgs = _payloads(tmp_path / 'graph' / 'bag'), _payloads(core['bag'])
    assert sorted(core_msgs) == sorted(graph_msgs)
    compared = 0
    for topic, by_stamp in graph_msgs.items():
        assert len(by_stamp) == 500, topic
        assert core_msgs[topic] == by_stamp, topic
        compared += len(by_stamp)
    assert compared == 8 * 500        # /clock and seven step topics
    # a graph node fed from the core engine's bag gives its commands again, bit for bit
    proc = run_cli(['replay', tmp_path / 'core', '--rerun', 'qsmc', '--check-identical',
                    '--out', tmp_path / 'rerun'])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '/command: 500 of 500 recorded messages reproduced bit for bit' in proc.stdout

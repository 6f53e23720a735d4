"""The core engine's compiled loop gives the Python loop's numbers bit for bit (no ROS).

The Python loop of :class:`vswt_bringup.engine.CoreLoop` is proven equal to both graphs
(tests/integration/test_engine_equality*.py). Here the same cases run twice in the core
engine, with the compiled loop (:mod:`vswt_bringup.engine_kernel`) and without it
(``VSWT_ENGINE_KERNEL=0``), and every recorded float64 is compared bit for bit, with the
exit code, the fault's message and step, and the count of every topic's messages. The
horizons cross the kernel's 1,000-step chunks.
"""

import numpy as np
import pytest

from vswt_bringup import engine, engine_kernel
from vswt_bringup.engine_check import Case, record_core, scenario_files

CASES = [
    Case('swtc', 2, False, 'true'),
    Case('swtc', 2, True, 'true'),
    Case('qsmc', 2, True, 'true'),
    Case('qsmc', 3, False, 'true'),
    Case('smc', 2, False, 'true'),
    Case('smc', 3, True, 'true'),
    Case('qsmc', 3, True, 'true', 'turbulent'),     # the rotor-effective wind
    Case('pi', 3, True, 'true'),
    Case('pi', 3, False, 'anemometer'),             # its seeded noise
    Case('swtc', 2, True, 'anemometer'),
    Case('smc', 3, False, 'anemometer', 'turbulent'),
    Case('qsmc', 2, False, 'estimator'),
    Case('swtc', 2, False, 'estimator'),
    Case('pi', 3, True, 'estimator', 'turbulent'),
    Case('qft', 2, True, 'true'),
    Case('qft', 3, False, 'anemometer'),
    Case('qft', 2, False, 'estimator', 'turbulent'),
    # the full-range laws on the through-rated step: a switch up and one down
    Case('swtc_pi', 0, False, 'true'),
    Case('swtc_pi', 0, True, 'estimator'),
    Case('qft_full', 0, True, 'anemometer'),
    Case('qft_full', 0, False, 'true'),
    Case('smc_full', 0, True, 'estimator'),
    Case('qsmc_full', 0, False, 'true'),
    Case('qsmc_full', 0, True, 'anemometer'),
    Case('rosco', 2, False, 'true'),                # NREL's ROSCO, its DISCON library
    Case('rosco', 3, True, 'anemometer'),
    Case('rosco', 3, False, 'estimator', 'turbulent'),
    Case('openloop', 2, True, 'true'),              # the SMO test input: pitch(t), torque(t)
    Case('openloop', 2, False, 'anemometer'),
    Case('swtc', 3, False, 'true'),                 # no pitch in Region III: an overspeed
]


def _run(case, tmp_path, monkeypatch, compiled: bool, horizon: float = 12.0):
    monkeypatch.setenv('VSWT_ENGINE_KERNEL', '1' if compiled else '0')
    scenario, extra = scenario_files(case, horizon, str(tmp_path))
    stats: dict = {}
    code, message, recording, _ = record_core(scenario, case.controller, extra,
                                              case.wind_measurement, stats)
    return code, message, recording, stats


def _differences(a, b) -> tuple[int, list[str]]:
    """Compare two recordings value by value: (values compared, what differs)."""
    compared, differ = 0, []
    for topic, names in engine.FIELDS_OF.items():
        if a.count(topic) != b.count(topic):
            differ.append(f'{topic}: {a.count(topic)} against {b.count(topic)} messages')
            continue
        for name in names:
            x = np.ascontiguousarray(a.column(topic, name), dtype=np.float64)
            y = np.ascontiguousarray(b.column(topic, name), dtype=np.float64)
            compared += x.size
            same = x.view(np.int64) == y.view(np.int64)
            if not same.all():
                differ.append(f'{topic}.{name}: {int((~same).sum())} values')
    return compared, differ


@pytest.mark.parametrize('case', CASES, ids=lambda c: c.name)
def test_the_compiled_loop_equals_the_python_loop(case, tmp_path, monkeypatch):
    horizon = 20.0 if case.region == 0 else 12.0     # the through-rated step's two switches
    code, message, compiled, stats = _run(case, tmp_path, monkeypatch, True, horizon)
    code_py, message_py, python, stats_py = _run(case, tmp_path, monkeypatch, False, horizon)
    assert stats['loop'] == 'compiled'
    assert stats_py['loop'] == 'python (VSWT_ENGINE_KERNEL=0)'
    assert (code, message, stats['steps']) == (code_py, message_py, stats_py['steps'])
    compared, differ = _differences(compiled, python)
    assert differ == []
    steps = python.count('/command')
    assert compared >= steps * 36     # 36 values a step without the observers, 54 with
    if case.region == 3 and case.controller == 'swtc':
        assert code == engine.EXIT_FAULT and 'rotor overspeed' in message, message
        assert python.count('/truth/plant_state') == stats['steps'] + 1
    else:
        assert code == 0 and steps == round(horizon / 0.01)
    # a full-range law's switches of region: the law's step of each runs in Python (the
    # anemometer, in the rotor's wake, may read too little wind to switch up)
    if case.region != 0:
        assert stats['python_law_steps'] == 0
    elif case.wind_measurement != 'anemometer':
        assert stats['python_law_steps'] >= 2, stats['python_law_steps']


def test_a_compiled_run_carries_its_state_into_the_objects(tmp_path, monkeypatch):
    """After the kernel, the step objects hold the state the Python loop would leave."""
    case = Case('qsmc', 2, True, 'true')
    scenario, extra = scenario_files(case, 3.0, str(tmp_path))
    from vswt_bringup.engine_check import core_loop
    loops = {}
    for compiled in (True, False):
        monkeypatch.setenv('VSWT_ENGINE_KERNEL', '1' if compiled else '0')
        loop = core_loop(scenario, case.controller, extra, case.wind_measurement)
        assert loop.run() == 0
        loops[compiled] = loop
    a, b = loops[True], loops[False]
    assert a.plant.sim.time == b.plant.sim.time
    assert a.plant.sim.state.tobytes() == b.plant.sim.state.tobytes()
    assert a.plant.applied.tobytes() == b.plant.applied.tobytes()
    assert a.smo.observer.time == b.smo.observer.time
    assert a.smo.innovation == b.smo.innovation
    assert a.nfdo.observer.time == b.nfdo.observer.time
    assert a.law.law.command() == b.law.law.command()
    assert a.u_held.tobytes() == b.u_held.tobytes() and a.wind_prev == b.wind_prev


def test_a_law_without_a_compiled_step_runs_in_python():
    """A law step class the kernel does not know (e.g. one registered in the node table)."""
    from types import SimpleNamespace

    from vswt_controller.steps import LawStep, SwtcStep

    class ConstantTorque(LawStep):
        def compute(self, time_s, inputs):
            return 0.0, 1.0e4

    def loop(law):
        return SimpleNamespace(wind=SimpleNamespace(publish_control_wind=True),
                               anemometer=None, estimator=None, law=law, controller='mine',
                               smo=None, nfdo=None, plant=SimpleNamespace(period_s=0.01),
                               period_s=0.01)
    law = object.__new__(ConstantTorque)
    assert engine_kernel.unsupported(loop(law)) == "the law 'mine' has no compiled loop"
    assert engine_kernel.unsupported(loop(object.__new__(SwtcStep))) is None


def test_the_python_loop_is_kept_on_request(tmp_path, monkeypatch):
    code, _, recording, stats = _run(Case('openloop', 2, False, 'true'), tmp_path,
                                     monkeypatch, False, horizon=2.0)
    assert code == 0 and recording.count('/command') == 200
    assert stats['loop'] == 'python (VSWT_ENGINE_KERNEL=0)'
    assert recording.arrays == {}                   # the Python loop's rows


def test_the_kernel_records_every_topic_it_is_given():
    assert set(engine_kernel.COLUMNS) == set(engine.FIELDS_OF)
    for topic, width in engine_kernel.COLUMNS.items():
        start, last = engine.column_slices(topic)[-1]
        assert start + last == width, topic


def test_a_compiled_rosco_run_hands_rosco_its_calls_and_held_commands(tmp_path, monkeypatch):
    """ROSCO's last call (status -1 at close) needs the calls and steps the kernel made."""
    case = Case('rosco', 2, False, 'true')
    scenario, extra = scenario_files(case, 3.0, str(tmp_path))
    from vswt_bringup.engine_check import core_loop
    seen = {}
    for compiled in (True, False):
        monkeypatch.setenv('VSWT_ENGINE_KERNEL', '1' if compiled else '0')
        loop = core_loop(scenario, case.controller, extra, case.wind_measurement)
        try:
            assert loop.run() == 0
            rosco = loop.law.rosco
            seen[compiled] = (loop.law.held_state(), rosco.calls, rosco.failed,
                              rosco.swap.tobytes())
        finally:
            loop.close()
    assert seen[True] == seen[False]
    assert seen[True][1] == 300 and seen[True][0][2] == 300     # a call every step

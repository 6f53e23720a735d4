"""No observer or controller may read ground truth: inspect the live graph.

The expected topic sets are written out literally (derived from the node classes and
:mod:`vswt_common.lockstep`), so a node that gains a subscription, or a plant that gains a
publisher, fails here until the set is reviewed. Every node subscribes to
``/vswt/run_end`` (the run's end, :func:`vswt_common.lockstep.watch_run_end`) and
publishes ``/vswt/events`` (its faults); no controller or observer reads
``/clock``: their lockstep inputs carry the step's stamp and move their sim-time clock, and
rclpy's own ``/clock`` subscription is removed (``rclpy_private.take_over_sim_time``). The
only topics ignored are rclpy's own, which every rclpy node has: the ``/rosout`` and
``/parameter_events`` publishers (:data:`ros_graph.RCLPY_TOPICS`). The graph is judged
once it has settled (every node discovered, its endpoint set unchanged for a second:
:func:`ros_graph.settled_graph`), not as soon as the expected topics show.

The wind: the wind node publishes the true wind on ``/truth/wind`` (for the plant) and, only
with ``wind_measurement: true``, on ``/wind``; with ``anemometer`` or ``estimator`` the
control side's ``/wind`` comes from the anemometer (a plant-side sensor, which reads
``/truth/plant_state``) or the wind estimator (a control-side node, which must not). The live
graph runs the wind node as those two modes do (``publish_control_wind`` false) with both
sources beside it.
"""

import subprocess

import pytest
from helpers import BIN, ROOT, ros_env
from ros_graph import probe_node, settled_graph

from vswt_common import schemas

#: What the plant publishes: the measurement, the ground truth and its fault events.
PLANT_PUBLISHES = {'/rotor_speed', '/truth/plant_state', '/vswt/events'}

#: The truth side's wind: the plant reads the true wind, never the control side's /wind.
PLANT_SUBSCRIBES = {'/truth/wind', '/command', '/vswt/run_end'}

#: The wind node of an anemometer or estimator run: the true wind only.
WIND_PUBLISHES = {'/truth/wind', '/vswt/events'}

#: The nacelle anemometer: a turbine sensor on the plant's side (it may read the truth):
#: the hub point's wind and the plant's state.
ANEMOMETER_SUBSCRIBES = {'/truth/wind', '/truth/plant_state', '/vswt/run_end'}

#: Who publishes the control side's /wind in the live graph (anemometer and estimator).
CONTROL_WIND_PUBLISHERS = {'anemometer', 'wind_estimator'}

#: What each controller and observer subscribes to, with the parameters of
#: ``config/scenarios/region2.yaml`` (the SMO without ``disturbance_feedback``).
CONTROL_SIDE_SUBSCRIBES = {
    'smo': {'/rotor_speed', '/wind', '/command', '/vswt/run_end'},
    'nfdo': {'/state_estimate', '/wind', '/command', '/vswt/run_end'},
    'swtc': {'/rotor_speed', '/vswt/run_end'},
    'qsmc': {'/rotor_speed', '/wind', '/state_estimate', '/disturbance_estimate',
             '/vswt/run_end'},
    'smc': {'/rotor_speed', '/wind', '/state_estimate', '/disturbance_estimate',
            '/vswt/run_end'},
    'pi': {'/rotor_speed', '/vswt/run_end'},
    'qft': {'/rotor_speed', '/wind', '/vswt/run_end'},
    'openloop': {'/rotor_speed', '/vswt/run_end'},
    'rosco': {'/rotor_speed', '/wind', '/vswt/run_end'},
    'wind_estimator': {'/rotor_speed', '/command', '/vswt/run_end'},
    # the full-range laws: their sub-laws' inputs and /wind (the region switch)
    'swtc_pi': {'/rotor_speed', '/wind', '/vswt/run_end'},
    'qft_full': {'/rotor_speed', '/wind', '/vswt/run_end'},
    'smc_full': {'/rotor_speed', '/wind', '/state_estimate', '/disturbance_estimate',
                 '/vswt/run_end'},
    'qsmc_full': {'/rotor_speed', '/wind', '/state_estimate', '/disturbance_estimate',
                  '/vswt/run_end'},
}

#: every observer and controller node there is (all the launcher knows)
CONTROL_SIDE = list(schemas.OBSERVERS) + list(schemas.CONTROLLERS) + ['wind_estimator']

#: Wall time to discover the graph of seventeen processes on a loaded machine [s].
DISCOVERY_TIMEOUT = 90.0


def test_every_control_side_node_has_an_expected_set():
    """A new controller or observer needs its subscriptions written down here."""
    assert set(CONTROL_SIDE_SUBSCRIBES) == set(CONTROL_SIDE)
    assert not [n for n, topics in CONTROL_SIDE_SUBSCRIBES.items()
                if any(t.startswith('/truth/') for t in topics)]


#: Every node of the live graph, by its node name.
LIVE_NODES = ['wind', 'plant', 'anemometer'] + CONTROL_SIDE


@pytest.fixture(scope='module')
def live_graph():
    """Start the wind, the plant and every controller and observer, each in its own process.

    On a reserved domain; yields the settled graph (:func:`ros_graph.settled_graph`: every
    node discovered, no endpoint added or removed for a second) as ``{node:
    {'publishers': topics, 'subscriptions': topics}}``, judged once for every test here.
    """
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    args = ['--ros-args', '--params-file', str(ROOT / 'config' / 'turbine.yaml'),
            '--params-file', str(ROOT / 'config' / 'wind_measurement.yaml'),
            '--params-file', str(ROOT / 'config' / 'scenarios' / 'region2.yaml')]
    extra = {'pi': ['-p', 'region:=3'],          # the PI law is Region III only
             'wind': ['-p', 'publish_control_wind:=false']}   # as anemometer / estimator
    procs = [subprocess.Popen([str(BIN / f'vswt-{name}')] + args + extra.get(name, []), env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              stdin=subprocess.DEVNULL)
             for name in LIVE_NODES]
    try:
        with probe_node(reservation.domain_id) as probe:
            yield settled_graph(probe, LIVE_NODES, DISCOVERY_TIMEOUT)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        reservation.release()


def _topics(graph, kind, names):
    """``{node: set of topics}`` each of ``names`` publishes or subscribes to."""
    return {n: set(graph[n][kind]) for n in names}


def test_plant_publishes_exactly_its_set(live_graph):
    """Ground truth is where it belongs: the plant publishes it, next to the measurement."""
    assert _topics(live_graph, 'publishers', ['plant'])['plant'] == PLANT_PUBLISHES


def test_plant_reads_the_true_wind(live_graph):
    assert _topics(live_graph, 'subscriptions', ['plant'])['plant'] == PLANT_SUBSCRIBES


def test_wind_node_publishes_only_the_truth_without_wind_measurement_true(live_graph):
    assert _topics(live_graph, 'publishers', ['wind'])['wind'] == WIND_PUBLISHES


def test_control_wind_comes_from_the_anemometer_or_the_estimator(live_graph):
    seen = _topics(live_graph, 'publishers', LIVE_NODES)
    publishers = {n for n, topics in seen.items() if '/wind' in topics}
    assert publishers == CONTROL_WIND_PUBLISHERS
    assert seen['wind_estimator'] == {'/wind', '/vswt/events'}
    sensor = _topics(live_graph, 'subscriptions', ['anemometer'])
    assert sensor['anemometer'] == ANEMOMETER_SUBSCRIBES


@pytest.mark.parametrize('mode, source', [('true', None), ('anemometer', 'anemometer'),
                                          ('estimator', 'wind_estimator')])
def test_launcher_wires_the_wind_measurement(mode, source, tmp_path):
    """The launcher's graph of each mode: who gives /wind, and the wind node's setting."""
    from vswt_bringup.launch import Graph, RunOptions
    graph = Graph(RunOptions(scenario=str(ROOT / 'config' / 'scenarios' / 'region2.yaml'),
                             controller='qsmc', wind_measurement=mode))
    launch = graph.launch_params(str(tmp_path / 'bag'), False, str(tmp_path / 's.json'))
    assert launch['wind']['ros__parameters']['publish_control_wind'] is (mode == 'true')
    extra = [n for n in ('anemometer', 'wind_estimator') if n in graph.control_nodes]
    assert extra == ([] if source is None else [source])
    assert '/truth/wind' in launch['recorder']['ros__parameters']['topics']


def test_control_side_subscribes_to_exactly_its_sets(live_graph):
    """No controller or observer reads ground truth, nor anything not written down."""
    seen = _topics(live_graph, 'subscriptions', CONTROL_SIDE)
    for name in CONTROL_SIDE:
        assert seen[name] == CONTROL_SIDE_SUBSCRIBES[name], name
        assert not [t for t in seen[name] if t.startswith('/truth/')], (name, seen[name])

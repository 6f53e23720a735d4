""":func:`ros_graph.settled_graph` on a scripted graph (no ROS): it waits for the whole graph.

A fake probe answers the graph queries from a script of (time, node, kind, topic) events
on a fake clock, so what a discovery a moment late looks like is exact.
"""

import pytest
from ros_graph import settled_graph


def _no_wait(_seconds):
    pass


class FakeClock:
    """A clock that moves by ``tick`` seconds on each reading."""

    def __init__(self, tick=0.05):
        self.now, self.tick = 0.0, tick

    def __call__(self):
        self.now += self.tick
        return self.now


class ScriptedProbe:
    """Graph queries answered from ``events``: (time, node, kind, topic) seen from then on."""

    def __init__(self, clock, events):
        self.clock, self.events = clock, events

    def _seen(self):
        return [e for e in self.events if e[0] <= self.clock.now]

    def get_node_names_and_namespaces(self):
        return sorted({(n, '/') for _t, n, _k, _topic in self._seen()})

    def _by_node(self, node, kind):
        return [(topic, ['std_msgs/msg/Float64']) for _t, n, k, topic in self._seen()
                if n == node and k == kind and topic]

    def get_publisher_names_and_types_by_node(self, node, namespace):
        return self._by_node(node, 'publishers') + [('/rosout', ['rcl_interfaces/msg/Log'])]

    def get_subscriber_names_and_types_by_node(self, node, namespace):
        return self._by_node(node, 'subscriptions')


def test_an_endpoint_discovered_a_moment_after_the_expected_ones_is_in_the_result():
    clock = FakeClock()
    events = [(0.2, 'smo', 'subscriptions', '/rotor_speed'),
              (0.3, 'smo', 'publishers', '/state_estimate'),
              (0.9, 'smo', 'subscriptions', '/truth/plant_state'),     # 0.6 s later
              (0.4, 'nfdo', 'subscriptions', '/state_estimate')]
    graph = settled_graph(ScriptedProbe(clock, events), ['smo', 'nfdo'], timeout_s=30,
                          stable_s=1.0, clock=clock, sleep=_no_wait)
    assert graph['smo']['subscriptions'] == {'/rotor_speed', '/truth/plant_state'}
    assert graph['smo']['publishers'] == {'/state_estimate'}           # /rosout left out
    assert clock.now >= 0.9 + 1.0                                      # a second unchanged


def test_a_node_never_discovered_fails_naming_it():
    clock = FakeClock()
    events = [(0.1, 'smo', 'subscriptions', '/rotor_speed')]
    with pytest.raises(pytest.fail.Exception, match=r"missing nodes \['nfdo'\]"):
        settled_graph(ScriptedProbe(clock, events), ['smo', 'nfdo'], timeout_s=5,
                      stable_s=1.0, clock=clock, sleep=_no_wait)


def test_a_graph_that_keeps_changing_does_not_settle():
    clock = FakeClock()
    events = [(0.1 * k, 'smo', 'subscriptions', f'/t{k}') for k in range(200)]
    with pytest.raises(pytest.fail.Exception, match='did not settle within 5 s'):
        settled_graph(ScriptedProbe(clock, events), ['smo'], timeout_s=5, stable_s=1.0,
                      clock=clock, sleep=_no_wait)

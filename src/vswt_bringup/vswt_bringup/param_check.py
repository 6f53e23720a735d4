"""The check of a user's controller section against what its node declares, before step 0.

A run's parameter files may hold a section for the user's controller node (named by
``--controller-name`` or ``vswt.controller_node``): the launcher passes it through to the
node, which declares what it reads; rcl would silently ignore a name it does not declare.
The clock, which waits for the graph before step 0, therefore asks the node once it is up
(its ``list_parameters`` service, :class:`ParameterCheck`) and refuses a name the node does
not declare, in one line (:func:`undeclared_line`), as it refuses a section for a node that
is not in the graph once the rest of it is up. A node that does not answer within the
timeout (a plain node may run without parameter services) is a one-line warning.
"""

from __future__ import annotations

import difflib
import time
from collections.abc import Callable
from typing import Any

#: Parameters every rclpy node declares: accepted in a section, not listed in the line.
ROS_BUILTINS = ('use_sim_time', 'start_type_description_service')


def parse_sets(entries) -> dict[str, str]:
    """``["gain=/p/mine.yaml", ...]`` -> ``{"gain": "/p/mine.yaml", ...}``."""
    out = {}
    for entry in entries:
        name, _sep, path = entry.partition('=')
        out[name] = path
    return out


def sets_entries(sets: dict[str, str]) -> list[str]:
    """Return the entries of ``sets`` (the inverse of :func:`parse_sets`)."""
    return [f'{name}={path}' for name, path in sets.items()]


def undeclared_line(node: str, sets: dict[str, str], declared) -> str | None:
    """Return the line refusing the names of ``sets`` that ``node`` does not declare, or None.

    Parameters
    ----------
    node : str
        The node (and section) name.
    sets : dict
        Parameter name -> the file whose ``node:`` section sets it.
    declared : iterable of str
        The names the node declares (its ``list_parameters`` answer).
    """
    known = set(declared)
    bad = [name for name in sets if name not in known]
    if not bad:
        return None
    by_file: dict[str, list[str]] = {}
    for name in bad:
        by_file.setdefault(sets[name], []).append(name)
    path, names = next(iter(by_file.items()))
    what = ', '.join(repr(n) for n in names)
    more = sum(len(v) for v in by_file.values()) - len(names)
    also = f' (and {more} more in other files)' if more else ''
    own = sorted(n for n in known if n not in ROS_BUILTINS and not n.startswith('qos_overrides.'))
    listing = ', '.join(own) or 'none of its own'
    close = difflib.get_close_matches(names[0], own, n=1)
    hint = f' (did you mean {close[0]!r}?)' if close else ''
    return (f"{path}: section '{node}' sets {what}{also}, which node {node} does not declare "
            f'(it declares: {listing}){hint}; fix the name or declare it in the node')


class ParameterCheck:
    """Ask a node for the parameters it declares, without blocking the caller's executor.

    :meth:`poll` is called until it returns False (done); it then says why in
    :attr:`error` (a name the node does not declare, or no such node in the graph: the run
    must not start) or :attr:`warning` (the node did not answer in time: the run goes on).

    Parameters
    ----------
    node : rclpy.node.Node
        The node that asks (the clock).
    target : str
        The user's node name (its namespace is found in the ROS graph).
    sets : dict
        Parameter name -> the file that sets it in the ``target:`` section.
    timeout_s : float
        Wall seconds from the first :meth:`poll` for the node to appear and answer.
    clock : callable
        Monotonic time [s] (a parameter for the tests).
    """

    def __init__(self, node, target: str, sets: dict[str, str], timeout_s: float,
                 clock: Callable[[], float] = time.monotonic):
        self.node = node
        self.target = target
        self.sets = dict(sets)
        self.timeout_s = timeout_s
        self._clock = clock
        self._t0: float | None = None
        self._client: Any = None
        self._future: Any = None
        self.error: str | None = None
        self.warning: str | None = None
        self.done = not self.sets

    def waiting(self) -> str:
        """Return what the clock waits for while the check runs (its discovery-timeout line)."""
        return f"node '{self.target}' to list its parameters"

    def _namespace(self) -> str | None:
        for name, namespace in self.node.get_node_names_and_namespaces():
            if name == self.target:
                return namespace
        return None

    def poll(self) -> bool:
        """Advance the check; return True while it is not done."""
        if self.done:
            return False
        now = self._clock()
        if self._t0 is None:
            self._t0 = now
        if self._future is not None and self._future.done():
            self._finish()
            return not self.done
        if now - self._t0 > self.timeout_s:
            self._give_up()
            return False
        if self._client is None:
            namespace = self._namespace()
            if namespace is None:
                return True
            from rcl_interfaces.srv import ListParameters
            service = f'{namespace.rstrip("/")}/{self.target}/list_parameters'
            self._client = self.node.create_client(ListParameters, service)
        if self._future is None and self._client.service_is_ready():
            from rcl_interfaces.srv import ListParameters
            request = ListParameters.Request()
            request.depth = ListParameters.Request.DEPTH_RECURSIVE
            self._future = self._client.call_async(request)
        return True

    def _finish(self) -> None:
        try:
            response = self._future.result()
        except Exception as exc:  # the service failed: the run goes on unchecked
            self.warning = (f"node {self.target} did not list its parameters ({exc}); its "
                            f"section of the parameter files is not checked")
        else:
            self.error = undeclared_line(self.target, self.sets, response.result.names)
        self._close()

    def _give_up(self) -> None:
        files = ', '.join(dict.fromkeys(self.sets.values()))
        if self._client is None:      # the graph is up without it: the section names no node
            others = sorted({name for name, _ns in self.node.get_node_names_and_namespaces()
                             if not name.startswith('_')})
            self.error = (f"{files}: section '{self.target}' is for node {self.target}, which "
                          f'is not in the ROS graph (its nodes: {", ".join(others)}); name the '
                          f'section and --controller-name (or controller_node) after your node')
        else:
            self.warning = (f'node {self.target} did not answer list_parameters within '
                            f'{self.timeout_s:g} s (no parameter services?); its section in '
                            f'{files} is not checked (clock.parameter_check_timeout)')
        self._close()

    def _close(self) -> None:
        self.done = True
        if self._client is not None:
            self.node.destroy_client(self._client)
            self._client = None


def check_of(node, values: dict) -> ParameterCheck | None:
    """Return the check the clock's ``check_node`` / ``check_parameters`` ask for, or None."""
    if not (values['check_node'] and values['check_parameters']):
        return None
    return ParameterCheck(node, values['check_node'], parse_sets(values['check_parameters']),
                          values['parameter_check_timeout'])

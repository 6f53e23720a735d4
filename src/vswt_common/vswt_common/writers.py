"""One writer per loop topic: a stray publisher on the run's domain stops the run.

The PyPI Fast DDS has no DDS-Security, so any process on the run's ROS domain can publish
into it. On ``/command`` (read by the plant) and ``/rotor_speed`` (read by the controller)
a second writer would steer the loop: the plant takes, per stamp, whichever command comes
first. So the node that reads such a topic looks at its publishers in the ROS graph
(``get_publishers_info_by_topic``) twice a second and, on a second one (a second
controller left running, two runs on one domain, a replay left open), stops the run
through the fault path with one line naming every writer (:func:`stray_writers`).
Subscribers (the recorder, the live view, the clock) are never writers; a composed run's
nodes publish through DDS endpoints of their own as well, one per topic, so the rule is the
same there and across hosts (``--only``).
"""

from __future__ import annotations

from collections.abc import Iterable

#: Wall seconds between two looks at a loop topic's publishers.
WRITER_CHECK_S = 0.5

#: Wall seconds a second writer whose node name the graph does not know yet is given
#: before it is reported unnamed (DDS may show an endpoint before its node's name).
WRITER_NAME_WAIT_S = 3.0

#: What rmw reports for a node whose name has not been discovered yet.
UNKNOWN_NAME = '_NODE_NAME_UNKNOWN_'


def _qualified(namespace: str, name: str) -> str:
    if not name or name == UNKNOWN_NAME:
        return 'an unnamed node'
    namespace = namespace if namespace and namespace.startswith('/') else '/'
    return f'{namespace.rstrip("/")}/{name}'


def names_known(writers: Iterable[tuple[bytes, str, str]]) -> bool:
    """Return whether the graph knows the node name of every writer."""
    return all(name and name != UNKNOWN_NAME for _gid, _ns, name in writers)


def stray_writers(topic: str, writers: Iterable[tuple[bytes, str, str]],
                  domain_id: str | None = None) -> str | None:
    """Return the one line of a loop topic with more than one writer, else None.

    Parameters
    ----------
    topic : str
        The topic (``/command``, ``/rotor_speed``).
    writers : iterable of (bytes, str, str)
        ``(endpoint gid, node namespace, node name)`` of each publisher of the topic, as
        ``get_publishers_info_by_topic`` lists them.
    domain_id : str, optional
        The run's ``ROS_DOMAIN_ID``, named in the fix.

    Returns
    -------
    str or None
        ``"/command has 2 writers, nodes '/swtc' and '/swtc_example': ..."``.
    """
    endpoints: dict[bytes, str] = {}
    for gid, namespace, name in writers:
        endpoints.setdefault(bytes(gid), _qualified(namespace, name))
    if len(endpoints) <= 1:
        return None
    names = sorted(endpoints.values())
    quoted = [n if n == 'an unnamed node' else f"'{n}'" for n in names]
    listed = ', '.join(quoted[:-1]) + f' and {quoted[-1]}'
    where = f'ROS_DOMAIN_ID {domain_id}' if domain_id else 'the run\'s ROS domain'
    return (f'{topic} has {len(endpoints)} writers, nodes {listed}: a run takes it from one '
            f'(a second controller, a second run or a replay on {where}?); stop the other '
            f'node, or give each run a ROS domain of its own')

"""A vswt node in its own process: the entry point of every ``vswt-*`` console script.

:func:`run_standalone` reads the node's ``--ros-args`` parameter files, validates them
(one line and exit code 2 on a bad value), spins the node on vswt's executor
(:mod:`.executor`) until the run ends for it, and turns SIGINT, SIGTERM and SIGHUP into a
clean stop (:func:`catch_stop_signals`).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import yaml

from .config import ConfigError, ParamsFile, load_params_file
from .executor import make_executor, spin_until_finished
from .lockstep import NodeSetup


def parse_ros_args(argv: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Find ``--params-file F`` and ``-p name:=value`` among the ``--ros-args`` of argv."""
    files: list[str] = []
    overrides: list[tuple[str, str]] = []
    in_ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg == '--params-file' and i + 1 < len(args):
            files.append(args[i + 1])
            i += 1
        elif in_ros and arg in ('-p', '--param') and i + 1 < len(args):
            name, sep, value = args[i + 1].partition(':=')
            if not sep:
                raise ConfigError(f'bad parameter override {args[i + 1]!r}; write -p name:=value')
            overrides.append((name, value))
            i += 1
        i += 1
    return files, overrides


def load_parameter_sources(argv: Sequence[str]) -> list[ParamsFile]:
    """Return the parameter files of argv, and its ``-p`` overrides as a last pseudo-file."""
    files, overrides = parse_ros_args(argv)
    sources = [load_params_file(f) for f in files]
    if overrides:
        sources.append(ParamsFile('-p', {'/**': {n: yaml.safe_load(v) for n, v in overrides}}))
    return sources


#: Signals that end a node's process cleanly (like Ctrl-C): SIGINT, SIGTERM, SIGHUP.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def catch_stop_signals() -> list[int]:
    """Record SIGINT, SIGTERM and SIGHUP in the returned list instead of dying.

    The spin loop polls the list (:func:`spin_until_finished` ``should_stop``), so a
    signal never interrupts a callback half-way: the node finishes the message at hand,
    its ``close()`` runs (the recorder closes its bag), and the process exits with
    ``128 + signal number``.
    """
    received: list[int] = []

    def handler(signum, frame) -> None:
        received.append(signum)

    for sig in STOP_SIGNALS:
        signal.signal(sig, handler)
    return received


def run_standalone(program: str, node_name: str, factory: Callable[[NodeSetup], Any],
                   argv: Sequence[str] | None = None) -> int:
    """Entry point of a ``vswt-*`` console script: one node in its own process.

    Parameter problems end the process with one line on stderr and exit code 2. SIGINT,
    SIGTERM and SIGHUP end it cleanly (:func:`catch_stop_signals`; nodes release resources
    in ``close()``): with the node's own exit code if the run had ended for it, else with
    ``128 + signal number``, after calling the node's ``interrupted(signum)`` if it has one
    (the clock reports where the run stopped).
    """
    argv = list(sys.argv if argv is None else argv)
    received = catch_stop_signals()
    try:
        setup = NodeSetup(node_name, load_parameter_sources(argv))
    except ConfigError as exc:
        print(f'{program}: {exc}', file=sys.stderr)
        return 2
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:   # rcl's own argument/params-file errors
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f'{program}: cannot start: {reason}', file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        node = factory(setup)
        executor = make_executor([node])
        spin_until_finished(executor, [node], should_stop=lambda: bool(received))
        code = getattr(node, 'exit_code', 0)
        if received and not getattr(node, 'finished', False):
            interrupted = getattr(node, 'interrupted', None)
            if interrupted is not None:
                interrupted(received[0])
            code = 128 + received[0]
    except ConfigError as exc:
        print(f'{program}: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 128 + (received[0] if received else signal.SIGINT)
    finally:
        if node is not None:
            close_nodes([node])
        if rclpy.ok():
            rclpy.shutdown()
    return code


def close_nodes(nodes) -> None:
    """Call each node's ``close()``, if it has one, then destroy it, in the given order."""
    for node in nodes:
        close = getattr(node, 'close', None)
        if close is not None:
            close()
        node.destroy_node()

"""``vswt``: the testbed's command line (launcher and analysis).

``vswt run`` starts the node graph of a scenario, each node in its own process (or all in
one process with ``--composed``), steps it in lockstep to the horizon, records every
topic into a rosbag2 MCAP bag and prints a summary computed from that bag.
"""

from __future__ import annotations

import argparse
import sys

from vswt_common.config import ConfigError, one_line

#: Modules of :mod:`.commands` that add a subcommand after ``run``: each has
#: ``register(subparsers)`` which adds its parser and sets ``func`` (taking the parsed args,
#: returning the exit code).
SUBCOMMAND_MODULES = ('table1', 'compare', 'campaign', 'tune', 'info', 'report', 'replay',
                      'rosco_tune')


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line with exit code 2, like all bad input.

    argparse prints the usage before the error; here the line names the problem and
    points at ``--help`` for the usage. The subcommands' parsers are of this class too.
    """

    def error(self, message: str):
        """Print ``PROG: MESSAGE; see PROG --help`` on one line and exit with code 2."""
        self.exit(2, f'{self.prog}: {one_line(message)}; see {self.prog} --help\n')


def build_parser() -> argparse.ArgumentParser:
    """Return the ``vswt`` argument parser with every subcommand."""
    import importlib
    parser = Parser(prog='vswt', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    from .commands import run
    run.register(sub)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(f'{__package__}.commands.{name}')
        except ModuleNotFoundError as exc:
            if exc.name != f'{__package__}.commands.{name}':
                raise
            continue
        module.register(sub)
    return parser


def main(argv=None) -> int:
    """Run one subcommand; exit codes: its own, 2 for bad input, 128 + N on signal N.

    SIGINT, SIGTERM and SIGHUP all stop a command like Ctrl-C (:mod:`.children`): every
    process it started is stopped, recordings are closed, and the exit code is
    ``128 + signal number`` with one line naming the signal.
    """
    from . import children
    children.install()
    parser = build_parser()
    args = parser.parse_args(argv)
    say_stop = False
    try:
        code = args.func(args)
        if children.stop_requested() and code == 0:   # after the work was done
            code, say_stop = children.stop_exit_code(), True
    except ConfigError as exc:
        print(one_line(f'vswt {args.command}: {exc}'), file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code, say_stop = children.stop_exit_code(), True
    if say_stop:
        print(f'vswt {args.command}: stopped by '
              f'{children.signal_name(children.stop_signal() or 2)}; exit code {code}',
              file=sys.stderr, flush=True)
    raise SystemExit(code)


if __name__ == '__main__':  # pragma: no cover
    main()

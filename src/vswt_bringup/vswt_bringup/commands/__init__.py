"""The ``vswt`` subcommands, one module each.

Each has ``register(subparsers)``, which adds its parser and sets ``func`` (taking the parsed
args, returning the exit code); :mod:`vswt_bringup.cli` adds them in a fixed order.
"""


def add_live_arguments(parser, what: str, rate_note: str = '') -> None:
    """Add ``--live``, ``--live-port`` and ``--live-rate`` (docs/live.md) to ``parser``.

    ``what`` names the streamed topics in the help (e.g. "every recorded topic");
    ``rate_note`` is appended to the rate's help.
    """
    parser.add_argument('--live', action='store_true',
                        help=f'serve a live Foxglove view of {what} (WebSocket, '
                             'ws://127.0.0.1:PORT; layout config/foxglove/vswt.json, see '
                             'docs/live.md)')
    parser.add_argument('--live-port', type=str, default='8765', metavar='P',
                        help='TCP port of the live view (default 8765; 0: any free port)')
    parser.add_argument('--live-rate', type=str, default='20', metavar='HZ',
                        help='highest rate streamed per topic [Hz of simulated time] '
                             f'(default 20{rate_note})')

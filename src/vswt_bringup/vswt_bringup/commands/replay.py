"""``vswt replay BAG``: play a bag to the graph, or re-run nodes on its inputs (:mod:`..replay`)."""

from __future__ import annotations

import sys

import vswt_bag as bagmod
from vswt_common.config import ConfigError

from .. import children
from ..replay import EXIT_BAD_INPUT, ReplayError, ReplayOptions, play, rerun
from . import add_live_arguments


def register(subparsers) -> None:
    """Add the ``vswt replay`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        'replay', help='play a bag back into a live graph (like ros2 bag play), or re-run '
                       'an observer/controller on its recorded inputs',
        description='Republish the recorded messages of a bag on their topics, with their '
                    'recorded QoS, in recorded order, paced by sim time (or in lockstep); '
                    'or re-run a node on the recorded inputs (--rerun) and record it.')
    p.add_argument('bag', help='bag directory, run directory of vswt run, or .mcap file')
    p.add_argument('-r', '--rate', type=float, default=None,
                   help='sim seconds per wall second (default 1; 0: as fast as the '
                        'subscribers acknowledge)')
    p.add_argument('--lockstep', action='store_true',
                   help='same as --rate 0; with --expect or --rerun, step by the lockstep '
                        'handshake')
    p.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                   help='replay only these topics')
    p.add_argument('-x', '--exclude', '--exclude-topics', nargs='+', default=[], dest='exclude',
                   metavar='TOPIC', help='do not replay these topics')
    p.add_argument('-e', '--regex', default='', help='replay only topics matching this regex')
    p.add_argument('--exclude-regex', default='', help='do not replay topics matching this regex')
    p.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                   help='start this many seconds into the bag')
    p.add_argument('--duration', '--playback-duration', type=float, default=None, metavar='D',
                   dest='duration', help='play only D seconds of the bag')
    p.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    p.add_argument('--clock', type=float, nargs='?', const=0.0, default=None, metavar='HZ',
                   help='publish /clock: at every recorded stamp, or at HZ (wall) with the '
                        'player\'s time; the bag\'s /clock is then not replayed')
    p.add_argument('-d', '--delay', type=float, default=0.0, metavar='S',
                   help='wall seconds to wait before playing (each loop)')
    p.add_argument('--wait-for-subscribers', action='store_true',
                   help='start only when every replayed topic has a subscriber')
    p.add_argument('--expect', nargs='+', default=[], metavar='NODE',
                   help='lockstep: nodes (already running) to wait for, and whose outputs '
                        'of each step to wait for before the next')
    p.add_argument('--rerun', default=None, metavar='NODE[,NODE]',
                   help='start these observer/controller nodes fresh, feed them the recorded '
                        'inputs in lockstep, record them into --out and compare their outputs '
                        'with the recorded ones')
    p.add_argument('--scenario', default=None,
                   help='re-run: scenario file of the nodes (default: the one the bag\'s run '
                        'used)')
    p.add_argument('--turbine', default=None,
                   help='re-run: turbine file (default: the run\'s, else config/turbine.yaml)')
    p.add_argument('--params-file', action='append', default=None, metavar='FILE',
                   help='re-run: extra parameter file (later files win), e.g. a retuned '
                        'observer; repeatable')
    p.add_argument('--out', default=None,
                   help='re-run: run directory to create (default: runs/rerun-NODE-<time>)')
    p.add_argument('--check-identical', action='store_true',
                   help='re-run: exit 1 unless the outputs equal the recorded ones')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID for playback, a free reserved '
                        'one for --rerun)')
    p.add_argument('--step-timeout', type=float, default=10.0, metavar='S',
                   help='lockstep: wall seconds a node may take for one step (default 10)')
    p.add_argument('--discovery-timeout', type=float, default=60.0, metavar='S',
                   help='wall seconds to wait for the nodes / subscribers (default 60)')
    add_live_arguments(p, 'the replayed topics')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vswt replay``; return the exit code."""
    # SIGINT, SIGTERM and SIGHUP raise children.Stopped (a KeyboardInterrupt) here: the
    # player stops where it is, started nodes are stopped and the bag is closed. SIGINT
    # is handled even when the program started with it ignored (a background job of a
    # non-interactive shell inherits SIG_IGN).
    children.install()
    rate = args.rate
    if args.lockstep:
        if rate not in (None, 0):
            print('vswt replay: --lockstep plays as fast as acknowledged; drop --rate '
                  f'{rate:g} or --lockstep', file=sys.stderr)
            return EXIT_BAD_INPUT
        rate = 0.0
    if rate is None:
        rate = 0.0 if (args.rerun or args.expect) else 1.0
    options = replay_options(args, rate)
    try:
        if options.rerun:
            return rerun(options)
        return play(options)
    except (ReplayError, bagmod.BagError, ConfigError) as exc:
        print(f'vswt replay: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:                   # e.g. /proc/self/mem: EIO on the first read
        print(f'vswt replay: cannot read {args.bag}: {exc.strerror or exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'vswt replay: stopped by {children.signal_name(children.stop_signal() or 2)}',
              file=sys.stderr)
        return children.stop_exit_code()


def replay_options(args, rate: float) -> ReplayOptions:
    """Return the :class:`ReplayOptions` of the parsed CLI ``args`` (``rate`` resolved)."""
    return ReplayOptions(
        bag=args.bag, rate=rate,
        topics=tuple(args.topics) if args.topics is not None else None,
        exclude=tuple(args.exclude), regex=args.regex, exclude_regex=args.exclude_regex,
        start_offset=args.start_offset, duration=args.duration, loop=args.loop,
        clock=args.clock, delay=args.delay, wait_for_subscribers=args.wait_for_subscribers,
        expect=tuple(args.expect), rerun=args.rerun, scenario=args.scenario,
        turbine=args.turbine, params_files=tuple(args.params_file or ()), out=args.out,
        check_identical=args.check_identical, domain_id=args.domain_id,
        step_timeout=args.step_timeout, discovery_timeout=args.discovery_timeout,
        progress=not args.no_progress, live_port=args.live_port if args.live else None,
        live_rate=args.live_rate)

"""``vswt tune``: options and the course of a study (docs/tuning.md).

The tuning file is :mod:`vswt_bringup.tune_spec`, the study :mod:`vswt_bringup.tune`, its
tables, front and variant :mod:`vswt_bringup.tune_report`.
"""

from __future__ import annotations

import os
import time

from vswt_common.config import ConfigError

from .. import children


def register(subparsers) -> None:
    """Add the ``tune`` subcommand."""
    p = subparsers.add_parser(
        'tune', help="tune a law's gains under turbulence with Optuna, each trial a "
                     'campaign on the core engine (docs/tuning.md)',
        description='Run an Optuna study of a tuning file (config/tuning/*.yaml): each trial '
                    'runs the training cases as a campaign on the Dask cluster and is judged '
                    'by its objectives and constraints; writes trials.csv, the Pareto front '
                    'and the chosen trial as a variant file.')
    p.add_argument('file', nargs='?', default=None,
                   help='tuning file, or a name in config/tuning (e.g. qsmc)')
    p.add_argument('--out', default=None,
                   help='study directory (default runs/tune-<name>-<time>)')
    p.add_argument('--trials', type=int, default=None,
                   help="finished trials the study should reach (default: the file's)")
    p.add_argument('--timeout', type=float, default=None, metavar='S',
                   help='start no trial after S seconds of tuning')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None,
                       help='local worker processes (default: the number of cores)')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='an existing Dask scheduler, e.g. tcp://head:8786')
    p.add_argument('--connect-timeout', type=float, default=10.0,
                   help='seconds to reach --scheduler before giving up (default 10)')
    p.add_argument('--resume', action='store_true',
                   help='continue the study of --out (its study.log)')
    p.add_argument('--report', default=None, metavar='DIR',
                   help='rewrite the tables, front and variant of a study directory (runs '
                        'nothing)')
    p.add_argument('--trial', type=int, default=None, metavar='N',
                   help='with --report: write the variant of trial N instead of the chosen '
                        'one (another point of the front, or the nearest to feasible when no '
                        'trial is)')
    p.add_argument('--no-plots', action='store_true', help='skip the Pareto plot')
    p.set_defaults(func=_cmd_tune)


def _check_args(args) -> None:
    if args.trial is not None and args.report is None:
        raise ConfigError('--trial N picks the trial whose variant --report DIR writes; give '
                          'it with --report')
    if args.report is not None:
        if args.file or args.resume or args.trials is not None:
            raise ConfigError('--report DIR rewrites the outputs of a study: give it alone '
                              '(no FILE, --resume or --trials)')
        return
    if args.file is None:
        raise ConfigError('give a tuning FILE (e.g. config/tuning/qsmc.yaml) or --report DIR')
    if args.trials is not None and args.trials < 1:
        raise ConfigError(f'--trials {args.trials} must be >= 1')
    if args.timeout is not None and not args.timeout > 0:
        raise ConfigError(f'--timeout {args.timeout:g} must be > 0 [s]')
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers} must be >= 1')
    if args.resume and args.out is None:
        raise ConfigError('--resume needs --out DIR, the study directory to continue')


def _cmd_tune(args) -> int:
    from ..tune import open_study, run_study
    from ..tune_report import write_outputs
    from ..tune_spec import load_tuning
    _check_args(args)
    if args.report is not None:
        tuning = os.path.join(args.report, 'tuning.yaml')
        if not os.path.isfile(tuning):
            raise ConfigError(f'{args.report} holds no study (no tuning.yaml); give the --out '
                              f'directory of a `vswt tune` run')
        spec = load_tuning(tuning)
        info = write_outputs(spec, open_study(spec, args.report, resume=True), args.report,
                             plots=not args.no_plots, trial=args.trial)
        _say(info, args.report)
        return 0
    spec = load_tuning(args.file)
    out = args.out or os.path.join('runs', f'tune-{spec.name}-{time.strftime("%Y%m%d-%H%M%S")}')
    done = run_study(spec, out, scheduler=args.scheduler,
                     workers=args.workers or os.cpu_count() or 1,
                     connect_timeout_s=args.connect_timeout, resume=args.resume,
                     trials=args.trials, timeout_s=args.timeout)
    info = write_outputs(spec, done['study'], out, plots=not args.no_plots)
    rate = done['ran'] / (done['wall_s'] / 60.0) if done['wall_s'] > 0 else 0.0
    print(f'vswt tune: {done["ran"]} trial(s) run in {done["wall_s"]:.1f} s '
          f'({rate:.1f} per minute)', flush=True)
    _say(info, out)
    if done['stopped']:
        print(f'vswt tune: stopped by {children.signal_name(children.stop_signal() or 2)}; '
              f'--resume --out {out} continues the study', flush=True)
        return children.stop_exit_code()
    return 0


def _say(info: dict, out: str) -> None:
    print(f'vswt tune: {info["trials"]} trials ({info["complete"]} complete, '
          f'{info["feasible"]} feasible), Pareto front {info["pareto"]}; wrote '
          f'{os.path.join(out, "trials.csv")}', flush=True)
    picked = info.get('variant_trial')
    if picked is not None and picked != info['chosen']:
        print(f'vswt tune: trial {picked} (--trial; the chosen one: {info["chosen"]}): '
              f'{info["variant_file"]} (vswt run --params {info["variant_file"]})', flush=True)
    elif info['chosen'] is None:
        print('vswt tune: no feasible trial yet: no variant written', flush=True)
    else:
        vals = ', '.join(f'{k} = {v:.6g}' for k, v in info['chosen_values'].items())
        print(f'vswt tune: chosen trial {info["chosen"]} ({vals}): {info["variant_file"]} '
              f'(vswt run --params {info["variant_file"]})', flush=True)

"""``vswt rosco-tune``: ROSCO's DISCON.IN and performance table for the vswt plant.

Reads the turbine (``config/turbine.yaml``) and the tuning choices
(``config/rosco/tuning.yaml``), runs ROSCO's own tuning
(:mod:`vswt_controller.rosco_tune`) and writes ``DISCON.IN`` and ``Cp_Ct_Cq.vswt.txt``
(default: ``config/rosco/``, where the ``vswt-rosco`` node finds them), then prints the
gains it derived.
"""

from __future__ import annotations

import os

from vswt_common.config import ConfigError, find_config, read_yaml


def register(subparsers) -> None:
    """Add the ``vswt rosco-tune`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        'rosco-tune', help="tune ROSCO for the plant of config/turbine.yaml",
        description='Run ROSCO\'s tuning on the plant of config/turbine.yaml with the '
                    'choices of config/rosco/tuning.yaml; write DISCON.IN and its rotor '
                    'performance table.')
    p.add_argument('--turbine', default=None, help='turbine parameter file (default '
                   'config/turbine.yaml)')
    p.add_argument('--tuning', default=None, help='tuning file (default '
                   'config/rosco/tuning.yaml)')
    p.add_argument('--out', default=None, help='directory to write (default config/rosco '
                   'of the repository, when run from its root)')
    p.set_defaults(func=_cmd)


def load_tuning(path: str) -> dict:
    """Read the tuning choices of ``path``; raise ConfigError if unreadable."""
    data = read_yaml(path, 'ROSCO tuning file')   # one line: unreadable, not UTF-8, not YAML
    if not isinstance(data, dict) or not set(data) <= {'turbine_params', 'controller_params'}:
        raise ConfigError(f'{path}: expected the sections turbine_params and '
                          f'controller_params only (ROSCO tuning file layout)')
    return data


def _cmd(args) -> int:
    from vswt_common.turbine import load_turbine_parameters
    from vswt_controller import rosco_tune
    turbine_file = args.turbine or find_config('turbine.yaml')
    tuning_file = args.tuning or find_config('rosco/tuning.yaml')
    out = args.out or os.path.join('config', 'rosco')
    params = load_turbine_parameters(turbine_file)
    tuning = load_tuning(tuning_file)
    try:
        path = rosco_tune.tune_vswt(params, tuning, out)
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    except (KeyError, ValueError) as exc:
        raise ConfigError(f'ROSCO tuning failed ({type(exc).__name__}: {exc}); check '
                          f'{tuning_file}') from None
    values = rosco_tune.read_discon(path)
    print(f'wrote {path} and {os.path.join(out, rosco_tune.PERFORMANCE_FILE)} from '
          f'{turbine_file} and {tuning_file}')
    for key in ('VS_Rgn2K', 'VS_RefSpd', 'VS_MinOMSpd', 'VS_KP', 'VS_KI', 'VS_TSRopt',
                'VS_RtTq', 'VS_MaxTq', 'PC_RefSpd', 'PC_MinPit', 'PC_MaxPit',
                'F_LPFCornerFreq', 'WE_Jtot'):
        print(f'  {key:<16} {values[key]}')
    angles = values['PC_GS_angles']
    print(f'  PC_GS_angles     {len(angles)} points, {angles[0]:.4f} .. {angles[-1]:.4f} rad; '
          f'PC_GS_KP {values["PC_GS_KP"][0]:.4g} .. {values["PC_GS_KP"][-1]:.4g} s, '
          f'PC_GS_KI {values["PC_GS_KI"][0]:.4g} .. {values["PC_GS_KI"][-1]:.4g}')
    return 0

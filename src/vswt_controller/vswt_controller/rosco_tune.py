"""ROSCO's own tuning, run on the vswt turbine: a DISCON.IN and a rotor performance table.

The ROSCO toolbox (``rosco.toolbox``, wheel ``rosco`` 2.10.6) tunes its controller with
``Controller.tune_controller(turbine)`` and writes the inputs of the compiled controller
with ``utilities.write_DISCON`` and ``write_rotor_performance``. Those functions need only
numpy and scipy, but the modules holding them import three packages at module level that
the tuning never calls:

* ``wisdem.inputs`` (``load_yaml``, ``validation.simple_types``): wisdem 4.2.9 pulls
  openmdao, pandas, statsmodels, ORBIT, WOMBAT and more; the two functions used are a YAML
  reader and a numpy-to-builtin converter;
* ``pandas`` and ``openfast_io`` (``rosco.toolbox.turbine``): used only by
  ``Turbine.load_from_fast``, which reads OpenFAST models (we build the turbine from
  ``config/turbine.yaml`` instead).

:func:`import_toolbox` imports the toolbox with minimal stand-ins for exactly those names
(the two functions are re-implemented here, behaviour for behaviour) placed in
``sys.modules`` only for the duration of the import, and only for packages that are not
installed; afterwards ``sys.modules`` is as before. The tuning then runs ROSCO's own code.
It is checked on ROSCO's NREL-5MW example: :func:`nrel5mw_reference_turbine` with ROSCO's
shipped tuning input writes a DISCON.IN identical to the shipped one
(``tests/unit/test_rosco_tune.py``).

For the vswt plant, :func:`vswt_turbine` builds ROSCO's ``Turbine`` from
:class:`vswt_common.turbine.TurbineParameters`: the C_p surface of eq. (3) over lambda and
theta, C_t = C_q = C_p / lambda (eq. 6, as the plant uses), the inertia J_r + N_g^2 J_g,
gear ratio, rated speed, power and torque, the paper's torque and pitch limits, and the
rated wind speed at which eq. (3) gives rated power at rated speed and minimum pitch.
The tuning choices (damping and frequency of the loops, modes, wind speed estimator) are
in ``config/rosco/tuning.yaml``; ``vswt rosco-tune`` writes ``config/rosco/DISCON.IN``
and its performance table.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import math
import os
import sys
import types
from typing import Any

import numpy as np
import yaml

__all__ = ['import_toolbox', 'schema_defaults', 'tuning_inputs', 'vswt_turbine',
           'nrel5mw_reference_turbine', 'tune', 'write_discon', 'rated_wind_speed',
           'example_dir', 'PERFORMANCE_FILE', 'DISCON_FILE', 'GAIN_KEYS']

PERFORMANCE_FILE = 'Cp_Ct_Cq.vswt.txt'
DISCON_FILE = 'DISCON.IN'

#: The DISCON.IN entries ROSCO's tuning derives (the rest are modes and pass-through).
GAIN_KEYS = ('VS_Rgn2K', 'VS_RefSpd', 'VS_MinOMSpd', 'VS_KP', 'VS_KI', 'VS_TSRopt',
             'VS_RtTq', 'VS_MaxTq', 'VS_RtPwr', 'PC_GS_angles', 'PC_GS_KP', 'PC_GS_KI',
             'PC_RefSpd', 'PC_MinPit', 'PC_MaxPit', 'WE_FOPoles_v', 'WE_FOPoles',
             'WE_BladeRadius', 'WE_Jtot', 'WE_GearboxRatio', 'WE_RhoAir', 'F_LPFCornerFreq',
             'PS_BldPitchMin', 'PS_WindSpeeds', 'SS_PCGain', 'SS_VSGain')


# ----------------------------------------------------------------------------- the shim
def _simple_types(indict):
    """wisdem.inputs.validation.simple_types: numpy values to builtins, recursively."""
    def convert(value):
        if isinstance(value, np.ndarray):
            return convert(value.tolist())
        if isinstance(value, dict):
            return {key: convert(v) for key, v in value.items()}
        if isinstance(value, (list, tuple, set)):
            return [convert(item) for item in value]
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, (float, int, bool, str)):
            return value
        return ''
    return convert(indict)


def _load_yaml(path, *args, **kwargs):
    """wisdem.inputs.load_yaml for the toolbox's own schema: a plain YAML read."""
    with open(path, encoding='utf-8') as f:
        return yaml.safe_load(f)


def _stand_ins() -> dict:
    # Any: the stand-ins get their attributes assigned below, which ModuleType does not declare.
    wisdem: Any = types.ModuleType('wisdem')
    inputs: Any = types.ModuleType('wisdem.inputs')
    validation: Any = types.ModuleType('wisdem.inputs.validation')
    inputs.load_yaml = validation.load_yaml = _load_yaml
    validation.simple_types = _simple_types
    inputs.validation = validation
    wisdem.inputs = inputs
    openfast_io: Any = types.ModuleType('openfast_io')
    openfast_io.FileTools = types.ModuleType('openfast_io.FileTools')
    return {'wisdem': wisdem, 'wisdem.inputs': inputs, 'wisdem.inputs.validation': validation,
            'pandas': types.ModuleType('pandas'), 'openfast_io': openfast_io,
            'openfast_io.FileTools': openfast_io.FileTools}


def _installed(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


@contextlib.contextmanager
def _temporary_modules(modules: dict):
    added = [n for n in modules if n not in sys.modules and not _installed(n.split('.')[0])]
    for name in added:
        sys.modules[name] = modules[name]
    try:
        yield
    finally:
        for name in added:
            sys.modules.pop(name, None)


def import_toolbox():
    """Return the ``(controller, turbine, utilities)`` modules of ``rosco.toolbox``.

    Raises
    ------
    ImportError
        With a one-line fix when the ``rosco`` wheel is not installed.
    """
    if not _installed('rosco'):
        raise ImportError('the rosco package is not installed; run make setup (it installs '
                          'rosco==2.10.6 with pip --no-deps, see requirements-nodeps.txt)')
    names = ('rosco.toolbox.controller', 'rosco.toolbox.turbine', 'rosco.toolbox.utilities')
    if all(n in sys.modules for n in names):
        return tuple(sys.modules[n] for n in names)
    with _temporary_modules(_stand_ins()):
        return tuple(importlib.import_module(n) for n in names)


def example_dir() -> str:
    """Return the ``Examples`` directory the rosco wheel installs at the top of site-packages."""
    import rosco
    site = os.path.dirname(os.path.dirname(os.path.abspath(rosco.__file__)))
    path = os.path.join(site, 'Examples')
    if not os.path.isdir(path):
        raise FileNotFoundError(f'{path} not found: the rosco wheel installs its examples '
                                f'there; reinstall it with make setup')
    return path


# ----------------------------------------------------------------------------- inputs
def schema_defaults(section: str) -> dict:
    """Defaults of one section of ROSCO's tuning schema (``toolbox_schema.yaml``).

    ROSCO fills them with wisdem's jsonschema validator; objects get their own default
    merged with their properties' defaults, as that validator does.
    """
    _, _, utilities = import_toolbox()
    schema = _load_yaml(os.path.join(os.path.dirname(utilities.__file__), 'inputs',
                                     'toolbox_schema.yaml'))

    def defaults(props):
        out = {}
        for key, prop in props.items():
            if prop.get('type') == 'object' and 'properties' in prop:
                value = dict(prop.get('default') or {})
                value.update(defaults(prop['properties']))
                out[key] = value
            elif 'default' in prop:
                out[key] = prop['default']
        return out
    return defaults(schema['properties'][section]['properties'])


def tuning_inputs(user: dict) -> tuple[dict, dict]:
    """``(turbine_params, controller_params)``: schema defaults updated with ``user``'s."""
    turbine_params = schema_defaults('turbine_params')
    turbine_params.update(user.get('turbine_params') or {})
    controller_params = schema_defaults('controller_params')
    for key, value in (user.get('controller_params') or {}).items():
        if isinstance(value, dict) and isinstance(controller_params.get(key), dict):
            controller_params[key] = {**controller_params[key], **value}
        else:
            controller_params[key] = value
    return turbine_params, controller_params


def _finish_turbine(turb, T, pitch_rad, tsr, cp, ct, cq, name):
    """Return what ``Turbine.load_from_fast`` derives once the geometry and tables are set."""
    turb.TurbineName = name
    turb.J = turb.rotor_inertia + turb.generator_inertia * turb.Ng ** 2
    turb.rated_torque = turb.rated_power / (turb.GenEff / 100 * turb.rated_rotor_speed
                                            * turb.Ng)
    turb.rotor_radius = turb.TipRad
    turb.pitch_initial_rad, turb.TSR_initial = pitch_rad, tsr
    turb.Cp_table, turb.Ct_table, turb.Cq_table = cp, ct, cq
    turb.Cp = T.RotorPerformance(cp, pitch_rad, tsr)
    turb.Ct = T.RotorPerformance(ct, pitch_rad, tsr)
    turb.Cq = T.RotorPerformance(cq, pitch_rad, tsr)
    if not turb.TSR_operational:
        turb.TSR_operational = turb.Cp.TSR_opt
    turb.Cp_operational = turb.Cp.interp_surface(turb.Cp.pitch_opt, turb.TSR_operational)
    return turb


def nrel5mw_reference_turbine(turbine_params: dict):
    """Return ROSCO's NREL-5MW example turbine, as ``load_from_fast`` reads it.

    It reads it from its OpenFAST model (values of the example's ElastoDyn, AeroDyn and ServoDyn
    files), with the performance table the example ships (``Cp_Ct_Cq.NREL5MW.txt``).
    """
    _, T, U = import_toolbox()
    with contextlib.redirect_stdout(sys.stderr):
        turb = T.Turbine(turbine_params)
    table = os.path.join(example_dir(), 'Test_Cases', 'NREL-5MW', 'Cp_Ct_Cq.NREL5MW.txt')
    pitch, tsr, cp, ct, cq = U.load_from_txt(table)
    turb.TipRad, turb.Rhub, turb.TowerHt, turb.hubHt = 63.0, 1.5, 87.6, 90.0
    turb.NumBl, turb.shearExp, turb.rho, turb.mu = 3, 0.2, 1.225, 1.464e-5
    turb.Ng, turb.GenEff, turb.GBoxEff = 97.0, 94.4, 100.0
    turb.DTTorSpr, turb.generator_inertia = 8.67637e8, 534.116
    turb.tilt, turb.precone, turb.yaw = 5.0, -2.5, 0.0
    return _finish_turbine(turb, T, pitch, tsr, cp, ct, cq, 'NREL-5MW')


def rated_wind_speed(params) -> float:
    """Wind [m/s] at which eq. (3) gives the rated power at rated speed and minimum pitch."""
    from scipy import optimize

    from vswt_plant.aero import aerodynamic_power

    def excess(v):
        return float(aerodynamic_power(params.rated_rotor_speed, v, params.min_pitch_deg,
                                       params.rotor_radius, params.air_density)) \
            - params.nominal_power
    grid = np.linspace(3.0, 40.0, 371)
    values = [excess(v) for v in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=False):
        if fa < 0.0 <= fb:
            return float(optimize.brentq(excess, a, b, xtol=1e-10))
    raise ValueError('eq. (3) never reaches the rated power at rated speed and minimum pitch '
                     'below 40 m/s; check nominal_power and rated_rotor_speed in '
                     'config/turbine.yaml')


def performance_grid(params, pitch_deg=None, tsr=None):
    """Return ``(pitch_rad, tsr, cp, ct, cq)`` of eq. (3) on a grid.

    C_t = C_q = C_p / lambda (eq. 6). Rows are tip speed ratios, columns pitch angles, as ROSCO's
    tables.
    """
    from vswt_plant.aero import power_coefficient
    if pitch_deg is None:
        pitch_deg = np.arange(params.min_pitch_deg, 30.0 + 1e-9, 0.5)
    if tsr is None:
        tsr = np.arange(2.0, 16.0 + 1e-9, 0.25)
    lam, th = np.meshgrid(tsr, pitch_deg, indexing='ij')
    cp = power_coefficient(lam, th)
    cq = cp / lam
    return np.deg2rad(pitch_deg), np.asarray(tsr, dtype=float), cp, cq.copy(), cq


def vswt_turbine(params, tuning: dict):
    """ROSCO ``Turbine`` of the vswt plant (``params``: TurbineParameters).

    ``tuning['turbine_params']`` may set what the plant does not define (cut-in and
    cut-out wind, pitch and torque rate limits, blade edgewise frequency); the rest comes
    from ``params``.
    """
    _, T, _ = import_toolbox()
    turbine_params, _ = tuning_inputs(tuning)
    turbine_params.update(
        rotor_inertia=params.rotor_inertia,
        rated_rotor_speed=params.rated_rotor_speed,
        v_rated=rated_wind_speed(params),
        rated_power=params.nominal_power,
        TSR_operational=params.optimal_tip_speed_ratio)
    with contextlib.redirect_stdout(sys.stderr):
        turb = T.Turbine(turbine_params)
    turb.TipRad, turb.Rhub = params.rotor_radius, 0.0
    turb.TowerHt = turb.hubHt = params.hub_height
    turb.NumBl, turb.shearExp = 3, 0.0
    turb.rho, turb.mu = params.air_density, 1.464e-5
    turb.Ng, turb.GenEff, turb.GBoxEff = params.gear_ratio, 100.0, 100.0
    turb.DTTorSpr, turb.generator_inertia = params.shaft_stiffness, params.generator_inertia
    turb.tilt = turb.precone = turb.yaw = 0.0
    pitch, tsr, cp, ct, cq = performance_grid(params)
    return _finish_turbine(turb, T, pitch, tsr, cp, ct, cq, 'vswt 5 MW (paper Table A1)')


def vswt_controller_params(params, tuning: dict) -> dict:
    """Return the vswt plant's controller inputs: the tuning file's, plus the plant's limits."""
    _, controller_params = tuning_inputs(tuning)
    rated_torque = params.nominal_power / (params.rated_rotor_speed * params.gear_ratio)
    controller_params.update(
        min_pitch=math.radians(params.min_pitch_deg),
        max_pitch=math.radians(params.max_pitch_deg),
        max_torque_factor=params.max_generator_torque / rated_torque,
        vs_minspd=params.min_generator_speed / params.gear_ratio)
    return controller_params


def tune(turbine, controller_params: dict):
    """Run ``Controller.tune_controller``; returns the tuned controller.

    ROSCO prints its progress; that output is kept off stdout (on stderr).
    """
    C, _, _ = import_toolbox()
    with contextlib.redirect_stdout(sys.stderr), np.errstate(divide='ignore',
                                                              invalid='ignore'):
        controller = C.Controller(controller_params)
        controller.tune_controller(turbine)
    return controller


def write_discon(turbine, controller, out_dir: str, discon_name: str = DISCON_FILE,
                 performance_name: str = PERFORMANCE_FILE, write_performance: bool = True):
    """Write DISCON.IN (and the performance table it names) into ``out_dir``.

    ``PerfFileName`` in DISCON.IN is the table's name relative to DISCON.IN's directory,
    which is how ROSCO resolves it. Returns the DISCON.IN path.
    """
    _, _, U = import_toolbox()
    os.makedirs(out_dir, exist_ok=True)
    discon = os.path.join(out_dir, discon_name)
    with contextlib.redirect_stdout(sys.stderr):
        if write_performance:
            U.write_rotor_performance(turbine, txt_filename=os.path.join(out_dir,
                                                                         performance_name))
        U.write_DISCON(turbine, controller, param_file=discon, txt_filename=performance_name)
    return discon


def read_discon(path: str) -> dict:
    """Return the entries of a DISCON.IN as a dict (ROSCO's own reader)."""
    _, _, U = import_toolbox()
    with contextlib.redirect_stdout(sys.stderr):
        return U.read_DISCON(path)


def tune_vswt(params, tuning: dict, out_dir: str) -> str:
    """Tune ROSCO for the vswt plant and write DISCON.IN + table into ``out_dir``."""
    turbine = vswt_turbine(params, tuning)
    controller = tune(turbine, vswt_controller_params(params, tuning))
    path = write_discon(turbine, controller, out_dir)
    _stamp_source(path)
    return path


def _stamp_source(path: str) -> None:
    """Replace ROSCO's date line (which changes daily) with where the file comes from."""
    with open(path, encoding='utf-8') as f:
        lines = f.readlines()
    for i, line in enumerate(lines[:5]):
        if 'File written using ROSCO' in line:
            version = line.split('version', 1)[-1].split('controller')[0].strip()
            lines[i] = (f'!    - File written using ROSCO version {version} controller tuning '
                        f'logic by vswt rosco-tune from config/turbine.yaml and '
                        f'config/rosco/tuning.yaml\n')
            break
    with open(path, 'w', encoding='utf-8') as f:
        f.writelines(lines)

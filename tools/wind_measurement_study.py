"""Accuracy of the control side's wind against the true wind, in process (no ROS).

For each case the plant of config/turbine.yaml (PlantSimulator, RK4, 0.01 s, no uncertainty)
runs under the paper's law of the region, as `vswt compare --set turbulent` picks it (mean
speed below the rated 10.75 m/s: SWTC of eq. 84, else PI of eq. 85; corrected variant of
config/variants/), from the turbulent scenario's initial state. Beside the loop, and never
fed back to the law, run

* the wind-speed estimator (vswt_observers.wind_estimator) on the measured rotor speed and
  the commands, and
* the nacelle anemometer (vswt_plant.anemometer) on the relative wind and the rotor's state,

both with config/wind_measurement.yaml. The table gives each one's error against the true
(free) hub wind: RMS over the whole run, RMS and mean for t > 10 s, and the estimator's RMS
against the relative wind v_w - d(xi)/dt that the rotor feels (eq. 14).

Cases: IEC NTM class B turbulence at 8, 11, 14, 18 m/s, seeds 1-3, 600 s (the turbulent
set, config/campaigns/turbulent.yaml), and two steps (7 -> 9 m/s and 14 -> 16 m/s at 50 s, 100 s).

Run:  .venv/bin/python tools/wind_measurement_study.py [--measurement-noise 0.02] [--json]
(docs/wind_measurement.md quotes it).
"""

import argparse
import json
import math
import os
import sys

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for pkg in ('vswt_common', 'vswt_plant', 'vswt_wind', 'vswt_observers', 'vswt_controller'):
    sys.path.insert(0, os.path.join(ROOT, 'src', pkg))

from vswt_common.turbine import load_turbine_parameters  # noqa: E402
from vswt_controller.pi import PiController, PiParameters  # noqa: E402
from vswt_controller.swtc import SwtcParameters, swtc_command  # noqa: E402
from vswt_observers.wind_estimator import (  # noqa: E402
    WindSpeedEstimator,
    load_wind_estimator_parameters,
)
from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters  # noqa: E402
from vswt_plant.integrate import PlantSimulator  # noqa: E402
from vswt_plant.model import TurbineModel  # noqa: E402
from vswt_wind.profiles import make_profile  # noqa: E402

PERIOD = 0.01
RATED_WIND = 10.75          # [m/s] the set's split between Region II and III laws
TRANSIENT = 10.0            # [s] start of the "t > 10 s" figures


def _variant(name):
    path = os.path.join(ROOT, 'config', 'variants', 'corrected', f'{name}.yaml')
    with open(path, encoding='utf-8') as f:
        return yaml.safe_load(f)[name]['ros__parameters']


def _initial_state():
    path = os.path.join(ROOT, 'config', 'scenarios', 'turbulent.yaml')
    with open(path, encoding='utf-8') as f:
        return yaml.safe_load(f)['plant']['ros__parameters']['initial_state']


def make_law(params, region):
    """Return ``law(omega_r) -> (theta_ref, T_g,ref)`` of the region (corrected variant)."""
    if region == 3:
        pi = PiController(params, PERIOD, PiParameters.from_mapping(_variant('pi')))
        return pi.step
    swtc = SwtcParameters.from_mapping(_variant('swtc'))
    return lambda w: swtc_command(w, params, swtc)


def run_case(params, wind, region, horizon, estimator_overrides=None,
             anemometer_overrides=None):
    """Run one case; return arrays t, free wind, relative wind, estimate, anemometer.

    A rotor that stops (omega_r <= 0, where the plant node's default ``min_rotor_speed``
    stops a run with a fault) ends the case there: the arrays stop at that step.
    """
    sim = PlantSimulator(TurbineModel(params), _initial_state())
    est = WindSpeedEstimator(load_wind_estimator_parameters(overrides=estimator_overrides),
                             params, PERIOD)
    anemometer = NacelleAnemometer(load_anemometer_parameters(overrides=anemometer_overrides),
                                   params, PERIOD)
    law = make_law(params, region)
    n = int(round(horizon / PERIOD))
    out = np.empty((n, 5))
    u = None
    for k in range(n):
        t = k * PERIOD
        x = sim.state
        if not x[0] > 0.0:
            return out[:k].T
        v = float(wind(t))
        v_rel = v - float(x[4])
        v_hat = est.step(x[0]) if u is None else est.step(x[0], *u)
        reading = anemometer.step(v_rel, x[0], x[5])
        u = tuple(float(c) for c in law(float(x[0])))
        out[k] = t, v, v_rel, v_hat, reading
        sim.advance(u, v, PERIOD)
    return out.T


def metrics(t, v, v_rel, v_hat, reading):
    """Return the error figures of one run (see the module notes)."""
    late = t > TRANSIENT

    def rms(a):
        return float(np.sqrt(np.mean(a * a)))
    e, ea = v_hat - v, reading - v
    return {'est_rms': rms(e), 'est_rms_late': rms(e[late]), 'est_mean_late': float(e[late].mean()),
            'est_rms_rel_late': rms((v_hat - v_rel)[late]),
            'anem_rms': rms(ea), 'anem_rms_late': rms(ea[late]),
            'anem_mean_late': float(ea[late].mean())}


def settle_time(t, v, v_hat, t_step, size, fraction=0.1):
    """Seconds after ``t_step`` from which |v_hat - v| stays below ``fraction * size``."""
    bad = (t >= t_step) & (np.abs(v_hat - v) > fraction * size)
    return float(t[bad].max() - t_step) if bad.any() else 0.0


def main(argv=None):
    """Run the study and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--measurement-noise', type=float, default=None,
                        help='override the EKF R_m [(rad/s)^2] (ROSCO: 0.02)')
    parser.add_argument('--speeds', type=float, nargs='+', default=[8.0, 11.0, 14.0, 18.0])
    parser.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3])
    parser.add_argument('--horizon', type=float, default=600.0)
    parser.add_argument('--json', action='store_true')
    a = parser.parse_args(argv)
    params = load_turbine_parameters(os.path.join(ROOT, 'config', 'turbine.yaml'))
    overrides = ({} if a.measurement_noise is None
                 else {'measurement_noise': a.measurement_noise})
    rows = []
    head = (f'{"case":<26} {"law":>4} {"est RMS":>8} {"t>10":>6} {"mean":>6} {"vs rel":>6} '
            f'{"anem RMS":>8} {"t>10":>6} {"mean":>6}')
    if not a.json:
        print(f'R_m = {a.measurement_noise if a.measurement_noise is not None else "config"}'
              f', errors in m/s against the free wind')
        print(head, flush=True)

    def show(row):
        rows.append(row)
        if not a.json:
            print(f'{row["case"]:<26} {row["law"]:>4} {row["est_rms"]:8.3f} '
                  f'{row["est_rms_late"]:6.3f} {row["est_mean_late"]:+6.3f} '
                  f'{row["est_rms_rel_late"]:6.3f} {row["anem_rms"]:8.3f} '
                  f'{row["anem_rms_late"]:6.3f} {row["anem_mean_late"]:+6.3f}'
                  + (f'  settle {row["settle_s"]:.2f} s' if 'settle_s' in row else ''),
                  flush=True)
    for speed in a.speeds:
        region = 2 if speed < RATED_WIND else 3
        for seed in a.seeds:
            wind = make_profile('turbulence', {
                'mean_speed': speed, 'turbulence_class': 'B', 'seed': seed,
                'duration': max(600.0, a.horizon), 'time_step': PERIOD, 'hub_height': 90.0})
            arrays = run_case(params, wind, region, a.horizon, overrides)
            m = metrics(*arrays)
            stalled = arrays[0].size < int(round(a.horizon / PERIOD))
            show({'case': f'NTM B {speed:g} m/s seed {seed}'
                  + (f' (rotor stopped at {arrays[0][-1]:.1f} s)' if stalled else ''),
                  'speed': speed, 'seed': seed, 'stalled': stalled,
                  'law': 'swtc' if region == 2 else 'pi', **m})
    for v1, v2, region in ((7.0, 9.0, 2), (14.0, 16.0, 3)):
        wind = make_profile('step', {'initial_speed': v1, 'final_speed': v2,
                                     'step_time': 50.0})
        t, v, v_rel, v_hat, reading = run_case(params, wind, region, 100.0, overrides)
        show({'case': f'step {v1:g} -> {v2:g} m/s at 50 s', 'law': 'swtc' if region == 2
              else 'pi', **metrics(t, v, v_rel, v_hat, reading),
              'settle_s': settle_time(t, v, v_hat, 50.0, abs(v2 - v1))})
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        for speed in a.speeds:
            sel = [r for r in rows if r.get('speed') == speed and not r.get('stalled')]
            if sel:
                def mean(key, sel=sel):
                    return sum(r[key] for r in sel) / len(sel)
                print(f'mean of {len(sel)} seeds at {speed:g} m/s: est RMS {mean("est_rms"):.3f}'
                      f', t>10 {mean("est_rms_late"):.3f}; anemometer RMS '
                      f'{mean("anem_rms"):.3f}, t>10 {mean("anem_rms_late"):.3f}')
    return 0 if all(math.isfinite(r['est_rms']) for r in rows) else 1


if __name__ == '__main__':
    raise SystemExit(main())

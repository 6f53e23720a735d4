"""The full-range laws against the single-region laws at 11 m/s turbulence (core engine).

Each case is ``vswt run --engine core --scenario config/scenarios/turbulent_rated.yaml
--controller C --variant corrected`` (IEC NTM class B, 11 m/s mean, 300 s) with the
turbulence seed given, for the four full-range laws and the laws the turbulent campaign
(config/campaigns/turbulent.yaml) picks at 11 m/s: its Region III laws and ROSCO. The table
gives, over the whole run and for t > 10 s:

* the RMS of the summary's tracking error (the scenario's region's reference: with
  turbulent_rated.yaml, region 3, omega_rated, which the campaign's 11 m/s cases are scored
  against) and of omega_r - min(lambda_opt v / R, omega_rated) (the turbulent set's
  reference), v the true wind;
* for a full-range law, the RMS against its own switched reference (lambda_opt
  v / R while its switch is in Region II, omega_rated in Region III) and its switches;
* the time at the torque limit, at the pitch limits, the largest omega_r, the mean power.

Run from the repository root:  .venv/bin/python tools/full_range_study.py [--seeds 1 2 3]
[--scenario config/scenarios/through_rated.yaml --controllers swtc_pi ...]
(docs/controllers_full_range.md and docs/results.md quote it).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

FULL = ('swtc_pi', 'qft_full', 'smc_full', 'qsmc_full')
SINGLE = ('pi', 'qft', 'smc', 'qsmc', 'rosco')


def run_case(controller: str, seed: int, out: str,
             scenario: str = 'config/scenarios/turbulent_rated.yaml') -> str:
    """Run one case in the core engine; return its directory (summary.json, series.npz)."""
    seed_file = os.path.join(out, f'seed{seed}.yaml')
    with open(seed_file, 'w', encoding='utf-8') as f:
        f.write(f'wind:\n  ros__parameters:\n    turbulence:\n      seed: {seed}\n')
    run = os.path.join(out, f'{controller}-seed{seed}')
    subprocess.run([os.path.join(os.path.dirname(sys.executable), 'vswt'), 'run',
                    '--engine', 'core', '--scenario', scenario,
                    '--controller', controller, '--variant', 'corrected', '--params',
                    seed_file, '--out', run, '--series', os.path.join(run, 'series.npz'),
                    '--no-progress'], stdout=subprocess.DEVNULL, check=False)
    return run


def figures(controller: str, run: str, turbine) -> dict:
    """Return the table's figures of one run."""
    from vswt_analysis.series import read_series
    from vswt_common import topics
    from vswt_controller.region_switch import RegionSwitch, RegionSwitchParameters
    with open(os.path.join(run, 'summary.json'), encoding='utf-8') as f:
        summary = json.load(f)
    m = summary['metrics']
    s = read_series(os.path.join(run, 'series.npz'))
    w = s[topics.ROTOR_SPEED]['rotor_speed']
    t = s[topics.ROTOR_SPEED].time
    rated = turbine.rated_rotor_speed
    w_opt = turbine.optimal_tip_speed_ratio * s[topics.PLANT_STATE]['wind_speed'] \
        / turbine.rotor_radius
    late = t > 10.0

    def rms(e):
        return float(np.sqrt(np.mean(e * e)))
    out = {'status': summary['status'], 'rms_rated': m['rms_tracking_error'],
           'rms_rated_late': m['rms_tracking_error_after_transient'],
           'rms_capped': rms(w - np.minimum(w_opt, rated)),
           'rms_capped_late': rms((w - np.minimum(w_opt, rated))[late]),
           'torque_limit_s': m['time_at_torque_limit_s'],
           'max_pitch_s': m['time_at_max_pitch_s'], 'min_pitch_s': m['time_at_min_pitch_s'],
           'max_rotor_speed': float(np.max(w)),
           'mean_power_mw': m['mean_electrical_power_after_transient'] / 1e6}
    if controller in FULL:
        switch = RegionSwitch(RegionSwitchParameters(), turbine, 0.01)
        region = np.array([switch.update(v) for v in s[topics.WIND]['wind_speed']])
        ref = np.where(region == 2, w_opt, rated)
        out['rms_switched'] = rms(w - ref)
        out['rms_switched_late'] = rms((w - ref)[late])
        out['switches'] = int(np.count_nonzero(np.diff(region)))
    return out


def main(argv=None) -> int:
    """Run the cases and print the table (Markdown) or, with --json, the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, nargs='+', default=[1],
                    help='turbulence seeds (a scenario without turbulence ignores them)')
    ap.add_argument('--scenario', default='config/scenarios/turbulent_rated.yaml',
                    help='e.g. config/scenarios/through_rated.yaml (the wind step)')
    ap.add_argument('--controllers', nargs='+', default=list(FULL + SINGLE))
    ap.add_argument('--out', default=None, help='directory of the runs (default: temporary)')
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    from vswt_common.turbine import load_turbine_parameters
    turbine = load_turbine_parameters()
    rows = []
    with tempfile.TemporaryDirectory(prefix='vswt-full-range-') as tmp:
        out = a.out or tmp
        os.makedirs(out, exist_ok=True)
        for seed in a.seeds:
            for c in a.controllers:
                rows.append({'seed': seed, 'controller': c,
                             **figures(c, run_case(c, seed, out, a.scenario), turbine)})
    if a.json:
        print(json.dumps(rows, indent=2))
        return 0
    print('| seed | controller | status | RMS vs the scenario region\'s reference (summary), '
          'whole / t>10 s | RMS vs min(opt, rated), whole / t>10 s | RMS vs own reference, '
          'whole / t>10 s | switches | torque limit s | max pitch s | min pitch s | '
          'max omega_r rad/s | mean P_e t>10 s MW |')
    print('|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|')
    for r in rows:
        own = (f'{r["rms_switched"]:.4f} / {r["rms_switched_late"]:.4f}' if 'switches' in r
               else '')
        print(f'| {r["seed"]} | {r["controller"]} | {r["status"].split(" (")[0]} | '
              f'{r["rms_rated"]:.4f} / {r["rms_rated_late"]:.4f} | {r["rms_capped"]:.4f} / '
              f'{r["rms_capped_late"]:.4f} | {own} | {r.get("switches", "")} | '
              f'{r["torque_limit_s"]:.1f} | {r["max_pitch_s"]:.1f} | {r["min_pitch_s"]:.1f} | '
              f'{r["max_rotor_speed"]:.3f} | {r["mean_power_mw"]:.3f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

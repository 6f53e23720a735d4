"""Held-out table of tuned laws: campaigns' controllers side by side (docs/results.md).

Each ``LABEL=DIR[:CONTROLLER[/WIND]]`` names a campaign directory (``vswt campaign --out``)
and, optionally, which of its columns to take (default: every column). A row per column
gives, over the campaign's bins (seeds combined, docs/campaigns.md):

* AEP and the lifetime tower and shaft DELs of the first wind class;
* the tracking RMS after the transient and over the whole run, each the mean over the
  bins weighted by their probability (the objective of ``vswt tune``);
* the largest omega_r of any case, over the rated rotor speed;
* the mean time per case with P_e > 1.1 P_nom after the transient, and at the torque limit;
* the cases completed.

Run from the repository root, e.g. (corrected and tuned QSMC under the true wind):
    .venv/bin/python tools/tuned_table.py corrected=DLC_DIR:qsmc_full/true
    tuned=TUNED_DIR:qsmc_full/true
"""

import argparse
import math
import sys

from vswt_analysis.campaign_report import finite_mean, load_stored, metric_value, summarise
from vswt_common.config import find_config
from vswt_common.turbine import load_turbine_parameters


def _weighted(rows, key):
    pairs = [(r[key], r['probability']) for r in rows
             if math.isfinite(r.get(key, math.nan)) and r['probability'] > 0]
    total = sum(w for _, w in pairs)
    return sum(v * w for v, w in pairs) / total if total else math.nan


def columns(spec: str, rated_speed: float):
    """Yield one row of figures per selected column of the campaign ``spec`` names."""
    label, _, rest = spec.partition('=')
    where, _, pick = rest.partition(':')
    manifest, results = load_stored(where)
    summary = summarise(manifest, results)
    for entry in summary['controllers']:
        name = entry['label']
        if pick and name != pick and name.split('/')[0] != pick:
            continue
        bins = [b for b in summary['bins'] if b['label'] == name]
        cases = [c for c in manifest['cases'] if (c['label'] if 'label' in c else
                                                  c['controller']) == name]
        done = [results[c['id']] for c in cases
                if results.get(c['id'], {}).get('status') == 'completed']
        metric = [(r.get('metrics') or {}) for r in done]
        yield {
            'row': f'{label}: {name}' if label else name,
            'aep': entry['aep_MWh'],
            'tower': entry['lifetime_tower_del_Nm'],
            'shaft': entry['lifetime_shaft_del_Nm'],
            'rms_late': _weighted(bins, 'rms_error_capped_reference_after_transient'),
            'rms_whole': _weighted(bins, 'rms_error_capped_reference'),
            'max_speed': max((metric_value(m, 'max_rotor_speed') for m in metric),
                             default=math.nan) / rated_speed,
            'above_rated': finite_mean([metric_value(m, 'loads_after_transient.'
                                                  'time_above_rated_power_s')
                                  for m in metric]),
            'torque_limit': finite_mean([metric_value(m, 'loads_after_transient.'
                                                   'time_at_torque_limit_s')
                                   for m in metric]),
            'completed': f'{len(done)}/{len(cases)}',
        }


def _f(v, digits):
    return '-' if not math.isfinite(v) else f'{v:,.{digits}f}'


def main(argv=None) -> int:
    """Print the table of the campaigns' columns given."""
    p = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    p.add_argument('columns', nargs='+', metavar='LABEL=DIR[:CONTROLLER[/WIND]]')
    args = p.parse_args(argv)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    rows = [r for spec in args.columns for r in columns(spec, turbine.rated_rotor_speed)]
    if not rows:
        print('no column matched', file=sys.stderr)
        return 2
    print('| controller | AEP MWh | lifetime tower DEL MN m | lifetime shaft DEL MN m | '
          'RMS e after transient rad/s | RMS e whole run rad/s | max omega_r / rated | '
          'P_e > 1.1 rated s/case | torque limit s/case | cases ok |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|')
    for r in rows:
        print(f'| {r["row"]} | {_f(r["aep"], 0)} | {_f(r["tower"] * 1e-6, 2)} | '
              f'{_f(r["shaft"] * 1e-6, 3)} | {_f(r["rms_late"], 4)} | '
              f'{_f(r["rms_whole"], 4)} | {_f(r["max_speed"], 3)} | '
              f'{_f(r["above_rated"], 1)} | {_f(r["torque_limit"], 1)} | {r["completed"]} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())

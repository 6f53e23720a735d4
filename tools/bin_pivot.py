"""One figure of a campaign's per-bin table as a pivot: a row per bin, a column per law.

Reads ``<campaign dir>/results/bins.csv`` (written by ``vswt campaign`` and ``vswt campaign
report DIR``) and prints, for each figure asked, a Markdown table with a row per mean speed
and a column per controller (and control-side wind), the best value of each row in bold
(the lowest, or with ``--best max`` the highest). docs/results.md's DLC 1.1 tables are its
output.

Run from the repository root:
    .venv/bin/python tools/bin_pivot.py DIR rms_error_capped_after_transient_rad_s
    [--wind true] [--controllers swtc_pi rosco] [--scale 1e-6] [--digits 3] [--best max]
"""

import argparse
import csv
import math
import os
import sys


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def pivot(rows, figure, wind=None, controllers=None, scale=1.0, digits=4, best='min'):
    """Return the Markdown lines of ``figure`` by bin (rows) and column (controller/wind)."""
    if rows and figure not in rows[0]:
        raise SystemExit(f'bins.csv has no column {figure!r}; it has {", ".join(rows[0])}')
    chosen = [r for r in rows if (wind is None or r['wind_measurement'] == wind)
              and (not controllers or r['controller'] in controllers)]
    labels = list(dict.fromkeys(r['label'] for r in chosen))
    speeds = sorted({float(r['mean_speed_mps']) for r in chosen})
    cell = {(float(r['mean_speed_mps']), r['label']): (_number(r[figure]) * scale,
                                                        f'{r["completed"]}/{r["runs"]}')
            for r in chosen}
    out = ['| V m/s | ' + ' | '.join(labels) + ' |', '|---:|' + '---:|' * len(labels)]
    for v in speeds:
        values = [cell.get((v, lab), (math.nan, ''))[0] for lab in labels]
        finite = [x for x in values if math.isfinite(x)]
        top = (min if best == 'min' else max)(finite) if finite else None
        cells = []
        for lab, x in zip(labels, values, strict=True):
            runs = cell.get((v, lab), (math.nan, ''))[1]
            text = '-' if not math.isfinite(x) else f'{x:.{digits}f}'
            if top is not None and math.isfinite(x) and x == top:
                text = f'**{text}**'
            if runs and runs.split('/')[0] != runs.split('/')[1]:
                text += f' ({runs})'
            cells.append(text)
        out.append(f'| {v:g} | ' + ' | '.join(cells) + ' |')
    return out


def main(argv=None) -> int:
    """Print the pivot of each figure asked."""
    p = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    p.add_argument('campaign_dir')
    p.add_argument('figures', nargs='+', help='columns of results/bins.csv')
    p.add_argument('--wind', default=None, help='only this control-side wind')
    p.add_argument('--controllers', nargs='*', default=None)
    p.add_argument('--scale', type=float, default=1.0)
    p.add_argument('--digits', type=int, default=4)
    p.add_argument('--best', choices=('min', 'max'), default='min')
    a = p.parse_args(argv)
    path = os.path.join(a.campaign_dir, 'results', 'bins.csv')
    if not os.path.isfile(path):
        print(f'{path} not found: give a campaign directory (vswt campaign --out)',
              file=sys.stderr)
        return 2
    with open(path, encoding='utf-8') as f:
        rows = list(csv.DictReader(f))
    for figure in a.figures:
        print(f'{figure}{f" (x {a.scale:g})" if a.scale != 1.0 else ""}'
              f'{f", {a.wind} wind" if a.wind else ""}:\n')
        print('\n'.join(pivot(rows, figure, a.wind, a.controllers, a.scale, a.digits, a.best)))
        print()
    return 0


if __name__ == '__main__':
    sys.exit(main())

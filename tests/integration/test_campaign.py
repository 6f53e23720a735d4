"""``vswt campaign`` on Dask (config/campaigns/smoke.yaml).

The same numbers on 1 worker, 2 workers and a real cluster; resume, Ctrl-C, a worker
killed mid-campaign, bad input.
"""

import csv
import json
import os
import re
import signal
import subprocess
import time

import pytest
import yaml
from bag_checks import closed_bag_counts
from helpers import (
    BIN,
    ROOT,
    SESSION_MARK,
    assert_one_line_error,
    kill_group,
    ros_env,
    run_cli,
    start_vswt,
)
from wind_checks import assert_seeded_turbulence

SMOKE = ROOT / 'config' / 'campaigns' / 'smoke.yaml'
CASES = 4                                # 2 controllers x 2 speeds x 1 seed


def _results(out):
    found = {}
    for path in sorted((out / 'cases').glob('*/result.json')):
        r = json.loads(path.read_text())
        found[r['id']] = r
    return found


def _dask_processes(marker: str) -> list[str]:
    """Command lines of live processes that mention ``marker`` (a test's own directory)."""
    out = subprocess.run(['pgrep', '-af', marker], capture_output=True, text=True).stdout
    return [ln for ln in out.splitlines() if 'pgrep' not in ln]


def _local_cluster_processes() -> list[str]:
    """List this venv's multiprocessing children (LocalCluster workers, resource tracker).

    Only those of this test process (:data:`conftest.SESSION_MARK` in their environment):
    a pytest-xdist worker beside this one may run a campaign engine of its own.
    """
    python = str(BIN / 'python')
    mark = SESSION_MARK.encode()
    found = []
    for entry in os.listdir('/proc'):
        try:
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                argv = [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
            if not (argv and argv[0] == python and any('multiprocessing' in a for a in argv)):
                continue
            with open(f'/proc/{entry}/environ', 'rb') as f:
                if mark not in f.read().split(b'\0'):
                    continue
        except (OSError, ValueError):
            continue
        found.append(' '.join(argv))
    return found


def _wait_gone(find, timeout_s: float = 20.0) -> list:
    """Return what ``find()`` still finds after up to ``timeout_s`` (empty: all gone)."""
    deadline = time.monotonic() + timeout_s
    while (left := find()) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _wait_until(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    pytest.fail(f'{what} not within {timeout_s:g} s')


@pytest.fixture(scope='module')
def two_workers(tmp_path_factory):
    out = tmp_path_factory.mktemp('campaign') / 'two'
    t0 = time.monotonic()
    proc = run_cli(['campaign', SMOKE, '--workers', '2', '--out', out], timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert not _wait_gone(_local_cluster_processes), 'the LocalCluster left processes'
    return out, proc, time.monotonic() - t0


def test_two_workers_run_every_case_and_write_the_tables(two_workers):
    out, proc, _ = two_workers
    manifest = json.loads((out / 'manifest.json').read_text())
    assert len(manifest['cases']) == CASES
    assert len({c['id'] for c in manifest['cases']}) == CASES
    # the turbulence seed depends on speed and index, not on the controller
    seeds = {(c['mean_speed'], c['seed_index']): set() for c in manifest['cases']}
    for c in manifest['cases']:
        seeds[(c['mean_speed'], c['seed_index'])].add(c['seed'])
    assert all(len(s) == 1 for s in seeds.values()) and len(
        {next(iter(s)) for s in seeds.values()}) == len(seeds)
    results = _results(out)
    assert set(results) == {c['id'] for c in manifest['cases']}
    assert all(r['status'] == 'completed' for r in results.values()), results
    for r in results.values():               # metrics from the bag, channels after t0
        assert r['metrics']['horizon_s'] == pytest.approx(20.0)
        assert r['channels']['electrical_power']['samples'] > 1000
        counts = closed_bag_counts(out / r['run_dir'] / 'bag')
        assert counts['/command'] == counts['/clock'] == 2000, counts     # 20 s at 0.01 s
    # each case's wind is the turbulence its manifest entry names (mean speed and seed)
    for c in manifest['cases']:
        assert_seeded_turbulence(out / results[c['id']]['run_dir'] / 'bag', c['mean_speed'],
                                 c['seed'], c['turbulence_class'], what=c['id'])
    assert sorted({c['mean_speed'] for c in manifest['cases']}) == yaml.safe_load(
        SMOKE.read_text())['mean_speeds']
    assert 'done 4, failed 0, running 0, left 0' in proc.stderr
    assert 'ETA' in proc.stderr
    # the per-controller table agrees with the bins table through campaign_stats
    from vswt_analysis import campaign_stats as cs
    with open(out / 'results' / 'bins.csv') as f:
        bins = list(csv.DictReader(f))
    with open(out / 'results' / 'controllers.csv') as f:
        ctrls = {r['controller']: r for r in csv.DictReader(f)}
    assert set(ctrls) == {'rosco', 'qft'} and len(bins) == CASES
    for name, row in ctrls.items():
        mine = [b for b in bins if b['controller'] == name]
        p = [float(b['probability']) for b in mine]
        aep = cs.annual_energy_kwh(p, [float(b['electrical_power_mean']) for b in mine])
        assert float(row['aep_MWh']) == pytest.approx(aep / 1000.0, rel=1e-12)
        life = cs.lifetime_del(p, [float(b['tower_del_Nm']) for b in mine], 4.0)
        assert float(row['lifetime_tower_del_Nm']) == pytest.approx(life, rel=1e-12)
    md = (out / 'summary.md').read_text()
    assert 'AEP MWh' in md and 'ROSCO' in md and 'QFT' in md
    for name in ('power_curve.png', 'del_per_bin.png', 'aep_vs_tower_del.png'):
        assert (out / 'plots' / name).stat().st_size > 1000


def test_resume_of_a_finished_campaign_runs_nothing_and_report_recomputes(two_workers):
    out, _, _ = two_workers
    before = (out / 'results' / 'controllers.csv').read_text()
    stamps = {p: p.stat().st_mtime_ns for p in (out / 'cases').glob('*/result.json')}
    proc = run_cli(['campaign', SMOKE, '--out', out, '--resume', '--no-plots'], timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '4 already done, 0 to run' in proc.stdout
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    (out / 'results' / 'controllers.csv').unlink()
    proc = run_cli(['campaign', '--report', out, '--no-plots'], timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / 'results' / 'controllers.csv').read_text() == before


def test_resume_finds_the_results_of_an_earlier_selection(two_workers, tmp_path):
    """Cases done under another selection (--seeds, --wind-measurement) count.

    The stored manifest need not list them, and their directories may be named otherwise.
    """
    import shutil
    out = tmp_path / 'selected'
    shutil.copytree(two_workers[0], out)
    manifest = json.loads((out / 'manifest.json').read_text())
    keep, moved = manifest['cases'][0], manifest['cases'][1]
    manifest['cases'] = [keep]                       # as a smaller selection leaves it
    (out / 'manifest.json').write_text(json.dumps(manifest))
    other = re.sub(r'_s\d+_', '_s99999_', moved['dir'])   # as under another naming
    assert other != moved['dir']
    (out / moved['dir']).rename(out / other)
    result = json.loads((out / other / 'result.json').read_text())
    result.update(dir=other, run_dir=f'{other}/run')
    (out / other / 'result.json').write_text(json.dumps(result))
    proc = run_cli(['campaign', SMOKE, '--out', out, '--resume', '--no-plots'], timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'{CASES} already done, 0 to run' in proc.stdout
    manifest = json.loads((out / 'manifest.json').read_text())
    assert {c['id']: c['dir'] for c in manifest['cases']}[moved['id']] == other
    assert (out / 'results' / 'controllers.csv').read_text() == \
        (two_workers[0] / 'results' / 'controllers.csv').read_text()
    # --seeds: a seed list of the command line instead of the file's; bad ones refused
    proc = run_cli(['campaign', SMOKE, '--seeds', '3', '3', '--out', tmp_path / 'no'],
                   timeout=60)
    assert_one_line_error(proc, '--seeds 3 3: seeds must differ from each other',
                          tmp_path / 'no')


def test_ctrl_c_then_resume_runs_only_the_rest_with_the_same_numbers(two_workers, tmp_path):
    out = tmp_path / 'one'
    proc = start_vswt(['campaign', SMOKE, '--workers', '1', '--out', out, '--no-plots'])
    try:
        _wait_until(lambda: list((out / 'cases').glob('*/result.json')) if
                    (out / 'cases').is_dir() else None, 300, 'the first case result')
        os.killpg(proc.pid, signal.SIGINT)             # Ctrl-C: the whole process group
        _, stderr = proc.communicate(timeout=120)
        # before the clean-up below kills the group (an orphan of it would die unseen)
        left_behind = _wait_gone(lambda: _dask_processes(str(out)))
    finally:
        kill_group(proc)
    assert proc.returncode == 130, stderr
    assert not left_behind, f'processes outlived the stopped campaign: {left_behind}'
    assert 'stopped by SIGINT' in stderr
    first = _results(out)
    assert 1 <= len(first) < CASES
    assert all(r['status'] == 'completed' for r in first.values())
    assert not list(out.rglob('*.tmp*')), 'a half-written file was left'
    assert not _wait_gone(_local_cluster_processes), 'the LocalCluster left processes'
    proc = run_cli(['campaign', SMOKE, '--workers', '1', '--out', out, '--resume',
                    '--no-plots'], timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'{len(first)} already done, {CASES - len(first)} to run' in proc.stdout
    assert proc.stderr.count('completed in') == CASES - len(first)
    after = _results(out)
    assert all(after[i] == r for i, r in first.items())       # the done ones untouched
    # bit for bit the numbers of the two-worker run
    ref = _results(two_workers[0])
    got = _results(out)
    assert set(got) == set(ref)
    for cid in ref:
        assert got[cid]['metrics'] == ref[cid]['metrics'], cid
        assert got[cid]['channels'] == ref[cid]['channels'], cid


def _start(args, tmp_path, name):
    log = open(tmp_path / f'{name}.log', 'w')  # noqa: SIM115 (the child's log, kept open)
    return subprocess.Popen([str(BIN / 'dask')] + args, cwd=ROOT, env=ros_env(),
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            start_new_session=True)


def test_cluster_by_hand_with_a_killed_worker_gives_the_same_numbers(two_workers, tmp_path):
    sched_file = tmp_path / 'scheduler.json'
    procs = [_start(['scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                     '--scheduler-file', str(sched_file)], tmp_path, 'scheduler')]
    out = tmp_path / 'cluster'
    campaign = None
    try:
        address = _wait_until(lambda: sched_file.is_file() and json.loads(
            sched_file.read_text() or '{}').get('address'), 60, 'the scheduler')
        for i in range(2):
            procs.append(_start(['worker', address, '--nthreads', '1', '--no-nanny',
                                 '--no-dashboard', '--name', f'w{i}',
                                 '--local-directory', str(tmp_path / f'w{i}')],
                                tmp_path, f'worker{i}'))
        campaign = start_vswt(['campaign', SMOKE, '--scheduler', address, '--out', out,
                               '--no-plots', '--bags', 'failed'])
        # both workers busy: kill the first (SIGKILL, no clean-up) in the middle of its case
        _wait_until(lambda: len(list((out / 'cases').glob('*/run/logs'))) >= 2
                    if (out / 'cases').is_dir() else None, 300, 'two cases running')
        procs[1].kill()
        procs[1].wait(timeout=30)
        stdout, stderr = campaign.communicate(timeout=600)
        assert campaign.returncode == 0, stdout + stderr
        # the killed worker's case (its `vswt run` and nodes name the campaign's directory),
        # looked for while the scheduler and the other worker still run and before any kill
        left_behind = _wait_gone(lambda: _dask_processes(str(out)))
    finally:
        if campaign is not None:
            kill_group(campaign)
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)
    assert not left_behind, f'processes outlived the killed worker: {left_behind}'
    assert 'done 4, failed 0' in stderr
    ref = _results(two_workers[0])
    got = _results(out)
    assert set(got) == set(ref)
    assert {r['host'] for r in got.values()} == {os.uname().nodename}
    # the killed worker's case was run again by the one left (a no-nanny worker runs its
    # tasks in its own process)
    assert {r['pid'] for r in got.values()} == {procs[2].pid}
    for cid in ref:
        assert got[cid]['metrics'] == ref[cid]['metrics'], cid
        assert got[cid]['channels'] == ref[cid]['channels'], cid
    assert not _wait_gone(lambda: _dask_processes(str(tmp_path))), 'the clean-up left some'
    # --bags failed: the bags of completed cases are gone after their analysis, logs stay
    for r in got.values():
        assert not (out / r['run_dir'] / 'bag').exists()
        assert (out / r['run_dir'] / 'summary.json').is_file()


#: A case's parent as a campaign's worker is one: ``vswt run`` started by
#: :func:`vswt_bringup.children.popen` (argv: the command), then waiting for it.
_CASE_PARENT = ('import sys\nfrom vswt_bringup import children\n'
                'children.popen(sys.argv[1:]).wait()\n')


def test_the_orphan_check_reports_a_case_that_outlives_its_worker(tmp_path):
    """:func:`_dask_processes`, as the tests above use it, against a broken build.

    With the parent-death signal left out (``VSWT_TEST_NO_PDEATHSIG=1``, a test hook of
    :mod:`vswt_bringup.children`), a case's ``vswt run`` outlives its killed worker; the
    check must name it before the clean-up kills it.
    """
    from helpers import scenario_copy
    marker = tmp_path / 'orphaned'
    out = marker / 'run'
    env = ros_env()
    env['VSWT_TEST_NO_PDEATHSIG'] = '1'
    scenario = scenario_copy(tmp_path, clock={'horizon': 600.0})
    parent = subprocess.Popen(
        [str(BIN / 'python'), '-c', _CASE_PARENT, str(BIN / 'vswt'), 'run', '--composed',
         '--scenario', str(scenario), '--out', str(out), '--no-progress'],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        _wait_until(lambda: any((out / 'bag').glob('*.mcap')) if (out / 'bag').is_dir()
                    else None, 120, 'the case stepping')
        parent.kill()                                  # the worker dies, without clean-up
        parent.wait(timeout=30)
        orphans = _wait_gone(lambda: _dask_processes(str(marker)))   # as the tests do
    finally:
        os.killpg(parent.pid, signal.SIGKILL)          # the case shares the worker's group
    assert [ln for ln in orphans if ' run --composed ' in ln], orphans
    assert not _wait_gone(lambda: _dask_processes(str(marker))), 'the clean-up left some'


def _bad_campaign(tmp_path, **changes):
    data = yaml.safe_load(SMOKE.read_text())
    data.update(changes)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('changes, expected', [
    ({'controllers': ['rosco', 'nosuch']}, 'unknown controller(s) nosuch'),
    ({'mean_speeds': []}, 'mean_speeds is empty'),
    ({'seeds_per_speed': -2}, 'seeds_per_speed = -2 is invalid: must be >= 1'),
])
def test_bad_campaign_is_one_line_exit_2_and_creates_nothing(tmp_path, changes, expected):
    out = tmp_path / 'never'
    proc = run_cli(['campaign', _bad_campaign(tmp_path, **changes), '--out', out], timeout=60)
    assert_one_line_error(proc, expected, out)


def test_unreachable_scheduler_is_one_line_exit_2_and_creates_nothing(tmp_path):
    out = tmp_path / 'never'
    t0 = time.monotonic()
    proc = run_cli(['campaign', SMOKE, '--scheduler', 'tcp://127.0.0.1:9', '--out', out,
                    '--connect-timeout', '2'], timeout=60)
    assert_one_line_error(proc, 'cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 2 s',
                          out)
    assert time.monotonic() - t0 < 40

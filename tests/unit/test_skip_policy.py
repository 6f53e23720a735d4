"""The skip policy of the suite (tests/skip_policy.py) and :func:`skip_policy.require`.

Each case runs pytest in a subprocess over a small generated test directory whose
conftest imports the suite's hooks, as tests/conftest.py does.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import skip_policy
from skip_policy import require

TESTS = Path(skip_policy.__file__).resolve().parent

CONFTEST = ('from skip_policy import pytest_make_collect_report, '
            'pytest_runtest_makereport  # noqa\n')

TESTS_WITH_SKIPS = '''
import pytest

def test_runs():
    assert True

def test_skips_allowed():
    pytest.skip('allowed: the thing is absent here')

@pytest.mark.skipif(True, reason='marker: not on the list')
def test_skipif_not_allowed():
    pass

def test_skips_not_allowed():
    pytest.skip('not on the list')

@pytest.mark.xfail(reason='known')
def test_expected_failure():
    assert False
'''


def _pytest(tmp_path, files, require_all, allowed='allowed: *\n'):
    """Run pytest on ``files`` (name -> text) in ``tmp_path``; return the CompletedProcess."""
    for name, text in {'conftest.py': CONFTEST, **files}.items():
        (tmp_path / name).write_text(text)
    (tmp_path / 'pytest.ini').write_text('[pytest]\n')
    (tmp_path / 'allowed.txt').write_text(allowed)
    env = dict(os.environ)
    env.pop('VSWT_REQUIRE_ALL', None)
    if require_all:
        env['VSWT_REQUIRE_ALL'] = '1'
    env['VSWT_ALLOWED_SKIPS'] = str(tmp_path / 'allowed.txt')
    env['PYTHONPATH'] = str(TESTS) + os.pathsep + env.get('PYTHONPATH', '')
    return subprocess.run([sys.executable, '-m', 'pytest', '-v', '-p', 'no:cacheprovider',
                           '-p', 'no:xdist', '-p', 'no:randomly', str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def _outcomes(stdout):
    """``{test name: outcome}`` from pytest's verbose lines (``file::test OUTCOME ...``)."""
    words = ('PASSED', 'FAILED', 'SKIPPED', 'XFAIL', 'ERROR')
    found = {}
    for line in stdout.splitlines():
        head, _, rest = line.partition('::')
        parts = rest.split()
        if head.endswith('.py') and len(parts) >= 2 and parts[1] in words:
            found[parts[0]] = parts[1]
    return found


def test_under_require_all_a_skip_not_on_the_list_fails_the_run(tmp_path):
    proc = _pytest(tmp_path, {'test_some.py': TESTS_WITH_SKIPS}, require_all=True)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    got = _outcomes(proc.stdout)
    assert got['test_runs'] == 'PASSED'
    assert got['test_skips_not_allowed'] == 'FAILED'
    assert got['test_skipif_not_allowed'] == 'ERROR'          # skipped in its setup
    assert got['test_expected_failure'] == 'XFAIL'
    assert 'not in ' in proc.stdout and ': not on the list' in proc.stdout
    assert ': marker: not on the list' in proc.stdout


def test_under_require_all_a_skip_on_the_list_passes(tmp_path):
    only_allowed = ('import pytest\n\ndef test_a():\n    pass\n\n'
                    'def test_b():\n    pytest.skip("allowed: the thing is absent here")\n')
    proc = _pytest(tmp_path, {'test_some.py': only_allowed}, require_all=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert _outcomes(proc.stdout) == {'test_a': 'PASSED', 'test_b': 'SKIPPED'}
    # the same skip with the list emptied fails: the list, not the reason, lets it pass
    proc = _pytest(tmp_path, {'test_some.py': only_allowed}, require_all=True,
                   allowed='# nothing allowed\n')
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert _outcomes(proc.stdout)['test_b'] == 'FAILED'


def test_without_require_all_skips_stay_skips(tmp_path):
    proc = _pytest(tmp_path, {'test_some.py': TESTS_WITH_SKIPS}, require_all=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    got = _outcomes(proc.stdout)
    assert [got[n] for n in ('test_skips_allowed', 'test_skipif_not_allowed',
                             'test_skips_not_allowed')] == ['SKIPPED'] * 3


def test_under_require_all_a_module_skipped_at_collection_fails(tmp_path):
    module = ('import pytest\npytest.importorskip("no_such_module_here")\n\n'
              'def test_never():\n    pass\n')
    files = {'test_mod.py': module, 'test_other.py': 'def test_runs():\n    pass\n'}
    proc = _pytest(tmp_path, files, require_all=True)
    assert proc.returncode == 2, proc.stdout + proc.stderr        # a collection error
    assert "could not import 'no_such_module_here'" in proc.stdout, proc.stdout
    proc = _pytest(tmp_path, files, require_all=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_suites_allow_list_is_read_and_matches_whole_reasons(tmp_path):
    patterns = skip_policy.allowed_patterns(skip_policy.ALLOWED_SKIPS)
    assert patterns and not [p for p in patterns if p.startswith('#')]
    assert skip_policy.is_allowed('interpreted (VSWT_JIT=0): nothing is compiled', patterns)
    assert not skip_policy.is_allowed('node/npm not found', patterns)
    assert not skip_policy.is_allowed('x interpreted (VSWT_JIT=0)', ['interpreted (VSWT_JIT=0)*'])
    with pytest.raises(pytest.UsageError, match='cannot read the allow-list'):
        skip_policy.allowed_patterns(tmp_path / 'missing.txt')


def test_require_skips_or_fails_under_require_all(monkeypatch):
    monkeypatch.delenv('VSWT_REQUIRE_ALL', raising=False)
    with pytest.raises(pytest.skip.Exception, match='^needs a thing$'):
        require('needs a thing')
    monkeypatch.setenv('VSWT_REQUIRE_ALL', '1')
    with pytest.raises(pytest.fail.Exception,
                       match=r'^needs a thing \(VSWT_REQUIRE_ALL=1: a missing prerequisite'):
        require('needs a thing')
    monkeypatch.setenv('VSWT_REQUIRE_ALL', '0')
    with pytest.raises(pytest.skip.Exception):
        require('needs a thing')

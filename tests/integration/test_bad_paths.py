"""Every command that writes a directory refuses one it cannot write: one line, exit 2."""

import pytest
from helpers import run_cli

COMMANDS = {
    'run': ['run', '--horizon', '0.1', '--no-progress'],
    'compare': ['compare', '--region', '2', '--uncertainty', 'off', '--variant', 'corrected',
                '--controllers', 'swtc', '--horizon', '0.1', '--no-plots'],
    'table1': ['table1', '--horizon', '0.1'],
}


def _unwritable(tmp_path, kind):
    if kind == 'proc':
        return '/proc/vswt-no-such-dir'          # /proc takes no new directories
    blocker = tmp_path / 'a-file'
    blocker.write_text('not a directory\n')
    return str(blocker / 'run')


@pytest.mark.parametrize('kind', ['proc', 'file-in-the-way'])
@pytest.mark.parametrize('command', sorted(COMMANDS))
def test_unwritable_out_is_one_line_and_exit_2(tmp_path, command, kind):
    out = _unwritable(tmp_path, kind)
    proc = run_cli(COMMANDS[command] + ['--out', out], timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stdout + proc.stderr
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1, proc.stderr
    assert err[0].startswith(f'vswt {command}: cannot write to '), err
    assert out in err[0] and '--out' in err[0], err
    # nothing started: no run directory, no progress lines
    assert 'runs,' not in proc.stdout and '[1/' not in proc.stdout, proc.stdout

"""The leftover check counts only the processes this test session started."""

import os
import subprocess
import time

from helpers import BIN, vswt_processes


def _cmdline(pid: int) -> bytes:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return f.read()
    except OSError:
        return b''


def test_a_vswt_process_started_elsewhere_is_neither_counted_nor_killed():
    name = str(BIN / 'vswt-marking-test')        # looks like one of this venv's programs
    elsewhere = {k: v for k, v in os.environ.items() if k != 'VSWT_TEST_SESSION'}
    other = subprocess.Popen(['bash', '-c', f'exec -a {name} sleep 60'], env=elsewhere)
    mine = subprocess.Popen(['bash', '-c', f'exec -a {name} sleep 60'])
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not all(
                _cmdline(p.pid).startswith(name.encode()) for p in (other, mine)):
            time.sleep(0.05)
        found = vswt_processes()
        assert mine.pid in found, found
        assert other.pid not in found, found
    finally:
        for p in (other, mine):
            p.kill()
            p.wait()

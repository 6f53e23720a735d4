"""The venv holds exactly the locks: requirements.lock and requirements-nodeps.lock.

``tools/setup_workspace.sh`` installs them with every hash checked; this test compares
the installed distributions (``importlib.metadata``) with the locks, names and versions,
the local vswt packages (``src/``) excepted.
"""

import importlib.metadata as md
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LOCKS = ('requirements.lock', 'requirements-nodeps.lock')
#: The requirement files each lock is made from (``make lock``).
SOURCES = {'requirements.lock': ('requirements-build.txt', 'requirements.txt',
                                 'requirements-dev.txt'),
           'requirements-nodeps.lock': ('requirements-nodeps.txt',)}


def _canonical(name: str) -> str:
    return re.sub(r'[-_.]+', '-', name).lower()


def _pins(path: Path) -> dict[str, str]:
    """Return name -> version of every ``name==version`` line of a requirements file."""
    pins = {}
    for line in path.read_text().splitlines():
        m = re.match(r'^([A-Za-z0-9][A-Za-z0-9_.\-]*)==([^\s\\;#]+)', line)
        if m:
            pins[_canonical(m.group(1))] = m.group(2)
    return pins


def _locked() -> dict[str, str]:
    pins: dict[str, str] = {}
    for lock in LOCKS:
        pins.update(_pins(ROOT / lock))
    return pins


def _local_packages() -> set[str]:
    return {_canonical(p.name) for p in (ROOT / 'src').iterdir() if (p / 'package.xml').exists()}


def _installed():
    """Yield the distributions installed in this venv (an installer leaves an INSTALLER file)."""
    prefix = Path(sys.prefix).resolve()
    for dist in md.distributions():
        path = Path(str(dist.locate_file(''))).resolve()
        if prefix in path.parents or path == prefix:
            yield dist


def test_every_lock_entry_is_pinned_with_hashes():
    for lock in LOCKS:
        text = (ROOT / lock).read_text()
        entries = re.split(r'\n(?=[A-Za-z0-9])', text.split('\n', 2)[-1])
        pinned = [e for e in entries if re.match(r'^[A-Za-z0-9][A-Za-z0-9_.\-]*==', e)]
        assert pinned, lock
        for entry in pinned:
            assert '--hash=sha256:' in entry, (lock, entry.splitlines()[0])


def test_locks_hold_every_direct_pin():
    for lock, sources in SOURCES.items():
        pins = _pins(ROOT / lock)
        for source in sources:
            for name, version in _pins(ROOT / source).items():
                assert pins.get(name) == version, (lock, source, name, version, pins.get(name))


def test_the_venv_holds_exactly_the_locks():
    if not (Path(sys.prefix) / 'bin' / 'uv').exists():
        pytest.skip('not the workspace venv (tools/setup_workspace.sh installs uv into it)')
    locked = _locked()
    local = _local_packages()
    installed = {}
    for dist in _installed():
        if dist.read_text('INSTALLER') is None:
            continue         # a package's own egg-info shipped inside a locked ROS wheel
        name = _canonical(dist.metadata['Name'])
        if name not in local:
            installed[name] = dist.version
    missing = {n: v for n, v in locked.items() if n not in installed}
    extra = {n: v for n, v in installed.items() if n not in locked}
    other = {n: (locked[n], v) for n, v in installed.items() if n in locked and locked[n] != v}
    assert not missing and not extra and not other, \
        f'not installed: {missing}; not locked: {extra}; other versions: {other}'


def test_unrecorded_metadata_belongs_to_a_locked_wheel():
    """Every distribution without an INSTALLER is a file of an installed wheel, or local."""
    owned = {}                   # (directory, top-level entry) -> the wheel that holds it
    for dist in _installed():
        if dist.read_text('INSTALLER') is None:
            continue
        base, name = Path(str(dist.locate_file(''))), dist.metadata['Name']
        for line in (dist.read_text('RECORD') or '').splitlines():
            top = line.split(',', 1)[0].split('/', 1)[0]
            if top and top != '..':
                owned.setdefault((base, top), name)
    local = _local_packages()
    for dist in _installed():
        if dist.read_text('INSTALLER') is not None or \
                _canonical(dist.metadata['Name']) in local:
            continue
        path = Path(str(dist._path))   # noqa: SLF001 (its metadata directory)
        assert (path.parent, path.name) in owned, \
            f'{dist.metadata["Name"]} {dist.version} ({path}) is in no locked wheel'

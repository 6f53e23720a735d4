"""No vswt module uses another vswt module's private (``_name``) names.

A name with a leading underscore is its module's own: another module that needs it needs
a public name (the bring-up's split into graph, supervisor and summary modules made every
shared helper public). Checked on the source, without importing it: ``from M import _x``,
and ``m._x`` where ``m`` is a vswt module imported by the file.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FILES = sorted([*ROOT.glob('src/*/*/**/*.py'), *ROOT.glob('bench/*.py'),
                *ROOT.glob('tools/*.py')])


def _private(name: str) -> bool:
    return name.startswith('_') and not (name.startswith('__') and name.endswith('__'))


def _is_vswt(module: str | None, level: int) -> bool:
    return level > 0 or (module or '').split('.')[0].startswith('vswt')


def violations(source: str) -> list[str]:
    """Return ``line: what`` of every use of another vswt module's private name."""
    tree = ast.parse(source)
    modules: set[str] = set()         # local names bound to vswt modules
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _is_vswt(alias.name, 0):
                    modules.add(alias.asname or alias.name.split('.')[0])
        elif isinstance(node, ast.ImportFrom) and _is_vswt(node.module, node.level):
            for alias in node.names:
                if _private(alias.name):
                    found.append(f'{node.lineno}: from {"." * node.level}{node.module or ""} '
                                 f'import {alias.name}')
                else:
                    modules.add(alias.asname or alias.name)   # may be a module
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) \
                and isinstance(node.value, ast.Name) and node.value.id in modules:
            found.append(f'{node.lineno}: {node.value.id}.{node.attr}')
    return sorted(found, key=lambda line: int(line.split(':')[0]))


@pytest.mark.parametrize('path', FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_uses_another_modules_private_names(path):
    found = violations(path.read_text(encoding='utf-8'))
    assert not found, f'{path.relative_to(ROOT)} uses private names of other modules: ' \
                      f'{"; ".join(found)}; give them a public name'


def test_the_check_finds_both_forms():
    src = ('from .launch import _program\nfrom . import launch\nimport vswt_bag as b\n'
           'launch._stop({})\nb._x\nimport os\nos._exit\n')
    assert violations(src) == ['1: from .launch import _program', '4: launch._stop',
                               '5: b._x']

"""Two rules of the source tree, checked on its syntax trees.

* Library code does not import the command line: no ``from .commands`` /
  ``vswt_bringup.commands`` import outside ``commands/`` and ``cli.py``.
* No module writes another module's global: no assignment to an attribute of an
  imported module, nor to an item of a name imported from another module.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(p for p in (ROOT / 'src').glob('*/*/**/*.py') if 'build' not in p.parts)


def _imports_commands(tree: ast.Module, package: str) -> list[int]:
    """Line numbers of the imports of ``<package>.commands`` in ``tree``."""
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ''
            if node.level and (module == 'commands' or module.startswith('commands.')):
                lines.append(node.lineno)
            elif node.level and not module and any(a.name == 'commands' for a in node.names):
                lines.append(node.lineno)
            elif module == f'{package}.commands' or module.startswith(f'{package}.commands.'):
                lines.append(node.lineno)
            elif module == package and any(a.name == 'commands' for a in node.names):
                lines.append(node.lineno)
        elif isinstance(node, ast.Import) and any(
                a.name == f'{package}.commands' or a.name.startswith(f'{package}.commands.')
                for a in node.names):
            lines.append(node.lineno)
    return lines


def _imported_names(tree: ast.Module) -> tuple[set, set]:
    """``(modules, names)`` bound by the imports of ``tree``: modules and other names."""
    modules, names = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                modules.add(a.asname or a.name.partition('.')[0])
        elif isinstance(node, ast.ImportFrom):
            for a in node.names:
                names.add(a.asname or a.name)
    return modules, names


def _foreign_writes(tree: ast.Module) -> list[tuple[int, str]]:
    """``(line, target)`` of every assignment to another module's global in ``tree``."""
    modules, names = _imported_names(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign, ast.Delete)):
            targets = node.targets if isinstance(node, (ast.Assign, ast.Delete)) \
                else [node.target]
            for t in targets:
                for part in ast.walk(t):
                    if isinstance(part, ast.Attribute) and isinstance(part.value, ast.Name) \
                            and part.value.id in modules | names and \
                            isinstance(part.ctx, (ast.Store, ast.Del)):
                        found.append((node.lineno, ast.unparse(part)))
                    elif isinstance(part, ast.Subscript) and isinstance(part.value, ast.Name) \
                            and part.value.id in names and \
                            isinstance(part.ctx, (ast.Store, ast.Del)):
                        found.append((node.lineno, ast.unparse(part)))
    return found


def test_the_tree_is_found():
    assert any(p.name == 'campaign.py' and p.parent.name == 'vswt_bringup' for p in SOURCES)
    assert len(SOURCES) > 50


def test_no_library_module_imports_the_command_line():
    bad = []
    for path in SOURCES:
        package = path.relative_to(ROOT / 'src').parts[1]
        rel = path.relative_to(ROOT / 'src' / path.relative_to(ROOT / 'src').parts[0])
        if rel.parts[1:2] == ('commands',) or rel.parts[1:] == ('cli.py',):
            continue
        tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
        bad += [f'{path.relative_to(ROOT)}:{n}' for n in _imports_commands(tree, package)]
    assert not bad, 'library modules import a command module: ' + ', '.join(bad)


def test_no_module_writes_another_modules_global():
    bad = []
    for path in SOURCES:
        tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
        bad += [f'{path.relative_to(ROOT)}:{n}: {t}' for n, t in _foreign_writes(tree)]
    assert not bad, 'writes to an imported module\'s global: ' + ', '.join(bad)


def test_the_checks_find_what_they_look_for():
    tree = ast.parse('from .commands.campaign import select\n'
                     'from vswt_bringup import commands\n'
                     'import vswt_bringup.commands.compare\n'
                     'from . import commands as c\n')
    assert _imports_commands(tree, 'vswt_bringup') == [1, 2, 3, 4]
    assert _imports_commands(ast.parse('from .campaign import select\n'), 'vswt_bringup') == []
    tree = ast.parse('import os\nfrom vswt_analysis import table2\n'
                     'from vswt_analysis.table2 import REGION_CONTROLLERS\n'
                     'os.environ = {}\ntable2.REGION_CONTROLLERS = {}\n'
                     'REGION_CONTROLLERS[2] = ()\nmine = {}\nmine[1] = 2\n'
                     'os.environ["A"] = "1"\n')
    assert [n for n, _ in _foreign_writes(tree)] == [4, 5, 6]

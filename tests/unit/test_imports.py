"""The module import graph of the vswt_* packages: no cycles, and analysis without ROS.

The graph is built with :mod:`ast` from the installed sources: an edge ``a -> b`` for every
``import b`` / ``from b import x`` / ``from . import x`` in module ``a`` (at any depth: an
import inside a function is a dependency too), ``b`` reduced to the vswt module it names
(``from pkg import name`` counts as ``pkg.name`` when that is a module, else ``pkg``).
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import subprocess
import sys
from pathlib import Path

PACKAGES = ('vswt_bag', 'vswt_analysis', 'vswt_bringup', 'vswt_common', 'vswt_controller',
            'vswt_observers', 'vswt_plant', 'vswt_wind')


def _package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    assert spec is not None and spec.submodule_search_locations, f'{name} is not installed'
    return Path(list(spec.submodule_search_locations)[0])


@functools.lru_cache(maxsize=1)
def _trees() -> dict[str, ast.Module]:
    """Return module name -> its parsed source (each file parsed once per session)."""
    return {m: ast.parse(p.read_text(encoding='utf-8'), filename=str(p))
            for m, p in _modules().items()}


@functools.lru_cache(maxsize=1)
def _modules() -> dict[str, Path]:
    """Dotted module name -> source file of every module of every vswt package."""
    out = {}
    for pkg in PACKAGES:
        root = _package_dir(pkg)
        for path in root.rglob('*.py'):
            rel = path.relative_to(root.parent).with_suffix('')
            parts = list(rel.parts)
            if parts[-1] == '__init__':
                parts = parts[:-1]
            out['.'.join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """Absolute name of a (possibly relative) import in ``module``."""
    if level == 0:
        return target or ''
    base = module.split('.')
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (level - 1)] if level > 1 else base
    return '.'.join(base + ([target] if target else []))


@functools.lru_cache(maxsize=1)
def import_graph() -> dict[str, set[str]]:
    """Return module -> the vswt modules it imports (see the module docstring); cached."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}

    def owner(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition('.')[0]
        return name or None

    for module, path in modules.items():
        is_package = path.name == '__init__.py'
        for node in ast.walk(_trees()[module]):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node.level, node.module)
                targets = [f'{base}.{a.name}' if f'{base}.{a.name}' in modules else base
                           for a in node.names]
            for t in targets:
                dep = owner(t)
                if dep is not None and dep != module:
                    graph[module].add(dep)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """Return one cycle ``[a, b, ..., a]`` of ``graph``, or None (iterative DFS)."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = dict.fromkeys(graph, WHITE)
    for start in sorted(graph):
        if colour[start] != WHITE:
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        colour[start] = GREY
        while stack:
            node, children = stack[-1]
            for child in children:
                if colour.get(child, BLACK) == GREY:
                    return path[path.index(child):] + [child]
                if colour.get(child) == WHITE:
                    colour[child] = GREY
                    stack.append((child, iter(sorted(graph[child]))))
                    path.append(child)
                    break
            else:
                colour[node] = BLACK
                stack.pop()
                path.pop()
    return None


def test_every_vswt_import_names_an_existing_module():
    """A moved module leaves no import behind (also those inside functions, run late)."""
    modules = _modules()
    missing = []
    for module, path in modules.items():
        is_package = path.name == '__init__.py'
        for node in ast.walk(_trees()[module]):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [_resolve(module, is_package, node.level, node.module)]
            else:
                continue
            missing += [f'{module}:{node.lineno} imports {n}' for n in names
                        if n.split('.')[0] in PACKAGES and n not in modules]
    assert not missing, '; '.join(missing)


def test_the_cycle_finder_finds_and_names_a_cycle():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b'}, 'b': set(), 'c': {'a', 'b'}}) is None


def test_the_graph_sees_relative_and_function_level_imports():
    graph = import_graph()
    assert 'vswt_bringup.compare' in graph['vswt_bringup.compare_set']     # from .compare
    assert 'vswt_analysis.series' in graph['vswt_analysis.metrics']
    assert 'vswt_bag' in graph['vswt_analysis.series']


def test_no_import_cycle_in_any_vswt_package():
    cycle = find_cycle(import_graph())
    assert cycle is None, 'import cycle: ' + ' -> '.join(cycle or [])


def test_no_package_cycle():
    """Packages depend one way too (vswt_bag <- vswt_analysis <- vswt_bringup, ...)."""
    packages: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for module, deps in import_graph().items():
        for dep in deps:
            a, b = module.split('.')[0], dep.split('.')[0]
            if a != b:
                packages[a].add(b)
    cycle = find_cycle(packages)
    assert cycle is None, 'package cycle: ' + ' -> '.join(cycle or [])


def test_the_ros_free_packages_do_not_import_rclpy():
    """No rclpy after ``import vswt_analysis.report``, nor after every module of both.

    In a fresh interpreter: vswt_bag and vswt_analysis read bags where ROS is not installed.
    """
    names = sorted(m for m in _modules() if m.split('.')[0] in ('vswt_bag', 'vswt_analysis'))
    assert {'vswt_analysis.report', 'vswt_analysis.table2', 'vswt_bag.writer'} <= set(names)
    code = ('import importlib, sys\n'
            "importlib.import_module('vswt_analysis.report')\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))\n"
            f'for name in {names!r}:\n'
            '    importlib.import_module(name)\n'
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))\n")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split('\n')[:2] == ['[]', '[]'], f'rclpy imported: {proc.stdout}'


def test_every_test_module_has_a_basename_of_its_own():
    """No two modules under tests/ share a basename.

    pytest imports test modules by basename (there are no packages under tests/): two files
    of one name in tests/unit and tests/integration stop the whole suite at collection.
    """
    tests = Path(__file__).resolve().parents[1]
    seen: dict[str, list[str]] = {}
    for path in sorted(tests.rglob('*.py')):
        seen.setdefault(path.name, []).append(str(path.relative_to(tests)))
    twice = {name: paths for name, paths in seen.items()
             if len(paths) > 1 and name not in ('__init__.py', 'conftest.py')}
    assert not twice, f'test modules sharing a basename (rename one): {twice}'

"""A user's controller in a campaign file: the optional keys of its ``{name, cmd}`` entry.

A user's controller entry is ``{name: NAME, cmd: "COMMAND"}`` with, optionally:

- ``node``: its node's name, the section of the run's parameter files that is passed to it
  (``vswt.controller_node``; checked against what the node declares once it is up);
- ``observers``: the observers it needs, ``[smo]``, ``[smo, nfdo]`` (``vswt.observers``);
- ``variants``: its own parameter file(s) per variant of the paper's laws, e.g.
  ``{corrected: mine_corrected.yaml}``; the campaign's variant must be among them.

All three are part of the case's id (docs/campaigns.md).
"""

from __future__ import annotations

import os

from vswt_analysis.table2 import VARIANTS  # the variants of the paper's laws
from vswt_common.config import ConfigError

#: The keys of a user's controller entry: its name, command, node name (its section of the
#: parameter files), the observers it needs and its files per variant of the paper's laws.
USER_ENTRY_KEYS = ('name', 'cmd', 'node', 'observers', 'variants')


def user_options(path: str, name: str, entry: dict) -> dict:
    """Check the ``node``, ``observers`` and ``variants`` of a user's controller entry.

    Returns ``{'node': str | None, 'observers': [names], 'variants': {variant: [paths]}}``;
    a bad value raises a one-line :class:`ConfigError`.
    """
    from vswt_common import schemas
    where = f'{path}: controller {name}'
    node = entry.get('node')
    if node is not None and not (isinstance(node, str) and node.isidentifier()):
        raise ConfigError(f'{where}: node {node!r} is not a ROS node name; give the name '
                          f'your node has (e.g. node: swtc_example)')
    observers = entry.get('observers') or []
    if not isinstance(observers, list) or any(o not in schemas.OBSERVERS for o in observers):
        raise ConfigError(f'{where}: observers {observers!r}: give a list of '
                          f'{", ".join(schemas.OBSERVERS)}')
    variants = entry.get('variants') or {}
    if not isinstance(variants, dict):
        raise ConfigError(f'{where}: variants must map a variant to its parameter file(s), '
                          f'e.g. {{corrected: mine_corrected.yaml}}')
    files: dict[str, list[str]] = {}
    for variant, given in variants.items():
        if variant not in VARIANTS:
            raise ConfigError(f'{where}: unknown variant {variant!r} in variants; choose '
                              f'from {", ".join(VARIANTS)}')
        listed = given if isinstance(given, list) else [given]
        for f in listed:
            if not isinstance(f, str) or not os.path.isfile(f):
                raise ConfigError(f'{where}: variants.{variant}: {f!r} is not a file (a path '
                                  f'relative to where vswt runs)')
        files[variant] = [os.path.abspath(f) for f in listed]
    return {'node': node, 'observers': list(dict.fromkeys(observers)), 'variants': files}


def check_variant(path: str, user: dict, variant: str) -> None:
    """Refuse a user's controller whose ``variants`` lack the campaign's ``variant``."""
    for name, opts in user.items():
        if opts['variants'] and variant not in opts['variants']:
            raise ConfigError(f"{path}: controller {name}: variants has no file of the "
                              f"campaign's variant {variant}; add variants: {{{variant}: "
                              f"FILE}}")


def user_overrides(overrides: dict, opts: dict) -> dict:
    """Return the campaign's ``overrides`` with a user controller's node and observers."""
    vswt: dict = {}
    if opts.get('node'):
        vswt['controller_node'] = opts['node']
    if opts.get('observers'):
        given = list(overrides.get('vswt', {}).get('observers', []))
        vswt['observers'] = list(dict.fromkeys(given + opts['observers']))
    if not vswt:
        return overrides
    return {**overrides, 'vswt': {**overrides.get('vswt', {}), **vswt}}

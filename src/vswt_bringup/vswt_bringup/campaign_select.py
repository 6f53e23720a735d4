"""The command line's selection of a campaign's cases: ``--seeds`` and ``--wind-measurement``.

Used by ``vswt campaign``, ``vswt compare --set`` and ``vswt tune``; the rules of a
campaign file's ``seeds:`` and ``wind_measurements:`` are these too.
"""

from __future__ import annotations

from vswt_common.config import ConfigError, key_text


def select(campaign, seeds=None, modes=None):
    """Return ``campaign`` with the command line's seeds and winds instead of its file's.

    ``seeds`` (``--seeds``) and ``modes`` (``--wind-measurement``) apply where given.

    A case's id does not depend on the selection, so the results of a selection count for
    the whole campaign in the same directory (``--resume``).
    """
    if modes is not None:
        campaign.data['wind_measurements'] = modes
    if seeds is not None:
        campaign.data.update(seeds=list(seeds), seeds_per_speed=None)
    return campaign


def wind_measurement_arg(values) -> list[str] | None:
    """``--wind-measurement A [B ...]`` (each may be comma-separated) as a checked list."""
    if values is None:
        return None
    if isinstance(values, str):
        values = [values]
    items = [v.strip() for text in values for v in str(text).split(',') if v.strip()]
    try:
        return wind_measurement_list(items)
    except ConfigError as exc:
        raise ConfigError(f'--wind-measurement {" ".join(map(str, values))}: {exc}') from None


def check_seeds(seeds) -> None:
    """Check ``--seeds`` (None: not given); raise a one-line :class:`ConfigError`.

    The rule is the campaign file's (:func:`seed_list_problem`).
    """
    problem = None if seeds is None else seed_list_problem(list(seeds))
    if problem:
        raise ConfigError(f'--seeds {" ".join(map(str, seeds))}: {problem}')


def wind_measurement_list(values) -> list[str] | None:
    """``values`` (a list, or None: the scenario's) as control-side wind names, checked.

    YAML reads an unquoted ``true`` as a boolean: it is the mode ``true``.

    Raises
    ------
    ConfigError
        For an empty list or an unknown name (the message names the choices).
    """
    from vswt_common.schemas import WIND_MEASUREMENTS
    if values is None:
        return None
    if not isinstance(values, list) or not values:
        raise ConfigError(f'give a non-empty list of {", ".join(WIND_MEASUREMENTS)}, '
                          f'got {values!r}')
    names = ['true' if v is True else str(v) for v in values]
    bad = [key_text(n) for n in names if n not in WIND_MEASUREMENTS]
    if bad:
        raise ConfigError(f'unknown {", ".join(bad)}; choose from {", ".join(WIND_MEASUREMENTS)}')
    return list(dict.fromkeys(names))


def seed_list_problem(seeds) -> str | None:
    """Return what is wrong with a list of turbulence seeds, or None if nothing is.

    The one rule of a campaign file's ``seeds:`` and of ``--seeds``: a non-empty list of
    distinct integers >= 0.
    """
    if not isinstance(seeds, (list, tuple)) or not seeds or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in seeds):
        return 'seeds must be a non-empty list of integers >= 0'
    if len(set(seeds)) != len(seeds):
        return 'seeds must differ from each other'
    return None

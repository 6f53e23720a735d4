"""The command line's selection of a campaign's cases: ``--seeds`` and ``--wind-measurement``.

Used by ``vswt campaign``, ``vswt compare --set`` and ``vswt tune``; the rules are the
campaign file's (:mod:`vswt_bringup.campaign_file`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vswt_common.config import ConfigError

if TYPE_CHECKING:
    from .campaign_file import Campaign


def select(campaign: Campaign, seeds=None, modes=None) -> Campaign:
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
        from .campaign_file import wind_measurement_list
        return wind_measurement_list(items)
    except ConfigError as exc:
        raise ConfigError(f'--wind-measurement {" ".join(map(str, values))}: {exc}') from None


def check_seeds(seeds) -> None:
    """Check ``--seeds`` (None: not given); raise a one-line :class:`ConfigError`.

    The rule is the campaign file's (:func:`seed_list_problem`).
    """
    from .campaign_file import seed_list_problem
    problem = None if seeds is None else seed_list_problem(list(seeds))
    if problem:
        raise ConfigError(f'--seeds {" ".join(map(str, seeds))}: {problem}')

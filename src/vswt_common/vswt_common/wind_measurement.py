"""What wind the control side gets, and where its sensor parameters live.

A scenario's ``wind_measurement`` says which wind the controllers and observers are fed on
``/wind`` (docs/wind_measurement.md):

* ``true``: the free hub wind that drives the plant (``/truth/wind``), the paper's
  idealisation;
* ``anemometer``: a nacelle anemometer behind the rotor (:mod:`vswt_plant.anemometer`);
* ``estimator``: a rotor-effective wind-speed estimator on the control side
  (:mod:`vswt_observers.wind_estimator`).

The parameters of the anemometer and the estimator are in one file,
``config/wind_measurement.yaml``, a ROS 2 parameter file with one section per node::

    anemometer:
      ros__parameters:
        anemometer:
          distance_constant: 3.0
          ...
    wind_estimator:
      ros__parameters:
        wind_estimator:
          ...

This module finds and reads that file (ROS-free); the models check the values.
"""

import os
from pathlib import Path

from .schemas_wind_measurement import WIND_MEASUREMENTS

__all__ = ['WIND_MEASUREMENTS', 'default_wind_measurement_file', 'load_section']

_FILE = 'wind_measurement.yaml'


def default_wind_measurement_file():
    """Return the path of ``config/wind_measurement.yaml``.

    Looks in the source tree this module belongs to, then under
    ``share/vswt_common/config`` of every prefix of ``$AMENT_PREFIX_PATH``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If no location holds the file; the message lists the places searched.

    """
    candidates = [Path(__file__).resolve().parents[3] / 'config' / _FILE]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / 'vswt_common' / 'config' / _FILE)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f'{_FILE} not found; searched: ' + ', '.join(str(c) for c in candidates)
        + ' (set AMENT_PREFIX_PATH to the install prefix or pass a path)')


def load_section(node, path=None):
    """Return the parameter mapping ``node -> ros__parameters -> node`` of the file.

    Parameters
    ----------
    node : str
        ``'anemometer'`` or ``'wind_estimator'``.
    path : str or os.PathLike, optional
        The parameter file; :func:`default_wind_measurement_file` if omitted.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If the file cannot be read, is not YAML or lacks the section; the message names
        the file and the missing key.

    """
    import yaml

    path = Path(default_wind_measurement_file() if path is None else path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise ValueError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    except yaml.YAMLError as exc:
        raise ValueError(f'{path}: not a valid YAML file: {exc}') from exc
    entry = document
    trail: list[str] = []
    for key in (node, 'ros__parameters', node):
        if not isinstance(entry, dict) or key not in entry:
            where = ' -> '.join(trail) or 'the top level'
            raise ValueError(f'{path}: no {key!r} under {where}; expected '
                             f'{node} -> ros__parameters -> {node}')
        entry = entry[key]
        trail.append(key)
    if not isinstance(entry, dict):
        raise ValueError(f'{path}: {" -> ".join(trail)} must be a mapping')
    return dict(entry)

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

This module finds and reads that file (ROS-free), checking the values against the models'
settings dataclasses as the launcher does.
"""

from pathlib import Path

from .schemas_wind_measurement import WIND_MEASUREMENTS

__all__ = ['WIND_MEASUREMENTS', 'default_wind_measurement_file', 'load_settings']

_FILE = 'wind_measurement.yaml'


def default_wind_measurement_file():
    """Return the path of ``config/wind_measurement.yaml`` (:func:`~.config.find_config`).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ConfigNotFound
        If no place of :func:`~.config.config_dirs` holds the file (also a
        ``FileNotFoundError``).

    """
    from .config import find_config
    return Path(find_config(_FILE))


def load_settings(cls, node, path=None, overrides=None):
    """Return the settings dataclass ``cls`` of ``node`` read from the file, checked.

    The values are checked as the launcher checks a run's files (:class:`~.config.Param`
    of :func:`~.parameters.schema_of`), so a bad value gives the same one line.

    Parameters
    ----------
    cls : type
        The node's settings dataclass (``PARAM_PREFIX`` ``'<node>.'``), e.g.
        :class:`vswt_plant.anemometer.AnemometerParameters`.
    node : str
        ``'anemometer'`` or ``'wind_estimator'``: the file's section.
    path : str or os.PathLike, optional
        The parameter file; :func:`default_wind_measurement_file` if omitted.
    overrides : mapping, optional
        Values that replace the file's, by field name.

    Returns
    -------
    cls

    Raises
    ------
    ConfigError
        The file cannot be read, or a value is missing, unknown or out of range; the
        message names the file, the key and the allowed range.

    """
    from .config import ParamsFile, load_params_file, validate_node_parameters
    from .parameters import from_parameters, schema_of

    files = [load_params_file(default_wind_measurement_file() if path is None else path)]
    if overrides:
        prefix = getattr(cls, 'PARAM_PREFIX', '')
        files.append(ParamsFile('overrides', {node: {prefix + str(k): v
                                                     for k, v in overrides.items()}}))
    values = validate_node_parameters(node, files, schema_of(cls))
    return from_parameters(cls, values)

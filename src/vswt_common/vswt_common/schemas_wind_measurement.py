"""The anemometer and wind-estimator nodes: which runs have them, where their parameters are.

Which of them a run has follows from the scenario's ``wind_measurement`` (``vswt`` section):
``anemometer`` adds the ``anemometer`` node (plant side, reads ``/truth/plant_state``),
``estimator`` the ``wind_estimator`` node (control side). Their parameters are the fields of
their models' settings dataclasses (:mod:`vswt_common.parameters`), named here as
``module:Class`` like the laws' in :mod:`.schemas`, under the prefix ``<node>.``
(``anemometer.distance_constant``). Every parameter is required (default ``None``): its
value lives once, in config/wind_measurement.yaml, which the launcher passes to every node
before the scenario, so a scenario may override any of them (docs/wind_measurement.md).
"""

from .nodes import settings_of

#: The values of the scenario's ``wind_measurement`` (as :mod:`.wind_measurement`).
WIND_MEASUREMENTS = ('true', 'anemometer', 'estimator')

#: ``wind_measurement`` -> the node that publishes the control side's ``/wind``.
WIND_MEASUREMENT_NODES = {'true': 'wind', 'anemometer': 'anemometer',
                          'estimator': 'wind_estimator'}

#: Wind-measurement node -> ``module:Class`` of the settings dataclass its parameters are
#: generated from (``PARAM_PREFIX`` = ``'<node>.'``).
WIND_MEASUREMENT_PARAMETERS = settings_of('measurement')

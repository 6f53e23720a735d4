"""Declared parameters of the anemometer and wind-estimator nodes (see :mod:`.schemas`).

Which of them a run has follows from the scenario's ``wind_measurement`` (``vswt`` section):
``anemometer`` adds the ``anemometer`` node (plant side, reads ``/truth/plant_state``),
``estimator`` the ``wind_estimator`` node (control side). Every parameter is required
(default ``None``): its value lives once, in config/wind_measurement.yaml, which the
launcher passes to every node before the scenario, so a scenario may override any of them
(docs/wind_measurement.md).
"""

from .config import Param

#: The values of the scenario's ``wind_measurement`` (as :mod:`.wind_measurement`).
WIND_MEASUREMENTS = ('true', 'anemometer', 'estimator')

#: ``wind_measurement`` -> the node that publishes the control side's ``/wind``.
WIND_MEASUREMENT_NODES = {'true': 'wind', 'anemometer': 'anemometer',
                          'estimator': 'wind_estimator'}

ANEMOMETER = [
    Param('anemometer.distance_downstream', 'float', None, 'x, distance of the cups behind '
          'the rotor plane (wake deficit k(x) a v, k = 1 + x / sqrt(R^2 + x^2))', 'm',
          minimum=0.0),
    Param('anemometer.induction_from', 'str', None, 'rotor coefficient that sets the axial '
          'induction a: eq. (3) C_P = 4a(1-a)^2, or eq. (6) C_t = 4a(1-a)',
          choices=('power_coefficient', 'thrust_coefficient')),
    Param('anemometer.distance_constant', 'float', None, 'cup distance constant l_0: lag '
          'time constant tau = l_0 / v', 'm', minimum=0.0, exclusive_minimum=True),
    Param('anemometer.min_speed', 'float', None, 'speed below which tau stays '
          'l_0 / min_speed', 'm/s', minimum=0.0, exclusive_minimum=True),
    Param('anemometer.noise_std', 'float', None, 'standard deviation of the Gaussian '
          'reading error', 'm/s', minimum=0.0),
    Param('anemometer.sample_rate', 'float', None, 'readings per second, held in between '
          '(1 / sample_rate a whole number of control periods)', 'Hz', minimum=0.0,
          exclusive_minimum=True),
    Param('anemometer.seed', 'int', None, 'seed of numpy.random.default_rng for the reading '
          'error', minimum=0),
]

WIND_ESTIMATOR = [
    Param('wind_estimator.turbulence_length_scale_radii', 'float', None, 'L / R of the '
          'turbulence model (ROSCO: 6)', minimum=0.0, exclusive_minimum=True),
    Param('wind_estimator.turbulence_intensity', 'float', None, 'Ti of the turbulence model '
          '(ROSCO: 0.18)', minimum=0.0, exclusive_minimum=True),
    Param('wind_estimator.rotor_speed_process_noise', 'float', None, 'Q11 of the EKF',
          '(rad/s)^2/s', minimum=0.0),
    Param('wind_estimator.mean_wind_process_noise', 'float', None, 'Q33 of the EKF',
          '(m/s)^2/s', minimum=0.0),
    Param('wind_estimator.measurement_noise', 'float', None, 'R_m, variance of the '
          'rotor-speed measurement', '(rad/s)^2', minimum=0.0, exclusive_minimum=True),
    Param('wind_estimator.initial_variances', 'float_list', None, 'diagonal of P(0) '
          '(omega_r, v_t, v_m)', minimum=0.0, length=3),
    Param('wind_estimator.initial_wind_speed', 'float', None, 'v_m(0) of the EKF', 'm/s',
          minimum=0.0, exclusive_minimum=True),
    Param('wind_estimator.min_wind_speed', 'float', None, 'floor of the wind the model is '
          'evaluated at', 'm/s', minimum=0.0, exclusive_minimum=True),
    Param('wind_estimator.actuator_model', 'bool', None, 'run the actuator models of eqs '
          '(15), (17) on the commands (true) or take the commands as measured'),
]

WIND_MEASUREMENT_SCHEMAS = {'anemometer': ANEMOMETER, 'wind_estimator': WIND_ESTIMATOR}

"""The per-step work of the plant-side nodes, without ROS: the plant and the anemometer.

A node of the graph (:mod:`.plant_node`, :mod:`.anemometer_node`) and the ROS-free engine
(:mod:`vswt_bringup.engine`) both step these objects, on the same float64 values a message
carries, so the two give the same numbers bit for bit. Each is built from a node's
validated parameters (:class:`vswt_common.lockstep.NodeSetup`).
"""

from __future__ import annotations

import math

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.parameters import from_parameters
from vswt_common.simtime import period_to_ns

from .anemometer import AnemometerParameters, NacelleAnemometer
from .friction import FrictionParameters
from .integrate import PlantSimulator
from .model import (
    TurbineModel,
    Uncertainty,
    plant_outputs,
    saturate_scalar,
    uncertainty_term_into,
)

#: Fields of ``/truth/plant_state`` in :meth:`PlantStep.measure`'s ``truth`` tuple, in the
#: message's order (vswt_interfaces/PlantState).
TRUTH_FIELDS = ('rotor_speed', 'generator_speed', 'shaft_twist', 'tower_displacement',
                'tower_velocity', 'pitch_deg', 'pitch_rate_deg', 'generator_torque',
                'wind_speed', 'relative_wind_speed', 'tip_speed_ratio', 'power_coefficient',
                'aerodynamic_torque', 'aerodynamic_power', 'thrust_force',
                'electrical_power', 'rotor_friction_torque', 'generator_friction_torque',
                'disturbance', 'pitch_ref_deg', 'generator_torque_ref', 'command_saturated')


def uncertainty_from_setup(setup) -> Uncertainty | None:
    """Friction (19) and d(t) from the node parameters, or None when uncertainty is off."""
    v = setup.values
    if not v['uncertainty']:
        return None
    friction = FrictionParameters(coulomb=v['friction.coulomb'], stiction=v['friction.stiction'],
                                  viscous=v['friction.viscous'],
                                  stiction_velocity=v['friction.stiction_velocity'])
    return Uncertainty(friction=friction, disturbance_amplitude=v['disturbance.amplitude'],
                       disturbance_frequency=v['disturbance.frequency'],
                       disturbance_gains=tuple(np.asarray(v['disturbance.gains'], dtype=float)))


class PlantStep:
    """The plant of eq. (22) in two halves per step: measure, then apply the command.

    Step ``k`` (stamp ``t_k``): :meth:`measure` with the true wind of ``t_k`` gives the
    measurement y = x1 and the ground truth of ``t_k``; :meth:`apply` with the command of
    ``t_k`` checks it, holds it and the wind over the period (zero-order hold) and
    integrates x(t_k) -> x(t_k + T) with fixed-step RK4. A fault (a command that is not
    finite or outside the limits with ``command_limits: fault``, a state that is not
    finite, an overspeed, a stall) is returned as the one-line reason.

    Parameters
    ----------
    setup : NodeSetup
        The plant node's validated parameters.
    """

    def __init__(self, setup):
        self.params = params = setup.values
        self.turbine = setup.turbine
        self.model = TurbineModel(self.turbine)
        self.uncertainty = uncertainty_from_setup(setup)
        self.sim = PlantSimulator(self.model, np.asarray(params['initial_state'], float),
                                  uncertainty=self.uncertainty, substeps=params['substeps'])
        self.period_ns = period_to_ns(params['control_period'])
        self.period_s = self.period_ns * 1e-9
        self.wind_speed = float('nan')
        self.applied = np.zeros(2)   # command held over the period that ends at this stamp
        self.saturated = False
        self._no_disturbance = [0.0] * 8
        self._output_constants = self.model.kernel_constants(self.uncertainty)
        self._output_values = np.empty(9)
        self._disturbance = np.empty(8)
        self.max_speed = float(params['max_rotor_speed'])
        self.min_speed = float(params['min_rotor_speed'])
        if not self.min_speed < self.max_speed:
            raise ConfigError(f'plant: min_rotor_speed {self.min_speed:g} must be below '
                              f'max_rotor_speed {self.max_speed:g} [rad/s]')
        self.limits_fault = params['command_limits'] == 'fault'

    @property
    def output_constants(self) -> np.ndarray:
        """Constants :meth:`measure` gives ``plant_outputs`` and ``uncertainty_term_into``."""
        return self._output_constants

    def measure(self, stamp_ns: int, wind_speed: float) -> tuple[float, tuple]:
        """Return ``(rotor_speed, truth)`` of step ``stamp_ns`` with the true wind given.

        ``truth`` holds the values of ``/truth/plant_state`` in :data:`TRUTH_FIELDS` order.
        """
        self.wind_speed = wind_speed = float(wind_speed)
        state = self.sim.state
        x = state.tolist()
        out = self._outputs(state, wind_speed)
        if self.uncertainty is None:
            disturbance = self._no_disturbance
        else:                   # T_Fd(x, t) of eq. (26), as TurbineModel.uncertainty_term
            uncertainty_term_into(state, stamp_ns * 1e-9, self._output_constants,
                                  self._disturbance)
            disturbance = self._disturbance.tolist()
        truth = (*x, wind_speed, *out, disturbance, float(self.applied[0]),
                 float(self.applied[1]), self.saturated)
        return x[0], truth

    def apply(self, stamp_ns: int, pitch_ref_deg: float, generator_torque_ref: float,
              controller: str) -> str | None:
        """Integrate over the period from ``stamp_ns`` with this command; a fault's reason.

        Returns None when the step was sound.
        """
        p0, p1 = float(pitch_ref_deg), float(generator_torque_ref)
        if not (math.isfinite(p0) and math.isfinite(p1)):
            return self.command_fault(stamp_ns, p0, p1, controller, False)
        u, saturated = self._saturate(p0, p1)
        if saturated and self.limits_fault:
            return self.command_fault(stamp_ns, p0, p1, controller, True)
        self.applied = u
        self.saturated = saturated
        x = self.sim.advance(u, self.wind_speed, self.period_s, saturate=False)
        return self.state_fault(stamp_ns, x)

    def _when(self, stamp_ns: int) -> str:
        return f'step {stamp_ns // self.period_ns} (t = {stamp_ns * 1e-9:.3f} s)'

    def command_fault(self, stamp_ns: int, p0: float, p1: float, controller: str,
                      outside: bool) -> str:
        """Return the reason of a command of ``stamp_ns`` the plant refuses.

        Not finite, or (``outside``) outside the actuator limits with
        ``command_limits: fault``.
        """
        when = self._when(stamp_ns)
        if not outside:
            return (f'plant: the command of {when} from {controller!r} is not '
                    f'finite: pitch_ref_deg = {p0!r}, generator_torque_ref = {p1!r}')
        t = self.turbine
        return (f'plant: the command of {when} from {controller!r} is '
                f'outside the actuator limits: pitch_ref_deg = {p0:g} (limits '
                f'{t.min_pitch_deg:g}..{t.max_pitch_deg:g} deg), '
                f'generator_torque_ref = {p1:g} (limit '
                f'+-{t.max_generator_torque:g} N m); controllers saturate '
                f'their own output (plant.command_limits: saturate clips it)')

    def state_fault(self, stamp_ns: int, x) -> str | None:
        """Return the reason of a state ``x`` after the period of ``stamp_ns`` that is unsound.

        Not finite, an overspeed or a stall; None when it is sound.
        """
        if not all(map(math.isfinite, x.tolist())):
            return (f'plant: state is not finite after {self._when(stamp_ns)}: '
                    f'{self.sim.state.tolist()}')
        if x[0] > self.max_speed:
            return (f'plant: rotor overspeed after {self._when(stamp_ns)}: omega_r = '
                    f'{x[0]:.4f} rad/s > max_rotor_speed = {self.max_speed:g} rad/s')
        if x[0] < self.min_speed:
            return (f'plant: rotor stalled after {self._when(stamp_ns)}: omega_r = '
                    f'{x[0]:.4f} rad/s < min_rotor_speed = {self.min_speed:g} rad/s (the '
                    f'generator torque exceeds what the wind gives)')
        return None

    def _saturate(self, p0: float, p1: float):
        """Apply :func:`~vswt_plant.model.saturate_scalar` to two finite floats."""
        s0, s1, saturated = saturate_scalar(p0, p1, self.turbine)
        return np.array([s0, s1]), saturated

    def _outputs(self, x, wind_speed) -> list:
        """Return v_w^r, lambda, C_p, T_r, P_r, F_t, P_e, F_r, F_g of the state ``x``.

        :meth:`TurbineModel.outputs` of one state, its kernel (``model.plant_outputs``)
        called directly.
        """
        plant_outputs(x, wind_speed, self._output_constants, self._output_values)
        return self._output_values.tolist()


class AnemometerStep:
    """The nacelle anemometer's reading of each step, from ``/truth/plant_state``.

    Parameters
    ----------
    setup : NodeSetup
        The anemometer node's validated parameters (``anemometer.*``).
    """

    def __init__(self, setup):
        params = from_parameters(AnemometerParameters, setup.values)
        try:
            self.sensor = NacelleAnemometer(params, setup.turbine, setup.values['control_period'])
        except ValueError as exc:
            raise ConfigError(f'anemometer: {exc}') from None

    def step(self, relative_wind_speed: float, rotor_speed: float, pitch_deg: float) -> float:
        """Return the reading [m/s] of this step from the relative wind at the cups."""
        return float(self.sensor.step(relative_wind_speed, rotor_speed, pitch_deg))

    def step_hub(self, hub_wind_speed: float, tower_velocity: float, rotor_speed: float,
                 pitch_deg: float) -> float:
        """Return the reading [m/s] of this step: the cups at the hub point see its wind.

        The relative wind at the cups is v_hub - d(xi)/dt (eq. 14, the nacelle moving with
        the tower top); with ``plant_wind: hub_point`` it is the plant's own v_w^r, bit for
        bit (the same float64 subtraction).
        """
        return self.step(float(hub_wind_speed) - float(tower_velocity), rotor_speed,
                         pitch_deg)

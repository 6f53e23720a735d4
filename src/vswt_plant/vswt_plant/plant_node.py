"""Plant node: the 8-state nonlinear turbine of eq. (22), stepped in lockstep.

Step ``k`` of the plant has two halves:

1. on ``/truth/wind`` stamped ``t_k`` (the true wind; the control side's ``/wind`` may be
   a measurement of it, docs/wind_measurement.md): publish the measurement
   ``/rotor_speed`` (y = x1, the only thing the control side ever sees) and the ground
   truth ``/truth/plant_state``;
2. on ``/command`` stamped ``t_k``: saturate it to the actuator limits and integrate
   x(t_k) -> x(t_k + T) with fixed-step RK4, command and wind held over the period
   (zero-order hold). Its next ``/rotor_speed`` is the proof it did; after the run's last
   step (parameter ``steps``, from the launcher) there is none, so the plant says it on
   ``/vswt/events`` (the clock's ``last_step_node`` waits for that word).

A state that is not finite stops the run with a fault naming the step.
"""

import math

import numpy as np
from rclpy.node import Node

from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    StampedInputs,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, PlantState, RotorSpeed, Wind

from .friction import FrictionParameters, friction_torque
from .integrate import PlantSimulator
from .model import TurbineModel, Uncertainty

_sin, _power, _PI = np.sin, np.power, np.pi


def uncertainty_from_setup(setup: NodeSetup):
    """Friction (19) and d(t) from the node parameters, or None when uncertainty is off."""
    v = setup.values
    if not v['uncertainty']:
        return None
    friction = FrictionParameters(coulomb=v['friction.coulomb'], stiction=v['friction.stiction'],
                                  viscous=v['friction.viscous'],
                                  stiction_velocity=v['friction.stiction_velocity'])
    return Uncertainty(friction=friction, disturbance_amplitude=v['disturbance.amplitude'],
                       disturbance_frequency=v['disturbance.frequency'],
                       disturbance_gains=np.asarray(v['disturbance.gains'], dtype=float))


class PlantNode(LockstepMixin, Node):
    """Publishes ``/rotor_speed``, ``/truth/plant_state``; reads ``/truth/wind``, ``/command``."""

    def __init__(self, setup: NodeSetup, name: str = 'plant'):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.model = TurbineModel(self.turbine)
        self.uncertainty = uncertainty_from_setup(setup)
        self.sim = PlantSimulator(self.model, np.asarray(self.params['initial_state'], float),
                                  uncertainty=self.uncertainty, substeps=self.params['substeps'])
        self.period_s = self.period_ns * 1e-9
        self._inputs = StampedInputs(('wind', 'command'))
        self._next_ns = 0            # stamp of the step the plant is at
        self._measured = False       # measurement of _next_ns published, waiting for command
        self._wind_speed = float('nan')
        self._applied = np.zeros(2)  # command held over the period that ends at _next_ns
        self._saturated = False
        self._speed_pub = self.step_publisher(RotorSpeed, topics.ROTOR_SPEED)
        self._truth_pub = self.step_publisher(PlantState, topics.PLANT_STATE)
        self._speed_msg = RotorSpeed()
        t = self.turbine
        self._guard = t.min_rotor_speed_for_aero
        self._radius = t.rotor_radius
        self._k_power = 0.5 * t.air_density * math.pi * t.rotor_radius ** 2
        self._friction = None if self.uncertainty is None else self.uncertainty.friction
        self._no_disturbance = [0.0] * 8
        self._max_speed = float(self.params['max_rotor_speed'])
        self._min_speed = float(self.params['min_rotor_speed'])
        if not self._min_speed < self._max_speed:
            raise ConfigError(f'plant: min_rotor_speed {self._min_speed:g} must be below '
                              f'max_rotor_speed {self._max_speed:g} [rad/s]')
        self._limits_fault = self.params['command_limits'] == 'fault'
        self._steps = self.params['steps']   # of the run (0: unknown)
        self._truth_msg = PlantState()
        self.step_subscription(Wind, topics.TRUE_WIND, self._on_wind)
        self.step_subscription(Command, topics.COMMAND, self._on_command)

    # -- callbacks ----------------------------------------------------------------------
    def _on_wind(self, msg: Wind) -> None:
        self._inputs.put('wind', stamp_to_ns(msg.header.stamp), msg)
        self._advance_pipeline()

    def _on_command(self, msg: Command) -> None:
        self._inputs.put('command', stamp_to_ns(msg.header.stamp), msg)
        self._advance_pipeline()

    def _advance_pipeline(self) -> None:
        while True:
            stamp = self._next_ns
            if not self._measured:
                got = self._inputs.take(stamp, ('wind',))
                if got is None:
                    return
                self._wind_speed = float(got['wind'].wind_speed)
                self._publish_measurement(stamp)
                self._measured = True
            got = self._inputs.take(stamp, ('command',))
            if got is None:
                return
            cmd = got['command']
            k = stamp // self.period_ns
            when = f'step {k} (t = {stamp * 1e-9:.3f} s)'
            p0, p1 = float(cmd.pitch_ref_deg), float(cmd.generator_torque_ref)
            if not (math.isfinite(p0) and math.isfinite(p1)):
                self.fault(stamp, f'plant: the command of {when} from {cmd.controller!r} is not '
                                  f'finite: pitch_ref_deg = {p0!r}, generator_torque_ref = {p1!r}')
                return
            u, saturated = self._saturate(p0, p1)
            if saturated and self._limits_fault:
                t = self.turbine
                self.fault(stamp, f'plant: the command of {when} from {cmd.controller!r} is '
                                  f'outside the actuator limits: pitch_ref_deg = {p0:g} (limits '
                                  f'{t.min_pitch_deg:g}..{t.max_pitch_deg:g} deg), '
                                  f'generator_torque_ref = {p1:g} (limit '
                                  f'+-{t.max_generator_torque:g} N m); controllers saturate '
                                  f'their own output (plant.command_limits: saturate clips it)')
                return
            self._applied = u
            self._saturated = saturated
            x = self.sim.advance(u, self._wind_speed, self.period_s, saturate=False)
            self._measured = False
            self._next_ns = stamp + self.period_ns
            if not all(map(math.isfinite, x.tolist())):
                self.fault(stamp, f'plant: state is not finite after {when}: '
                                  f'{self.sim.state.tolist()}')
                return
            if x[0] > self._max_speed:
                self.fault(stamp, f'plant: rotor overspeed after {when}: omega_r = {x[0]:.4f} '
                                  f'rad/s > max_rotor_speed = {self._max_speed:g} rad/s')
                return
            if x[0] < self._min_speed:
                self.fault(stamp, f'plant: rotor stalled after {when}: omega_r = {x[0]:.4f} '
                                  f'rad/s < min_rotor_speed = {self._min_speed:g} rad/s (the '
                                  f'generator torque exceeds what the wind gives)')
                return
            if k + 1 == self._steps:
                self.last_step_done(stamp)      # the run's last integration was sound

    def _saturate(self, p0: float, p1: float):
        """Apply :func:`~vswt_plant.model.saturate_command` to two finite floats.

        The same values, no array round trips.
        """
        t = self.turbine
        tmax = t.max_generator_torque
        s0 = min(max(p0, t.min_pitch_deg), t.max_pitch_deg)
        s1 = min(max(p1, -tmax), tmax)
        return np.array([s0, s1]), (s0 != p0 or s1 != p1)

    # -- outputs ------------------------------------------------------------------------
    def _publish_measurement(self, stamp_ns: int) -> None:
        x = self.sim.state.tolist()
        speed = self._speed_msg
        ns_to_stamp(stamp_ns, speed.header.stamp)
        speed.rotor_speed = x[0]
        self.publish_step(self._speed_pub, speed, stamp_ns)

        truth = self._truth_msg
        truth.header.stamp = speed.header.stamp
        (truth.rotor_speed, truth.generator_speed, truth.shaft_twist, truth.tower_displacement,
         truth.tower_velocity, truth.pitch_deg, truth.pitch_rate_deg,
         truth.generator_torque) = x
        truth.wind_speed = self._wind_speed
        out = self._outputs(x, self._wind_speed)
        (truth.relative_wind_speed, truth.tip_speed_ratio, truth.power_coefficient,
         truth.aerodynamic_torque, truth.aerodynamic_power, truth.thrust_force,
         truth.electrical_power, truth.rotor_friction_torque,
         truth.generator_friction_torque) = out
        if self.uncertainty is None:
            truth.disturbance = self._no_disturbance
        else:
            truth.disturbance = [float(v) for v in self.model.uncertainty_term(
                np.array(x), stamp_ns * 1e-9, self.uncertainty)]
        truth.pitch_ref_deg = float(self._applied[0])
        truth.generator_torque_ref = float(self._applied[1])
        truth.command_saturated = self._saturated
        self.publish_step(self._truth_pub, truth, stamp_ns)

    def _outputs(self, x, wind_speed):
        """Return the derived quantities of :meth:`TurbineModel.outputs`, as a tuple of floats.

        Same operations in the same order on floats (numpy's sin and power where the model
        uses them, so every value is bit-identical); a relative wind <= 0 or a rotor below
        the aerodynamic guard takes the model's own array code.
        """
        w, vr = x[0], wind_speed - x[4]
        if not (vr > 0.0 and w > self._guard):
            o = self.model.outputs(np.array(x), wind_speed, self.uncertainty)
            return (o['relative_wind_speed'], o['tip_speed_ratio'], o['power_coefficient'],
                    o['aerodynamic_torque'], o['aerodynamic_power'], o['thrust_force'],
                    o['electrical_power'], o['rotor_friction_torque'],
                    o['generator_friction_torque'])
        R = self._radius
        lam = w * R / vr
        dth = x[5] - 2.0
        cp = float((0.5 - 0.0167 * dth) * _sin(_PI * (lam + 0.1) / (18.0 - 0.3 * dth))
                   - 0.00184 * (lam - 3.0) * dth)
        power = float(self._k_power * _power(vr, 3) * cp)
        torque = power / w
        if self._friction is None:
            fr = fg = 0.0
        else:
            fr = float(friction_torque(w, self._friction))
            fg = float(friction_torque(x[1], self._friction))
        return (vr, lam, cp, torque, power, torque / R, x[7] * x[1], fr, fg)

def main(argv=None):
    """Run the plant node (console script)."""
    raise SystemExit(run_standalone('vswt-plant', 'plant', PlantNode, argv))


if __name__ == '__main__':
    main()

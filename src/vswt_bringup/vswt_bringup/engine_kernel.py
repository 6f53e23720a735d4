"""The core engine's whole loop as one compiled kernel: the same steps, without Python per step.

:class:`vswt_bringup.engine.CoreLoop` steps a run's node steps one after the other, in
Python: about ten calls, the truth and the conversions of every step. For the runs that
campaigns and studies make most -- the control side reading the true wind, the plant under
SWTC (eq. 84), or under SMC (63) / QSMC (68) on the SMO (25) and the NFDO (41)-(42) --
:func:`fused_steps` runs those same steps in one numba kernel: it calls the very kernels
the steps call (``advance_period``, ``plant_outputs``, ``uncertainty_term_into``,
``smo_advance``, ``nfdo_advance``, ``sliding_step``, ``swtc_law``), on the very buffers the
step objects hold, with the same float64 values in the same order, so the numbers are the
graph's bit for bit (``tests/integration/test_engine_equality.py``). What the Python loop
appends to lists, the kernel writes into preallocated arrays (:class:`FusedRecording`).

Step 0 runs through the Python loop (it starts the observers and the law); the kernel takes
steps 1 to N-1 in chunks, so that a stop signal and the progress line are seen between
chunks as they are every 1,000 steps in the Python loop. A fault ends the kernel at its step
with a code; :class:`FusedLoop` then gives the message the step objects would have given.
ROS-free.
"""

from __future__ import annotations

import math

import numpy as np

from vswt_common import topics
from vswt_common.jit import kernel
from vswt_controller._blas import dot
from vswt_controller.pi import pi_law
from vswt_controller.qft import lti_step
from vswt_controller.smc import D_OK, sliding_step
from vswt_controller.swtc import swtc_law
from vswt_observers.nfdo import ESTIMATE_ROW, nfdo_advance
from vswt_observers.smo import DISTURBANCE_ROW, STATE_ROW, smo_advance
from vswt_observers.wind_estimator import ekf_step
from vswt_plant.anemometer import anemometer_step
from vswt_plant.integrate import advance_period
from vswt_plant.model import plant_outputs, uncertainty_term_into

#: Law kinds of the kernel.
LAW_SWTC, LAW_SLIDING, LAW_PI, LAW_QFT = 0, 1, 2, 3

#: Sources of the control side's wind: the true wind, the anemometer, the wind estimator.
WIND_TRUE, WIND_ANEMOMETER, WIND_ESTIMATOR = 0, 1, 2

#: Fault codes the kernel ends with (0: the chunk ran to its end).
(OK, FAULT_SMO, FAULT_NFDO_INPUT, FAULT_NFDO, FAULT_LAW, FAULT_COMMAND, FAULT_LIMITS,
 FAULT_WIND, FAULT_STATE, FAULT_OVERSPEED, FAULT_STALL, FAULT_ESTIMATE, FAULT_EKF,
 FAULT_LAW_INPUT) = range(14)

#: Columns of the arrays the kernel writes, by topic (the disturbance vector flattened).
COLUMNS = {topics.TRUE_WIND: 2, topics.WIND: 2, topics.ROTOR_SPEED: 1, topics.COMMAND: 2,
           topics.PLANT_STATE: 29, topics.STATE_ESTIMATE: 9, topics.DISTURBANCE_ESTIMATE: 9}

# scalar slots of the kernel's ``carry`` (the state that passes from step to step)
(K_U0, K_U1, K_WIND_PREV, K_APPLIED0, K_APPLIED1, K_SATURATED, K_SIM_TIME, K_SMO_Y,
 K_SMO_TIME, K_INNOVATION, K_NFDO_TIME, K_INTEGRAL) = range(12)
CARRY_SIZE = 12
# integer slots of ``icarry``: the anemometer's steps, the next noise sample of the chunk
I_ANEMOMETER_STEPS, I_NOISE = range(2)
ICARRY_SIZE = 2

# slots of ``limits``
(L_MIN_PITCH, L_MAX_PITCH, L_MAX_TORQUE, L_MAX_SPEED, L_MIN_SPEED, L_PERIOD, L_K_OPT,
 L_DAMPING, L_EFFICIENCY, L_RATIO) = range(10)
LIMITS_SIZE = 10

# slots of ``law_prm`` (PI, eq. 85, and QFT, eq. 86)
(P_KP, P_KI, P_SCALE, P_LOWER, P_UPPER, P_CLAMP, P_RATED_TORQUE, P_REFERENCE, P_CONVENTION,
 P_GENERATOR_SIDE, P_GEAR_RATIO, Q_REGION, Q_TSR, Q_RADIUS, Q_MIN_PITCH, Q_D) = range(16)
LAW_PRM_SIZE = 16

# flags of ``flags``
(F_LAW, F_SMO, F_NFDO, F_FEEDBACK, F_LAW_DISTURBANCE, F_UNCERTAINTY, F_LIMITS_FAULT,
 F_SUBSTEPS, F_WIND, F_EVERY) = range(10)
FLAGS_SIZE = 10


@kernel(inline='always')
def _clip(value, low, high):
    """``min(max(value, low), high)`` as Python's: the first argument wins ties."""
    m = low if low > value else value
    return high if high < m else m


@kernel(inline='always')
def _all_finite(x):
    for j in range(x.shape[0]):  # noqa: SIM110  (a plain loop: numba compiles it)
        if not math.isfinite(x[j]):
            return False
    return True


@kernel(inline='always')
def _speed_error(y, reference, convention, generator_side, gear_ratio):
    """Return ``speed_error`` of :mod:`vswt_controller.qft` (the comparators' error).

    omega_r - omega_ref (``convention`` > 0) or omega_ref - omega_r, times N_g on the
    generator side.
    """
    e = y - reference if convention > 0.0 else reference - y
    return gear_ratio * e if generator_side != 0.0 else e


@kernel
def fused_steps(k0, k1, period_ns, flags, limits, carry, icarry, plant_wind, hub_wind, noise,
                x, sim_c, out_c, work, outputs, dist, applied, new_state,
                anemometer_buf, estimator_buf, estimator_x,
                smo_buf, nfdo_buf, x_hat, d_prev, zeros,
                u, lower, upper, cfg, prm, powers, samples, count, offsets, matrices,
                net_a, w_a, net_b, w_b, net_c, w_c, scratch, law_out, law_prm,
                qft_a, qft_b, qft_c, qft_modes, qft_state, qft_new, qft_scratch, qft_out,
                true_wind, control_wind, speed, command, truth, state_estimate,
                disturbance_estimate, counts):
    """Run steps ``k0`` .. ``k1 - 1`` of the core engine's loop, in its order.

    The order of :meth:`vswt_bringup.engine.CoreLoop.run`: the wind of t_k; the plant's
    measurement and truth of t_k; the control side's wind of t_k (true, the anemometer's
    reading or the estimator's v_hat); the SMO, then the NFDO, on the command and wind of
    t_{k-1}; the law; the command clipped; the plant's checks and its RK4 over the period.
    Row k of each recorded array receives what the Python loop appends at step k;
    ``counts`` (per topic, :data:`COLUMNS` order) the rows written. Returns
    ``(fault code, step)``: ``(OK, k1)`` when every step ran.
    """
    law = flags[F_LAW]
    source = flags[F_WIND]
    every = flags[F_EVERY]
    has_smo = flags[F_SMO] != 0
    has_nfdo = flags[F_NFDO] != 0
    has_dist = flags[F_FEEDBACK] != 0 and has_nfdo
    law_dist = flags[F_LAW_DISTURBANCE] != 0 and has_nfdo
    uncertain = flags[F_UNCERTAINTY] != 0
    limits_fault = flags[F_LIMITS_FAULT] != 0
    substeps = flags[F_SUBSTEPS]
    period_s = limits[L_PERIOD]
    min_pitch, max_pitch, tmax = limits[L_MIN_PITCH], limits[L_MAX_PITCH], limits[L_MAX_TORQUE]
    u0 = carry[K_U0]
    u1 = carry[K_U1]
    wind_prev = carry[K_WIND_PREV]
    for k in range(k0, k1):
        stamp = k * period_ns
        v = plant_wind[k - k0]
        v_hub = hub_wind[k - k0]
        true_wind[k, 0] = v
        true_wind[k, 1] = v_hub
        counts[0] = k + 1
        # the plant's measurement and truth of t_k (PlantStep.measure)
        for j in range(8):
            truth[k, j] = x[j]
        truth[k, 8] = v
        plant_outputs(x, v, out_c, outputs)
        for j in range(9):
            truth[k, 9 + j] = outputs[j]
        if uncertain:
            uncertainty_term_into(x, stamp * 1e-9, out_c, dist)
            for j in range(8):
                truth[k, 18 + j] = dist[j]
        else:
            for j in range(8):
                truth[k, 18 + j] = 0.0
        truth[k, 26] = carry[K_APPLIED0]
        truth[k, 27] = carry[K_APPLIED1]
        truth[k, 28] = carry[K_SATURATED]
        y = x[0]
        speed[k, 0] = y
        counts[2] = k + 1
        counts[4] = k + 1
        # the control side's wind of t_k
        if source == WIND_TRUE:
            v_ctrl = v
        elif source == WIND_ANEMOMETER:
            # AnemometerStep.step_hub: the cups see v_hub - d(xi)/dt
            n = icarry[I_ANEMOMETER_STEPS]
            sample = n % every == 0
            draw = 0.0
            if sample:
                draw = noise[icarry[I_NOISE]]
                icarry[I_NOISE] += 1
            v_ctrl = anemometer_step(anemometer_buf, v_hub - x[4], x[0], x[5], sample, draw)
            icarry[I_ANEMOMETER_STEPS] = n + 1
            v_hub = v_ctrl
        else:
            # WindEstimatorStep.advance: omega_r(t_k) and the held command of t_{k-1}
            if not ekf_step(estimator_buf, y, u0, u1, True):
                return FAULT_EKF, k
            v_ctrl = estimator_x[1] + estimator_x[2]
            if not math.isfinite(v_ctrl):
                return FAULT_ESTIMATE, k
            v_hub = v_ctrl
        control_wind[k, 0] = v_ctrl
        control_wind[k, 1] = v_hub
        counts[1] = k + 1
        if has_smo:
            if has_dist:
                for j in range(8):
                    smo_buf[DISTURBANCE_ROW, j] = d_prev[j]
            innovation = smo_advance(smo_buf, u0, u1, wind_prev, carry[K_SMO_Y], y,
                                     period_s, has_dist)
            carry[K_INNOVATION] = innovation
            carry[K_SMO_Y] = y
            carry[K_SMO_TIME] += period_s
            for j in range(8):
                x_hat[j] = smo_buf[STATE_ROW, j]
            if not _all_finite(x_hat):
                return FAULT_SMO, k
            for j in range(8):
                state_estimate[k, j] = x_hat[j]
            state_estimate[k, 8] = innovation
            counts[5] = k + 1
        if has_nfdo:
            if not nfdo_advance(nfdo_buf, x_hat, u0, u1, wind_prev, period_s):
                return FAULT_NFDO_INPUT, k
            carry[K_NFDO_TIME] += period_s
            for j in range(8):
                d_prev[j] = nfdo_buf[ESTIMATE_ROW, j]
            if not _all_finite(d_prev):
                return FAULT_NFDO, k
            for j in range(8):
                disturbance_estimate[k, j] = d_prev[j]
            disturbance_estimate[k, 8] = math.sqrt(dot(d_prev, d_prev))
            counts[6] = k + 1
        # the law on its inputs of t_k, clipped (saturate_output)
        if law == LAW_SWTC:
            pitch = 0.0
            torque = swtc_law(y, limits[L_K_OPT], limits[L_DAMPING], limits[L_EFFICIENCY],
                              limits[L_RATIO], True, tmax)
        elif law == LAW_PI:
            e = _speed_error(y, law_prm[P_REFERENCE], law_prm[P_CONVENTION],
                             law_prm[P_GENERATOR_SIDE], law_prm[P_GEAR_RATIO])
            if not math.isfinite(e):
                return FAULT_LAW_INPUT, k
            pitch, _, integral = pi_law(e, carry[K_INTEGRAL], law_prm[P_SCALE],
                                        law_prm[P_KP], law_prm[P_KI], law_prm[P_LOWER],
                                        law_prm[P_UPPER], period_s, law_prm[P_CLAMP] != 0.0)
            carry[K_INTEGRAL] = integral
            torque = law_prm[P_RATED_TORQUE]
        elif law == LAW_QFT:
            region2 = law_prm[Q_REGION] == 2.0
            # QftController.reference: eq. (24) in Region II, the rated speed in Region III
            reference = (law_prm[Q_TSR] * v_ctrl / law_prm[Q_RADIUS] if region2
                         else law_prm[P_REFERENCE])
            e = _speed_error(y, reference, law_prm[P_CONVENTION], law_prm[P_GENERATOR_SIDE],
                             law_prm[P_GEAR_RATIO])
            if not math.isfinite(e):
                return FAULT_LAW_INPUT, k
            lti_step(e, qft_a, qft_b, qft_c, law_prm[Q_D], law_prm[P_LOWER], law_prm[P_UPPER],
                     law_prm[P_CLAMP] != 0.0, qft_modes, qft_state, qft_new, qft_scratch,
                     qft_out)
            if region2:
                pitch = law_prm[Q_MIN_PITCH]
                torque = qft_out[0]
            else:
                pitch = qft_out[0] * law_prm[P_SCALE]
                torque = law_prm[P_RATED_TORQUE]
        else:
            sliding_step(y, v_ctrl, x_hat, d_prev if law_dist else zeros, u, lower, upper,
                         cfg, prm, powers, samples, count, offsets, matrices, net_a, w_a,
                         net_b, w_b, net_c, w_c, scratch, law_out)
            if law_out[D_OK] == 0.0:
                return FAULT_LAW, k
            pitch = u[0]
            torque = u[1]
        pitch = _clip(pitch, min_pitch, max_pitch)
        torque = _clip(torque, -tmax, tmax)
        command[k, 0] = pitch
        command[k, 1] = torque
        counts[3] = k + 1
        # the plant's checks and its integration over the period (PlantStep.apply)
        if not (math.isfinite(pitch) and math.isfinite(torque)):
            return FAULT_COMMAND, k
        s0 = _clip(pitch, min_pitch, max_pitch)
        s1 = _clip(torque, -tmax, tmax)
        saturated = s0 != pitch or s1 != torque
        if saturated and limits_fault:
            return FAULT_LIMITS, k
        applied[0] = s0
        applied[1] = s1
        carry[K_APPLIED0] = s0
        carry[K_APPLIED1] = s1
        carry[K_SATURATED] = 1.0 if saturated else 0.0
        status = advance_period(x, applied, v, carry[K_SIM_TIME], period_s, substeps, False,
                                sim_c, work, applied, new_state)
        if status < 0:
            return FAULT_WIND, k
        carry[K_SIM_TIME] = carry[K_SIM_TIME] + period_s
        if not _all_finite(new_state):
            return FAULT_STATE, k
        if new_state[0] > limits[L_MAX_SPEED]:
            return FAULT_OVERSPEED, k
        if new_state[0] < limits[L_MIN_SPEED]:
            return FAULT_STALL, k
        # the command of t_k as the plant held it (held_command), the control wind of t_k
        u0 = s0
        u1 = s1
        carry[K_U0] = u0
        carry[K_U1] = u1
        wind_prev = v_ctrl
        carry[K_WIND_PREV] = wind_prev
    return OK, k1


#: The recorded topics in the order of the kernel's ``counts``.
TOPIC_ORDER = tuple(COLUMNS)

#: Steps per call of the kernel: a stop request and the progress line are seen between
#: calls, every 1,000 steps as in the Python loop.
CHUNK = 1000


def unsupported(loop) -> str | None:
    """Why the compiled loop cannot run the steps of ``loop`` (a CoreLoop); None if it can.

    ``VSWT_ENGINE_KERNEL=0`` in the environment keeps every step in Python.
    """
    import os

    from vswt_controller.steps import PiStep, QftStep, QsmcStep, SmcStep, SwtcStep
    if os.environ.get('VSWT_ENGINE_KERNEL', '1').strip() in ('0', 'false', 'no', 'off'):
        return 'VSWT_ENGINE_KERNEL=0'
    if not (loop.wind.publish_control_wind or loop.anemometer is not None
            or loop.estimator is not None):
        return 'no source of the control-side wind'
    kind = type(loop.law)
    if kind not in (SwtcStep, PiStep, QftStep, SmcStep, QsmcStep):
        return f'the law {loop.controller!r} has no compiled loop'
    sliding = kind in (SmcStep, QsmcStep)
    if sliding and (loop.smo is None or loop.nfdo is None):
        return f'{loop.controller!r} runs without the SMO and the NFDO'
    if not sliding and (loop.smo is not None or loop.nfdo is not None):
        return f'{loop.controller!r} with observers in the graph'
    periods = [loop.plant.period_s] + [s.period_s for s in (loop.smo, loop.nfdo)
                                       if s is not None]
    if any(p != loop.period_s for p in periods):
        return 'a node with another control period'
    return None


#: What the kernel is given for the QFT's arrays when the law is another (never read).
_QFT_DUMMIES = (np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int64),
                np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(2))


def _like(a) -> np.ndarray:
    """Return a small array of ``a``'s type for numba (a law's array the SWTC never reads)."""
    return np.zeros((1,) * a.ndim, dtype=a.dtype)


_SLIDING_TEMPLATE: tuple | None = None


def _sliding_arrays(loop) -> tuple:
    """Return the law's arrays of :func:`sliding_step` after ``(y, v, xhat, d)``, its zeros."""
    global _SLIDING_TEMPLATE
    from vswt_controller.steps import QsmcStep, SmcStep
    if type(loop.law) in (SmcStep, QsmcStep):
        law = loop.law.law
        args = law.kernel_arguments()
        _SLIDING_TEMPLATE = tuple(_like(a) for a in args)
        zeros = law.disturbance_input
        return args, (np.zeros(8) if zeros is None else zeros)
    if _SLIDING_TEMPLATE is None:    # the types of a sliding law's arrays, for one compile
        from vswt_controller.qsmc import QsmcController
        from vswt_plant.model import TurbineModel  # noqa: F401  (the law needs its model)
        law = QsmcController(loop.turbine, 2, None, loop.period_s)
        _SLIDING_TEMPLATE = tuple(_like(a) for a in law.kernel_arguments())
    return _SLIDING_TEMPLATE, np.zeros(8)


class FusedRun:
    """The steps after step 0 of a :class:`~vswt_bringup.engine.CoreLoop`, compiled.

    Built after step 0 ran in Python: it takes the step objects' buffers as they are, the
    state the Python loop carries (the held command, the wind of t_{k-1}, the NFDO's
    estimate) and the rows recorded so far, and hands the state back when it ends.
    """

    def __init__(self, loop):
        from vswt_controller.steps import PiStep, QftStep, SwtcStep
        self.loop = loop
        plant, turbine = loop.plant, loop.turbine
        n = loop.steps
        rows = loop.recording.rows
        self.tables = {}
        for topic in TOPIC_ORDER:
            table = np.empty((n, COLUMNS[topic]))
            for i, row in enumerate(rows.get(topic, ())):
                table[i] = _flatten(row)
            self.tables[topic] = table
        self.counts = np.array([len(rows.get(t, ())) for t in TOPIC_ORDER], dtype=np.int64)
        kind = type(loop.law)
        sliding = kind not in (SwtcStep, PiStep, QftStep)
        self.flags = np.zeros(FLAGS_SIZE, dtype=np.int64)
        self.flags[F_LAW] = {SwtcStep: LAW_SWTC, PiStep: LAW_PI,
                             QftStep: LAW_QFT}.get(kind, LAW_SLIDING)
        self.flags[F_SMO] = loop.smo is not None
        self.flags[F_NFDO] = loop.nfdo is not None
        self.flags[F_FEEDBACK] = loop.smo is not None and bool(loop.smo.feedback)
        self.flags[F_LAW_DISTURBANCE] = sliding and loop.law.law.disturbance_input is None
        self.flags[F_UNCERTAINTY] = plant.uncertainty is not None
        self.flags[F_LIMITS_FAULT] = plant.limits_fault
        self.flags[F_SUBSTEPS] = plant.sim.substeps
        self.limits = np.zeros(LIMITS_SIZE)
        self.limits[L_MIN_PITCH] = turbine.min_pitch_deg
        self.limits[L_MAX_PITCH] = turbine.max_pitch_deg
        self.limits[L_MAX_TORQUE] = turbine.max_generator_torque
        self.limits[L_MAX_SPEED] = plant.max_speed
        self.limits[L_MIN_SPEED] = plant.min_speed
        self.limits[L_PERIOD] = loop.period_s
        self.law_prm = np.zeros(LAW_PRM_SIZE)
        self.carry = np.zeros(CARRY_SIZE)
        self.icarry = np.zeros(ICARRY_SIZE, dtype=np.int64)
        self.qft_arrays = _QFT_DUMMIES
        if kind is PiStep:
            self._pi_arguments(loop.law.law)
        if kind is QftStep:
            self._qft_arguments(loop.law.law)
        if kind is SwtcStep:            # the arguments of swtc_torque's kernel call
            from vswt_controller.swtc import optimal_gain
            law = loop.law.law
            self.limits[L_K_OPT] = float(optimal_gain(turbine, law))
            self.limits[L_DAMPING] = float(law.drivetrain_damping)
            self.limits[L_EFFICIENCY] = float(law.efficiency)
            self.limits[L_RATIO] = float(turbine.gear_ratio if law.torque_side == 'generator'
                                         else 1.0)
        self.carry[K_U0], self.carry[K_U1] = (float(c) for c in loop.u_held)
        self.carry[K_WIND_PREV] = loop.wind_prev
        self.carry[K_APPLIED0], self.carry[K_APPLIED1] = (float(a) for a in plant.applied)
        self.carry[K_SATURATED] = 1.0 if plant.saturated else 0.0
        self.carry[K_SIM_TIME] = plant.sim.time
        if loop.smo is not None:
            obs = loop.smo.observer
            self.carry[K_SMO_Y], self.carry[K_SMO_TIME] = obs.last_measurement, obs.time
            self.carry[K_INNOVATION] = obs.innovation
            self.smo_buf = obs.buffer
        else:
            self.smo_buf = np.zeros((9, 1))
        if loop.nfdo is not None:
            self.carry[K_NFDO_TIME] = loop.nfdo.observer.time
            self.nfdo_buf = loop.nfdo.observer.buffer
        else:
            self.nfdo_buf = np.zeros((12, 1))
        self.x_hat = (np.array(loop.x_hat, dtype=float) if loop.x_hat is not None
                      else np.zeros(8))
        self.d_prev = (np.array(loop.disturbance, dtype=float) if loop.disturbance is not None
                       else np.zeros(8))
        self.law_arrays, self.zeros = _sliding_arrays(loop)
        x, sim_constants, work = plant.sim.kernel_buffers()
        self.plant_buffers = (x, sim_constants, plant.output_constants, work, np.empty(9),
                              np.empty(8), np.empty(2), np.empty(8))
        self.winds = (np.empty(CHUNK), np.empty(CHUNK))
        self.flags[F_WIND] = (WIND_TRUE if loop.wind.publish_control_wind
                              else WIND_ANEMOMETER if loop.anemometer is not None
                              else WIND_ESTIMATOR)
        self.sensor = loop.anemometer.sensor if loop.anemometer is not None else None
        if self.sensor is not None:
            self.flags[F_EVERY] = self.sensor.every
            self.icarry[I_ANEMOMETER_STEPS] = self.sensor.steps_taken
            self.anemometer_buf = self.sensor.buffer
        else:
            self.flags[F_EVERY] = 1
            self.anemometer_buf = np.zeros(1)
        if loop.estimator is not None and self.flags[F_WIND] == WIND_ESTIMATOR:
            est = loop.estimator.estimator
            self.estimator_buf, self.estimator_x = est.buffer, est.state
        else:
            self.estimator_buf, self.estimator_x = np.zeros(1), np.zeros(3)
        self.no_noise = np.zeros(0)

    def _pi_arguments(self, law) -> None:
        """Fill :attr:`law_prm` and the integral as ``PiController.pitch_demand`` calls it."""
        from vswt_controller.qft import ERROR_CONVENTIONS, ERROR_SIDES
        settings, turbine = law.pi, self.loop.turbine
        if settings.error not in ERROR_CONVENTIONS or settings.error_side not in ERROR_SIDES:
            raise ValueError(f'pi: error {settings.error!r} on side {settings.error_side!r}')
        prm = self.law_prm
        prm[P_KP], prm[P_KI], prm[P_SCALE] = settings.kp, settings.ki, law.scale
        prm[P_LOWER], prm[P_UPPER] = turbine.min_pitch_deg, turbine.max_pitch_deg
        prm[P_CLAMP] = settings.anti_windup == 'clamp'
        prm[P_RATED_TORQUE] = float(turbine.rated_generator_torque)
        prm[P_REFERENCE] = turbine.rated_rotor_speed
        prm[P_CONVENTION] = 1.0 if settings.error == 'measured_minus_reference' else -1.0
        prm[P_GENERATOR_SIDE] = settings.error_side == 'generator'
        prm[P_GEAR_RATIO] = turbine.gear_ratio
        self.carry[K_INTEGRAL] = float(law.integral)
        if law.period != self.loop.period_s:
            raise ValueError('pi: its period is not the loop\'s')

    def run(self, k_start: int, progress: bool) -> int | None:
        """Run steps ``k_start`` .. N-1; an exit code if the run ended early, else None."""
        loop = self.loop
        n, period_ns = loop.steps, loop.period_ns
        plant_wind, hub_wind = self.winds
        speeds = loop.wind.speeds
        tables = [self.tables[t] for t in TOPIC_ORDER]
        k = k_start
        while k < n:
            if k % CHUNK == 0:
                code = loop.check_stop(k, progress)
                if code is not None:
                    self._hand_back(k)
                    return code
            k_end = min(n, (k // CHUNK + 1) * CHUNK)
            for i, kk in enumerate(range(k, k_end)):
                plant_wind[i], hub_wind[i] = speeds(kk * period_ns)
            noise = self._noise(k, k_end)
            fault, at = fused_steps(k, k_end, period_ns, self.flags, self.limits, self.carry,
                                    self.icarry, plant_wind, hub_wind, noise,
                                    *self.plant_buffers, self.anemometer_buf,
                                    self.estimator_buf, self.estimator_x, self.smo_buf,
                                    self.nfdo_buf, self.x_hat, self.d_prev, self.zeros,
                                    *self.law_arrays, self.law_prm, *self.qft_arrays,
                                    *tables, self.counts)
            if fault != OK:
                self._hand_back(at + 1, speeds(at * period_ns)[0])
                return self._fault(fault, at)
            k = k_end
        self._hand_back(n, plant_wind[(n - 1) % CHUNK] if n > k_start else None)
        return None

    def _qft_arguments(self, law) -> None:
        """Fill :attr:`law_prm` and :attr:`qft_arrays` as ``QftController.step`` does."""
        from vswt_controller.qft import ERROR_CONVENTIONS, ERROR_SIDES
        settings, turbine = law.qft, self.loop.turbine
        if settings.error not in ERROR_CONVENTIONS or settings.error_side not in ERROR_SIDES:
            raise ValueError(f'qft: error {settings.error!r} on side {settings.error_side!r}')
        (Ad, Bd, Cd, Dd, lower, upper, clamp, modes, state, new, scratch,
         out) = law.filter.kernel_arguments()
        prm = self.law_prm
        prm[Q_REGION], prm[Q_D] = law.region, Dd
        prm[P_LOWER], prm[P_UPPER], prm[P_CLAMP] = lower, upper, clamp
        prm[P_SCALE] = law.scale
        prm[P_RATED_TORQUE] = float(turbine.rated_generator_torque)
        prm[P_REFERENCE] = float(turbine.rated_rotor_speed)
        prm[Q_TSR], prm[Q_RADIUS] = turbine.optimal_tip_speed_ratio, turbine.rotor_radius
        prm[Q_MIN_PITCH] = float(turbine.min_pitch_deg)
        prm[P_CONVENTION] = 1.0 if settings.error == 'measured_minus_reference' else -1.0
        prm[P_GENERATOR_SIDE] = settings.error_side == 'generator'
        prm[P_GEAR_RATIO] = turbine.gear_ratio
        self.qft_arrays = (Ad, Bd, Cd, modes, state, new, scratch, out)

    def _noise(self, k: int, k_end: int) -> np.ndarray:
        """Draw the anemometer's noise of its samples among steps ``k`` .. ``k_end - 1``."""
        self.icarry[I_NOISE] = 0
        if self.sensor is None:
            return self.no_noise
        every, first = self.sensor.every, int(self.icarry[I_ANEMOMETER_STEPS])
        samples = sum(1 for i in range(k_end - k) if (first + i) % every == 0)
        return self.sensor.noise_of_samples(samples)

    def _hand_back(self, k: int, last_wind: float | None = None) -> None:
        """Hand the step objects and the loop the state and the rows the kernel holds."""
        loop, c = self.loop, self.carry
        plant = loop.plant
        plant.sim.time = float(c[K_SIM_TIME])
        plant.applied = np.array([c[K_APPLIED0], c[K_APPLIED1]])
        plant.saturated = bool(c[K_SATURATED])
        if last_wind is not None:
            plant.wind_speed = float(last_wind)
        if loop.smo is not None:
            obs = loop.smo.observer
            obs.last_measurement, obs.time = float(c[K_SMO_Y]), float(c[K_SMO_TIME])
            obs.innovation = float(c[K_INNOVATION])
        if loop.nfdo is not None:
            loop.nfdo.observer.time = float(c[K_NFDO_TIME])
        if self.sensor is not None:
            self.sensor.steps_taken = int(self.icarry[I_ANEMOMETER_STEPS])
        if self.flags[F_LAW] == LAW_PI:
            loop.law.law.integral = float(c[K_INTEGRAL])
        loop.u_held = np.array([c[K_U0], c[K_U1]])
        loop.wind_prev = float(c[K_WIND_PREV])
        if loop.nfdo is not None:
            loop.disturbance = self.d_prev.copy()
        if loop.smo is not None:
            loop.x_hat = self.x_hat.copy()
        rec = loop.recording
        for i, topic in enumerate(TOPIC_ORDER):
            count = int(self.counts[i])
            if count:
                rec.arrays[topic] = self.tables[topic][:count]
                rec.rows[topic] = []

    def _fault(self, fault: int, k: int) -> int:
        """Return the exit code of the kernel's fault at step ``k``.

        The message is the one the step objects give for it.
        """
        from vswt_observers.steps import estimate_fault
        loop = self.loop
        stamp = k * loop.period_ns
        if fault == FAULT_SMO:
            reason = estimate_fault('smo', stamp, loop.period_ns, self.x_hat)
            return loop.stop(k, 'smo', reason or 'estimate is not finite')
        if fault == FAULT_NFDO:
            reason = estimate_fault('nfdo', stamp, loop.period_ns, self.d_prev)
            return loop.stop(k, 'nfdo', reason or 'estimate is not finite')
        if fault == FAULT_NFDO_INPUT:
            raise ValueError(f'x_next must be 8 finite numbers, got {self.x_hat.tolist()}')
        if fault == FAULT_ESTIMATE:
            state = loop.estimator.estimator.state
            reason = estimate_fault('wind_estimator', stamp, loop.period_ns,
                                    np.array([float(state[1] + state[2])]))
            return loop.stop(k, 'wind_estimator', reason or 'estimate is not finite')
        if fault == FAULT_EKF:
            raise ValueError(loop.estimator.estimator.divergence_message())
        if fault == FAULT_LAW_INPUT:            # the error of the comparator's input
            raise ValueError(f'{loop.controller}: the speed error of step {k} is not finite '
                             f'(control-side wind {self.tables[topics.WIND][k, 0]!r})')
        if fault == FAULT_LAW:
            from vswt_controller.smc import D_S_BAR
            law = loop.law.law
            raise ValueError(f'{law.networks["a"].name}: sliding variable is not finite '
                             f'({law.kernel_arguments()[-1][D_S_BAR]})')
        plant = loop.plant
        pitch, torque = (float(v) for v in self.tables[topics.COMMAND][k])
        if fault in (FAULT_COMMAND, FAULT_LIMITS):
            return loop.stop(k, 'plant', plant.command_fault(
                stamp, pitch, torque, loop.controller, fault == FAULT_LIMITS))
        if fault == FAULT_WIND:
            raise ValueError(f'wind_speed = {plant.wind_speed!r} must be finite')
        reason = plant.state_fault(stamp, plant.sim.kernel_buffers()[0])
        return loop.stop(k, 'plant', reason or 'state fault')


def _flatten(row) -> list:
    """One recorded row (a tuple, the disturbance vector a list in it) as a flat list."""
    out: list = []
    for value in row:
        if isinstance(value, list):
            out.extend(value)
        else:
            out.append(value)
    return out

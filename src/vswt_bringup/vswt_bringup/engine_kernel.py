"""The core engine's whole loop as one compiled kernel: the same steps, without Python per step.

:class:`vswt_bringup.engine.CoreLoop` steps a run's node steps one after the other, in
Python: about ten calls, the truth and the conversions of every step. :func:`fused_steps`
runs those same steps in one numba kernel for the laws of the paper -- SWTC (eq. 84), PI
(85), QFT (86), SMC (63) and QSMC (68) on the SMO (25) and the NFDO (41)-(42), and the
full-range laws made of them (``swtc_pi``, ``qft_full``, ``smc_full``, ``qsmc_full``) --
under each control-side wind (true, the nacelle anemometer, the wind estimator). It calls
the very kernels the steps call (``advance_period``, ``plant_outputs``,
``uncertainty_term_into``, ``anemometer_step``, ``ekf_step``, ``smo_advance``,
``nfdo_advance``, ``swtc_law``, ``pi_law``, ``lti_step``, ``sliding_step``,
``differentiate``), on the very buffers the step objects hold, with the same float64 values
in the same order, so the numbers are the graph's bit for bit
(``tests/unit/test_engine_kernel.py`` against the Python loop,
``tests/integration/test_engine_equality*.py`` against both graphs). What the Python loop
appends to lists, the kernel writes into preallocated arrays
(:attr:`vswt_bringup.engine.Recording.arrays`).

Step 0 runs through the Python loop (it starts the observers and the law); the kernel takes
steps 1 to N-1 in chunks, so that a stop signal and the progress line are seen between
chunks as they are every 1,000 steps in the Python loop. A full-range law's switch of
region (a hand-over, rare) is one step of the law in Python: the kernel stops before the
law, :class:`FusedRun` runs the law's step and the plant's, then the kernel goes on. A
fault ends the kernel at its step with a code; :class:`FusedRun` then gives the message the
step objects would have given. ROS-free: nothing here imports rclpy.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from vswt_common import topics
from vswt_common.jit import kernel
from vswt_controller._blas import dot
from vswt_controller.pi import pi_law
from vswt_controller.qft import lti_step
from vswt_controller.smc import D_OK, differentiate, sliding_step
from vswt_controller.swtc import swtc_law
from vswt_observers.nfdo import ESTIMATE_ROW, nfdo_advance
from vswt_observers.smo import DISTURBANCE_ROW, STATE_ROW, smo_advance
from vswt_observers.wind_estimator import ekf_step
from vswt_plant.anemometer import anemometer_step
from vswt_plant.integrate import advance_period
from vswt_plant.model import plant_outputs, uncertainty_term_into

#: Law kinds of the kernel (of each of its two law slots).
LAW_SWTC, LAW_SLIDING, LAW_PI, LAW_QFT, LAW_ROSCO, LAW_OPEN = 0, 1, 2, 3, 4, 5

#: Sources of the control side's wind: the true wind, the anemometer, the wind estimator.
WIND_TRUE, WIND_ANEMOMETER, WIND_ESTIMATOR = 0, 1, 2

#: Codes the kernel ends with (OK: the chunk ran to its end; PYTHON_STEP: the law's step
#: of this step is a full-range law's switch, to run in Python).
(OK, FAULT_SMO, FAULT_NFDO_INPUT, FAULT_NFDO, FAULT_LAW, FAULT_COMMAND, FAULT_LIMITS,
 FAULT_WIND, FAULT_STATE, FAULT_OVERSPEED, FAULT_STALL, FAULT_ESTIMATE, FAULT_EKF,
 FAULT_LAW_INPUT, FAULT_SWITCH_WIND, PYTHON_STEP, FAULT_ROSCO, FAULT_ROSCO_VALUE) = range(18)

#: Columns of the arrays the kernel writes, by topic (the disturbance vector flattened).
COLUMNS = {topics.TRUE_WIND: 2, topics.WIND: 2, topics.ROTOR_SPEED: 1, topics.COMMAND: 2,
           topics.PLANT_STATE: 29, topics.STATE_ESTIMATE: 9, topics.DISTURBANCE_ESTIMATE: 9}

# scalar slots of the kernel's ``carry`` (the state that passes from step to step)
(K_U0, K_U1, K_WIND_PREV, K_APPLIED0, K_APPLIED1, K_SATURATED, K_SIM_TIME, K_SMO_Y,
 K_SMO_TIME, K_INNOVATION, K_NFDO_TIME, K_INTEGRAL, K_INTEGRAL2, K_FILTERED, K_REGION,
 K_OFFSET0, K_OFFSET1, K_LAST0, K_LAST1, K_ROSCO_PITCH, K_ROSCO_TORQUE) = range(21)
CARRY_SIZE = 21
# integer slots of ``icarry``: the anemometer's steps, the next noise sample of the chunk,
# the steps left of a full-range law's command transfer, ROSCO's steps and DISCON calls
I_ANEMOMETER_STEPS, I_NOISE, I_LEFT, I_ROSCO_STEPS, I_ROSCO_CALLS = range(5)
ICARRY_SIZE = 5

# slots of ``limits``
L_MIN_PITCH, L_MAX_PITCH, L_MAX_TORQUE, L_MAX_SPEED, L_MIN_SPEED, L_PERIOD = range(6)
# the region switch of a full-range law (RegionSwitch)
L_UP, L_DOWN, L_ALPHA = range(6, 9)
LIMITS_SIZE = 9

# slots of a row of ``law_prm`` (a row per law slot): PI (85), QFT (86), SWTC (84), SMC/QSMC
(P_KP, P_KI, P_SCALE, P_LOWER, P_UPPER, P_CLAMP, P_RATED_TORQUE, P_REFERENCE, P_CONVENTION,
 P_GENERATOR_SIDE, P_GEAR_RATIO, Q_REGION, Q_TSR, Q_RADIUS, Q_MIN_PITCH, Q_D, W_K_OPT,
 W_DAMPING, W_EFFICIENCY, W_RATIO, S_USE_DISTURBANCE, R_EVERY, R_DT, R_MESSAGE_LENGTH,
 R_INFILE_LENGTH, R_OUTNAME_LENGTH, R_BLADES) = range(27)
LAW_PRM_SIZE = 27

#: ``math.degrees``: x * (180 / pi), CPython's constant.
RAD_TO_DEG = 180.0 / math.pi

# flags of ``flags``
(F_LAW, F_LAW2, F_FULL, F_TRANSFER_STEPS, F_IDLE_FIT, F_SMO, F_NFDO, F_FEEDBACK,
 F_UNCERTAINTY, F_LIMITS_FAULT, F_SUBSTEPS, F_WIND, F_EVERY) = range(13)
FLAGS_SIZE = 13


@kernel(inline='always')
def _clip(value, low, high):
    """Return ``min(max(value, low), high)`` as Python's: the first argument wins ties."""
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


@kernel(inline='always')
def _rosco_command(time_s, y, v_ctrl, prm, carry, icarry, discon, ro):
    """Return ``(code, pitch_ref_deg, generator_torque_ref)`` of ROSCO's step.

    ``RoscoStep.compute``: every ``R_EVERY`` steps a DISCON call with avrSWAP filled as
    ``RoscoController._fill`` fills it from ``RoscoStep.measurements`` (the commands of the
    last call as the measured pitch and torque), its commands held in between.
    """
    n = icarry[I_ROSCO_STEPS]
    if n % int(prm[R_EVERY]) == 0:
        swap, fail = ro[0], ro[1]
        generator_speed = prm[P_GEAR_RATIO] * y
        pitch_rad = carry[K_ROSCO_PITCH]
        torque = carry[K_ROSCO_TORQUE]
        swap[0] = 0.0 if icarry[I_ROSCO_CALLS] == 0 else 1.0
        swap[1] = time_s
        swap[2] = prm[R_DT]
        swap[3] = pitch_rad
        swap[32] = pitch_rad
        swap[33] = pitch_rad
        swap[9] = 0.0
        swap[13] = torque * generator_speed
        swap[14] = torque * generator_speed
        swap[19] = generator_speed
        swap[20] = y
        swap[22] = torque
        swap[26] = v_ctrl
        swap[27] = 0.0
        swap[48] = prm[R_MESSAGE_LENGTH]
        swap[49] = prm[R_INFILE_LENGTH]
        swap[50] = prm[R_OUTNAME_LENGTH]
        swap[52] = 0.0
        swap[60] = prm[R_BLADES]
        discon(swap.ctypes, fail.ctypes, ro[2].ctypes, ro[3].ctypes, ro[4].ctypes)
        icarry[I_ROSCO_CALLS] += 1
        if fail[0] < 0:
            return FAULT_ROSCO, 0.0, 0.0
        pitch_rad = float(swap[44])
        torque = float(swap[46])
        carry[K_ROSCO_PITCH] = pitch_rad
        carry[K_ROSCO_TORQUE] = torque
        if not (math.isfinite(pitch_rad) and math.isfinite(torque)):
            return FAULT_ROSCO_VALUE, 0.0, 0.0
    icarry[I_ROSCO_STEPS] = n + 1
    return OK, carry[K_ROSCO_PITCH] * RAD_TO_DEG, carry[K_ROSCO_TORQUE]


@kernel(inline='always')
def _law_command(kind, y, v_ctrl, x_hat, d_prev, has_nfdo, zeros, prm, tmax, period_s,
                 carry, integral_slot, sl, q):
    """Return ``(code, pitch_ref_deg, generator_torque_ref)`` of one law slot's step.

    The law step's ``compute`` (:mod:`vswt_controller.steps`): SWTC, PI, QFT on their
    kernels with the arguments their objects give them; SMC/QSMC on ``sliding_step`` with
    its arrays ``sl`` (``SlidingBase.kernel_arguments``). ``code`` is OK or a fault.
    """
    if kind == LAW_SWTC:
        return OK, 0.0, swtc_law(y, prm[W_K_OPT], prm[W_DAMPING], prm[W_EFFICIENCY],
                                 prm[W_RATIO], True, tmax)
    if kind == LAW_PI:
        e = _speed_error(y, prm[P_REFERENCE], prm[P_CONVENTION], prm[P_GENERATOR_SIDE],
                         prm[P_GEAR_RATIO])
        if not math.isfinite(e):
            return FAULT_LAW_INPUT, 0.0, 0.0
        pitch, _, integral = pi_law(e, carry[integral_slot], prm[P_SCALE], prm[P_KP],
                                    prm[P_KI], prm[P_LOWER], prm[P_UPPER], period_s,
                                    prm[P_CLAMP] != 0.0)
        carry[integral_slot] = integral
        return OK, pitch, prm[P_RATED_TORQUE]
    if kind == LAW_QFT:
        region2 = prm[Q_REGION] == 2.0
        # QftController.reference: eq. (24) in Region II, the rated speed in Region III
        reference = prm[Q_TSR] * v_ctrl / prm[Q_RADIUS] if region2 else prm[P_REFERENCE]
        e = _speed_error(y, reference, prm[P_CONVENTION], prm[P_GENERATOR_SIDE],
                         prm[P_GEAR_RATIO])
        if not math.isfinite(e):
            return FAULT_LAW_INPUT, 0.0, 0.0
        lti_step(e, q[0], q[1], q[2], prm[Q_D], prm[P_LOWER], prm[P_UPPER],
                 prm[P_CLAMP] != 0.0, q[3], q[4], q[5], q[6], q[7])
        if region2:
            return OK, prm[Q_MIN_PITCH], q[7][0]
        return OK, q[7][0] * prm[P_SCALE], prm[P_RATED_TORQUE]
    d = d_prev if (has_nfdo and prm[S_USE_DISTURBANCE] != 0.0) else zeros
    sliding_step(y, v_ctrl, x_hat, d, sl[0], sl[1], sl[2], sl[3], sl[4], sl[5], sl[6], sl[7],
                 sl[8], sl[9], sl[10], sl[11], sl[12], sl[13], sl[14], sl[15], sl[16], sl[17])
    if sl[17][D_OK] == 0.0:
        return FAULT_LAW, 0.0, 0.0
    return OK, sl[0][0], sl[0][1]


@kernel
def fused_steps(k0, k1, base, period_ns, flags, limits, carry, icarry, plant_wind, hub_wind,
                noise, x, sim_c, out_c, work, outputs, dist, applied, new_state,
                anemometer_buf, estimator_buf, estimator_x,
                smo_buf, nfdo_buf, x_hat, d_prev, law_prm, sl1, sl2, q1, q2, zeros1, zeros2,
                fit1, fit2, discon, ro, open_pitch, open_torque, true_wind, control_wind,
                speed, command, truth, state_estimate, disturbance_estimate, counts):
    """Run steps ``k0`` .. ``k1 - 1`` of the core engine's loop, in its order.

    The order of :meth:`vswt_bringup.engine.CoreLoop.run`: the wind of t_k (``plant_wind``
    and ``hub_wind`` hold the chunk's from step ``base`` on); the plant's measurement and
    truth of t_k; the control side's wind of t_k (true, the anemometer's reading or the
    estimator's v_hat); the SMO, then the NFDO, on the command and wind of t_{k-1}; the law
    (a full-range law: its region switch, the sub-law of the region, the command transfer,
    the idle sliding law's wind fit); the command clipped; the plant's checks and its RK4
    over the period. Row k of each recorded array receives what the Python loop appends at
    step k; ``counts`` (per topic, :data:`COLUMNS` order) the rows written. Returns
    ``(code, step)``: ``(OK, k1)`` when every step ran.
    """
    source = flags[F_WIND]
    every = flags[F_EVERY]
    full = flags[F_FULL] != 0
    has_smo = flags[F_SMO] != 0
    has_nfdo = flags[F_NFDO] != 0
    has_dist = flags[F_FEEDBACK] != 0 and has_nfdo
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
        v = plant_wind[k - base]
        v_hub = hub_wind[k - base]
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
        # the law on its inputs of t_k
        if flags[F_LAW] == LAW_OPEN:
            # OpenLoopStep.compute: pitch(t), torque(t) of the chunk, computed by its step
            pitch = open_pitch[k - base]
            torque = open_torque[k - base]
        elif flags[F_LAW] == LAW_ROSCO:
            code, pitch, torque = _rosco_command(stamp * 1e-9, y, v_ctrl, law_prm[0], carry,
                                                 icarry, discon, ro)
            if code != OK:
                return code, k
        elif not full:
            code, pitch, torque = _law_command(flags[F_LAW], y, v_ctrl, x_hat, d_prev,
                                               has_nfdo, zeros1, law_prm[0], tmax, period_s,
                                               carry, K_INTEGRAL, sl1, q1)
            if code != OK:
                return code, k
        else:
            # FullRangeStep.compute: RegionSwitch.update on the control-side wind
            if not math.isfinite(v_ctrl):
                return FAULT_SWITCH_WIND, k
            filtered = carry[K_FILTERED]
            f = filtered + limits[L_ALPHA] * (v_ctrl - filtered)
            region = carry[K_REGION]
            if (region == 2.0 and f > limits[L_UP]) or (region == 3.0 and f < limits[L_DOWN]):
                return PYTHON_STEP, k       # a switch: its hand-over runs in Python
            carry[K_FILTERED] = f
            if region == 2.0:
                code, pitch, torque = _law_command(flags[F_LAW], y, v_ctrl, x_hat, d_prev,
                                                   has_nfdo, zeros1, law_prm[0], tmax,
                                                   period_s, carry, K_INTEGRAL, sl1, q1)
            else:
                code, pitch, torque = _law_command(flags[F_LAW2], y, v_ctrl, x_hat, d_prev,
                                                   has_nfdo, zeros2, law_prm[1], tmax,
                                                   period_s, carry, K_INTEGRAL2, sl2, q2)
            if code != OK:
                return code, k
            pitch = _clip(pitch, min_pitch, max_pitch)
            torque = _clip(torque, -tmax, tmax)
            left = icarry[I_LEFT]                           # CommandTransfer.apply
            if left > 0:
                w = left / flags[F_TRANSFER_STEPS]
                icarry[I_LEFT] = left - 1
                pitch = pitch + w * carry[K_OFFSET0]
                torque = torque + w * carry[K_OFFSET1]
            pitch = _clip(pitch, min_pitch, max_pitch)
            torque = _clip(torque, -tmax, tmax)
            if flags[F_IDLE_FIT] != 0:      # SlidingFullStep.idle: the other law's wind fit
                if region == 2.0:
                    differentiate(v_ctrl, sl2[6], sl2[7], sl2[8], sl2[9], fit2)
                else:
                    differentiate(v_ctrl, sl1[6], sl1[7], sl1[8], sl1[9], fit1)
            carry[K_LAST0] = pitch
            carry[K_LAST1] = torque
        # the command clipped (saturate_output)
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


def _kinds():
    """Return law step class -> kernel kind, and the full-range step classes."""
    from vswt_controller.steps import (
        OpenLoopStep,
        PiStep,
        QftFullStep,
        QftStep,
        QsmcFullStep,
        QsmcStep,
        RoscoStep,
        SmcFullStep,
        SmcStep,
        SwtcPiStep,
        SwtcStep,
    )
    kinds = {SwtcStep: LAW_SWTC, PiStep: LAW_PI, QftStep: LAW_QFT, SmcStep: LAW_SLIDING,
             QsmcStep: LAW_SLIDING, RoscoStep: LAW_ROSCO, OpenLoopStep: LAW_OPEN}
    return kinds, (SwtcPiStep, QftFullStep, SmcFullStep, QsmcFullStep)


def unsupported(loop) -> str | None:
    """Return why the compiled loop cannot run the steps of ``loop`` (a CoreLoop), or None.

    ``VSWT_ENGINE_KERNEL=0`` in the environment keeps every step in Python.
    """
    import os
    if os.environ.get('VSWT_ENGINE_KERNEL', '1').strip() in ('0', 'false', 'no', 'off'):
        return 'VSWT_ENGINE_KERNEL=0'
    if not (loop.wind.publish_control_wind or loop.anemometer is not None
            or loop.estimator is not None):
        return 'no source of the control-side wind'
    kinds, full_range = _kinds()
    kind = type(loop.law)
    if kind in full_range:
        subs = [type(sub) for sub in loop.law.laws.values()]
    elif kind in kinds:
        subs = [kind]
    else:
        return f'the law {loop.controller!r} has no compiled loop'
    if any(sub not in kinds for sub in subs):
        return f'a sub-law of {loop.controller!r} has no compiled loop'
    sliding = any(kinds[sub] == LAW_SLIDING for sub in subs)
    if sliding and (loop.smo is None or loop.nfdo is None):
        return f'{loop.controller!r} runs without the SMO and the NFDO'
    if loop.nfdo is not None and loop.smo is None:
        return 'the NFDO without the SMO'
    if not (sliding or kinds.get(kind) == LAW_OPEN) and (loop.smo or loop.nfdo) is not None:
        return f'{loop.controller!r} with observers in the graph'
    periods = [loop.plant.period_s] + [s.period_s for s in (loop.smo, loop.nfdo)
                                       if s is not None]
    if any(p != loop.period_s for p in periods):
        return 'a node with another control period'
    if kinds.get(kind) == LAW_ROSCO and loop.law.held_state()[3]:
        return 'ROSCO failed'
    return None


def _like(a) -> np.ndarray:
    """Return a small array of ``a``'s type for numba (a law's array the kernel never reads)."""
    return np.zeros((1,) * a.ndim, dtype=a.dtype)


def _no_discon(*args) -> None:
    """Stand in for DISCON when the law is another (never called)."""
    raise AssertionError('DISCON called without ROSCO')


#: DISCON's type for the kernel, and what it is given when the law is not ROSCO: a
#: function of the same type that is never called, and arrays of ROSCO's types.
_DISCON_TYPE = ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * 5))
_NO_DISCON = _DISCON_TYPE(_no_discon)
_NO_ROSCO = (np.zeros(1, dtype=np.float32), np.zeros(1, dtype=np.int32),
             np.zeros(1, dtype=np.uint8), np.zeros(1, dtype=np.uint8), np.zeros(1, dtype=np.uint8))

#: What the kernel is given for a slot's QFT arrays when its law is another (never read).
_QFT_DUMMIES = (np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int64),
                np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(2))
_SLIDING_DUMMIES: tuple | None = None


def _sliding_dummies(loop) -> tuple:
    """Return arrays of the types of a sliding law's, for a slot whose law is another."""
    global _SLIDING_DUMMIES
    if _SLIDING_DUMMIES is None:
        from vswt_controller.qsmc import QsmcController
        law = QsmcController(loop.turbine, 2, None, loop.period_s)
        _SLIDING_DUMMIES = tuple(_like(a) for a in law.kernel_arguments())
    return _SLIDING_DUMMIES


class FusedRun:
    """The steps after step 0 of a :class:`~vswt_bringup.engine.CoreLoop`, compiled.

    Built after step 0 ran in Python: it takes the step objects' buffers as they are, the
    state the Python loop carries (the held command, the wind of t_{k-1}, the NFDO's
    estimate) and the rows recorded so far, and hands the state back when it ends.
    """

    def __init__(self, loop):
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
        kinds, full_range = _kinds()
        law = loop.law
        self.full = type(law) in full_range
        self.subs = [law.laws[2], law.laws[3]] if self.full else [law]
        self.flags = np.zeros(FLAGS_SIZE, dtype=np.int64)
        self.flags[F_LAW] = kinds[type(self.subs[0])]
        self.flags[F_LAW2] = kinds[type(self.subs[-1])]
        self.flags[F_FULL] = self.full
        self.flags[F_IDLE_FIT] = self.full and kinds[type(self.subs[0])] == LAW_SLIDING
        self.flags[F_SMO] = loop.smo is not None
        self.flags[F_NFDO] = loop.nfdo is not None
        self.flags[F_FEEDBACK] = loop.smo is not None and bool(loop.smo.feedback)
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
        if self.full:
            switch = law.switch
            self.limits[L_UP], self.limits[L_DOWN] = switch.up, switch.down
            self.limits[L_ALPHA] = switch.alpha
            self.flags[F_TRANSFER_STEPS] = law.transfer.steps
        self.carry = np.zeros(CARRY_SIZE)
        self.icarry = np.zeros(ICARRY_SIZE, dtype=np.int64)
        self.law_prm = np.zeros((2, LAW_PRM_SIZE))
        self.winds = (np.empty(CHUNK), np.empty(CHUNK))
        self.flags[F_WIND] = (WIND_TRUE if loop.wind.publish_control_wind
                              else WIND_ANEMOMETER if loop.anemometer is not None
                              else WIND_ESTIMATOR)
        self.sensor = loop.anemometer.sensor if loop.anemometer is not None else None
        if self.sensor is not None:
            self.flags[F_EVERY] = self.sensor.every
            self.anemometer_buf = self.sensor.buffer
        else:
            self.flags[F_EVERY] = 1
            self.anemometer_buf = np.zeros(1)
        if loop.estimator is not None and self.flags[F_WIND] == WIND_ESTIMATOR:
            est = loop.estimator.estimator
            self.estimator_buf, self.estimator_x = est.buffer, est.state
        else:
            self.estimator_buf, self.estimator_x = np.zeros(1), np.zeros(3)
        self.smo_buf = loop.smo.observer.buffer if loop.smo is not None else np.zeros((9, 1))
        self.nfdo_buf = (loop.nfdo.observer.buffer if loop.nfdo is not None
                         else np.zeros((12, 1)))
        x, sim_constants, work = plant.sim.kernel_buffers()
        self.plant_buffers = (x, sim_constants, plant.output_constants, work, np.empty(9),
                              np.empty(8), np.empty(2), np.empty(8))
        self.x_hat, self.d_prev = np.zeros(8), np.zeros(8)
        self.no_noise = np.zeros(0)
        self.discon, self.ro = _NO_DISCON, _NO_ROSCO
        self.open_loop = (np.zeros(CHUNK), np.zeros(CHUNK))
        #: Steps whose law ran in Python (a full-range law's switches of region).
        self.python_steps = 0
        self._load()

    # -- the state, from the objects and back ----------------------------------------------
    def _load(self) -> None:
        """Take the state the step objects and the loop hold (after step 0, or a Python step)."""
        loop, c = self.loop, self.carry
        plant = loop.plant
        c[K_U0], c[K_U1] = (float(v) for v in loop.u_held)
        c[K_WIND_PREV] = loop.wind_prev
        c[K_APPLIED0], c[K_APPLIED1] = (float(a) for a in plant.applied)
        c[K_SATURATED] = 1.0 if plant.saturated else 0.0
        c[K_SIM_TIME] = plant.sim.time
        if loop.smo is not None:
            obs = loop.smo.observer
            c[K_SMO_Y], c[K_SMO_TIME] = obs.last_measurement, obs.time
            c[K_INNOVATION] = obs.innovation
        if loop.nfdo is not None:
            c[K_NFDO_TIME] = loop.nfdo.observer.time
        if self.sensor is not None:
            self.icarry[I_ANEMOMETER_STEPS] = self.sensor.steps_taken
        if loop.x_hat is not None:
            self.x_hat[:] = loop.x_hat
        if loop.disturbance is not None:
            self.d_prev[:] = loop.disturbance
        slots = []
        for i, sub in enumerate(self.subs):
            slots.append(self._slot(i, sub))
        if len(slots) == 1:
            slots.append((_sliding_dummies(loop), _QFT_DUMMIES, np.zeros(8), np.zeros(1)))
        (self.sl1, self.q1, self.zeros1, self.fit1), (self.sl2, self.q2, self.zeros2,
                                                      self.fit2) = slots
        if self.full:
            law = loop.law
            c[K_FILTERED], c[K_REGION] = law.switch.filtered_wind, law.switch.region
            c[K_OFFSET0], c[K_OFFSET1] = law.transfer.offset
            c[K_LAST0], c[K_LAST1] = law.last
            self.icarry[I_LEFT] = law.transfer.left

    def _slot(self, i: int, sub) -> tuple:
        """Fill row ``i`` of :attr:`law_prm` from law step ``sub``; return its arrays.

        ``(sliding arrays, QFT arrays, zeros, wind-fit output)`` of :func:`_law_command`.
        """
        from vswt_controller.steps import OpenLoopStep, PiStep, QftStep, RoscoStep, SwtcStep
        loop = self.loop
        if isinstance(sub, OpenLoopStep):
            pass                        # its commands are computed chunk by chunk (run)
        elif isinstance(sub, RoscoStep):
            self._rosco_arguments(i, sub)
        elif isinstance(sub, SwtcStep):
            self._swtc_arguments(i, sub.law)
        elif isinstance(sub, PiStep):
            self._pi_arguments(i, sub.law)
        elif isinstance(sub, QftStep):
            return (_sliding_dummies(loop), self._qft_arguments(i, sub.law), np.zeros(8),
                    np.zeros(1))
        else:
            law = sub.law
            zeros = law.disturbance_input
            self.law_prm[i, S_USE_DISTURBANCE] = zeros is None
            return (law.kernel_arguments(), _QFT_DUMMIES,
                    np.zeros(8) if zeros is None else zeros,
                    np.empty(law.wind_derivatives.order + 1))
        return _sliding_dummies(loop), _QFT_DUMMIES, np.zeros(8), np.zeros(1)

    def _rosco_arguments(self, i: int, step) -> None:
        """Fill row ``i`` of :attr:`law_prm`, the carry and DISCON's arguments from ``step``."""
        rosco = step.rosco
        self.discon, swap, fail, infile, outname, message, constants = rosco.kernel_arguments()
        self.ro = (swap, fail, infile, outname, message)
        prm = self.law_prm[i]
        prm[R_EVERY] = step.call_every
        prm[R_DT], prm[R_MESSAGE_LENGTH], prm[R_INFILE_LENGTH] = constants[:3]
        prm[R_OUTNAME_LENGTH], prm[R_BLADES] = constants[3:]
        prm[P_GEAR_RATIO] = self.loop.turbine.gear_ratio
        pitch_rad, torque, steps, _ = step.held_state()
        self.carry[K_ROSCO_PITCH], self.carry[K_ROSCO_TORQUE] = pitch_rad, torque
        self.icarry[I_ROSCO_STEPS], self.icarry[I_ROSCO_CALLS] = steps, rosco.calls

    def _swtc_arguments(self, i: int, law) -> None:
        """Fill row ``i`` of :attr:`law_prm` as ``swtc_torque`` calls ``swtc_law``."""
        from vswt_controller.swtc import optimal_gain
        turbine, prm = self.loop.turbine, self.law_prm[i]
        prm[W_K_OPT] = float(optimal_gain(turbine, law))
        prm[W_DAMPING] = float(law.drivetrain_damping)
        prm[W_EFFICIENCY] = float(law.efficiency)
        prm[W_RATIO] = float(turbine.gear_ratio if law.torque_side == 'generator' else 1.0)

    def _pi_arguments(self, i: int, law) -> None:
        """Fill row ``i`` of :attr:`law_prm` and its integral as ``pitch_demand`` does."""
        from vswt_controller.qft import ERROR_CONVENTIONS, ERROR_SIDES
        settings, turbine, prm = law.pi, self.loop.turbine, self.law_prm[i]
        if settings.error not in ERROR_CONVENTIONS or settings.error_side not in ERROR_SIDES:
            raise ValueError(f'pi: error {settings.error!r} on side {settings.error_side!r}')
        if law.period != self.loop.period_s:
            raise ValueError('pi: its period is not the loop\'s')
        prm[P_KP], prm[P_KI], prm[P_SCALE] = settings.kp, settings.ki, law.scale
        prm[P_LOWER], prm[P_UPPER] = turbine.min_pitch_deg, turbine.max_pitch_deg
        prm[P_CLAMP] = settings.anti_windup == 'clamp'
        prm[P_RATED_TORQUE] = float(turbine.rated_generator_torque)
        prm[P_REFERENCE] = turbine.rated_rotor_speed
        self._error_convention(prm, settings)
        self.carry[K_INTEGRAL if i == 0 else K_INTEGRAL2] = float(law.integral)

    def _qft_arguments(self, i: int, law) -> tuple:
        """Fill row ``i`` of :attr:`law_prm` as ``QftController.step`` does; its arrays."""
        from vswt_controller.qft import ERROR_CONVENTIONS, ERROR_SIDES
        settings, turbine, prm = law.qft, self.loop.turbine, self.law_prm[i]
        if settings.error not in ERROR_CONVENTIONS or settings.error_side not in ERROR_SIDES:
            raise ValueError(f'qft: error {settings.error!r} on side {settings.error_side!r}')
        (Ad, Bd, Cd, Dd, lower, upper, clamp, modes, state, new, scratch,
         out) = law.filter.kernel_arguments()
        prm[Q_REGION], prm[Q_D] = law.region, Dd
        prm[P_LOWER], prm[P_UPPER], prm[P_CLAMP] = lower, upper, clamp
        prm[P_SCALE] = law.scale
        prm[P_RATED_TORQUE] = float(turbine.rated_generator_torque)
        prm[P_REFERENCE] = float(turbine.rated_rotor_speed)
        prm[Q_TSR], prm[Q_RADIUS] = turbine.optimal_tip_speed_ratio, turbine.rotor_radius
        prm[Q_MIN_PITCH] = float(turbine.min_pitch_deg)
        self._error_convention(prm, settings)
        return Ad, Bd, Cd, modes, state, new, scratch, out

    def _error_convention(self, prm: np.ndarray, settings) -> None:
        prm[P_CONVENTION] = 1.0 if settings.error == 'measured_minus_reference' else -1.0
        prm[P_GENERATOR_SIDE] = settings.error_side == 'generator'
        prm[P_GEAR_RATIO] = self.loop.turbine.gear_ratio

    def _hand_back(self, last_wind: float | None = None) -> None:
        """Hand the step objects and the loop the state and the rows the kernel holds."""
        from vswt_controller.steps import PiStep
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
        for i, sub in enumerate(self.subs):
            if isinstance(sub, PiStep):
                sub.law.integral = float(c[K_INTEGRAL if i == 0 else K_INTEGRAL2])
        if self.flags[F_LAW] == LAW_ROSCO:
            step = loop.law
            failed = int(self.ro[1][0]) < 0 or not (math.isfinite(c[K_ROSCO_PITCH])
                                                    and math.isfinite(c[K_ROSCO_TORQUE]))
            step.set_held_state(c[K_ROSCO_PITCH], c[K_ROSCO_TORQUE],
                                int(self.icarry[I_ROSCO_STEPS]), failed)
            step.rosco.after_kernel(int(self.icarry[I_ROSCO_CALLS]), self.ro[1], self.ro[4])
        if self.full:
            law = loop.law
            law.switch.filtered_wind = float(c[K_FILTERED])
            law.last = (float(c[K_LAST0]), float(c[K_LAST1]))
            law.transfer.left = int(self.icarry[I_LEFT])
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

    # -- the run ---------------------------------------------------------------------------
    def run(self, k_start: int, progress: bool) -> int | None:
        """Run steps ``k_start`` .. N-1; return an exit code if the run ended early, else None."""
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
                    self._hand_back()
                    return code
            base = k
            k_end = min(n, (k // CHUNK + 1) * CHUNK)
            for i, kk in enumerate(range(k, k_end)):
                plant_wind[i], hub_wind[i] = speeds(kk * period_ns)
            noise = self._noise(k, k_end)
            if self.flags[F_LAW] == LAW_OPEN:      # OpenLoopStep.compute's pitch(t), torque(t)
                pitch_of, torque_of = loop.law.pitch, loop.law.torque
                open_pitch, open_torque = self.open_loop
                for i, kk in enumerate(range(k, k_end)):
                    t = kk * period_ns * 1e-9
                    open_pitch[i], open_torque[i] = pitch_of(t), torque_of(t)
            while k < k_end:
                code, at = fused_steps(
                    k, k_end, base, period_ns, self.flags, self.limits, self.carry,
                    self.icarry, plant_wind, hub_wind, noise, *self.plant_buffers,
                    self.anemometer_buf, self.estimator_buf, self.estimator_x, self.smo_buf,
                    self.nfdo_buf, self.x_hat, self.d_prev, self.law_prm, self.sl1,
                    self.sl2, self.q1, self.q2, self.zeros1, self.zeros2, self.fit1,
                    self.fit2, self.discon, self.ro, *self.open_loop, *tables, self.counts)
                if code == OK:
                    k = k_end
                    break
                self._hand_back(float(plant_wind[at - base]))
                if code != PYTHON_STEP:
                    return self._fault(code, at)
                self.python_steps += 1
                fault = self._python_law_step(at)
                if fault is not None:
                    self._hand_back()
                    return fault
                self._load()
                k = at + 1
        self._hand_back(float(plant_wind[(n - 1) - base]) if n > k_start else None)
        return None

    def _python_law_step(self, k: int) -> int | None:
        """Run the law's and the plant's part of step ``k`` in Python (a region switch).

        What the Python loop does after the observers: the law on its inputs of t_k, the
        command clipped and recorded, the plant's checks and integration, the held command.
        Returns the exit code of a fault, or None.
        """
        from vswt_controller.steps import ControllerFault, saturate_output
        from vswt_observers.steps import held_command
        loop = self.loop
        stamp = k * loop.period_ns
        inputs = loop.inputs
        inputs['rotor_speed'] = float(self.tables[topics.ROTOR_SPEED][k, 0])
        inputs['wind'] = v_ctrl = float(self.tables[topics.WIND][k, 0])
        if loop.smo is not None:
            inputs['state_estimate'] = self.x_hat.copy()
        if loop.nfdo is not None:
            inputs['disturbance_estimate'] = self.d_prev.copy()
        try:
            pitch, torque = loop.law.compute(stamp * 1e-9, inputs)
        except ControllerFault as exc:
            return loop.stop(k, loop.controller, f'{loop.controller}: {exc}')
        pitch, torque = saturate_output(loop.turbine, pitch, torque)
        self.tables[topics.COMMAND][k] = pitch, torque
        self.counts[TOPIC_ORDER.index(topics.COMMAND)] = k + 1
        fault = loop.plant.apply(stamp, pitch, torque, loop.controller)
        if fault is not None:
            return loop.stop(k, 'plant', fault)
        loop.u_held = held_command(loop.turbine, pitch, torque)
        loop.wind_prev = v_ctrl
        return None

    def _noise(self, k: int, k_end: int) -> np.ndarray:
        """Draw the anemometer's noise of its samples among steps ``k`` .. ``k_end - 1``."""
        self.icarry[I_NOISE] = 0
        if self.sensor is None:
            return self.no_noise
        every, first = self.sensor.every, int(self.icarry[I_ANEMOMETER_STEPS])
        samples = sum(1 for i in range(k_end - k) if (first + i) % every == 0)
        return self.sensor.noise_of_samples(samples)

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
        if fault == FAULT_ESTIMATE:
            state = loop.estimator.estimator.state
            reason = estimate_fault('wind_estimator', stamp, loop.period_ns,
                                    np.array([float(state[1] + state[2])]))
            return loop.stop(k, 'wind_estimator', reason or 'estimate is not finite')
        if fault == FAULT_EKF:
            raise ValueError(loop.estimator.estimator.divergence_message())
        if fault == FAULT_NFDO_INPUT:
            raise ValueError(f'x_next must be 8 finite numbers, got {self.x_hat.tolist()}')
        if fault == FAULT_ROSCO:             # RoscoStep.compute: ROSCO's error, a fault
            exc = loop.law.rosco.failure(stamp * 1e-9)
            return loop.stop(k, loop.controller, f'{loop.controller}: {exc}')
        if fault == FAULT_ROSCO_VALUE:
            pitch_rad, torque, _, _ = loop.law.held_state()
            return loop.stop(k, loop.controller,
                             f'{loop.controller}: ROSCO returned a non-finite command at t = '
                             f'{stamp * 1e-9:g} s (pitch {pitch_rad}, torque {torque})')
        if fault == FAULT_SWITCH_WIND:
            wind = float(self.tables[topics.WIND][k, 0])
            raise ValueError(f'the control-side wind {wind!r} must be finite')
        if fault == FAULT_LAW_INPUT:            # the error of the comparator's input
            raise ValueError(f'{loop.controller}: the speed error of step {k} is not finite '
                             f'(control-side wind {self.tables[topics.WIND][k, 0]!r})')
        if fault == FAULT_LAW:
            from vswt_controller.smc import D_S_BAR
            region = int(self.carry[K_REGION]) if self.full else 0
            law = (self.subs[0] if region != 3 else self.subs[-1]).law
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
    """Return one recorded row (a tuple, the disturbance vector a list in it) as a flat list."""
    out: list = []
    for value in row:
        if isinstance(value, list):
            out.extend(value)
        else:
            out.append(value)
    return out

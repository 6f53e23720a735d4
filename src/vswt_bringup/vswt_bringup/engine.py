"""The core engine: a run's nodes stepped in one process, without ROS (``--engine core``).

The graph is the product: every node in its own process, messages over DDS, a clock, a
recorder and a bag. The core engine is its accelerator for campaigns and studies: it
builds the same nodes' ROS-free steps (:mod:`vswt_wind.steps`, :mod:`vswt_plant.steps`,
:mod:`vswt_observers.steps`, :mod:`vswt_controller.steps`) from the same validated
parameters (:class:`vswt_bringup.launch.Graph`) and calls them in the order the data
flows through the graph, one step after the other:

1. the wind of ``t_k``: the plant's and the hub point's (``/truth/wind``; ``/wind`` too with
   ``wind_measurement: true``);
2. the plant's measurement of ``t_k`` (``/rotor_speed``, ``/truth/plant_state``);
3. the control side's wind of ``t_k`` (the anemometer on the hub wind and truth of ``t_k``, or the
   estimator on ``omega_r(t_k)`` and the command of ``t_{k-1}``);
4. the SMO, then the NFDO (on x_hat(t_k)), each on the command of ``t_{k-1}`` as the plant
   held it and the control wind of ``t_{k-1}``;
5. the law on its inputs of ``t_k``, clipped to the actuator limits (``/command``);
6. the plant's integration over [t_k, t_k + T] with that command and the wind held.

Each value is the float64 a message would carry, so the engine's numbers equal the
graph's bit for bit (``tests/integration/test_engine_equality.py``). A fault stops the run
at its step with the clock's message and exit code 3; a stop signal ends it with
``128 + N``. Nothing here imports rclpy.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.exit_codes import ExitCode
from vswt_common.simtime import period_to_ns
from vswt_common.state import STATE_NAMES

from . import children

#: Exit code of a run stopped by a node's fault (the clock's EXIT_FAULT).
EXIT_FAULT = ExitCode.FAULT

#: Fields of the topics the engine records, in message order.
WIND_FIELDS = ('wind_speed', 'hub_wind_speed')
COMMAND_FIELDS = ('pitch_ref_deg', 'generator_torque_ref')


class Recording:
    """What the engine's run produced, topic by topic: rows of floats, or arrays, by step.

    The Python loop appends each message's values to :attr:`rows` (a tuple a message, the
    disturbance vector as a list); the compiled loop (:mod:`.engine_kernel`) writes them into
    :attr:`arrays` (a row a message, the vector flattened, :func:`column_slices`). Read
    either through :meth:`count`, :meth:`column` and :meth:`series`.
    """

    def __init__(self):
        self.rows: dict[str, list] = {}
        self.arrays: dict[str, np.ndarray] = {}

    def add(self, topic: str, row) -> None:
        """Append the values of one message of ``topic`` (the next step's)."""
        self.rows.setdefault(topic, []).append(row)

    def topics(self) -> list[str]:
        """Return the topics that hold at least one message."""
        return [t for t in FIELDS_OF if self.count(t)]

    def count(self, topic: str) -> int:
        """Return the number of messages of ``topic``."""
        if topic in self.arrays:
            return len(self.arrays[topic])
        return len(self.rows.get(topic, ()))

    def column(self, topic: str, name: str) -> np.ndarray:
        """Return the values of field ``name`` of every message of ``topic``.

        float64, shape (n,); (n, 8) for the disturbance vector.
        """
        i = FIELDS_OF[topic].index(name)
        if topic in self.arrays:
            start, width = column_slices(topic)[i]
            table = self.arrays[topic]
            return table[:, start] if width == 1 else table[:, start:start + width]
        col = [r[i] for r in self.rows.get(topic, ())]
        width = FIELD_WIDTHS.get(name, 1)
        return (np.array(col, dtype=float) if width == 1
                else np.array(col, dtype=float).reshape(-1, width))

    def series(self, wanted: dict[str, dict[str, int]] | None = None, period_ns: int = 0):
        """Return topic -> :class:`vswt_analysis.series.Series`, as :func:`load_series` would.

        ``wanted`` as :data:`vswt_analysis.series.TOPIC_FIELDS` (default
        :data:`~vswt_analysis.series.RUN_FIELDS`); time is ``sec + nanosec * 1e-9`` of each
        stamp, as the bag loader's ``seconds='header'``.
        """
        from vswt_analysis.series import NS, RUN_FIELDS, Series
        wanted = RUN_FIELDS if wanted is None else wanted
        out = {}
        for topic, fields in wanted.items():
            n = self.count(topic) if topic in FIELDS_OF else 0
            names = FIELDS_OF.get(topic)
            stamps = np.arange(n, dtype=np.int64) * period_ns
            values = {}
            for name, width in fields.items():
                if names is None or name not in names:
                    values[name] = np.full((n,) if width == 1 else (n, width), np.nan)
                    continue
                col = self.column(topic, name)
                values[name] = (np.array(col, dtype=float) if width == 1
                                else np.array(col, dtype=float).reshape(-1, width))
            s = Series(stamps, values)
            s.time = stamps // NS + (stamps % NS) * 1e-9
            out[topic] = s
        return out


def _fields_of() -> dict[str, tuple[str, ...]]:
    from vswt_plant.steps import TRUTH_FIELDS
    return {
        topics.TRUE_WIND: WIND_FIELDS, topics.WIND: WIND_FIELDS,
        topics.ROTOR_SPEED: ('rotor_speed',), topics.COMMAND: COMMAND_FIELDS,
        topics.PLANT_STATE: TRUTH_FIELDS,
        topics.STATE_ESTIMATE: STATE_NAMES + ('innovation',),
        topics.DISTURBANCE_ESTIMATE: ('disturbance', 'norm'),
    }


#: Step topic -> the names of its message fields the core engine records.
FIELDS_OF = _fields_of()

#: Fields of more than one value (a fixed array of the message): their width.
FIELD_WIDTHS = {'disturbance': 8}


def column_slices(topic: str) -> list[tuple[int, int]]:
    """``(first column, width)`` of each field of ``topic`` in a row of :attr:`Recording.arrays`."""
    out, start = [], 0
    for name in FIELDS_OF[topic]:
        width = FIELD_WIDTHS.get(name, 1)
        out.append((start, width))
        start += width
    return out


def check_core(graph, options) -> None:
    """Refuse, in one line, what the core engine cannot run."""
    if graph.external:
        raise ConfigError('a user controller (--controller-cmd, --controller external or a '
                          'cmd: entry) runs only in the graph; use --engine graph')
    for given, what in ((options.composed, '--composed'), (options.only, '--only'),
                        (options.realtime is not None, '--realtime'),
                        (options.rt_priority is not None, '--rt-priority'),
                        (options.live_port is not None, '--live'),
                        (options.domain_id is not None, '--domain-id')):
        if given:
            raise ConfigError(f'{what} is an option of the node graph; the core engine runs '
                              f'in one process without ROS: drop {what} or use --engine graph')


class CoreLoop:
    """The run's node steps, built from their setups, and the loop that steps them."""

    def __init__(self, graph, setups: dict):
        from vswt_common.nodes import law_step_class
        from vswt_controller.steps import saturate_output
        from vswt_observers.steps import held_command
        from vswt_plant.steps import AnemometerStep, PlantStep
        from vswt_wind.steps import WindStep
        self.setups = setups
        clock = setups['clock'].values
        self.period_ns = period_to_ns(clock['control_period'])
        self.period_s = self.period_ns * 1e-9
        self.steps = max(1, int(round(clock['horizon'] * 1e9 / self.period_ns)))
        self.turbine = setups['plant'].turbine
        self.wind = WindStep(setups['wind'])
        self.plant = PlantStep(setups['plant'])
        self.measurement = graph.wind_measurement
        self.anemometer = (AnemometerStep(setups['anemometer'])
                           if 'anemometer' in setups else None)
        self.estimator = None
        self.smo = self.nfdo = None
        if 'wind_estimator' in graph.control_nodes:
            from vswt_observers.steps import WindEstimatorStep
            self.estimator = WindEstimatorStep(setups['wind_estimator'], self.period_s)
        if 'smo' in graph.control_nodes:
            from vswt_observers.steps import SmoStep
            self.smo = SmoStep(setups['smo'], self.period_s)
        if 'nfdo' in graph.control_nodes:
            from vswt_observers.steps import NfdoStep
            self.nfdo = NfdoStep(setups['nfdo'], self.period_s)
        self.controller = graph.controller
        self.law = law_step_class(graph.controller)(setups[graph.controller],
                                                    graph.controller, self.period_s)
        self._saturate = saturate_output
        self._held = held_command
        self.recording = Recording()
        self.steps_done = 0
        self.message = ''
        self.fault: tuple[str, str] | None = None     # (node, reason) of a fault
        #: Why the steps after step 0 ran in Python (None: in the compiled loop).
        self.fused_reason: str | None = 'a run of one step'
        #: Steps of the compiled loop whose law ran in Python (a full-range law's switches).
        self.python_law_steps = 0

    def close(self) -> None:
        """Release the law's resources (ROSCO's library)."""
        self.law.close()

    def _stop(self, k: int, node: str, reason: str) -> int:
        self.fault = (node, reason)
        self.message = (f'run stopped at step {k} (t = {k * self.period_ns * 1e-9:.3f} s) '
                        f'by {node}: {reason}')
        self.steps_done = k
        return EXIT_FAULT

    def run(self, progress: bool = False) -> int:
        """Step the whole horizon; return the exit code (0, 3 on a fault, 128 + N stopped).

        Step 0 runs in Python (it starts the observers and the law); the steps after it run
        in the compiled loop of :mod:`.engine_kernel` when the run is one it covers
        (:func:`.engine_kernel.unsupported` names why not), else in Python too.
        """
        self._t_report = time.monotonic() + 10.0
        self._carry_init()
        code = self._python_steps(0, min(1, self.steps), progress)
        if code is not None:
            return code
        if self.steps > 1:
            from . import engine_kernel
            self.fused_reason = engine_kernel.unsupported(self)
            if self.fused_reason is None:
                fused = engine_kernel.FusedRun(self)
                code = fused.run(1, progress)
                self.python_law_steps = fused.python_steps
            else:
                code = self._python_steps(1, self.steps, progress)
            if code is not None:
                return code
        self.steps_done = self.steps
        return 0

    def _carry_init(self) -> None:
        """Set the state that passes from one step to the next, before step 0."""
        rec = self.recording.rows
        for topic in FIELDS_OF:
            rec.setdefault(topic, [])
        self.inputs: dict = {}
        # the command held over the last period; none before step 0 (the observers start
        # from the measurement there, start(), and read it from step 1 on)
        self.u_held = np.full(2, np.nan)
        self.wind_prev = float('nan')
        self.disturbance: np.ndarray | None = None
        self.x_hat: np.ndarray | None = None

    def check_stop(self, k: int, progress: bool) -> int | None:
        """Return the exit code of a stop request (None: go on); print the progress line."""
        if children.stop_requested():
            self.steps_done = k
            signum = children.stop_signal()
            self.message = (f'stopped by {children.signal_name(signum)}' if signum
                            else 'stopped')
            return children.stop_exit_code()
        if progress and time.monotonic() > self._t_report:
            self._t_report += 10.0
            print(f'vswt run: core engine, step {k} of {self.steps}', file=sys.stderr,
                  flush=True)
        return None

    def stop(self, k: int, node: str, reason: str) -> int:
        """Stop the run at step ``k`` on ``node``'s fault; return the fault's exit code."""
        return self._stop(k, node, reason)

    def _python_steps(self, k_start: int, k_end: int, progress: bool) -> int | None:
        """Step ``k_start`` .. ``k_end - 1`` in Python; an exit code if the run ended."""
        from vswt_controller.steps import ControllerFault
        from vswt_observers.steps import estimate_fault
        rec = self.recording.rows
        true_wind, control_wind = rec[topics.TRUE_WIND], rec[topics.WIND]
        speed_rows, truth_rows = rec[topics.ROTOR_SPEED], rec[topics.PLANT_STATE]
        command_rows = rec[topics.COMMAND]
        se_rows, de_rows = rec[topics.STATE_ESTIMATE], rec[topics.DISTURBANCE_ESTIMATE]
        wind, plant, law, smo, nfdo = self.wind, self.plant, self.law, self.smo, self.nfdo
        anemometer, estimator = self.anemometer, self.estimator
        saturate, held, turbine = self._saturate, self._held, self.turbine
        period_ns, controller = self.period_ns, self.controller
        publish_control = wind.publish_control_wind
        inputs = self.inputs
        u_held, wind_prev = self.u_held, self.wind_prev
        disturbance: Any = self.disturbance
        x_hat: Any = self.x_hat
        for k in range(k_start, k_end):
            if k % 1000 == 0:
                code = self.check_stop(k, progress)
                if code is not None:
                    return code
            stamp = k * period_ns
            v, v_hub = wind.speeds(stamp)
            true_wind.append((v, v_hub))
            y, truth = plant.measure(stamp, v)
            speed_rows.append((y,))
            truth_rows.append(truth)
            if publish_control:
                v_ctrl = v
            elif anemometer is not None:
                v_ctrl = v_hub = anemometer.step_hub(v_hub, truth[4], truth[0], truth[5])
            else:
                assert estimator is not None, 'no source of the control-side wind'
                est = estimator.start(y) if k == 0 else estimator.advance(y, u_held)
                fault = estimate_fault(estimator.kind, stamp, period_ns, est)
                if fault is not None:
                    return self._stop(k, estimator.kind, fault)
                v_ctrl = v_hub = float(est[0])
            control_wind.append((v_ctrl, v_hub))
            if smo is not None:
                x_hat = (smo.start(y) if k == 0 else
                         smo.advance(u_held, wind_prev, y, disturbance if smo.feedback
                                     else None))
                fault = estimate_fault(smo.kind, stamp, period_ns, x_hat)
                if fault is not None:
                    return self._stop(k, smo.kind, fault)
                # a new float64 array (the observer's copy): what /state_estimate carries
                se_rows.append((*x_hat.tolist(), smo.innovation))
                inputs['state_estimate'] = x_hat
            if nfdo is not None:
                d = (nfdo.start(x_hat) if k == 0 else nfdo.advance(x_hat, u_held, wind_prev))
                fault = estimate_fault(nfdo.kind, stamp, period_ns, d)
                if fault is not None:
                    return self._stop(k, nfdo.kind, fault)
                disturbance = d             # a new float64 array (the observer's copy)
                de_rows.append((d.tolist(), float(np.linalg.norm(d))))
                inputs['disturbance_estimate'] = disturbance
            inputs['rotor_speed'] = y
            inputs['wind'] = v_ctrl
            try:
                pitch, torque = law.compute(stamp * 1e-9, inputs)
            except ControllerFault as exc:
                return self._stop(k, controller, f'{controller}: {exc}')
            pitch, torque = saturate(turbine, pitch, torque)
            command_rows.append((pitch, torque))
            fault = plant.apply(stamp, pitch, torque, controller)
            if fault is not None:
                return self._stop(k, 'plant', fault)
            u_held = held(turbine, pitch, torque)
            wind_prev = v_ctrl
        self.u_held, self.wind_prev = u_held, wind_prev
        self.disturbance, self.x_hat = disturbance, x_hat
        return None


def run_core(graph, setups: dict, progress: bool = False) -> tuple[int, str, dict, Recording]:
    """Run the graph's nodes in the core engine; return (exit code, message, stats, recording).

    ``stats`` as the clock's (``steps``, ``wall_time``, ``steps_per_second``, ``message``).
    """
    loop = CoreLoop(graph, setups)
    t0 = time.monotonic()
    try:
        code = loop.run(progress)
    finally:
        loop.close()
    wall = time.monotonic() - t0
    if loop.message and code == EXIT_FAULT:
        print(f'vswt-engine: {loop.message}', file=sys.stderr, flush=True)
    stats = {'steps': loop.steps_done, 'wall_time': wall,
             'steps_per_second': loop.steps_done / wall if wall > 0 else 0.0,
             'message': loop.message, 'exit_code': code, 'fault': loop.fault,
             'loop': ('compiled' if loop.fused_reason is None
                      else f'python ({loop.fused_reason})'),
             'python_law_steps': loop.python_law_steps}
    return code, loop.message, stats, loop.recording


def all_fields() -> dict[str, dict[str, int]]:
    """Every field of the step topics the engine produces (topic -> field -> width)."""
    return {topic: {name: (8 if name == 'disturbance' else 1) for name in names}
            for topic, names in FIELDS_OF.items()}


def compare_to_bag(recording: Recording, bag_dir, period_ns: int) -> dict:
    """Compare the engine's messages with a graph run's bag, field by field, bit for bit.

    Returns ``{'messages': M, 'values': V, 'mismatches': [...]}``: M messages and V float64
    values compared on every step topic both hold; a mismatch names the topic, the field
    and the first step that differs (or a count of messages that differs).
    """
    from vswt_analysis.series import load_run
    wanted = all_fields()
    theirs = load_run(bag_dir, wanted, seconds='header').series
    mine = recording.series(wanted, period_ns)
    messages = values = 0
    mismatches = []
    for topic in wanted:
        a, b = mine[topic], theirs[topic]
        if len(a) != len(b) or not np.array_equal(a.stamps, b.stamps):
            mismatches.append(f'{topic}: {len(a)} messages in the engine, {len(b)} in the bag')
            continue
        messages += len(a)
        for name in wanted[topic]:
            x = np.ascontiguousarray(a[name], dtype=np.float64)
            y = np.ascontiguousarray(b[name], dtype=np.float64)
            same = x.view(np.int64) == y.view(np.int64)
            values += same.size
            if not same.all():
                first = int(np.argwhere(~same)[0][0])
                mismatches.append(f'{topic}.{name}: step {first}: engine {x[first]!r}, '
                                  f'bag {y[first]!r} ({int((~same).sum())} values differ)')
    return {'messages': messages, 'values': values, 'mismatches': mismatches}

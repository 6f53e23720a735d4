"""The summary of a run: computed from its bag, written to ``summary.json``, printed.

The metrics come from the recorded bag (or the core engine's series); the lines are what
``vswt run`` prints (:meth:`RunResult.summary_text`).
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field


@dataclass
class RunResult:
    """Exit code and summary (``summary.json``) of a run.

    ``series``: the bag's decoded series (:func:`vswt_analysis.series.load_series`) that the
    summary was computed from, None if the bag could not be analysed.
    """

    exit_code: int
    summary: dict
    series: dict | None = field(default=None, repr=False)

    def summary_text(self) -> str:
        """Return the summary as the lines ``vswt run`` prints."""
        s = self.summary
        lines = [f"vswt run: {s['scenario']} with {s['controller']}: {s['status']}"]
        wm = s.get('wind_measurement')
        if wm:
            lines.append(f"  control-side wind: {wm}"
                         + (' (an idealisation: the control side gets the true wind)'
                            if wm == 'true' else ''))
        m = s.get('metrics')
        if m:
            tr = m['transient_s']
            lines += [
                f"  simulated {m['horizon_s']:.2f} s in {m['steps']} steps of "
                f"{s['control_period']:g} s (region {m['region']})",
                f"  RMS(omega_r - omega_ref)  whole run {m['rms_tracking_error']:.4f} rad/s"
                f"   t > {tr:g} s {m['rms_tracking_error_after_transient']:.4f} rad/s",
                f"  mean electrical power     whole run {m['mean_electrical_power'] / 1e6:.4f} MW"
                f"   t > {tr:g} s {m['mean_electrical_power_after_transient'] / 1e6:.4f} MW",
                f"  time at limits            torque {m['time_at_torque_limit_s']:.2f} s"
                f"   pitch max {m['time_at_max_pitch_s']:.2f} s"
                f"   pitch min {m['time_at_min_pitch_s']:.2f} s",
            ]
        if s.get('steps_per_second'):
            rtf = s['steps_per_second'] * s['control_period']
            lines.append(f"  wall time {s['wall_time_s']:.2f} s (stepping "
                         f"{s['stepping_time_s']:.2f} s): {s['steps_per_second']:.0f} steps/s,"
                         f" real-time factor {rtf:.1f}, {s['mode']}"
                         + ('' if s.get('domain_id') is None
                            else f", ROS_DOMAIN_ID {s['domain_id']}"))
        rt = s.get('realtime')
        if rt and rt.get('steps'):
            from .pacing import TimingSummary
            lines += ['  ' + line for line in TimingSummary(**rt).lines()]
            if s.get('rt_priority'):
                lines.append(f"  every node under SCHED_FIFO priority {s['rt_priority']} "
                             f"(the clock ran under {s.get('clock_scheduling', '?')})")
        lv = s.get('live')
        if lv:
            lines.append(f"  live view {lv['url']}: {lv['streamed']} messages streamed, "
                         f"{lv['decimated']} decimated at {lv['rate_hz']:g} Hz, "
                         f"{lv['unwatched']} with no client, {lv['overflows']} client "
                         f"queue overflows")
        if s.get('bag'):
            lines.append(f"  bag {s['bag']}" + (f"   logs {s['logs']}" if s.get('logs') else ''))
        return '\n'.join(lines)


def summary_from_output(text: str) -> dict:
    """Return the summary ``vswt run --json`` printed in ``text`` ({} if there is none).

    The JSON object starts at the first line that opens one: a composed run's nodes may
    print before it (ROSCO's banner goes to stdout).
    """
    start = text.find('{\n')
    try:
        return json.loads(text[start:]) if start >= 0 else {}
    except json.JSONDecodeError:
        return {}



def run_status(code: int, message: str, steps_done: int | None,
               steps_expected: int | None) -> tuple[int, str, str]:
    """Exit code, status and stop reason of a run.

    A run is ``completed`` only with exit code 0 *and* every step of its horizon done (when
    the steps are known): a run that ended early without a reason is exit code 1.
    """
    if code == 0 and steps_done is not None and steps_expected is not None \
            and steps_done < steps_expected:
        code, message = 1, (f'the run ended after {steps_done} of {steps_expected} steps '
                            f'without reaching its horizon')
    if code == 0:
        return 0, 'completed', ''
    return code, f'FAILED ({message or f"exit code {code}"})', message or f'exit code {code}'



def summarise(options, graph, setups, out, code, message, stats, wall, domain_id,
               steps_expected, series=None) -> RunResult:
    """Return the run's summary (printed line on failure, ``summary.json``).

    Computed from the bag, or from the core engine's ``series`` when given.
    """
    bag_dir = os.path.join(out, 'bag')
    period = setups['clock'].values['control_period']
    metrics = None
    bag_problem = ''
    core = series is not None
    recorded = not (options.only and 'recorder' not in options.only) and (
        not core or os.path.isdir(bag_dir))
    if core:
        from vswt_analysis.metrics import tracking_metrics
        metrics = tracking_metrics(series, setups['plant'].turbine,
                                   setups['plant'].values['region'])
    elif recorded and os.path.isdir(bag_dir):
        try:
            from vswt_analysis.metrics import tracking_metrics
            from vswt_analysis.series import load_series
            series = load_series(bag_dir)
            metrics = tracking_metrics(series, setups['plant'].turbine,
                                       setups['plant'].values['region'])
        except Exception as exc:  # a truncated or empty bag still gets a summary line
            series = None
            bag_problem = f'; bag not analysed: {exc}'
    steps_done = stats.get('steps')
    if steps_done is None and metrics is not None:
        steps_done = metrics['steps']            # the clock died: what the bag holds
    judged = steps_done if not options.only or 'clock' in options.only else None
    if (code == 3 or code == 2 and stats.get('exit_code') == 2) and stats.get('message'):
        message = stats['message']      # the fault itself, whichever process ended first;
        #                                 or the clock's refusal of the user node's section
    bad_input = code == 2 and bool(message) and not steps_done
    code, status, reason = run_status(code, message, judged, steps_expected)
    if code != 0:
        if bad_input:
            pass                        # refused before step 0: the one line says it all
        elif steps_done is None:
            if stats.get('message'):
                reason += f'; {stats["message"]}'
        elif steps_done == 0:
            reason += '; no step was completed'
        else:
            reason += (f'; the run stopped after step {steps_done - 1} '
                       f'(t = {(steps_done - 1) * period:.3f} s)')
        status = f'FAILED ({reason})'
        print(f'vswt run: {reason}', file=sys.stderr, flush=True)
    summary = {
        'scenario': graph.name, 'scenario_file': graph.scenario_file,
        'turbine_file': os.fspath(graph.turbine_file), 'extra_files': graph.extra_files,
        'controller': options.controller_label or graph.controller,
        'mode': 'core' if core else 'composed' if options.composed else 'distributed',
        'wind_measurement': graph.wind_measurement,
        'domain_id': domain_id, 'exit_code': code,
        'status': status + bag_problem,
        'control_period': period,
        'steps_expected': steps_expected, 'steps_completed': steps_done,
        'wall_time_s': wall, 'stepping_time_s': stats.get('wall_time', 0.0),
        'steps_per_second': stats.get('steps_per_second', 0.0),
        'bag': bag_dir if recorded else '', 'logs': os.path.join(out, 'logs'),
    }
    if code != 0:
        summary['stop_reason'] = reason
        if steps_done:
            summary['stopped_after_step'] = steps_done - 1
            summary['stopped_at_s'] = (steps_done - 1) * period
    if metrics is not None:
        summary['metrics'] = metrics
    if stats.get('loop'):           # the core engine: compiled loop, or Python and why
        summary['core_loop'] = stats['loop']
        summary['core_python_law_steps'] = stats.get('python_law_steps', 0)
    if stats.get('realtime'):
        summary['realtime'] = stats['realtime']
    if graph.rt_priority:
        summary['rt_priority'] = graph.rt_priority
    if stats.get('scheduling'):
        summary['clock_scheduling'] = stats['scheduling']
    live_file = os.path.join(out, 'live_stats.json')
    if os.path.exists(live_file):
        try:
            with open(live_file, encoding='utf-8') as f:
                summary['live'] = json.load(f)
        except (OSError, ValueError):
            pass
    path = os.path.join(out, 'summary.json')
    try:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=2)
    except OSError as exc:       # a full disk: the run's own result still counts
        print(f'vswt run: cannot write {path}: {exc.strerror} (errno {exc.errno}); the '
              f'summary is printed only', file=sys.stderr, flush=True)
    if options.series_out and series is not None:
        from vswt_analysis.series import save_series
        try:
            save_series(options.series_out, series)
        except OSError as exc:
            print(f'vswt run: cannot write {options.series_out}: {exc.strerror} '
                  f'(errno {exc.errno}); the bag holds the same data', file=sys.stderr,
                  flush=True)
    return RunResult(code, summary, series)

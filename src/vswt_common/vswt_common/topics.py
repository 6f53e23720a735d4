"""Topic names and QoS profiles shared by every vswt node.

The control side of the graph sees only what a real turbine gives: the measured rotor
speed, the wind it measures or estimates (``/wind``), and commands. Ground truth lives
under ``/truth/`` (the plant's state and the true wind) and is for the plant, the recorder
and the reports only; no observer or controller may subscribe to it.
"""

CLOCK = '/clock'
WIND = '/wind'
ROTOR_SPEED = '/rotor_speed'
COMMAND = '/command'
STATE_ESTIMATE = '/state_estimate'
DISTURBANCE_ESTIMATE = '/disturbance_estimate'
PLANT_STATE = '/truth/plant_state'
#: The free hub wind that drives the plant (ground truth). The control side's ``/wind`` is
#: this wind only with ``wind_measurement: true`` (docs/wind_measurement.md).
TRUE_WIND = '/truth/wind'

#: Rare events: a node's FAULT (kind FAULT of vswt_interfaces/StepAck); nothing per step.
EVENTS = '/vswt/events'
#: Per-step wall-clock timings of a paced run (``vswt run --realtime``).
STEP_TIMING = '/vswt/step_timing'
#: The recorder's progress: every few recorded steps, and a status twice a second.
RECORDER_ACK = '/vswt/recorder_ack'
#: The clock's end of the run (kind RUN_END), to every vswt node.
RUN_END = '/vswt/run_end'

#: Topics only the evaluation side may read.
GROUND_TRUTH_PREFIX = '/truth/'

#: Depth of the step topics' history. The recorder may lag the graph by at most
#: ``recorder_window`` steps (see the clock), so this must stay well above that window.
STEP_HISTORY_DEPTH = 100


def step_qos():
    """QoS of what vswt publishes on a step topic: reliable, transient-local, keep-last 100.

    Transient-local offers a reader that asks for it (the recorder, which subscribes with
    the QoS offered) the last 100 samples when it matches late; a volatile reader (plain
    rclpy defaults: ``create_subscription(T, topic, cb, 10)``) matches it as well.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STEP_HISTORY_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def input_qos():
    """QoS of every vswt subscription to a step topic: reliable, volatile, keep-last 100.

    Volatile so that it matches any reliable publisher, also one with the plain rclpy
    defaults (``create_publisher(T, topic, 10)``: reliable, volatile); a transient-local
    reader would not match a volatile writer. What volatility can lose at start-up (a sample
    written before the writer's side of a match completed) is re-offered by the clock
    (see :mod:`vswt_common.lockstep`).
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STEP_HISTORY_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def event_qos():
    """QoS of the run's own messages (events, recorder progress, run end): as :func:`step_qos`."""
    return step_qos()


#: Separator of a step-topic entry's period: ``"/topic@N"`` is expected every N steps.
STEP_PERIOD_SEPARATOR = '@'


def step_topic_period(entry: str, where: str = 'step_topics') -> tuple[str, int]:
    """Return the topic of a step-topic entry and the steps between its messages.

    ``"/topic"`` is expected at every step, ``"/topic@N"`` at the steps ``k % N == 0``
    (the clock's and recorder's ``step_topics``, the scenario's
    ``vswt.external_publishes``).

    Parameters
    ----------
    entry : str
        ``"/topic"`` or ``"/topic@N"``.
    where : str, optional
        The parameter the entry comes from, named in the error.

    Returns
    -------
    topic : str
    every : int
        N >= 1 (1 without ``@N``).

    Raises
    ------
    vswt_common.config.ConfigError
        One line: the entry, what is wrong and how to write it.

    """
    from .config import ConfigError
    topic, sep, every = str(entry).partition(STEP_PERIOD_SEPARATOR)
    if not topic.startswith('/') or len(topic) < 2:
        raise ConfigError(f'{where}: {entry!r} is not an absolute topic name; write "/topic" '
                          f'or "/topic@N"')
    if not sep:
        return topic, 1
    if not (every.isascii() and every.isdigit()) or int(every) < 1:
        raise ConfigError(f'{where}: {entry!r}: the period after "@" must be a whole number '
                          f'of steps >= 1; write "{topic}@N" (every N steps) or "{topic}"')
    return topic, int(every)

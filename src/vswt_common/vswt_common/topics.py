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

STEP_ACK = '/vswt/step_ack'
READY = '/vswt/ready'
RECORDER_ACK = '/vswt/recorder_ack'
RUN_END = '/vswt/run_end'

#: Topics only the evaluation side may read.
GROUND_TRUTH_PREFIX = '/truth/'

#: Depth of the step topics' history. The recorder may lag the graph by at most
#: ``recorder_window`` steps (see the clock), so this must stay well above that window.
STEP_HISTORY_DEPTH = 100


def step_qos():
    """QoS of every lockstep data topic: reliable, transient-local, keep-last 100.

    Transient-local durability means a subscription that matches a publisher a little
    after the publisher's first message still receives it: discovery in DDS is not
    symmetric, and the first step must never be lost to it.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STEP_HISTORY_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def ready_qos():
    """QoS of the readiness announcements: reliable, volatile, shallow."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

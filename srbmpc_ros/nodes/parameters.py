"""Parameter tables of the nodes, declared once: name, type, default, description, range,
read_only. `declare(node, table)` turns each row into a ParameterDescriptor (ranges enforced
by ROS) and returns the values; a bad value at start-up raises ConfigError naming it.

Structure (robot, horizon, MPC step, modes) is read-only; weights, gait, pushes, heights and
timeouts are live-tunable (the nodes' on-set callbacks validate and apply them).
"""
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Tuple

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from ..core.gait import GAIT_NAMES, STANCE_RANGE_S, SWING_RANGE_S
from ..errors import ConfigError

DOUBLE = ParameterType.PARAMETER_DOUBLE
INTEGER = ParameterType.PARAMETER_INTEGER
STRING = ParameterType.PARAMETER_STRING
BOOL = ParameterType.PARAMETER_BOOL
DOUBLES = ParameterType.PARAMETER_DOUBLE_ARRAY
STRINGS = ParameterType.PARAMETER_STRING_ARRAY


@dataclass(frozen=True)
class Param:
    """One parameter. range: (min, max) for numbers; choices: allowed strings."""

    name: str
    type: int
    default: Any
    description: str
    range: Optional[Tuple[float, float]] = None
    read_only: bool = True
    choices: Optional[Sequence[str]] = None


_TYPES = {DOUBLE: Parameter.Type.DOUBLE, INTEGER: Parameter.Type.INTEGER,
          STRING: Parameter.Type.STRING, BOOL: Parameter.Type.BOOL,
          DOUBLES: Parameter.Type.DOUBLE_ARRAY, STRINGS: Parameter.Type.STRING_ARRAY}


def descriptor(param: Param) -> ParameterDescriptor:
    text = param.description
    if param.choices:
        text += f' (one of {list(param.choices)})'
    d = ParameterDescriptor(name=param.name, type=param.type, description=text,
                            read_only=param.read_only)
    if param.range is not None and param.type == DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(param.range[0]),
                                                     to_value=float(param.range[1]))]
    elif param.range is not None and param.type == INTEGER:
        d.integer_range = [IntegerRange(from_value=int(param.range[0]),
                                        to_value=int(param.range[1]), step=1)]
    return d


def declare(node, table: Sequence[Param]) -> dict:
    """Declare every row on `node`; {name: value}. Raises ConfigError on a bad override."""
    values = {}
    for param in table:
        # An empty array default gives rclpy no type, and None means "the node fills it in
        # from the robot description": declare the type itself (value None).
        default = param.default
        if param.default is None or (param.type == DOUBLES and not param.default):
            default = _TYPES[param.type]
        try:
            value = node.declare_parameter(param.name, default, descriptor(param)).value
        except (ParameterException, TypeError, ValueError) as err:
            raise ConfigError(f'{node.get_name()}: parameter {param.name!r}: {err}') from err
        if param.choices and value not in param.choices:
            raise ConfigError(f'{node.get_name()}: parameter {param.name!r} is {value!r}; '
                              f'expected one of {list(param.choices)}')
        values[param.name] = value
    return values


def check_choice(table: Sequence[Param], name: str, value) -> Optional[str]:
    """A reason to reject `value` for a choices parameter at run time, else None."""
    for param in table:
        if param.name == name and param.choices and value not in param.choices:
            return f'{name} must be one of {list(param.choices)}, got {value!r}'
    return None


# ---- shared rows ---------------------------------------------------------------------------
MODES = ('lockstep', 'realtime')
ROBOT = Param('robot', STRING, 'panther', 'robot description name (config/robots/<robot>.yaml)'
              ' or path')
MODE = Param('mode', STRING, 'lockstep', 'lockstep: step t is computed from the inputs stamped '
             'for t (the sim waits for the answers: deterministic); realtime: the newest '
             'inputs, paced by their arrival, judged stale on their stamps', choices=MODES)
DIAGNOSTICS = Param('diagnostics_period_s', DOUBLE, 1.0, 'diagnostics period (wall s)',
                    (0.05, 60.0))
FLIP_REFERENCE = Param('flip_reference', STRING, 'flip/flip_twist_45.csv', 'back flip '
                       'reference CSV under config/ (its metadata YAML beside it): the ramp,'
                       ' the initial state and the trajectory of the flip maneuver')

SIM = (
    ROBOT, MODE, DIAGNOSTICS,
    Param('gui', BOOL, False, 'PyBullet GUI instead of DIRECT'),
    Param('physics_dt_s', DOUBLE, 0.001, 'physics step (s); the joint command law runs at '
          'this rate', (1e-4, 0.01)),
    Param('joint_state_rate_hz', DOUBLE, 500.0, 'encoder sample rate (joint_states); a '
          'divisor of the physics rate', (10.0, 10000.0)),
    Param('imu_rate_hz', DOUBLE, 500.0, 'IMU sample rate (imu/data); a divisor of the physics '
          'rate', (10.0, 10000.0)),
    Param('ground_truth_rate_hz', DOUBLE, 100.0, 'ground_truth/odom and '
          'ground_truth/foot_forces rate', (1.0, 10000.0)),
    Param('clock_rate_hz', DOUBLE, 100.0, "/clock rate (sim time for the nodes' timers and "
          'realtime staleness checks, which it lags by at most a period; control inputs carry '
          'their own stamps)', (1.0, 10000.0)),
    Param('real_time_factor', DOUBLE, 1.0, 'realtime: sim time advances at this factor of the '
          'wall clock and never waits', (0.001, 1.0)),
    Param('imu_phase_offset', DOUBLE, 0.25, 'realtime: IMU sample times after the encoder '
          'samples, as a fraction of the IMU period', (0.0, 0.99)),
    Param('joint_state_latency_s', DOUBLE, 0.0002, 'realtime: encoder sample -> joint_states '
          'publication (sim s)', (0.0, 0.1)),
    Param('imu_latency_s', DOUBLE, 0.0005, 'realtime: IMU sample -> imu/data publication '
          '(sim s)', (0.0, 0.1)),
    Param('sensor_jitter_s', DOUBLE, 0.00005, 'realtime: 1-sigma jitter of sample stamps and '
          'of publication delays (sim s)', (0.0, 0.001)),
    Param('sensor_drop_rate', DOUBLE, 0.0, 'realtime: probability that a sample is never '
          'published', (0.0, 0.5)),
    Param('slope_rad', DOUBLE, 0.0, 'ground slope about the world y axis (rad)', (-0.4, 0.4)),
    Param('friction', DOUBLE, 0.8, 'foot-ground friction coefficient', (0.05, 3.0)),
    Param('start', STRING, 'stand', 'initial pose, standing on the ground at the origin '
          '(stand: nominal height; crouch: lowered; rolled: rolled by start_roll_rad with the '
          "feet on the ground below the shoulders; flip: the flip reference's ramp in the "
          "world and the robot at rest on it in the reference's initial state)",
          choices=('stand', 'crouch', 'rolled', 'flip')),
    FLIP_REFERENCE,
    Param('crouch_height_fraction', DOUBLE, 0.5, 'crouch start: body height / nominal',
          (0.3, 1.0)),
    Param('start_roll_rad', DOUBLE, 0.4363, 'rolled start: roll about the body x axis (rad)',
          (-1.0, 1.0)),
    Param('seed', INTEGER, 0, 'sensor noise seed', (0, 2 ** 31 - 1)),
    Param('imu_orientation_noise_deg', DOUBLE, 0.5, 'AHRS orientation noise, 1 sigma per axis'
          ' (deg)', (0.0, 20.0)),
    Param('imu_gyro_noise_radps', DOUBLE, 0.01, 'gyro noise 1 sigma (rad/s)', (0.0, 1.0)),
    Param('imu_accel_noise_mps2', DOUBLE, 0.05, 'accelerometer noise 1 sigma (m/s^2)',
          (0.0, 10.0)),
    Param('imu_orientation_bias_deg', DOUBLES, [0.0, 0.0, 0.0], 'AHRS orientation bias,'
          ' body-frame rotation vector (deg)'),
    Param('imu_gyro_bias_radps', DOUBLES, [0.0, 0.0, 0.0], 'gyro bias (rad/s)'),
    Param('imu_accel_bias_mps2', DOUBLES, [0.0, 0.0, 0.0], 'accelerometer bias (m/s^2)'),
    Param('push_duration_s', DOUBLE, 0.1, 'duration of a push from sim/push (s)', (0.0, 10.0),
          read_only=False),
    Param('lockstep_timeout_s', DOUBLE, 10.0, 'lock-step: wall seconds without the answer to '
          'the published sensors (while a controller is connected) before stepping with '
          'damping (counted as a timeout)', (0.01, 600.0), read_only=False),
    Param('startup_timeout_s', DOUBLE, 60.0, 'lock-step: wall seconds to wait for the first'
          ' answer', (0.1, 3600.0)),
    Param('resend_period_s', DOUBLE, 0.25, 'lock-step: republish the current sensors after this'
          ' many wall seconds without an answer (late subscribers)', (0.01, 10.0)),
    Param('command_timeout_s', DOUBLE, 0.02, 'realtime: joint command age (sim s, judged on '
          'its stamp) before the sim damps the joints', (0.001, 10.0), read_only=False),
    Param('stop_after_s', DOUBLE, 0.0, 'pause the physics at this sim time (0: never)',
          (0.0, 1e6), read_only=False),
)

#: the filter's noise (core.state_estimator.EstimatorSettings, same names), live: 0 keeps the
#: robot description's value (config/robots/<robot>.yaml `estimator`)
ESTIMATOR_NOISE = tuple(
    Param(name, DOUBLE, 0.0, f"{text}; 0: the robot description's", (0.0, high),
          read_only=False)
    for name, text, high in (
        ('process_accel_density', 'KF process noise: acceleration (m s^-2 / sqrt(Hz))', 100.0),
        ('process_position_density', 'KF process noise: position (m / sqrt(Hz))', 1.0),
        ('process_foot_stance_density', 'KF process noise: stance-foot slip (m / sqrt(Hz))',
         1.0),
        ('process_foot_swing_density', 'KF process noise: swing foot (m / sqrt(Hz))', 1000.0),
        ('foot_position_std_m', 'leg kinematics: foot position 1-sigma (m)', 1.0),
        ('foot_velocity_std_mps', 'leg kinematics: foot velocity 1-sigma (m/s)', 10.0),
        ('foot_height_std_m', 'stance foot height on the ground 1-sigma (m)', 1.0),
        ('velocity_gate_chi2', 'stance-foot velocity gate (squared Mahalanobis, 3 dof)',
         1000.0)))

ESTIMATOR = (
    ROBOT, MODE, DIAGNOSTICS,
    Param('imu_rate_hz', DOUBLE, 500.0, 'nominal IMU rate (for counting gaps)', (1.0, 10000.0)),
    Param('imu_timeout_s', DOUBLE, 0.02, 'the newest IMU sample may be this much older than a '
          'joint state (s); else no estimate (counted)', (0.001, 1.0), read_only=False),
    *ESTIMATOR_NOISE,
    Param('source', STRING, 'fusion', "fusion: IMU + encoders; ground_truth: the simulator's "
          'ground_truth/odom republished at each joint_states stamp (evaluation only: it '
          'separates estimation from control; needs ground_truth_rate_hz = '
          'joint_state_rate_hz)', choices=('fusion', 'ground_truth')),
)

SCHEDULER = (
    ROBOT, MODE, DIAGNOSTICS,
    Param('gait', STRING, 'trot', 'commanded gait (switchable at run time)', read_only=False,
          choices=GAIT_NAMES),
    Param('stance_s', DOUBLE, 0.0, "stance duration (s) of the commanded gait from its next "
          "stride; 0: the gait preset's (config/gaits.yaml); else within "
          f'[{STANCE_RANGE_S[0]:g}, {STANCE_RANGE_S[1]:g}]; the stand keeps its own',
          (0.0, STANCE_RANGE_S[1]), read_only=False),
    Param('swing_s', DOUBLE, 0.0, "swing duration (s) of the commanded gait from its next "
          "stride; 0: the gait preset's; else within "
          f'[{SWING_RANGE_S[0]:g}, {SWING_RANGE_S[1]:g}]', (0.0, SWING_RANGE_S[1]),
          read_only=False),
    Param('plan_step_s', DOUBLE, 0.02, 'contact plan sample step = its publication period (s)',
          (0.001, 0.1)),
    Param('plan_horizon_s', DOUBLE, 0.3, 'contact plan length (s)', (0.05, 5.0)),
    Param('cmd_vel_timeout_s', DOUBLE, 0.0, 'cmd_vel age (wall s, judged on arrival) before it'
          ' falls back to zero; 0: hold the last', (0.0, 3600.0), read_only=False),
    Param('maneuver', STRING, '', 'flip: the back flip (core.flip_maneuver) from the next '
          'plan, then a stand (the parameter goes back to empty)', read_only=False,
          choices=('', 'flip')),
    FLIP_REFERENCE,
    Param('recovery_height_fraction', DOUBLE, 0.7, 'below this fraction of the commanded '
          'height (above the ground) the plan is a stand until the body is up again; 0: off',
          (0.0, 1.0), read_only=False),
)

WEIGHT_TERMS = ('p', 'v', 'R', 'w')
MPC = (
    ROBOT, MODE, DIAGNOSTICS,
    Param('horizon', INTEGER, 0, "MPC horizon (steps) for every gait; 0: each gait preset's "
          '(config/gaits.yaml; a switch rebuilds the QP)', (0, 50)),
    Param('dt_s', DOUBLE, 0.0, 'MPC step (s), also its tick period, for every gait; 0: each '
          "gait preset's", (0.0, 0.1)),
    Param('formulation', STRING, 'vecR', 'linearization', choices=('vecR', 'eta')),
    Param('solver', STRING, 'daqp', 'QP solver: daqp (condensed, the default) or osqp (sparse)',
          choices=('daqp', 'osqp')),
    Param('weights', STRING, '', 'weight preset (config/weights/<name>.yaml, e.g. a Table II '
          "column: table2_sim_trotting); empty: the gait preset's", read_only=False),
    Param('mu', DOUBLE, 0.6, 'friction coefficient of the QP', (0.05, 3.0), read_only=False),
    Param('fz_max_factor', DOUBLE, 3.0, 'normal force limit x m g / stance feet', (0.5, 20.0),
          read_only=False),
    Param('visualization_rate_hz', DOUBLE, 10.0, 'mpc/markers and mpc/predicted_path rate '
          '(wall Hz; built only while someone subscribes)', (0.1, 10.0)),
    Param('height_m', DOUBLE, 0.0, 'commanded body height (m); 0: the robot nominal height',
          (0.0, 1.0), read_only=False),
    Param('estimate_timeout_s', DOUBLE, 0.05, 'realtime: estimate age (s, against the node '
          'clock) before a safe stance', (0.001, 10.0), read_only=False),
    Param('plan_timeout_s', DOUBLE, 0.1, 'contact plan age (s, against the estimate stamp) '
          'before a safe stance', (0.001, 10.0), read_only=False),
    FLIP_REFERENCE,
    # None: filled with the weights in force; a value you set persists across gait switches
    # until you set it back to empty ([])
    *(Param(f'weights.{stage}.{term}', DOUBLES, None, f'{stage} weight of {term} (3 values); '
            'set to override the preset, [] to go back to it', read_only=False)
      for stage in ('stage', 'terminal') for term in WEIGHT_TERMS),
    Param('weights.input', DOUBLES, None, 'input weight R_u (3 values); set to override the '
          'preset, [] to go back to it', read_only=False),
)

LEG_CONTROLLER = (
    ROBOT, MODE, DIAGNOSTICS,
    Param('grf_timeout_s', DOUBLE, 0.1, 'GRF age (s, against the joint state stamp) before '
          'the legs damp', (0.001, 10.0), read_only=False),
    Param('estimate_timeout_s', DOUBLE, 0.02, 'estimate age (s, against the joint state '
          'stamp) before the legs damp', (0.001, 10.0), read_only=False),
    Param('plan_timeout_s', DOUBLE, 0.1, 'plan age (s, against the joint state stamp) before '
          'the legs damp', (0.001, 10.0), read_only=False),
    FLIP_REFERENCE,
    Param('safe_behavior', STRING, 'damp', 'what the legs do while the estimate, plan or GRFs '
          'are missing or stale: damp (joint damping: the robot sinks; a robot then needs an '
          'explicit enable), hold (joint PD to the standing angles: the stack resumes when '
          'the inputs come back; the sim wiring uses it)', choices=('damp', 'hold'),
          read_only=False),
    Param('damping_kd', DOUBLE, 0.5, 'joint damping (N m s/rad) of the safe output',
          (0.0, 20.0), read_only=False),
    Param('hold_kp', DOUBLE, 20.0, 'hold: joint stiffness (N m/rad) towards the standing '
          'angles', (0.0, 200.0), read_only=False),
    Param('resume_ramp_s', DOUBLE, 0.05, 'after a safe period, the legs blend from the safe '
          "output to the controller's over this long (s of the joint state stamps; 0: at "
          'once): the stance forces come back without a jerk', (0.0, 1.0), read_only=False),
    Param('swing_height_m', DOUBLE, 0.0, 'swing apex above the higher end point (m); 0: the '
          "gait preset's", (0.0, 0.3), read_only=False),
    # None: the robot description's leg_controller section gives the value at start-up
    Param('swing_kp_cartesian_npm', DOUBLES, None, 'swing foot Cartesian stiffness, body x y z '
          '(N/m); default: the robot description', read_only=False),
    Param('swing_kd_cartesian_nspm', DOUBLES, None, 'swing foot Cartesian damping (N s/m); '
          'default: the robot description', read_only=False),
    Param('swing_joint_kp', DOUBLE, None, 'swing joint PD stiffness sent with the targets '
          '(N m/rad); default: the robot description', (0.0, 200.0), read_only=False),
    Param('swing_joint_kd', DOUBLE, None, 'swing joint PD damping (N m s/rad); default: the '
          'robot description', (0.0, 20.0), read_only=False),
    Param('stance_joint_kd', DOUBLE, None, 'stance joint damping (N m s/rad); default: the '
          'robot description', (0.0, 20.0), read_only=False),
    Param('stance_damping_no_slip', DOUBLE, None, 'stance damping target: this fraction of '
          'the joint velocity that keeps the foot still (1: damps slip only; 0: towards '
          'rest); default: the robot description', (0.0, 1.0), read_only=False),
)

BRINGUP = (
    ROBOT,
    Param('backend', STRING, 'sim', 'sim: PyBullet; hardware: the CAN hardware interface',
          choices=('sim', 'hardware')),
    Param('mode', STRING, '', "lockstep | realtime for every node (empty: the backend's "
          'default, lockstep for sim, realtime for hardware)', choices=('',) + MODES),
    Param('executor', STRING, 'events', 'rclpy executor', choices=('events', 'single')),
    Param('hil', BOOL, False, 'backend hardware only: hardware-in-the-loop rehearsal, the '
          'CAN node against emulated drives whose motors are the PyBullet joints'),
    Param('hil_rate_hz', DOUBLE, 1000.0, 'hil: CAN cycle rate, lock-step on sim time (Hz)',
          range=(100.0, 1000.0)),
)

# ---- hardware_interface_node (read-only: they shape the bring-up and the safety limits) ----
HARDWARE = (
    Param('robot', STRING, 'panther', 'robot name: config/robots/<robot>.yaml (command gains)'
          ' and config/hardware/<robot>_<protocol>.yaml'),
    Param('mode', STRING, 'realtime', 'realtime: the CAN cycle runs in its own thread on the'
          ' wall clock; lockstep: a simulator calls the cycle on its time (the'
          ' hardware-in-the-loop rehearsal only: needs emulate_drives)',
          choices=('lockstep', 'realtime')),
    Param('protocol', STRING, 'cia402', 'drive protocol', choices=('cia402', 'mit')),
    Param('hardware_config', STRING, '', 'hardware YAML path; empty: the robot/protocol'
          ' default'),
    Param('interface', STRING, 'socketcan', "python-can interface ('socketcan', 'virtual',"
          ' ...)'),
    Param('channels', STRINGS, ['can0', 'can1', 'can2', 'can3'], 'CAN channels, one per bus of'
          " the config, in the config's bus order"),
    Param('rate_hz', DOUBLE, 1000.0, 'control cycle rate (Hz); at least two keep-alives'
          " within the drives' own timeout (<= 20 ms); the stack's swing PD needs 1 kHz (at"
          ' 500 Hz the hardware-in-the-loop trot falls: docs/hardware.md)', (100.0, 1000.0)),
    Param('command_timeout_s', DOUBLE, 0.1, 'command age (s, judged on arrival) before'
          ' damping', (0.005, 5.0)),
    Param('damping_hold_s', DOUBLE, 2.0, 'damping time (s) after a command timeout before'
          ' disabling', (0.01, 60.0)),
    Param('enable_timeout_s', DOUBLE, 1.0, 'time (s) for every drive to reach operation',
          (0.05, 10.0)),
    Param('max_bus_load', DOUBLE, 0.8, 'refuse a configuration whose worst-case bus load'
          ' exceeds this share', (0.05, 1.0)),
    Param('max_tilt_rad', DOUBLE, 0.8, 'body roll/pitch limit (rad) from imu/data',
          (0.05, 1.57)),
    Param('imu_timeout_s', DOUBLE, 0.2, 'age (s, on arrival) of the last valid imu/data'
          ' orientation beyond which enabling is refused and, powered, it is a tilt fault',
          (0.005, 5.0)),
    Param('estop_action', STRING, 'damp', 'what the e-stop does', choices=('damp', 'disable')),
    Param('cycle_stall_cycles', INTEGER, 2, 'realtime: the node faults when the control'
          ' cycle misses this many cycles in a row (its thread stalled) or raises',
          (2, 1000)),
    Param('publish_rate_hz', DOUBLE, 500.0, 'joint_states publication rate (Hz; each new'
          " sample once, stamped with its sample time); the leg controller's and estimator's"
          " rate, as sim_node's joint_state_rate_hz", (1.0, 1000.0)),
    DIAGNOSTICS,
    Param('emulate_drives', BOOL, False, 'run the drive emulators in this process'
          " (interface 'virtual' only): a rehearsal without hardware"),
)

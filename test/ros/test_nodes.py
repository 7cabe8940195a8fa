"""Node tests through real rclpy topics: parameters, bad input, stale input, no NaN out."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from geometry_msgs.msg import PoseArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.core.leg_kinematics import joint_names, nominal_joint_angles  # noqa: E402
from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes import parameters  # noqa: E402
from srbmpc_ros.core.gait_schedule import sample_gait  # noqa: E402
from srbmpc_ros.nodes.gait_scheduler_node import GaitSchedulerNode  # noqa: E402
from srbmpc_ros.nodes.leg_controller_node import LegControllerNode  # noqa: E402
from srbmpc_ros.nodes.mpc_node import MpcNode  # noqa: E402
from srbmpc_ros.nodes.sim_node import SimNode  # noqa: E402
from srbmpc_ros.nodes.state_estimator_node import StateEstimatorNode  # noqa: E402

from ros_harness import REALTIME, standing_joints  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / 'config'
ROBOT = load_robot('panther')
NAMES = joint_names()
NODES = {'sim_node': SimNode, 'state_estimator_node': StateEstimatorNode,
         'gait_scheduler_node': GaitSchedulerNode, 'mpc_node': MpcNode,
         'leg_controller_node': LegControllerNode}


def _finite_msg(msg):
    values = []
    if isinstance(msg, JointState):
        values = [*msg.position, *msg.velocity, *msg.effort]
    elif isinstance(msg, JointTrajectory):
        values = [v for p in msg.points for v in (*p.positions, *p.velocities, *p.effort)]
    return all(math.isfinite(v) for v in values)


def _odometry(t_ns, p=(0.0, 0.0, 0.2)):
    return cv.odometry_msg(t_ns, p, [0, 0, 0, 1.0], [0, 0, 0], [0, 0, 0])


@pytest.mark.parametrize('name', sorted(NODES))
def test_each_node_starts_with_defaults_and_declares_ranges(harness, name):
    node = harness.add(NODES[name](context=harness.context))
    assert node.get_parameter('use_sim_time').value is True
    assert node.get_parameter('robot').value == 'panther'
    for param in NODES[name].TABLE:
        described = node.describe_parameter(param.name)
        assert described.read_only == param.read_only
        if param.range is not None:
            assert described.floating_point_range or described.integer_range


def test_out_of_range_parameter_stops_the_node_with_a_clear_message(harness):
    from srbmpc_ros.errors import ConfigError
    with pytest.raises(ConfigError, match='horizon'):
        MpcNode(context=harness.context,
                parameter_overrides=[Parameter('horizon', Parameter.Type.INTEGER, 500)])


def test_every_config_parameter_key_is_declared(harness):
    """ROS parameter files under config/ and the weight presets the MPC exposes."""
    declared = {name: {p.name for p in cls.TABLE} for name, cls in NODES.items()}
    for path in CONFIG.rglob('*.yaml'):
        data = yaml.safe_load(path.read_text()) or {}
        for node_name, section in (data.items() if isinstance(data, dict) else []):
            if isinstance(section, dict) and 'ros__parameters' in section:
                short = node_name.strip('/').split('/')[-1]
                if short in declared:
                    unknown = set(section['ros__parameters']) - declared[short]
                    assert not unknown, f'{path}: {short} does not declare {unknown}'
    for path in (CONFIG / 'weights').glob('*.yaml'):
        data = yaml.safe_load(path.read_text())
        keys = {f'weights.{stage}.{term}' for stage in ('stage', 'terminal')
                for term in data.get(stage, {})}
        if 'input' in data:
            keys.add('weights.input')
        assert keys <= declared['mpc_node'], f'{path}: {keys - declared["mpc_node"]}'
    # Live weight tuning is accepted and applied, a bad value is refused with a reason.
    node = harness.add(MpcNode(context=harness.context))
    ok = node.set_parameters([Parameter('weights.stage.p', Parameter.Type.DOUBLE_ARRAY,
                                        [1.0, 2.0, 3.0])])[0]
    assert ok.successful
    np.testing.assert_array_equal(node.core.mpc.weights.stage['p'], [1.0, 2.0, 3.0])
    bad = node.set_parameters([Parameter('weights.stage.p', Parameter.Type.DOUBLE_ARRAY,
                                         [1.0, -2.0, 3.0])])[0]
    assert not bad.successful and 'p' in bad.reason
    assert not node.set_parameters([Parameter('horizon', Parameter.Type.INTEGER, 9)])[0].successful


def test_bad_messages_are_rejected_and_counted(harness):
    mpc = harness.add(MpcNode(context=harness.context))
    est = harness.add(StateEstimatorNode(context=harness.context))
    harness.record(JointTrajectory, 'grf')
    harness.record(Odometry, 'state_estimate')
    odom = harness.publisher(Odometry, 'state_estimate')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    imu = harness.publisher(Imu, 'imu/data')
    assert harness.wait_matched()
    bad_odom = _odometry(0)
    bad_odom.pose.pose.position.x = math.nan
    odom.publish(bad_odom)
    bad_plan = cv.contact_plan_msg(sample_gait(load_gait('trot'), 0, 10_000_000, 10))
    bad_plan.joint_names = ['FL', 'FR', 'HL', 'XX']
    plan.publish(bad_plan)
    bad_imu = Imu()
    bad_imu.orientation.w = math.inf
    imu.publish(bad_imu)
    assert harness.spin_until(lambda: mpc.counters['rejected'] >= 2
                              and est.counters['rejected'] >= 2)
    assert mpc.counters['rejected.state_estimate'] == 1
    assert mpc.counters['rejected.contact_plan'] == 1
    assert est.counters['rejected.imu/data'] == 1
    assert harness.received['grf'] == []


def test_stale_plan_makes_the_mpc_hold_a_safe_stance(harness):
    """Realtime: the newest plan is 2 s older than the estimate (the scheduler stalled)."""
    mpc = harness.add(MpcNode(context=harness.context, parameter_overrides=REALTIME))
    harness.record(JointTrajectory, 'grf')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    assert harness.wait_matched()
    plan.publish(cv.contact_plan_msg(sample_gait(load_gait('trot'), 0, 10_000_000, 60)))
    harness.spin_until(lambda: mpc.plans.messages, 2.0)
    joints.publish(standing_joints(2_000_000_000))
    harness.spin_until(lambda: mpc._joints, 2.0)
    odom.publish(_odometry(2_000_000_000))       # plan is 2 s old: stale
    assert harness.spin_until(lambda: harness.received['grf'])
    grf = cv.grf_from_msg(harness.received['grf'][0])
    np.testing.assert_allclose(grf.forces_world[0, :, 2], ROBOT.weight_n / 4.0)
    np.testing.assert_allclose(grf.forces_world[0, :, :2], 0.0)
    assert mpc.counters['safe_stance'] == 1
    assert all(_finite_msg(m) for m in harness.received['grf'])


def test_fresh_inputs_give_a_solved_mpc_tick(harness):
    from diagnostic_msgs.msg import DiagnosticArray
    mpc = harness.add(MpcNode(context=harness.context))
    harness.record(JointTrajectory, 'grf')
    harness.record(DiagnosticArray, 'mpc/status')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    assert harness.wait_matched()
    t = 1_000_000_000
    plan.publish(cv.contact_plan_msg(sample_gait(load_gait('trot'), t, 10_000_000, 60)))
    joints.publish(standing_joints(t))
    odom.publish(_odometry(t))
    assert harness.spin_until(lambda: harness.received['grf'])
    grf = cv.grf_from_msg(harness.received['grf'][0])
    assert harness.spin_until(lambda: harness.received['mpc/status'])
    status = {kv.key: kv.value for kv in harness.received['mpc/status'][0].status[0].values}
    assert status['qp_status'] == '0' and float(status['solve_ms']) > 0.0
    assert status['safe_stance'] == 'False' and float(status['tick_period_ms']) == 20.0
    assert int(status['plan_stamp_ns']) == t
    assert mpc.counters['ticks'] == 1 and mpc.counters['qp_solved'] == 1
    assert mpc.counters['qp_failures'] == 0
    assert grf.t_ns == t and grf.step_ns == 20_000_000
    assert grf.forces_world[0, :, 2].sum() == pytest.approx(ROBOT.weight_n, rel=0.3)


def test_lockstep_mpc_waits_for_the_footholds_of_its_plan(harness):
    """Plan and footholds are two topics: in separate processes the footholds may come after
    the plan. A lock-step tick waits for them (while something publishes footholds) rather
    than ticking on the feet in their place (which run to run would depend on delivery)."""
    mpc = harness.add(MpcNode(context=harness.context))
    harness.record(JointTrajectory, 'grf')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    footholds = harness.publisher(PoseArray, 'footholds')
    assert harness.wait_matched()
    t = 1_000_000_000
    plan.publish(cv.contact_plan_msg(sample_gait(load_gait('trot'), t, 10_000_000, 60)))
    joints.publish(standing_joints(t))
    odom.publish(_odometry(t))
    # every input but the footholds is in: no tick (spinning longer only makes it surer)
    assert harness.spin_until(lambda: mpc.plans.messages
                              and (mpc._estimates or harness.received['grf']))
    harness.spin_until(lambda: harness.received['grf'], timeout_s=0.3)
    assert not harness.received['grf'] and mpc.counters.get('ticks', 0) == 0
    feet = np.array([[0.2, -0.1, 0.0], [0.2, 0.1, 0.0], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]])
    footholds.publish(cv.footholds_msg(t, feet))
    assert harness.spin_until(lambda: harness.received['grf'])
    assert mpc.counters['ticks'] == 1 and mpc.counters.get('no_footholds', 0) == 0
    assert cv.grf_from_msg(harness.received['grf'][0]).t_ns == t


def test_silent_controller_makes_the_leg_controller_damp(harness):
    """Lock-step, no estimator, scheduler or MPC on the graph: the leg controller does not
    wait for inputs that cannot come, it damps the joints (applied by the backend)."""
    from srbmpc_ros.core.joint_command import command_torque
    legs = harness.add(LegControllerNode(context=harness.context))
    harness.record(JointState, 'joint_commands')
    joints = harness.publisher(JointState, 'joint_states')
    assert harness.wait_matched()
    qd = np.linspace(-1.0, 1.0, 12)
    joints.publish(standing_joints(5_000_000, qd))       # no estimate, plan or GRFs ever arrive
    assert harness.spin_until(lambda: harness.received['joint_commands'])
    t_ns, command = cv.joint_command_from_msg(harness.received['joint_commands'][0], NAMES)
    assert t_ns == 5_000_000
    q = nominal_joint_angles(ROBOT)
    tau = command_torque(command, q, qd, np.full(12, 50.0), np.full(12, 5.0), np.full(12, 99.0))
    np.testing.assert_allclose(tau, -0.5 * qd)      # the command's own gains: damping only
    assert legs.counters['damping'] == 1 and legs.counters['timeouts'] == 1


def test_sim_rejects_bad_commands_and_damps_when_the_controller_is_silent(harness):
    sim = harness.add(SimNode(context=harness.context, parameter_overrides=[
        Parameter('lockstep_timeout_s', Parameter.Type.DOUBLE, 0.05),
        Parameter('startup_timeout_s', Parameter.Type.DOUBLE, 0.2)]))
    harness.record(JointState, 'joint_states')
    commands = harness.publisher(JointState, 'joint_commands')
    assert harness.wait_matched()
    assert harness.spin_until(lambda: harness.received['joint_states'])
    bad = cv.joint_command_msg(0, NAMES, np.zeros(12))
    bad.effort[3] = math.nan
    commands.publish(bad)
    assert harness.spin_until(lambda: sim.counters['rejected'] == 1)
    assert harness.spin_until(lambda: sim.counters['timeouts'] >= 2, 5.0)
    assert sim.t_ns >= 2_000_000                 # it stepped, with damping
    assert all(_finite_msg(m) for m in harness.received['joint_states'])


def test_lockstep_command_stamp_answers_the_joint_state_stamp(harness):
    sim = harness.add(SimNode(context=harness.context))
    harness.record(JointState, 'joint_states')
    commands = harness.publisher(JointState, 'joint_commands')
    grf = harness.publisher(JointTrajectory, 'grf')
    assert harness.wait_matched()
    assert harness.spin_until(lambda: harness.received['joint_states'])
    grf.publish(cv.grf_msg(cv.GrfPlan(0, 20_000_000, np.zeros((2, 4, 3)))))
    commands.publish(cv.joint_command_msg(1, NAMES, np.zeros(12)))   # wrong stamp: ignored
    harness.spin_until(lambda: False, 0.2)
    assert sim.t_ns == 0
    commands.publish(cv.joint_command_msg(0, NAMES, np.zeros(12)))
    # one joint_states period (500 Hz: 2 physics steps, the command law at each)
    assert harness.spin_until(lambda: sim.t_ns == 2_000_000)
    assert sim.counters['steps'] == 2
    commands.publish(cv.joint_command_msg(2_000_000, NAMES, np.zeros(12)))
    assert harness.spin_until(lambda: sim.t_ns == 4_000_000)
    assert sim.counters['timeouts'] == 0


def test_gait_switch_is_carried_by_the_plan(harness):
    scheduler = harness.add(GaitSchedulerNode(context=harness.context))
    harness.record(JointTrajectory, 'contact_plan')
    harness.record(PoseArray, 'footholds')
    odom = harness.publisher(Odometry, 'state_estimate')
    assert harness.wait_matched()
    odom.publish(_odometry(0))
    assert harness.spin_until(lambda: harness.received['contact_plan'])
    assert harness.received['contact_plan'][0].header.frame_id == 'trot'
    assert not scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING,
                                                   'moonwalk')])[0].successful
    assert scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING,
                                               'bound')])[0].successful
    odom.publish(_odometry(10_000_000))      # before the next plan is due: no plan
    odom.publish(_odometry(20_000_000))      # plan_step_s 0.02: the next plan
    assert harness.spin_until(lambda: len(harness.received['contact_plan']) == 2
                              and len(harness.received['footholds']) == 2)
    plan = cv.contact_plan_from_msg(harness.received['contact_plan'][1])
    assert plan.gait == 'bound'


def test_parameter_table_rows_are_well_formed():
    for table in (parameters.SIM, parameters.ESTIMATOR, parameters.SCHEDULER,
                  parameters.MPC, parameters.LEG_CONTROLLER, parameters.BRINGUP):
        names = [p.name for p in table]
        assert len(names) == len(set(names))
        for p in table:
            assert p.description
            if p.range is not None and p.default not in ([], None):
                assert p.range[0] <= p.default <= p.range[1] or p.default == 0.0




def test_realtime_mpc_ticks_on_its_step_grid_despite_jittered_estimate_stamps(harness):
    """Realtime: estimates at 500 Hz whose stamps jitter by up to +-0.4 ms; the MPC ticks
    once per MPC step, each tick within 1 ms of its grid time (the sample nearest to it),
    instead of on the first sample at or after the previous tick plus a step, which made
    about one tick in ten a sample late (446 of 500 bound ticks)."""
    from rclpy.serialization import serialize_message
    mpc = harness.add(MpcNode(context=harness.context, parameter_overrides=REALTIME))
    harness.record(JointTrajectory, 'grf')
    assert harness.wait_matched()
    step_ns = mpc.step_ns
    rng = np.random.default_rng(3)
    n_steps = 10
    samples = np.arange(0, n_steps * step_ns, 2_000_000)
    stamps = samples + rng.integers(-400_000, 400_001, samples.size)
    stamps[0] = 0
    for k, t_ns in enumerate(stamps):
        mpc.on_joints(serialize_message(standing_joints(int(t_ns))))
        mpc.on_estimate(serialize_message(_odometry(int(t_ns))))
    assert harness.spin_until(lambda: len(harness.received['grf']) >= n_steps)
    ticks = np.array([cv.grf_from_msg(m).t_ns for m in harness.received['grf']])
    grid = np.round(ticks / step_ns) * step_ns
    assert len(ticks) == n_steps, ticks
    assert np.all(np.abs(ticks - grid) <= 1_000_000), ticks - grid
    np.testing.assert_array_equal(grid, np.arange(n_steps) * step_ns)


def test_after_a_safe_period_the_legs_blend_back_to_the_controller(harness):
    """Realtime leg controller: fresh inputs (stance forces), then a joint state whose
    estimate is stale (damping), then fresh inputs again: over resume_ramp_s (0.05 s) the
    torque goes from the damping output's to the controller's (0, then 0.2 of it 10 ms
    later, all of it after 50 ms), not in one step."""
    from rclpy.serialization import serialize_message
    from srbmpc_ros.core.joint_command import command_torque
    legs = harness.add(LegControllerNode(context=harness.context, parameter_overrides=REALTIME))
    harness.record(JointState, 'joint_commands')
    assert harness.wait_matched()
    q = nominal_joint_angles(ROBOT)
    feet = legs.kinematics.foot_positions(q) + [0.0, 0.0, 0.2]
    weight = np.zeros((5, 4, 3))
    weight[:, :, 2] = ROBOT.weight_n / 4.0

    def inputs(t_ns, plan=True):
        if plan:
            legs.on_plan(serialize_message(cv.contact_plan_msg(
                sample_gait(load_gait('stand'), t_ns, 10_000_000, 20))))
            legs.on_footholds(serialize_message(cv.footholds_msg(t_ns, feet)))
        legs.on_grf(serialize_message(cv.grf_msg(cv.GrfPlan(t_ns, 20_000_000, weight))))
        legs.on_estimate(serialize_message(_odometry(t_ns)))

    def torque_at(t_ns):
        count = len(harness.received['joint_commands'])
        legs.on_joints(serialize_message(standing_joints(t_ns)))
        assert harness.spin_until(lambda: len(harness.received['joint_commands']) > count)
        stamp, command = cv.joint_command_from_msg(harness.received['joint_commands'][-1],
                                                   NAMES)
        assert stamp == t_ns
        return command_torque(command, q, np.zeros(12), np.zeros(12), np.zeros(12),
                              np.full(12, 99.0))

    inputs(0)
    full = torque_at(0)                          # standing: -J^T R^T f on every leg
    assert np.abs(full).max() > 1.0
    np.testing.assert_allclose(torque_at(200_000_000), 0.0)    # stale estimate: damping
    assert legs.counters['damping'] == 1
    inputs(400_000_000)
    np.testing.assert_allclose(torque_at(400_000_000), 0.0, atol=1e-9)   # the ramp starts
    inputs(410_000_000, plan=False)
    np.testing.assert_allclose(torque_at(410_000_000), 0.2 * full, rtol=1e-6, atol=1e-9)
    inputs(450_000_000, plan=False)
    np.testing.assert_allclose(torque_at(450_000_000), full, rtol=1e-6)
    assert legs.counters['resume_ramp_samples'] == 2

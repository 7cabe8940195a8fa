"""Live tuning while the lock-step stack walks: a leg-controller gain and an MPC weight
changed between two steps take effect at the next tick (the next joint command carries the
new swing gains; the next MPC tick solves with the new weights), an out-of-range value is
refused with a reason and changes nothing, and a weight preset loads by name."""
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = pytest.mark.ros

import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.core.leg_kinematics import joint_names  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.bringup import Stack  # noqa: E402
from srbmpc_ros.nodes.node_base import make_executor  # noqa: E402

WALL_LIMIT_S = 300.0


def _paused_stack(context):
    """The sim stack paused at t = 0 (stop_after_s ~0) and an executor spinning its nodes."""
    stack = Stack('sim', 'panther', context=context, overrides={'sim_node': [
        Parameter('stop_after_s', Parameter.Type.DOUBLE, 1e-9)]})
    executor = make_executor('events', context)
    for node in stack.nodes:
        executor.add_node(node)
    return stack, executor


def _run_to(stack, executor, t_s):
    sim = stack.backend
    sim.set_parameters([Parameter('stop_after_s', Parameter.Type.DOUBLE, t_s)])
    sim.advance()
    deadline = time.monotonic() + WALL_LIMIT_S
    while sim.t_ns < cv.seconds_to_ns(t_s) - sim.dt_ns // 2:
        executor.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, 'the stack did not reach the pause point'


def test_gain_and_weight_changes_apply_at_the_next_tick_and_bad_values_are_refused():
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = None
    try:
        stack, executor = _paused_stack(context)
        commands = []
        original = stack.backend.on_command

        def spy(data):
            commands.append(stack.backend.codec.command_from_bytes(data))
            original(data)
        for sub in stack.backend.subscriptions:
            if sub.topic_name == '/joint_commands':
                sub.callback = stack.backend.guarded('joint_commands', spy)
        legs, mpc = stack.leg_controller, stack.mpc
        _run_to(stack, executor, 0.42)                # trotting in place, FL and HR in swing
        before = legs.controller.gains.swing_joint_kp
        assert legs.get_parameter('swing_joint_kp').value == before   # shown, not empty
        ticks = mpc.counters['ticks']
        # out of range / invalid: refused with the reason, nothing changes
        refused = legs.set_parameters([Parameter('swing_joint_kp', Parameter.Type.DOUBLE,
                                                 500.0)])[0]
        assert not refused.successful and refused.reason
        assert legs.controller.gains.swing_joint_kp == before
        refused = mpc.set_parameters([Parameter('weights.stage.R', Parameter.Type.DOUBLE_ARRAY,
                                                [1.0, -5.0, 1.0])])[0]
        assert not refused.successful and 'R' in refused.reason
        refused = mpc.set_parameters([Parameter('weights', Parameter.Type.STRING,
                                                'no_such_preset')])[0]
        assert not refused.successful and 'unknown weights preset' in refused.reason
        # accepted: takes effect at the next tick
        assert legs.set_parameters([Parameter('swing_joint_kp', Parameter.Type.DOUBLE,
                                              7.5)])[0].successful
        assert mpc.set_parameters([Parameter('weights.stage.R', Parameter.Type.DOUBLE_ARRAY,
                                             [900.0, 900.0, 900.0])])[0].successful
        seen = len(commands)
        _run_to(stack, executor, 0.46)
        t_ns, command = commands[seen]
        swing = command.kp > 0.0
        assert swing.any(), 'a trot has swing legs'
        np.testing.assert_array_equal(command.kp[swing], 7.5)
        assert mpc.counters['ticks'] > ticks
        np.testing.assert_array_equal(mpc.core.mpc.weights.stage['R'], [900.0] * 3)
        # the user-set term persists, the rest follows a preset loaded by name
        assert mpc.set_parameters([Parameter('weights', Parameter.Type.STRING,
                                             'table2_sim_trotting')])[0].successful
        assert mpc.core.mpc.weights.name == 'table2_sim_trotting'
        np.testing.assert_array_equal(mpc.core.mpc.weights.stage['R'], [900.0] * 3)
        assert mpc.set_parameters([Parameter('weights.stage.R', Parameter.Type.DOUBLE_ARRAY,
                                             [])])[0].successful
        from srbmpc_ros.core.weights import load_weights
        np.testing.assert_array_equal(mpc.core.mpc.weights.stage['R'],
                                      load_weights('table2_sim_trotting').stage['R'])
        assert len(command.effort_nm) == len(joint_names())
    finally:
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)


class _PlanSpy:
    """Stands in for the scheduler's contact_plan publisher: keeps every plan it sends."""

    def __init__(self, publisher):
        self.publisher, self.plans = publisher, []

    def publish(self, data):
        self.plans.append(cv.contact_plan_from_bytes(data))
        self.publisher.publish(data)


def test_a_stance_duration_change_retimes_the_plan_from_the_next_stride():
    """stance_s changed while the stack trots: refused out of range (a reason, nothing
    changes); accepted, the published plans' stances last the new 0.3 s from one stride on
    (0.4 s before), no stance is cut shorter than that, and the robot keeps its height."""
    from srbmpc_ros.core.gait import load_gait
    from srbmpc_ros.core.robot import load_robot
    trot, new_stance_s, step_s = load_gait('trot'), 0.3, 0.02
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = None
    try:
        stack, executor = _paused_stack(context)
        scheduler = stack.scheduler
        spy = scheduler.pub_plan = _PlanSpy(scheduler.pub_plan)
        _run_to(stack, executor, 0.42)
        for value in (0.01, 5.0):          # below the range (the node's), above (ROS's)
            refused = scheduler.set_parameters([Parameter('stance_s', Parameter.Type.DOUBLE,
                                                          value)])[0]
            assert not refused.successful and refused.reason, value
            assert scheduler.get_parameter('stance_s').value == 0.0
            assert scheduler.scheduler.gait.stance_s == trot.stance_s
            assert scheduler.scheduler._requested is None
        request_s = 0.42
        assert scheduler.set_parameters([Parameter('stance_s', Parameter.Type.DOUBLE,
                                                   new_stance_s)])[0].successful
        _run_to(stack, executor, 1.7)
        plans = spy.plans
        t = np.array([p.t_ns for p in plans]) / 1e9
        first = np.array([p.duration_s[0][p.stance[0]].min() if p.stance[0].any() else np.nan
                          for p in plans])
        late = t > request_s + trot.period_s
        early = t < request_s
        assert np.allclose(first[early][~np.isnan(first[early])], trot.stance_s), first[early]
        assert np.allclose(first[late][~np.isnan(first[late])], new_stance_s), first[late]
        # realized stances (each plan's first point): none shorter than the new stance
        contact = np.array([p.stance[0] for p in plans])
        for leg in range(4):
            edges = np.flatnonzero(np.diff(contact[:, leg].astype(int)))
            lengths = [t[b + 1] - t[a + 1] for a, b in zip(edges[:-1], edges[1:])
                       if contact[a + 1, leg]]
            assert lengths and min(lengths) >= new_stance_s - step_s - 1e-6, (leg, lengths)
        assert scheduler.counters['gait_retimings'] == 1
        assert scheduler.diagnostic_values()['stance_s'] == new_stance_s
        z = stack.backend.world.ground_truth().p_world[2]
        assert z > 0.8 * load_robot('panther').nominal_height_m, z
    finally:
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)

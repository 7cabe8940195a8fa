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
        stack = Stack('sim', 'panther', context=context, overrides={'sim_node': [
            Parameter('stop_after_s', Parameter.Type.DOUBLE, 1e-9)]})
        executor = make_executor('events', context)
        for node in stack.nodes:
            executor.add_node(node)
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

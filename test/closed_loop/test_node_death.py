"""Nodes that die (issue 8 item 8): the stack as separate processes in realtime; killing the
estimator or the MPC mid-trot leads the leg controller to its safe behaviour within a few
periods (the sim wiring's: hold the standing angles; a robot's: damping), killing the leg
controller leads the sim to damping, nothing publishes NaN, and a restarted node lets the
stack resume (the robot walks on). Slow: five processes, restarts, ~10 s of sim time at
SRBMPC_REALTIME_FACTOR_PROCESSES (default 0.1)."""
import os
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from srbmpc_ros.core.leg_kinematics import joint_names  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.node_base import LATEST, RELIABLE, make_executor  # noqa: E402
from srbmpc_ros.nodes.wiring import CONTROL_NODES, wiring  # noqa: E402
from srbmpc_ros.tools.processes import NodeProcesses  # noqa: E402

#: five processes on a shared 2-core machine: a lower factor than the one-process runs
FACTOR = float(os.environ.get('SRBMPC_REALTIME_FACTOR_PROCESSES', '0.1'))
#: "within a few periods": the leg controller's estimate / GRF timeouts (0.02 s, 0.1 s of its
#: defaults) plus a few 2 ms samples for the news to travel
ESTIMATE_LOSS_S = 0.05
GRF_LOSS_S = 0.15
COMMAND_LOSS_S = 0.05
#: wall seconds a restarted node may take to come up (only ends a hang; nothing is judged on
#: it)
START_UP_WALL_S = 120.0


class Watcher(Node):
    """Ground truth, joint commands (damping or not, finite), GRFs, the sim's counters."""

    def __init__(self, context):
        super().__init__('death_watcher', context=context)
        self.codec = cv.JointCodec(joint_names())
        self.truth, self.commands, self.grf_stamps, self.sim = {}, [], [], {}
        self.bad = []
        self.cmd = self.create_publisher(Twist, 'cmd_vel', RELIABLE)
        self.create_subscription(Odometry, 'ground_truth/odom', self._truth, LATEST, raw=True)
        self.create_subscription(JointState, 'joint_commands', self._command, LATEST, raw=True)
        self.create_subscription(JointTrajectory, 'grf', self._grf, LATEST, raw=True)
        self.create_subscription(DiagnosticArray, 'diagnostics', self._diagnostics, 20)

    def _truth(self, data):
        s = cv.odometry_from_bytes(data)
        self.truth[s.t_ns] = s

    def _command(self, data):
        try:
            t_ns, command = self.codec.command_from_bytes(data)
        except Exception as err:          # noqa: BLE001  (a NaN would land here)
            self.bad.append(('joint_commands', err))
            return
        # the safe behaviour (hold or damp) sends no feed-forward torque at all; a walking
        # stack's stance legs always push
        safe = not command.effort_nm.any()
        self.commands.append((t_ns, safe))

    def _grf(self, data):
        try:
            self.grf_stamps.append(cv.grf_from_bytes(data).t_ns)
        except Exception as err:          # noqa: BLE001
            self.bad.append(('grf', err))

    def _diagnostics(self, msg):
        for status in msg.status:
            if status.name == 'sim_node':
                self.sim = {kv.key: kv.value for kv in status.values}

    @property
    def t_ns(self):
        return max(self.truth) if self.truth else 0


def _spin_until(executor, condition, wall_s, processes, watcher=None):
    """Spin; a teleop's cmd_vel at 5 Hz wall (a restarted node has not seen older ones)."""
    deadline = time.monotonic() + wall_s
    next_cmd = 0.0
    while not condition():
        executor.spin_once(timeout_sec=0.02)
        processes.check()
        if watcher is not None and time.monotonic() > next_cmd:
            watcher.cmd.publish(cv.twist_msg(0.3))
            next_cmd = time.monotonic() + 0.2
        assert time.monotonic() < deadline, 'timed out'


def _first_output(executor, watcher, victim, after_ns, processes):
    """Spin until the (restarted) victim's output stamped after after_ns arrives (a
    subscription only meanwhile: the watcher takes as little as it can from the stack)."""
    topic, msg_type = (('state_estimate', Odometry) if victim == 'state_estimator_node'
                       else ('grf', JointTrajectory))
    stamps = []
    subscription = watcher.create_subscription(
        msg_type, topic, lambda data: stamps.append(cv.stamp_of(data)), LATEST, raw=True)
    try:
        _spin_until(executor, lambda: stamps and max(stamps) > after_ns, START_UP_WALL_S,
                    processes, watcher)
    finally:
        watcher.destroy_subscription(subscription)


def _spin_sim(executor, watcher, seconds, processes):
    target = watcher.t_ns + int(seconds * 1e9)
    _spin_until(executor, lambda: watcher.t_ns >= target, 60.0 + 4 * seconds / FACTOR,
                processes, watcher)


def test_killed_nodes_lead_to_damping_and_a_restart_resumes():
    wired = wiring('sim', 'realtime')
    parameters = {name: dict(wired.parameters[name]) for name in wired.nodes}
    parameters['sim_node']['real_time_factor'] = FACTOR
    processes = NodeProcesses(parameters)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        watcher = Watcher(context)
        executor = make_executor('events', context)
        executor.add_node(watcher)
        for name in CONTROL_NODES:
            processes.start(name)
        _spin_until(executor, lambda: watcher.cmd.get_subscription_count() >= 2, 60.0,
                    processes)
        for _ in range(5):
            watcher.cmd.publish(cv.twist_msg(0.3))
            executor.spin_once(timeout_sec=0.02)
        processes.start('sim_node')
        _spin_sim(executor, watcher, 2.0, processes)           # trotting
        assert watcher.truth[watcher.t_ns].p_world[0] > 0.3, (watcher.truth[watcher.t_ns],
                                                              watcher.sim)

        def damping_after(t_ns):
            later = [(t, d) for t, d in watcher.commands if t > t_ns]
            return next((t for t, d in later if d), None)

        for victim, loss_s in (('state_estimator_node', ESTIMATE_LOSS_S),
                               ('mpc_node', GRF_LOSS_S)):
            killed_at = watcher.t_ns
            processes.kill(victim)
            _spin_sim(executor, watcher, 0.3, processes)
            if victim == 'mpc_node':
                # the watcher's newest ground truth lags the sim on a loaded machine: the
                # dead MPC's last GRF is a later lower bound of the kill's sim time
                killed_at = max(killed_at, max(watcher.grf_stamps))
            first = damping_after(killed_at)
            assert first is not None, f'no safe behaviour after killing {victim}'
            assert (first - killed_at) / 1e9 < loss_s, (victim, (first - killed_at) / 1e9)
            processes.start(victim)                            # the stack resumes
            restarted_at = watcher.t_ns
            # the window starts at the restarted node's first output, not at its spawn: its
            # start-up takes wall seconds (imports, building the QP), sim seconds at FACTOR
            # that a loaded machine would otherwise take out of the window
            _first_output(executor, watcher, victim, restarted_at, processes)
            _spin_sim(executor, watcher, 2.5, processes)
            # the last half second: commanding again (the stack stands up first if the body
            # sank)
            recent = [d for t, d in watcher.commands if t > watcher.t_ns - 0.5e9]
            print(victim, 'safe commands in the last 0.5 s', sum(recent), 'of', len(recent))
            # (an input late by more than its timeout on a loaded machine makes one safe
            # command now and then: a few per cent, not the stack staying safe)
            assert recent and sum(recent) < 0.05 * len(recent), \
                f'still safe after restarting {victim}'
            assert restarted_at < watcher.t_ns
            state = watcher.truth[watcher.t_ns]
            assert state.p_world[2] > 0.6 * 0.2, (victim, state.p_world)
            before = watcher.truth[max(s for s in watcher.truth if s < watcher.t_ns - 1e9)]
            assert state.p_world[0] - before.p_world[0] > 0.15, (victim, 'not walking on')
        # the leg controller dies: the sim damps the joints on its own
        timeouts_before = int(watcher.sim.get('command_timeouts', 0))
        processes.kill('leg_controller_node')
        _spin_sim(executor, watcher, 0.5, processes)
        _spin_until(executor, lambda: int(watcher.sim.get('command_timeouts', 0)) >
                    timeouts_before + 100, 30.0, processes)
        assert watcher.bad == []                              # nothing non-finite went out
        assert len(watcher.grf_stamps) > 50 and len(watcher.commands) > 1000
        assert np.isfinite([s.p_world for s in watcher.truth.values()]).all()
    finally:
        processes.stop()
        rclpy.shutdown(context=context)

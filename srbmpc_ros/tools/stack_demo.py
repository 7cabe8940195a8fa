"""The node stack in PyBullet, headless, lock-step, through real rclpy topics.

`srbmpc_stack_demo` (or `python -m srbmpc_ros.tools.stack_demo`) runs the demo of
tools/demo_stack.py. Every node runs in this process through real rclpy topics
(nodes.bringup); the sim publishes /clock and waits for each answer.

`run_stack(Scenario)` is the harness the closed-loop tests and the benchmark use: the
Stack plus a probe node that publishes cmd_vel / gait switches / pushes at sim times (the
sim paused at each, so they land on the same step every run) and records
ground_truth/odom and state_estimate. With `mode='realtime'` the same scenario runs with
the sim paced by the wall clock at `real_time_factor` and every node in its own executor
thread (bringup's realtime layout); only the pauses at the scheduled events stop it.
With `record_dir` it also records every stack topic
into a rosbag2 bag (tools/recorder.Recorder, in the same executor); `progress` is called
with (sim s, wall s) while it runs. The demo itself (record, plot, summary) is
tools/demo_stack.py; main() here runs it.
"""
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import rclpy
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from ..errors import ConfigError
from ..nodes import conversions as cv
from ..nodes.bringup import Stack
from ..nodes.node_base import RELIABLE, make_executor, spin_slice
from .run_data import fallen, ground_relative

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@dataclass
class Scenario:
    """What to run. commands: [(t_s, vx, vy, yaw_rate)]; gaits: [(t_s, name)];
    pushes: [(t_s, (fx, fy, fz))] world N for the sim's push_duration_s."""

    robot: str = 'panther'
    duration_s: float = 5.0
    commands: List[Tuple[float, float, float, float]] = field(
        default_factory=lambda: [(0.0, 0.3, 0.0, 0.0)])
    gaits: List[Tuple[float, str]] = field(default_factory=lambda: [(0.0, 'trot')])
    pushes: List[Tuple[float, tuple]] = field(default_factory=list)
    start: str = 'stand'
    executor: str = 'events'
    sim_overrides: List[Parameter] = field(default_factory=list)
    latency: bool = False           # record imu/data -> joint_commands arrival times
    mode: str = 'lockstep'
    real_time_factor: float = 1.0   # realtime only
    # {node name: [Parameter, ...]} for any node of the Stack, applied after the harness's
    # own (sim start / stop_after_s, the first gait), so they win
    overrides: Dict[str, List[Parameter]] = field(default_factory=dict)


@dataclass
class Record:
    """Ground truth (K, ...) at the sim's ground-truth rate and the estimates at the same
    stamps: t_s (K,), p (K, 3), v_world (K, 3), rpy (K, 3); est_p, est_v (K, 3)."""

    t_s: np.ndarray
    p: np.ndarray
    v_world: np.ndarray
    rpy: np.ndarray
    est_p: np.ndarray
    est_v: np.ndarray
    wall_s: float
    counters: dict
    latency_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    loop: dict = field(default_factory=dict)     # sim_node's LoopStats summary
    recording: object = None        # tools/recorder.RecordingSummary with record_dir
    # the sim's ground: the plane z = tan(slope_rad) x (sim_node slope_rad; 0: flat)
    slope_rad: float = 0.0


class Probe(Node):
    """Feeds cmd_vel and pushes; records truth and estimates."""

    def __init__(self, context=None, latency: bool = False) -> None:
        super().__init__('stack_probe', context=context)
        self.imu_wall, self.command_wall = {}, {}
        if latency:
            self.create_subscription(Imu, 'imu/data', self._on_imu, RELIABLE)
            self.create_subscription(JointState, 'joint_commands', self._on_command, RELIABLE)
        self.cmd = self.create_publisher(Twist, 'cmd_vel', RELIABLE)
        self.push = self.create_publisher(WrenchStamped, 'sim/push', RELIABLE)
        self.truth, self.estimates = {}, {}
        self.create_subscription(Odometry, 'ground_truth/odom', self._on_truth, RELIABLE,
                                 raw=True)
        self.create_subscription(Odometry, 'state_estimate', self._on_estimate, RELIABLE,
                                 raw=True)

    def _on_imu(self, msg):
        self.imu_wall.setdefault(cv.stamp_ns(msg.header.stamp), time.monotonic())

    def _on_command(self, msg):
        self.command_wall.setdefault(cv.stamp_ns(msg.header.stamp), time.monotonic())

    def latencies_ms(self) -> np.ndarray:
        """imu/data arrival -> joint_commands arrival of the same stamp (ms)."""
        common = sorted(set(self.imu_wall) & set(self.command_wall))
        return np.array([(self.command_wall[s] - self.imu_wall[s]) * 1e3 for s in common])

    def _on_truth(self, data):
        s = cv.odometry_from_bytes(data)
        self.truth[s.t_ns] = s

    def _on_estimate(self, data):
        t_ns = cv.stamp_of(data)
        # near the ground truth's stamps only (multiples of 10 ms; realtime stamps jitter)
        if abs((t_ns + 5_000_000) % 10_000_000 - 5_000_000) <= 1_000_000:
            self.estimates[t_ns] = cv.odometry_from_bytes(data)


def rpy_of(R: np.ndarray) -> np.ndarray:
    return np.array([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1, 1)),
                     np.arctan2(R[1, 0], R[0, 0])])


def run_stack(scenario: Scenario, wall_limit_s: float = 900.0, *,
              record_dir=None, record_topics: Optional[Sequence[str]] = None,
              progress: Optional[Callable[[float, float], None]] = None,
              progress_period_s: float = 5.0) -> Record:
    """Run the scenario through real rclpy topics (own context) and return the record.

    record_dir: a new folder for a rosbag2 bag of `record_topics` (default every stack
    topic; Recorder raises ConfigError if the folder exists), matched before the sim steps
    and closed at the end (Record.recording). progress(sim_s, wall_s): called every
    progress_period_s wall seconds while the sim steps, and once at the end."""
    from ..nodes.bringup import ExecutorThread
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = recorder = None
    threads = []
    try:
        sim = [Parameter('stop_after_s', Parameter.Type.DOUBLE, 1e-9 if scenario.mode ==
                         'realtime' else 0.0),
               Parameter('start', Parameter.Type.STRING, scenario.start),
               *scenario.sim_overrides]
        if scenario.mode == 'realtime':
            sim.append(Parameter('real_time_factor', Parameter.Type.DOUBLE,
                                 float(scenario.real_time_factor)))
        gait0 = scenario.gaits[0][1]
        overrides = {'sim_node': sim,
                     'gait_scheduler_node': [Parameter('gait', Parameter.Type.STRING, gait0)]}
        for name, params in scenario.overrides.items():
            overrides[name] = [*overrides.get(name, []), *params]
        stack = Stack('sim', scenario.robot, context=context, overrides=overrides,
                      mode=scenario.mode)
        probe = Probe(context, scenario.latency)
        groups = stack.executor_groups()
        executor = make_executor(scenario.executor, context)
        for node in [*groups[0], probe]:
            executor.add_node(node)
        threads = [ExecutorThread(group, scenario.executor, context).start()
                   for group in groups[1:]]
        if record_dir is not None:
            from .recorder import Recorder
            recorder = Recorder(record_dir, record_topics, context=context,
                                robot=scenario.robot)
            executor.add_node(recorder)
            recorder.start()
            _await_recorder(recorder, [*stack.nodes, probe], executor)
        commands = sorted(scenario.commands)
        gaits = sorted(scenario.gaits)[1:]
        pushes = sorted(scenario.pushes, key=lambda x: x[0])
        sim_node = stack.backend
        # The first command is in place before the sim starts stepping.
        _, vx, vy, wz = commands.pop(0)
        for _ in range(20):
            probe.cmd.publish(cv.twist_msg(vx, vy, wz))
            executor.spin_once(timeout_sec=0.005)
        # Pause points: every scheduled event happens at a step boundary, deterministic.
        events = sorted({t for t, *_ in commands} | {t for t, _ in gaits}
                        | {t for t, _ in pushes} | {scenario.duration_s})
        start = time.monotonic()
        next_report = start + progress_period_s
        for stop in events:
            sim_node.set_parameters([Parameter('stop_after_s', Parameter.Type.DOUBLE, stop)])
            if stack.wiring.mode == 'lockstep':
                sim_node.advance()
            while sim_node.t_ns < cv.seconds_to_ns(stop) - sim_node.dt_ns // 2:
                spin_slice(executor, 0.01, stack.realtime)   # as bringup spins it
                now = time.monotonic()
                if now - start > wall_limit_s:
                    raise TimeoutError(f'stack run exceeded {wall_limit_s} s of wall time')
                if progress is not None and now >= next_report:
                    progress(sim_node.t_ns / 1e9, now - start)
                    next_report = now + progress_period_s
            while commands and commands[0][0] <= stop + 1e-9:
                _, vx, vy, wz = commands.pop(0)
                _deliver(executor, probe.cmd, cv.twist_msg(vx, vy, wz),
                         lambda: stack.mpc.command.vx == vx and stack.mpc.command.yaw_rate == wz
                         and stack.scheduler.command.vx == vx)
            while gaits and gaits[0][0] <= stop + 1e-9:
                _, name = gaits.pop(0)
                result = stack.scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING,
                                                                   name)])[0]
                if not result.successful:
                    raise ConfigError(f'gait switch to {name!r} refused: {result.reason}')
            while pushes and pushes[0][0] <= stop + 1e-9:
                _, force = pushes.pop(0)
                count = sim_node.counters.get('pushes', 0)
                _deliver(executor, probe.push, cv.push_msg(sim_node.t_ns, force),
                         lambda: len(sim_node._pushes) > 0 or
                         sim_node.counters.get('pushes', 0) > count)
        wall = time.monotonic() - start
        if progress is not None:
            progress(sim_node.t_ns / 1e9, wall)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        counters = {node.get_name(): dict(node.counters) for node in stack.nodes}
        record = _record(probe, wall, counters)
        record.loop = sim_node.loop.summary()
        record.slope_rad = float(getattr(getattr(sim_node, 'world', None), 'slope_rad', 0.0))
        if recorder is not None:
            recorder.settle(executor)
            record.recording = recorder.stop()
        return record
    finally:
        for thread in threads:
            thread.stop()
        if recorder is not None:
            recorder.destroy_node()      # closes the bag if the run failed
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)


def _await_recorder(recorder, nodes, executor, timeout_s: float = 10.0) -> None:
    """Spin until the recorder has subscribed to (and matched) every recorded topic that
    these nodes publish, so the bag holds the run from its first step."""
    published = {pub.topic_name for node in nodes for pub in node.publishers}
    wanted = [c for name, c in recorder.channels.items() if name in published]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(c.subscription is not None or c.skip for c in wanted) and recorder.ready():
            return
        executor.spin_once(timeout_sec=0.02)
    missing = [c.fqn for c in wanted if c.subscription is None and not c.skip]
    recorder.notes.append(f'recording started before every topic was matched '
                          f'(not yet subscribed: {missing})')


def _deliver(executor, publisher, msg, arrived, budget_s: float = 5.0) -> None:
    """Publish while the sim is paused until the stack has it (deterministic timing)."""
    deadline = time.monotonic() + budget_s
    publisher.publish(msg)
    while not arrived() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    if not arrived():
        raise TimeoutError(f'{publisher.topic_name} did not reach the stack')


def _nearest(table: dict, stamps, tolerance_ns: int = 1_000_000):
    """table's entries at the stamps (nearest within tolerance, else None)."""
    keys = np.array(sorted(table), dtype=np.int64)
    out = []
    for stamp in stamps:
        if keys.size == 0:
            out.append(None)
            continue
        i = int(np.clip(np.searchsorted(keys, stamp), 1, keys.size - 1)) if keys.size > 1 else 0
        best = min((keys[j] for j in {i - 1, i} if 0 <= j < keys.size),
                   key=lambda k: abs(int(k) - stamp))
        out.append(table[int(best)] if abs(int(best) - stamp) <= tolerance_ns else None)
    return out


def _record(probe: Probe, wall: float, counters: dict) -> Record:
    stamps = sorted(probe.truth)
    truth = [probe.truth[s] for s in stamps]
    est = _nearest(probe.estimates, stamps)
    return Record(
        t_s=np.array(stamps) / 1e9, p=np.array([s.p_world for s in truth]),
        v_world=np.array([s.v_world for s in truth]),
        rpy=np.array([rpy_of(s.R_world_body) for s in truth]),
        est_p=np.array([est[i].p_world if est[i] is not None else np.full(3, np.nan)
                        for i in range(len(est))]),
        est_v=np.array([est[i].v_world if est[i] is not None else np.full(3, np.nan)
                        for i in range(len(est))]),
        wall_s=wall, counters=counters, latency_ms=probe.latencies_ms())


def body_z_of(rpy: np.ndarray) -> np.ndarray:
    """(K, 3) body z axes in the world from roll, pitch, yaw rpy (K, 3) rad (ZYX, world <-
    body)."""
    rpy = np.asarray(rpy, float)
    r, q, y = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    return np.column_stack([np.cos(y) * np.sin(q) * np.cos(r) + np.sin(y) * np.sin(r),
                            np.sin(y) * np.sin(q) * np.cos(r) - np.cos(y) * np.sin(r),
                            np.cos(q) * np.cos(r)])


def summary(record: Record, nominal_height_m: float, vx: Optional[float] = None) -> dict:
    """Distance, mean speed, heights, falls, timeouts, QP failures, estimator errors.

    fell: run_data.fallen on the height above the ground under the body (record.slope_rad's
    plane) and the tilt from its normal (max_tilt_to_ground_deg, height_above_ground_min_m:
    a test that wants the body more upright than "not fallen" asserts on those).
    height_mean_m, height_min_m: world z."""
    p, t = record.p, record.t_s
    above, tilt = ground_relative(p, body_z_of(record.rpy), record.slope_rad)
    fell = bool(fallen(above, tilt, nominal_height_m).any())
    ok = ~np.isnan(record.est_p[:, 0])
    distance = float(np.linalg.norm(p[-1, :2] - p[0, :2]))
    yaw = np.unwrap(record.rpy[:, 2])
    c = record.counters
    return {
        'sim_s': float(t[-1]), 'wall_s': record.wall_s,
        'real_time_factor': float(t[-1] / record.wall_s) if record.wall_s > 0 else float('nan'),
        'distance_m': distance, 'mean_vx_mps': float((p[-1, 0] - p[0, 0]) / (t[-1] - t[0])),
        'mean_yaw_rate_radps': float((yaw[-1] - yaw[0]) / (t[-1] - t[0])),
        'height_mean_m': float(p[:, 2].mean()), 'height_min_m': float(p[:, 2].min()),
        'max_roll_pitch_deg': float(np.degrees(np.abs(record.rpy[:, :2]).max())),
        'height_above_ground_min_m': float(above.min()),
        'max_tilt_to_ground_deg': float(tilt.max()),
        'fell': fell, 'nominal_height_m': float(nominal_height_m),
        'timeouts': sum(v.get('timeouts', 0) for v in c.values()),
        'rejected': sum(v.get('rejected', 0) for v in c.values()),
        'qp_failures': c.get('mpc_node', {}).get('qp_failures', 0),
        'safe_stance': c.get('mpc_node', {}).get('safe_stance', 0),
        'damping': c.get('leg_controller_node', {}).get('damping', 0),
        'estimator_final_xy_error_m': float(np.linalg.norm(
            record.est_p[ok][-1, :2] - p[ok][-1, :2])) if ok.any() else float('nan'),
        'estimator_velocity_rms_mps': float(np.sqrt(np.mean(np.sum(
            (record.est_v[ok] - record.v_world[ok]) ** 2, axis=1)))) if ok.any() else
        float('nan'),
    }


def main(argv=None) -> int:
    """The demo: tools/demo_stack.main (record, plot, one-line summary)."""
    from .demo_stack import main as demo_main
    return demo_main(argv)


if __name__ == '__main__':
    sys.exit(main())

"""Benchmark (not a test): real-time factor of the whole node stack in lock-step, in one
process (bringup, EventsExecutor and SingleThreadedExecutor) and as separate processes, and
the latency from an imu/data message to the joint_commands message of the same stamp, as
seen by a probe node (median, p99).

`srbmpc_bench_stack [--duration 4]` (or `python -m srbmpc_ros.tools.bench_stack`). The
figures depend on the machine's load: compare the rows of one run, not runs of two days.

`run_processes` runs the stack as separate processes (one per node, `python -m
srbmpc_ros.nodes.X`, as `ros2 run srbmpc_ros X`) started with their defaults; only the sim
gets `stop_after_s`, and cmd_vel is published before the sim starts. Counters come from each
node's diagnostics.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ..nodes import conversions as cv
from .stack_demo import Probe, Record, _record

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
CONTROL_NODES = ('state_estimator_node', 'gait_scheduler_node', 'mpc_node',
                 'leg_controller_node')


def node_command(name: str, *ros_args: str) -> list:
    """The command line of one node process."""
    command = [sys.executable, '-m', f'srbmpc_ros.nodes.{name}']
    return command + (['--ros-args', *ros_args] if ros_args else [])


class _Diagnostics(Node):
    def __init__(self, context):
        super().__init__('stack_diagnostics_probe', context=context)
        self.latest = {}
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on, 50)

    def _on(self, msg):
        for status in msg.status:
            self.latest[status.name] = {kv.key: kv.value for kv in status.values}


def run_processes(duration_s: float, vx: float = 0.3, yaw_rate: float = 0.0,
                  robot: Optional[str] = None, wall_limit_s: float = 900.0,
                  env: Optional[dict] = None, latency: bool = False) -> Record:
    """Start the five node processes, trot for duration_s sim seconds, stop them."""
    env = dict(os.environ if env is None else env)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    robot_args = ['-p', f'robot:={robot}'] if robot else []
    context = rclpy.Context()
    rclpy.init(context=context)
    processes = []
    try:
        probe = Probe(context, latency)
        diagnostics = _Diagnostics(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        executor.add_node(diagnostics)
        for name in CONTROL_NODES:
            processes.append(subprocess.Popen(node_command(name, *robot_args), env=env,
                                              stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE))
        deadline = time.monotonic() + 30.0
        while probe.cmd.get_subscription_count() < 2:
            executor.spin_once(timeout_sec=0.05)
            _check(processes)
            if time.monotonic() > deadline:
                raise TimeoutError('the scheduler and MPC did not subscribe to cmd_vel')
        for _ in range(10):
            probe.cmd.publish(cv.twist_msg(vx, 0.0, yaw_rate))
            executor.spin_once(timeout_sec=0.02)
        processes.append(subprocess.Popen(
            node_command('sim_node', '-p', f'stop_after_s:={duration_s}', *robot_args),
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
        start = None
        stop_ns = cv.seconds_to_ns(duration_s) - 500_000
        deadline = time.monotonic() + wall_limit_s
        while not probe.truth or max(probe.truth) < stop_ns:
            executor.spin_once(timeout_sec=0.05)
            if start is None and len(probe.truth) > 1:
                start = time.monotonic()
            _check(processes)
            if time.monotonic() > deadline:
                raise TimeoutError(f'separate-process run exceeded {wall_limit_s} s')
        wall = time.monotonic() - (start or time.monotonic())
        until = time.monotonic() + 3.0   # one more diagnostics round from every node
        while time.monotonic() < until and len(diagnostics.latest) < 5:
            executor.spin_once(timeout_sec=0.05)
        settle = time.monotonic() + 1.2
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        counters = {name: {k: _number(v) for k, v in values.items()}
                    for name, values in diagnostics.latest.items()}
        return _record(probe, wall, counters)
    finally:
        for process in processes:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        rclpy.shutdown(context=context)


def _number(text: str):
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def _check(processes) -> None:
    for process in processes:
        if process.poll() is not None:
            error = process.stderr.read().decode(errors='replace')[-2000:]
            raise RuntimeError(f'{" ".join(process.args)} exited with {process.returncode}: '
                               f'{error}')


def _row(label, record):
    latency = record.latency_ms
    sim_s = float(record.t_s[-1]) if len(record.t_s) else 0.0
    row = {'setup': label, 'sim_s': sim_s, 'wall_s': record.wall_s,
           'real_time_factor': sim_s / record.wall_s if record.wall_s else float('nan'),
           'steps_per_s': 1000.0 * sim_s / record.wall_s if record.wall_s else float('nan'),
           'latency_median_ms': float(np.median(latency)) if latency.size else float('nan'),
           'latency_p99_ms': float(np.percentile(latency, 99)) if latency.size else float('nan'),
           'timeouts': sum(int(v.get('timeouts', 0)) for v in record.counters.values())}
    print(f"{label:<34} RTF {row['real_time_factor']:5.3f}  ({row['steps_per_s']:6.0f} "
          f"steps/s)  IMU->command latency median {row['latency_median_ms']:6.2f} ms, "
          f"p99 {row['latency_p99_ms']:6.2f} ms  timeouts {row['timeouts']}", flush=True)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=4.0, help='sim seconds per setup')
    parser.add_argument('--json', help='write the rows to this file')
    parser.add_argument('--skip-processes', action='store_true')
    args = parser.parse_args(argv)
    from .stack_demo import Scenario, run_stack
    print(f'stack benchmark: panther trot 0.3 m/s, {args.duration} sim s per setup, '
          f'lock-step at 1 kHz physics and sensors, MPC 50 Hz', flush=True)
    rows = [
        _row('one process, EventsExecutor', run_stack(Scenario(duration_s=args.duration,
                                                                latency=True))),
        _row('one process, SingleThreadedExecutor', run_stack(Scenario(
            duration_s=args.duration, latency=True, executor='single'))),
    ]
    if not args.skip_processes:
        rows.append(_row('separate processes (EventsExecutor)',
                         run_processes(args.duration, latency=True)))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(rows, stream, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())

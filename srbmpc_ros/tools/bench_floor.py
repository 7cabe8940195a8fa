"""The machine's answer-latency floor with rclpy: what the realtime keep-up criterion (latency
p99 <= 3 ms, under 1 % missed deadlines) can at best be here, with none of the stack's work.

`python -m srbmpc_ros.tools.bench_floor [--seconds 10] [--rate 500] [--work-ms 0]`

The same layout as bringup's realtime stack, with nothing in it: a pacing thread publishes a
joint_states-sized JointState at `rate` Hz on the wall clock (sensor QoS, as sim_node), an
answering node in its own executor thread (bringup's ExecutorThread) publishes a JointState
of the same stamp for each (depth-1, as the leg controller; `work_ms` of pure-Python busy work
first, to stand in for its computation), and the source's own executor thread takes the
answers. Latency and deadlines as sim_node counts them (nodes/loop_stats.LoopStats). When this
floor's p99 is above 3 ms, no stack can meet the criterion on this machine at that load.
"""
import argparse
import json
import os
import threading
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ..core.leg_kinematics import joint_names
from ..nodes import conversions as cv
from ..nodes.bringup import ExecutorThread
from ..nodes.loop_stats import LoopStats
from ..nodes.node_base import LATEST, SENSOR
from .calibration import calibration_s

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _busy(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def measure_floor(seconds: float = 10.0, rate_hz: float = 500.0, work_ms: float = 0.0,
                  executor: str = 'events') -> dict:
    """LoopStats.summary() of a bare rclpy sample -> answer loop (module docstring), plus
    the settings and the load average."""
    context = rclpy.Context()
    rclpy.init(context=context)
    threads = []
    try:
        stats = LoopStats()
        names = joint_names()
        source = Node('floor_source', context=context)
        answer = Node('floor_answer', context=context)
        pub = source.create_publisher(JointState, 'floor/joint_states', SENSOR)
        reply = answer.create_publisher(JointState, 'floor/joint_commands', LATEST)

        def on_sample(msg):
            _busy(work_ms / 1e3)
            reply.publish(msg)

        answer.create_subscription(JointState, 'floor/joint_states', on_sample, SENSOR)
        source.create_subscription(
            JointState, 'floor/joint_commands',
            lambda msg: stats.answered(cv.stamp_ns(msg.header.stamp), time.monotonic()),
            LATEST)
        threads = [ExecutorThread([node], executor, context).start()
                   for node in (source, answer)]
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() == 0 or reply.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise TimeoutError('the floor nodes did not match within 10 s')
            time.sleep(0.01)
        msg = cv.joint_state_msg(0, names, [0.0] * 12, [0.0] * 12, [0.0] * 12)
        period = 1.0 / rate_hz
        stop = threading.Event()

        def pace():
            start = time.monotonic()
            k = 0
            while not stop.is_set():
                k += 1
                due = start + k * period
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                msg.header.stamp = cv.to_stamp(k * 1_000_000)
                stats.published(k * 1_000_000, time.monotonic())
                pub.publish(msg)

        pacer = threading.Thread(target=pace, name='floor_pacer', daemon=True)
        pacer.start()
        time.sleep(seconds)
        stop.set()
        pacer.join(timeout=2.0)
        time.sleep(0.05)
        return {**stats.summary(), 'rate_hz': rate_hz, 'work_ms': work_ms, 'seconds': seconds,
                'executor': executor, 'load_average': list(os.getloadavg())}
    finally:
        for thread in threads:
            thread.stop()
        rclpy.shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--rate', type=float, default=500.0, help='samples per second (Hz)')
    parser.add_argument('--work-ms', type=float, default=0.0,
                        help='busy work (ms) of the answering callback')
    parser.add_argument('--json', help='also write the figures to this file')
    args = parser.parse_args(argv)
    print(f'calibration {calibration_s():.2f} s CPU, load average {os.getloadavg()}')
    result = measure_floor(args.seconds, args.rate, args.work_ms)
    print(f"rclpy floor at {args.rate:g} Hz, work {args.work_ms:g} ms: latency median "
          f"{result['latency_median_ms']:.2f} ms, p99 {result['latency_p99_ms']:.2f} ms, "
          f"missed {100 * result['deadline_miss_fraction']:.2f} % of "
          f"{result['samples']} samples")
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""srbmpc_echo: print a topic's messages as YAML, or its receive rate, without ros2cli.

    srbmpc_echo TOPIC [--once]            like `ros2 topic echo` (one YAML document per message)
    srbmpc_echo TOPIC --rate [--window N] like `ros2 topic hz` (mean rate; min, max, std dev
                                          of the period over the last N messages, each second)

The type is discovered from the graph and the subscription's QoS matches the publishers'
(tools/ros_graph). Exit 0 on Ctrl-C / SIGTERM (or after one message / one rate report with
--once); 1 with the reason when the topic has no publisher within --timeout wall seconds.
"""
import argparse
import collections
import math
import os
import signal
import sys
import time
from typing import Optional

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..errors import ConfigError
from . import ros_graph
from .msg_yaml import to_yaml

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


class RateMonitor:
    """Receive times (s) of the last `window` messages -> rate statistics."""

    def __init__(self, window: int = 10000) -> None:
        if window < 2:
            raise ConfigError(f'the rate window must be >= 2 messages, got {window}')
        self.times = collections.deque(maxlen=window)
        self.total = 0

    def add(self, t_s: float) -> None:
        self.times.append(t_s)
        self.total += 1

    def stats(self) -> Optional[dict]:
        """{'rate_hz', 'min_s', 'max_s', 'std_s', 'window'} over the window, or None with
        fewer than 2 messages."""
        if len(self.times) < 2:
            return None
        times = list(self.times)
        periods = [b - a for a, b in zip(times[:-1], times[1:])]
        mean = sum(periods) / len(periods)
        std = math.sqrt(sum((p - mean) ** 2 for p in periods) / len(periods))
        return {'rate_hz': 1.0 / mean if mean > 0 else float('inf'), 'min_s': min(periods),
                'max_s': max(periods), 'std_s': std, 'window': len(times)}


def format_rate(stats: dict) -> str:
    """The two lines `ros2 topic hz` prints."""
    return (f"average rate: {stats['rate_hz']:.3f}\n"
            f"\tmin: {stats['min_s']:.3f}s max: {stats['max_s']:.3f}s "
            f"std dev: {stats['std_s']:.5f}s window: {stats['window']}")


def wait_for_publishers(node: Node, fqn: str, timeout_s: float, stop):
    """(type, publisher infos) once the topic has a publisher; None after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not stop():
        publishers = node.get_publishers_info_by_topic(fqn)
        if publishers:
            return publishers[0].topic_type, publishers
        if time.monotonic() >= deadline:
            return None
        rclpy.spin_once(node, timeout_sec=0.05)
    return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='srbmpc_echo', description=__doc__.splitlines()[0])
    parser.add_argument('topic', help='topic name (e.g. joint_states or /mpc/status)')
    parser.add_argument('--once', action='store_true',
                        help='exit after one message (with --rate: after one report)')
    parser.add_argument('--rate', action='store_true', help='report the receive rate')
    parser.add_argument('--window', type=int, default=10000,
                        help='--rate: messages in the statistics window')
    parser.add_argument('--period', type=float, default=1.0,
                        help='--rate: wall seconds between reports')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='wall seconds to wait for a publisher of the topic')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='--rate: measure periods in /clock time instead of wall time')
    args = parser.parse_args(argv)
    fqn = args.topic if args.topic.startswith('/') else '/' + args.topic
    try:
        monitor = RateMonitor(args.window) if args.rate else None
    except ConfigError as err:
        print(f'srbmpc_echo: {err}', file=sys.stderr)
        return 1

    stop = {'flag': False}

    def on_signal(_signum, _frame):
        stop['flag'] = True

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = Node('srbmpc_echo', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, bool(args.use_sim_time))])
        found = wait_for_publishers(node, fqn, args.timeout, lambda: stop['flag'])
        if found is None:
            if stop['flag']:
                return 0
            known = ros_graph.graph_types(node, fqn)
            why = 'it has subscribers only' if known else 'it is not on the graph'
            print(f'srbmpc_echo: topic {fqn!r} has no publisher after {args.timeout:g} s '
                  f'({why})', file=sys.stderr)
            return 1
        type_name, publishers = found
        try:
            msg_class = ros_graph.message_class(type_name)
        except ConfigError as err:
            print(f'srbmpc_echo: {err}', file=sys.stderr)
            return 1
        qos = ros_graph.compatible_qos(publishers, 1000 if args.rate else 100)
        state = {'done': False}

        def on_message(msg):
            if state['done']:
                return
            print(to_yaml(msg) + '---', flush=True)
            state['done'] = args.once

        def on_raw(_data):
            monitor.add(node.get_clock().now().nanoseconds * 1e-9)

        node.create_subscription(msg_class, fqn, on_raw if args.rate else on_message, qos,
                                 raw=args.rate)
        if args.rate:
            print(f'srbmpc_echo: {fqn} [{type_name}] rate ({ros_graph.qos_label(qos)})',
                  flush=True)
        next_report = time.monotonic() + args.period
        reported = 0
        while not stop['flag'] and not state['done']:
            rclpy.spin_once(node, timeout_sec=0.05)
            if args.rate and time.monotonic() >= next_report:
                next_report += args.period
                stats = monitor.stats() if monitor.total > reported else None
                reported = monitor.total
                print(format_rate(stats) if stats else 'no new messages', flush=True)
                state['done'] = args.once and stats is not None
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == '__main__':
    sys.exit(main())

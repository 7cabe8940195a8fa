"""srbmpc_record: record stack topics into a rosbag2 bag (MCAP), for machines without ros2cli.

    srbmpc_record --out DIR [--topics T ...] [--duration S] [--use-sim-time]

Default topics: every topic of the stack's contract (srbmpc_ros/nodes/topics.py), under its
fully qualified name. A topic outside the contract is accepted as NAME:pkg/msg/Type, or as
NAME when the graph shows its type within --discovery-timeout. Stops after --duration wall
seconds, or on Ctrl-C / SIGTERM, and closes the bag cleanly. Beside the bag: parameters.yaml,
robot.yaml, version.yaml, recording.yaml (tools/recorder.py). Exit 0 when the bag was
written, 1 when refused (unknown topic, existing --out) with the reason.
"""
import argparse
import os
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..errors import ConfigError
from ..nodes.node_base import make_executor
from . import ros_graph
from .recorder import Recorder, parse_topic

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _refuse(text: str) -> int:
    print(f'srbmpc_record: refused: {text}', file=sys.stderr)
    return 1


def resolve_topics(node: Node, specs, timeout_s: float):
    """Give every spec a type: the contract's, the one written after ':', or the graph's
    (waited for up to timeout_s). Returns ['name:type', ...]; raises ConfigError."""
    resolved, unknown = [], []
    for spec in specs:
        fqn, type_name = parse_topic(spec)
        if type_name is None:
            unknown.append(fqn)
        resolved.append((fqn, type_name))
    deadline = time.monotonic() + timeout_s
    found = {}
    for fqn in unknown:
        type_name = ros_graph.wait_for_type(node, fqn, max(0.0, deadline - time.monotonic()),
                                            spin=lambda: rclpy.spin_once(node, timeout_sec=0.05))
        if type_name is None:
            raise ConfigError(f'unknown topic {fqn!r}: not in the stack contract '
                              f'(srbmpc_ros/nodes/topics.py) and not on the graph within '
                              f'{timeout_s:g} s; give its type as {fqn}:pkg/msg/Type')
        found[fqn] = type_name
    return [f'{fqn}:{type_name or found[fqn]}' for fqn, type_name in resolved]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='srbmpc_record', description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, help='the bag folder to create (must not exist)')
    parser.add_argument('--topics', nargs='+', default=None,
                        help='topics (default: every stack topic); NAME or NAME:pkg/msg/Type')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='stop after this many wall seconds (0: until Ctrl-C / SIGTERM)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='stamp messages with /clock time instead of the wall clock')
    parser.add_argument('--discovery-timeout', type=float, default=3.0,
                        help='wall seconds to wait for the type of a topic outside the contract')
    parser.add_argument('--robot', default=None,
                        help="robot description to store (default: the nodes' robot parameter)")
    args = parser.parse_args(argv)
    if args.duration < 0:
        return _refuse(f'--duration must be >= 0, got {args.duration}')
    out = Path(args.out)
    if out.exists():
        return _refuse(f'--out {str(out)!r} already exists; choose a new folder')

    stop = {'reason': None}

    def on_signal(signum, _frame):
        stop['reason'] = signal.Signals(signum).name

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    recorder = None
    try:
        try:
            specs = args.topics or ros_graph.contract_names()
            if any(parse_topic(s)[1] is None for s in specs):
                lookup = Node('srbmpc_record_lookup')
                try:
                    specs = resolve_topics(lookup, specs, args.discovery_timeout)
                finally:
                    lookup.destroy_node()
            recorder = Recorder(out, specs, robot=args.robot, use_sim_time=args.use_sim_time)
        except ConfigError as err:
            return _refuse(str(err))
        executor = make_executor('events')
        executor.add_node(recorder)
        recorder.start()
        print(f'srbmpc_record: recording {len(recorder.channels)} topics into {out} '
              f'({"for %g s" % args.duration if args.duration else "until Ctrl-C"})',
              flush=True)
        start = time.monotonic()
        while stop['reason'] is None:
            if args.duration and time.monotonic() - start >= args.duration:
                stop['reason'] = 'duration'
                break
            executor.spin_once(timeout_sec=0.1)
        recorder.settle(executor, timeout_s=2.0)
        summary = recorder.stop()
        total = sum(summary.counts.values())
        print(f'srbmpc_record: stopped ({stop["reason"]}) after {time.monotonic() - start:.1f} s;'
              f' {total} messages in {out}')
        for fqn, count in summary.counts.items():
            if fqn not in summary.not_published:
                print(f'  {fqn}: {count}')
        if summary.not_published:
            print(f'  never published: {", ".join(summary.not_published)}')
        if summary.parameters_missing:
            print(f'  parameters not read from: {", ".join(summary.parameters_missing)}')
        for note in summary.notes:
            print(f'  note: {note}')
        return 0
    finally:
        if recorder is not None:
            recorder.destroy_node()
        rclpy.shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == '__main__':
    sys.exit(main())

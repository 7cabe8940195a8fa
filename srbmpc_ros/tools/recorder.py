"""The recorder: an rclpy node writing a rosbag2 bag (MCAP, format 9) with rosbags.

In-process use (next to the stack nodes, in the same executor):

    recorder = Recorder('out/run1', context=context)     # refuses an existing folder
    executor.add_node(recorder)
    recorder.start()                 # opens the bag, subscribes to what is published
    ...                              # spin the executor as usual
    recorder.settle(executor)        # optional: let the parameter reads finish (<= 2 s)
    summary = recorder.stop()        # closes the bag, writes the files beside it
    recorder.destroy_node()

Topics are subscribed raw (nothing is deserialized) once a publisher is on the graph, with
a QoS compatible with it (tools/ros_graph.compatible_qos), and written under their fully
qualified names; the bag's timestamps are the recorder clock's receive times (wall clock;
sim time with use_sim_time=True). Beside the bag: parameters.yaml, robot.yaml,
version.yaml (tools/run_snapshot) and recording.yaml (what was recorded: topics, types,
counts, QoS, what was never published, the parameter changes seen).
"""
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.rosbag2 import StoragePlugin, Writer

from ..errors import ConfigError
from . import bag_types, ros_graph, run_snapshot

RECORDING_FILE = 'recording.yaml'


def parse_topic(spec: str) -> tuple:
    """'name' or 'name:pkg/msg/Type' -> (fully qualified name, type or None). A name in the
    stack's contract (nodes/topics.py) gets its contract type."""
    name, _, type_name = spec.partition(':')
    name = name.strip()
    if not name:
        raise ConfigError(f'topic {spec!r} has no name')
    fqn = name if name.startswith('/') else '/' + name
    if type_name:
        ros_graph.split_type(type_name)
        return fqn, type_name
    return fqn, ros_graph.contract_type(fqn)


@dataclass
class _Channel:
    fqn: str
    type_name: str
    subscription: object = None
    connection: object = None
    count: int = 0
    qos: str = ''
    skip: bool = False              # cannot be recorded (type not installed); not retried


@dataclass
class RecordingSummary:
    """What stop() wrote: the bag folder, messages per topic, topics never published,
    nodes whose parameters could not be read, and notes."""

    path: Path
    counts: Dict[str, int]
    not_published: List[str]
    parameters_missing: List[str]
    notes: List[str] = field(default_factory=list)


class Recorder(Node):
    """Records topics into a new rosbag2 folder `out_dir` (refused if it exists).

    topics: names or 'name:pkg/msg/Type' (default: every topic of nodes/topics.TOPICS); a
    name outside the contract needs its type (the CLI looks it up on the graph). robot: the
    description to store (default: the nodes' `robot` parameter). Raises ConfigError.
    """

    def __init__(self, out_dir, topics: Optional[Sequence[str]] = None, *, context=None,
                 node_name: str = 'srbmpc_recorder', robot: Optional[str] = None,
                 use_sim_time: bool = False, discovery_period_s: float = 0.25,
                 queue_depth: int = 1000) -> None:
        self.out_dir = Path(out_dir)
        if self.out_dir.exists():
            raise ConfigError(f'--out {str(self.out_dir)!r} already exists; the recorder '
                              f'never overwrites a recording (choose a new folder)')
        specs = list(topics) if topics else ros_graph.contract_names()
        self.channels: Dict[str, _Channel] = {}
        for spec in specs:
            fqn, type_name = parse_topic(spec)
            if type_name is None:
                raise ConfigError(f'unknown topic {fqn!r}: not in the stack contract '
                                  f'(srbmpc_ros/nodes/topics.py); give it as NAME:pkg/msg/Type')
            self.channels.setdefault(fqn, _Channel(fqn, type_name))
        if queue_depth < 1:
            raise ConfigError(f'queue_depth must be >= 1, got {queue_depth}')
        super().__init__(node_name, context=context, parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, bool(use_sim_time))])
        self.robot = robot
        self.queue_depth = queue_depth
        self.discovery_period_s = discovery_period_s
        self.notes: List[str] = []
        self._lock = threading.Lock()
        self._writer = None
        self._timer = None
        self._snapshot = None
        self._summary = None
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

    # ---- lifecycle --------------------------------------------------------------------
    @property
    def recording(self) -> bool:
        return self._writer is not None

    def start(self) -> None:
        """Open the bag and subscribe to every wanted topic already published (the others
        as their publishers appear). Call once."""
        if self._writer is not None or self._summary is not None:
            raise ConfigError('the recorder was already started')
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        writer = Writer(self.out_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        self._writer = writer
        self._started_wall = time.time()
        self._snapshot = run_snapshot.ParameterSnapshot(self)
        self._snapshot.on_update = self._write_parameters
        self._discover()
        self._timer = self.create_timer(self.discovery_period_s, self._discover,
                                        clock=self._wall)

    def settle(self, executor, timeout_s: float = 2.0) -> bool:
        """Spin `executor` (which holds this node) until the parameter reads in flight are
        answered, at most timeout_s wall seconds. True if none is pending."""
        deadline = time.monotonic() + timeout_s
        self._discover()
        while self._snapshot is not None and self._snapshot.pending and \
                time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return not (self._snapshot and self._snapshot.pending)

    def ready(self) -> bool:
        """True when every wanted topic that has publishers is subscribed and matched."""
        for channel in self.channels.values():
            publishers = 0 if channel.skip else self.count_publishers(channel.fqn)
            if publishers and (channel.subscription is None or
                               channel.subscription.get_publisher_count() < publishers):
                return False
        return True

    def stop(self) -> RecordingSummary:
        """Stop recording, close the bag and write the files beside it (idempotent)."""
        if self._summary is not None:
            return self._summary
        if self._writer is None:
            raise ConfigError('the recorder was never started')
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        for channel in self.channels.values():
            if channel.subscription is not None:
                self.destroy_subscription(channel.subscription)
                channel.subscription = None
        with self._lock:
            writer, self._writer = self._writer, None
            writer.close()
        snapshot = self._snapshot
        snapshot.close()
        run_snapshot.write_parameters(self.out_dir, snapshot)
        reason = run_snapshot.write_robot(self.out_dir, self.robot or snapshot.robot())
        if reason:
            self.notes.append(f'robot description not stored: {reason}')
        version = run_snapshot.write_version(self.out_dir)
        missing = snapshot.pending + snapshot.failed
        self._summary = RecordingSummary(
            self.out_dir, {c.fqn: c.count for c in self.channels.values()},
            [c.fqn for c in self.channels.values() if c.connection is None], missing,
            list(self.notes))
        run_snapshot._write_yaml(self.out_dir / RECORDING_FILE, {
            'started_unix_s': round(self._started_wall, 3),
            'stopped_unix_s': round(time.time(), 3),
            'clock': 'sim' if self.get_parameter('use_sim_time').value else 'wall',
            'version': version,
            'topics': {c.fqn: {'type': c.type_name, 'count': c.count, 'qos': c.qos}
                       for c in self.channels.values() if c.connection is not None},
            'not_published': self._summary.not_published,
            'parameters_missing': missing,
            'parameters_uninitialized': snapshot.uninitialized,
            'parameter_changes': snapshot.changes,
            'notes': self.notes,
        })
        return self._summary

    def destroy_node(self) -> None:
        if self._writer is not None:
            self.stop()
        super().destroy_node()

    # ---- recording --------------------------------------------------------------------
    @property
    def counts(self) -> Dict[str, int]:
        return {c.fqn: c.count for c in self.channels.values()}

    def _discover(self) -> None:
        if self._writer is None:
            return
        for channel in self.channels.values():
            if channel.subscription is None and not channel.skip:
                self._subscribe(channel)
        self._snapshot.poll()

    def _subscribe(self, channel: _Channel) -> None:
        publishers = self.get_publishers_info_by_topic(channel.fqn)
        if not publishers:
            return
        graph_type = publishers[0].topic_type
        if graph_type != channel.type_name:
            self.notes.append(f'{channel.fqn}: published as {graph_type}, not '
                              f'{channel.type_name}; recorded as {graph_type}')
            channel.type_name = graph_type
        try:
            msg_class = ros_graph.message_class(channel.type_name)
            msgdef, rihs01 = bag_types.definition(channel.type_name)
        except ConfigError as err:
            self.notes.append(f'{channel.fqn} not recorded: {err}')
            channel.skip = True
            return
        qos = ros_graph.compatible_qos(publishers, self.queue_depth)
        channel.qos = ros_graph.qos_label(qos)
        with self._lock:
            channel.connection = self._writer.add_connection(
                channel.fqn, channel.type_name, msgdef=msgdef, rihs01=rihs01,
                offered_qos_profiles=[bag_types.bag_qos(p.qos_profile) for p in publishers])
        channel.subscription = self.create_subscription(
            msg_class, channel.fqn, lambda data, c=channel: self._write(c, data), qos,
            raw=True)

    def _write(self, channel: _Channel, data: bytes) -> None:
        stamp = self.get_clock().now().nanoseconds
        with self._lock:
            if self._writer is None:
                return
            self._writer.write(channel.connection, stamp, data)
            channel.count += 1

    def _write_parameters(self) -> None:
        if self._snapshot is not None:
            run_snapshot.write_parameters(self.out_dir, self._snapshot)

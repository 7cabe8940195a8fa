"""What every node of the stack shares: QoS per mode, raw (serialized) subscriptions and
publishers, parameter declaration, counters, throttled rejection of bad messages,
diagnostics, and a `run(node_class)` main for executables."""
import inspect
import os
import signal
import sys
import time
from typing import Callable, Optional, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from ..errors import ConfigError, MessageError
from . import conversions as cv
from . import parameters
from .rates import RateMonitor

#: Lock-step topics: reliable, so a step's message is never dropped.
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
#: /clock: reliable, last value only.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE)
#: Realtime control topics where only the newest matters: best effort (it accepts reliable
#: and best-effort publishers), depth 1, so a slow consumer never acts on a queued old one.
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
#: Realtime sensor streams the estimator integrates (every sample counts): best effort as
#: IMU drivers publish (sensor-data QoS), a short queue.
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)


def qos_for(mode: str, kind: str = 'latest') -> QoSProfile:
    """The QoS of a control topic: RELIABLE in lock-step; in realtime LATEST ('latest') or
    SENSOR ('sensor')."""
    if mode == 'lockstep':
        return RELIABLE
    return SENSOR if kind == 'sensor' else LATEST


class StackNode(Node):
    """A node with a parameter table, counters and a diagnostics publisher."""

    TABLE: Sequence[parameters.Param] = ()
    #: re-evaluate on every contact plan in realtime too (lock-step nodes always do)
    PROCESS_ON_PLAN = False

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        warm_up_logging()
        #: realtime, one process: a LoopPriority whose sample this node's callbacks wait
        #: for (bringup sets it on the nodes other than the loop's source and answerer)
        self.yield_to = None
        # use_sim_time defaults to true in this stack (the sim always publishes /clock);
        # an explicit value (constructor, -p, --params-file) is kept.
        if 'use_sim_time' not in getattr(self, '_parameter_overrides', {}):
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        self.params = parameters.declare(self, self.TABLE)
        self.mode = self.params.get('mode', 'lockstep')
        self.lockstep = self.mode == 'lockstep'
        # live-tunable parameters: once ROS has accepted a change (ranges, read-only and the
        # nodes' own on-set checks), mirror it into self.params, which the nodes read
        self.add_post_set_parameters_callback(self._mirror_parameters)
        self.counters = {'rejected': 0, 'timeouts': 0}
        self._newest_joints_ns = None     # lock-step: the newest joint_states stamp seen
        self.rates = RateMonitor()
        self._last_report = None
        self._last_log = {}
        self._diagnostics = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        # Pacing timers run on the wall clock: a sim-time timer would wait for the sim itself.
        self.wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.params.get('diagnostics_period_s', 1.0), self.publish_diagnostics,
                          clock=self.wall_clock)

    def _mirror_parameters(self, changes) -> None:
        for change in changes:
            if change.name in self.params:
                self.params[change.name] = change.value

    def on_plan(self, data: bytes) -> None:
        """contact_plan, for nodes with self.plans (a PeriodicInput) and process(): the one
        decode and validation path (conversions), then re-evaluate in lock-step."""
        plan = cv.contact_plan_from_bytes(data)
        self.plans.add(plan.t_ns, plan.step_ns, plan)
        if self.lockstep or self.PROCESS_ON_PLAN:
            self.process()

    def joint_states_resent(self, t_ns: int) -> bool:
        """Lock-step: whether a joint_states stamp (ns) is the newest one seen before: the
        simulator resends a step's sensors while it waits for their answer, and a node
        whose outputs are periodic (plan, GRFs) then sends its last one again, for a
        subscriber that matched after it went out (a reliable, volatile topic does not
        deliver it to that one, and nothing later replaces it before the step that needs
        it). Remembers the newest stamp. Realtime: always False."""
        if not self.lockstep:
            return False
        if t_ns == self._newest_joints_ns:
            return True
        if self._newest_joints_ns is None or t_ns > self._newest_joints_ns:
            self._newest_joints_ns = t_ns
        return False

    @staticmethod
    def keep_recent(store: dict, t_ns: int, value, limit: int = 200) -> None:
        """store[t_ns] = value, dropping the oldest stamp beyond limit entries."""
        store[t_ns] = value
        if len(store) > limit:
            del store[min(store)]

    def count(self, key: str, increment: int = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + increment

    def warn_throttled(self, key: str, text: str, period_s: float = 2.0) -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -1e9) >= period_s:
            self._last_log[key] = now
            self.get_logger().warning(text)

    def reject(self, topic: str, err: MessageError) -> None:
        """Count a malformed message and log (throttled)."""
        self.count('rejected')
        self.count(f'rejected.{topic}')
        self.warn_throttled(f'reject.{topic}', f'rejected a {topic} message: {err}')

    def guarded(self, topic: str, callback: Callable) -> Callable:
        """Wrap a subscription callback: counted arrival (rates); MessageError -> counted
        rejection."""
        key = f'received.{topic}'
        tick = self.rates.tick

        def wrapper(msg):
            if self.yield_to is not None:
                self.yield_to.wait_turn()
            tick(key)
            try:
                callback(msg)
            except MessageError as err:
                self.reject(topic, err)
        return wrapper

    def subscribe(self, msg_type, topic: str, callback: Callable, kind: str = 'latest',
                  raw: bool = True, qos: Optional[QoSProfile] = None):
        """A guarded subscription with the mode's QoS (qos_for); raw: the callback gets the
        serialized message (bytes), decoded by nodes/conversions."""
        return self.create_subscription(msg_type, topic, self.guarded(topic, callback),
                                        qos or qos_for(self.mode, kind), raw=raw)

    def advertise(self, msg_type, topic: str, kind: str = 'latest'):
        """A publisher with the mode's QoS (reliable in lock-step; in realtime reliable too
        for `latest` topics, which best-effort and reliable subscribers both accept, and
        best effort for sensor streams)."""
        if self.lockstep:
            qos = RELIABLE
        elif kind == 'sensor':
            qos = SENSOR
        else:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE)
        return CountedPublisher(self.create_publisher(msg_type, topic, qos), self.rates,
                                f'published.{topic}')

    def producer_present(self, topic: str) -> bool:
        """Whether anything publishes `topic` (lock-step waits for an input while its
        producer exists: a slow machine delays a step, it does not time it out)."""
        return self.count_publishers(topic) > 0

    def diagnostic_values(self) -> dict:
        """Extra key/values for diagnostics (override)."""
        return {}

    def publish_diagnostics(self) -> None:
        """One DiagnosticStatus per node: level and message from the counters and the rates
        (OK, or WARN naming what is wrong), values = counters, rates (Hz of the node's
        clock) and the node's own figures."""
        now = self.get_clock().now()
        report = self.rates.report(now.nanoseconds / 1e9)
        if report is not None:
            self._last_report = report
        rates = {} if self._last_report is None else {
            f'rate_hz.{key}': f'{value:.1f}' for key, value in
            sorted(self._last_report.rates_hz.items())}
        expected = {f'expected_hz.{key}': f'{value:.1f}'
                    for key, value in sorted(self.rates.expected_hz.items())}
        values = {**self.counters, **rates, **expected, **self.diagnostic_values()}
        problems = self.diagnostic_problems()
        if self._last_report is not None and self._last_report.low:
            problems.append('low rate: ' + ', '.join(self._last_report.low))
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if problems else DiagnosticStatus.OK,
            name=self.get_name(), message='; '.join(problems) or 'ok',
            hardware_id=str(self.params.get('robot', '')))
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = now.to_msg()
        self._diagnostics.publish(array)

    def diagnostic_problems(self) -> list:
        """What makes this node's status a warning (override to add; each a short phrase)."""
        problems = []
        for key in ('timeouts', 'rejected'):
            if self.counters.get(key, 0):
                problems.append(f'{self.counters[key]} {key}')
        return problems


def warm_up_logging() -> None:
    """rclpy's logger finds its caller with inspect.getframeinfo, whose first call resolves
    the file of every loaded module (~800 realpath calls: 130 ms of CPU, 350 ms wall here);
    a node's first warning, e.g. 'inputs stale' on the first realtime sample, then stalls
    the loop for many samples. Pay that once at start-up (later calls only resolve modules
    imported since)."""
    inspect.getframeinfo(sys._getframe())


class CountedPublisher:
    """A publisher that counts what it publishes (for the rates in the diagnostics)."""

    def __init__(self, publisher, rates: RateMonitor, key: str) -> None:
        self.publisher, self._tick, self._key = publisher, rates.tick, key

    def publish(self, msg) -> None:
        self._tick(self._key)
        self.publisher.publish(msg)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name


def make_executor(kind: str, context=None):
    """'events' (rclpy.experimental.EventsExecutor) or 'single' (SingleThreadedExecutor)."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return rclpy.executors.SingleThreadedExecutor(context=context)


def spin_for(executor, timeout_s: float) -> None:
    """Run callbacks for timeout_s (wall s) in the executor's own loop. spin_once returns to
    Python after every callback (the EventsExecutor's loop is C++): in the one-process
    lock-step stack, ~7000 callbacks per sim second, that cost 2-9 % of its speed. Realtime
    keeps the per-callback loop it was measured with: the one benchmark run with this in the
    realtime threads too answered slower (median 2.0-2.1 ms against 1.5-1.6 in the runs
    before it), which a direct comparison (two 1.5 s runs each at factor 0.1) did not
    separate from the machine's spread. A fresh future that never completes: the executor
    adds a done-callback to it at each call."""
    executor.spin_until_future_complete(Future(), timeout_sec=timeout_s)


def spin_slice(executor, timeout_s: float, realtime: bool) -> None:
    """One slice of a spin loop: per callback in realtime (latency), spin_for in lock-step
    (throughput)."""
    if realtime:
        executor.spin_once(timeout_sec=timeout_s)
    else:
        spin_for(executor, timeout_s)


def spin_until_shutdown(executor, nodes, context=None) -> None:
    """Spin until SIGINT/SIGTERM shut the context down, in slices (spin_slice; realtime if
    any node is). EventsExecutor.spin() does not return on shutdown, so this polls."""
    realtime = any(getattr(node, 'mode', 'lockstep') == 'realtime' for node in nodes)
    for node in nodes:
        executor.add_node(node)
    try:
        while rclpy.ok(context=context):
            try:
                spin_slice(executor, 0.1, realtime)
            except RuntimeError:
                # EventsExecutor raises from a spin that a shutdown interrupts
                if rclpy.ok(context=context):
                    raise
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass


#: Set by the tools that start node processes (tools/processes.Children): the node ends
#: (SIGTERM) when the process that started it does, also when that one was killed outright
#: (a benchmark or test stopped with SIGKILL leaves no node running on). Linux only.
PARENT_PID_ENV = 'SRBMPC_PARENT_PID'


def _end_with_parent() -> None:
    parent = os.environ.get(PARENT_PID_ENV)
    if not parent or not sys.platform.startswith('linux'):
        return
    import ctypes
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)      # PR_SET_PDEATHSIG
    if os.getppid() != int(parent):          # it ended before the prctl
        os.kill(os.getpid(), signal.SIGTERM)


def run(node_factory: Callable, args=None, executor: str = 'events') -> int:
    """main() of one node: init, build (a ConfigError stops it with a clear message), spin
    until Ctrl-C or SIGTERM, shut down. Returns the exit code."""
    rclpy.init(args=args)
    node = None
    try:
        _end_with_parent()
        try:
            node = node_factory()
        except ConfigError as err:
            print(f'error: {err}', file=sys.stderr)
            return 2
        spin_until_shutdown(make_executor(executor), [node])
    except KeyboardInterrupt:       # Ctrl-C while the node was still being built
        pass
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0

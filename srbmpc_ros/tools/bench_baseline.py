"""The baseline rows of srbmpc_bench_stack: today's design (commit 9509d1a) measured by its
own harness, in a child process whose PYTHONPATH is a git worktree of that commit
(`git worktree add /tmp/baseline 9509d1a`). Run as a script, never imported by the working
tree's package (this file must not import srbmpc_ros at module level: `srbmpc_ros` is the
baseline's here). Start it in the baseline's folder: its node processes are `python -m
srbmpc_ros.nodes.<node>`, which imports from the current folder first.

    PYTHONPATH=/tmp/baseline python bench_baseline.py run --setup one_process \
        --duration 3 --json out.json
    (separate_processes: the baseline's bench_stack.run_processes; its sim_node process is
    `python bench_baseline.py sim-node --ros-args ...`, the baseline's sim_node with the
    instrumentation below)

The old design publishes the sensors at 1 kHz (every physics step); its rtf is sim seconds /
wall seconds as its harness measures them (run_stack: from the first step; run_processes:
from the first ground-truth messages). Instrumentation, the same definition as the working
tree's sim_node.loop: the working tree's nodes/loop_stats.LoopStats (loaded from its file,
pure Python) is fed with each joint_states publication (not resends) and each arriving
joint_commands stamp, and the sim's diagnostics carry its summary.
"""
import argparse
import importlib.util
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
if sys.path and Path(sys.path[0] or '.').resolve() == HERE.parent:
    del sys.path[0]              # a script's folder would shadow nothing, but keep it clean


def _module(relative: str, name: str):
    """One of this tree's standalone modules, loaded by path (the package is the baseline's)."""
    spec = importlib.util.spec_from_file_location(name, HERE.parents[1] / relative)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _loop_stats_class():
    return _module('nodes/loop_stats.py', '_bench_loop_stats').LoopStats


SIMS = []


def instrument() -> None:
    """Patch the baseline's SimNode: latency / deadline bookkeeping as sim_node.loop, and
    the process's CPU time at its first and its last physics step."""
    from srbmpc_ros.nodes import conversions as cv
    from srbmpc_ros.nodes import sim_node
    LoopStats = _loop_stats_class()
    cls = sim_node.SimNode
    init, publish, on_command, values, step = (cls.__init__, cls.publish_sensors,
                                               cls.on_command, cls.diagnostic_values,
                                               cls._step_and_publish)

    def __init__(self, **kwargs):
        self.loop = LoopStats()
        self.steps_cpu = []            # CPU s of this process at the first and the last step
        init(self, **kwargs)
        SIMS.append(self)

    def step_and_publish(self, command):
        now = time.process_time()
        if not self.steps_cpu:
            self.steps_cpu = [now, now]
        self.steps_cpu[1] = now
        step(self, command)

    def publish_sensors(self, resend=False):
        publish(self, resend)
        if not resend:
            self.loop.published(self._published_ns, time.monotonic())

    def command(self, msg):
        self.loop.answered(cv.stamp_ns(msg.header.stamp), time.monotonic())
        on_command(self, msg)

    def diagnostic_values(self):
        out = dict(values(self))
        out.update({k: (f'{v:.3f}' if isinstance(v, float) else v)
                    for k, v in self.loop.summary().items()})
        return out

    cls.__init__, cls.publish_sensors, cls.on_command = __init__, publish_sensors, command
    cls._step_and_publish = step_and_publish
    cls.diagnostic_values = diagnostic_values


def calibration_s() -> float:
    """tools/calibration.calibration_s, the same figure as the working tree's rows."""
    return _module('tools/calibration.py', '_bench_calibration').calibration_s()


def _figures(record, loop: dict) -> dict:
    from srbmpc_ros.core.robot import load_robot
    from srbmpc_ros.tools.stack_demo import summary
    s = summary(record, load_robot('panther').nominal_height_m)
    return {'sim_s': s['sim_s'], 'wall_s': record.wall_s, 'rtf': s['real_time_factor'],
            'latency_median_ms': loop.get('latency_median_ms'),
            'latency_p99_ms': loop.get('latency_p99_ms'),
            'deadline_miss_fraction': loop.get('deadline_miss_fraction'),
            'samples': loop.get('samples'), 'cpu_s': loop.get('cpu_s'),
            'distance_m': s['distance_m'],
            'mean_vx_mps': s['mean_vx_mps'], 'fell': s['fell'], 'timeouts': s['timeouts']}


def run(setup: str, duration_s: float, wall_limit_s: float) -> dict:
    import srbmpc_ros
    package = Path(srbmpc_ros.__file__).resolve().parents[1]
    if package != Path.cwd().resolve():
        raise RuntimeError(f'the baseline package is {package} but its node processes would '
                           f'import from {Path.cwd()}: start this in the baseline tree')
    instrument()
    if setup == 'one_process':
        from srbmpc_ros.tools.stack_demo import Scenario, run_stack
        record = run_stack(Scenario(duration_s=duration_s), wall_limit_s=wall_limit_s)
        sim = SIMS[-1]
        loop = sim.loop.summary()
        # this process's CPU from the first to the last step (the whole stack runs here)
        loop['cpu_s'] = sim.steps_cpu[-1] - sim.steps_cpu[0] if sim.steps_cpu else None
    else:
        from srbmpc_ros.tools import bench_stack
        original = bench_stack.node_command

        def node_command(name, *ros_args):
            if name != 'sim_node':
                return original(name, *ros_args)
            return [sys.executable, str(HERE), 'sim-node', '--ros-args', *ros_args]
        bench_stack.node_command = node_command
        record = bench_stack.run_processes(duration_s, wall_limit_s=wall_limit_s)
        loop = record.counters.get('sim_node', {})
    row = _figures(record, loop)
    row['package'] = str(package)
    return row


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == 'sim-node':
        instrument()
        from srbmpc_ros.nodes import sim_node
        return sim_node.main()
    parser = argparse.ArgumentParser(description='baseline rows (run with PYTHONPATH=tree)')
    parser.add_argument('command', choices=['run'])
    parser.add_argument('--setup', choices=['one_process', 'separate_processes'],
                        required=True)
    parser.add_argument('--duration', type=float, default=3.0)
    parser.add_argument('--wall-limit', type=float, default=600.0)
    parser.add_argument('--json', required=True)
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    calibration = calibration_s()
    row = run(args.setup, args.duration, args.wall_limit)
    row['calibration_s'] = calibration
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(row, stream)
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""The `one_process` rows of srbmpc_bench_stack: the bringup Stack in this process, a trot
at vx, timed from the first physics step.

lockstep: every node and the probe in one executor spun here (bringup's lock-step layout).
realtime: bringup's one-executor-thread-per-node layout (Stack.executor_groups() +
ExecutorThread), the probe in a thread of its own, the sim paced by the wall clock at
`real_time_factor`. Both: the sim starts paused at t = 0 (stop_after_s), cmd_vel is
delivered to the scheduler and the MPC, then the pause moves to the run's end. The probe:
lock-step, stack_demo's (ground truth and estimates), as in the baseline's harness; realtime,
the ground truth only (bench_processes.TruthProbe). Latency and deadline misses are the sim
node's own (sim_node.loop, nodes/loop_stats.LoopStats).
"""
import sys
import time
from typing import Iterable, Optional

import rclpy
from rclpy.parameter import Parameter

from ..core.robot import load_robot
from ..nodes import conversions as cv
from ..nodes.bringup import ExecutorThread, Stack
from ..nodes.node_base import make_executor, spin_for
from .bench_processes import TimedProbe, TruthProbe
from .stack_demo import summary

#: stop_after_s while waiting at t = 0 (paused there for any physics step >= 2 ns)
PAUSE_AT_START_S = 1e-6


def _wait(condition, budget_s: float, what: str, spin=None) -> None:
    deadline = time.monotonic() + budget_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f'{what} within {budget_s:g} s')
        if spin is not None:
            spin()
        else:
            time.sleep(0.01)


def run_one_process(mode: str = 'lockstep', duration_s: float = 3.0, factor: float = 1.0,
                    executor: str = 'events', vx: float = 0.3, robot: str = 'panther',
                    sim_parameters: Iterable[Parameter] = (),
                    common: Iterable[Parameter] = (), wall_limit_s: float = 600.0) -> dict:
    """One trot of duration_s sim seconds; the row's figures. Raises TimeoutError past
    wall_limit_s (wall seconds for the whole run, start-up included)."""
    began = time.monotonic()
    switch_interval = sys.getswitchinterval()     # the realtime sim lowers it
    context = rclpy.Context()
    rclpy.init(context=context)
    stack, probe, threads, spinner = None, None, [], None
    try:
        sim_overrides = [Parameter('stop_after_s', value=PAUSE_AT_START_S), *sim_parameters]
        if mode == 'realtime':
            sim_overrides.append(Parameter('real_time_factor', value=float(factor)))
        stack = Stack('sim', robot, context=context, mode=mode, common=list(common),
                      overrides={'sim_node': sim_overrides})
        sim = stack.backend
        probe = (TruthProbe if stack.realtime else TimedProbe)(context)
        if stack.realtime:
            threads = [ExecutorThread(group, executor, context).start()
                       for group in stack.executor_groups()]
            threads.append(ExecutorThread([probe], executor, context).start())
            spin = None
        else:
            spinner = make_executor(executor, context)
            for node in [*stack.nodes, probe]:
                spinner.add_node(node)

            def spin():
                spinner.spin_once(timeout_sec=0.01)
        if stack.realtime:
            _wait(lambda: sim.count_publishers('joint_commands') >= 1
                  and sim.count_subscribers('joint_states') >= 3
                  and sim.count_subscribers('imu/data') >= 1, 10.0,
                  'the nodes did not match the sim topics')

        def delivered():
            probe.cmd.publish(cv.twist_msg(vx, 0.0, 0.0))
            time.sleep(0.002)
            return stack.mpc.command.vx == vx and stack.scheduler.command.vx == vx
        _wait(delivered, 10.0, 'cmd_vel did not reach the scheduler and the MPC', spin)
        stop_ns = cv.seconds_to_ns(duration_s)
        half_ns = sim.dt_ns // 2
        sim.set_parameters([Parameter('stop_after_s', value=float(duration_s))])
        start_wall, start_ns, start_cpu = time.monotonic(), 0, time.process_time()
        if stack.realtime:
            while sim.t_ns == 0:               # the first physics step
                _check_time(began, wall_limit_s)
                time.sleep(0.002)
            start_wall, start_ns, start_cpu = time.monotonic(), sim.t_ns, time.process_time()
            while sim.t_ns < stop_ns - half_ns:
                _check_time(began, wall_limit_s)
                time.sleep(0.005)
        else:
            sim.advance()
            while sim.t_ns < stop_ns - half_ns:
                _check_time(began, wall_limit_s)
                spin_for(spinner, 0.01)
        wall = time.monotonic() - start_wall
        cpu = time.process_time() - start_cpu
        sim_s = (sim.t_ns - start_ns) / cv.NS_PER_S
        if stack.realtime:
            time.sleep(0.05)                   # the answers to the last samples
        else:
            for _ in range(20):
                spinner.spin_once(timeout_sec=0.005)
        loop = sim.loop.summary()
        counters = {node.get_name(): dict(node.counters) for node in stack.nodes}
        s = summary(probe.record(wall, counters), load_robot(robot).nominal_height_m)
        return {'sim_s': sim_s, 'wall_s': wall, 'rtf': sim_s / wall,
                'latency_median_ms': loop['latency_median_ms'],
                'latency_p99_ms': loop['latency_p99_ms'],
                'deadline_miss_fraction': loop['deadline_miss_fraction'],
                'samples': loop['samples'], 'cpu_s': cpu, 'distance_m': s['distance_m'],
                'mean_vx_mps': s['mean_vx_mps'], 'fell': s['fell'],
                'timeouts': s['timeouts'], 'damping': s['damping'],
                'safe_stance': s['safe_stance'],
                'overruns': counters['sim_node'].get('overruns', 0),
                'command_timeouts': counters['sim_node'].get('command_timeouts', 0)}
    finally:
        errors = []
        for thread in threads:
            try:
                thread.stop()
            except BaseException as err:  # noqa: BLE001  (reported after the clean-up)
                errors.append(err)
        if spinner is not None:
            spinner.shutdown(timeout_sec=1.0)
        if probe is not None:
            probe.destroy_node()
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)
        sys.setswitchinterval(switch_interval)
        if errors and sys.exc_info()[0] is None:
            raise errors[0]


def _check_time(began: float, wall_limit_s: float, what: Optional[str] = None) -> None:
    if time.monotonic() - began > wall_limit_s:
        raise TimeoutError(what or f'run exceeded {wall_limit_s:g} s of wall time')


def profile_one_process(duration_s: float, top: int) -> None:
    """cProfile of a one-process lock-step trot (everything runs in this thread): the top
    functions by own time and by cumulative time."""
    import cProfile
    import pstats
    profiler = cProfile.Profile()
    profiler.enable()
    row = run_one_process('lockstep', duration_s)
    profiler.disable()
    print(f"one_process lockstep, {duration_s:g} sim s under cProfile: rtf {row['rtf']:.3f} "
          f"(the profiler slows it)")
    stats = pstats.Stats(profiler)
    for order in ('tottime', 'cumulative'):
        print(f'\n---- top {top} by {order} ----')
        stats.sort_stats(order).print_stats(top)

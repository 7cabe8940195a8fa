"""Hardware-in-the-loop rehearsal: the node stack trots panther in PyBullet with every joint
going through hardware_interface_node, the virtual CAN bus and the emulated drives.

`python -m srbmpc_ros.tools.hil_demo [--protocol cia402|mit] [--rate 1000] [--stand 0]
[--duration 10] [--vx 0.3] [--velocity-limit 30] [--realtime 0.02 [--one-process]]`.
Lock-step (default): one process, bringup's Stack with backend hardware and hil
(nodes/hil_plant.py) on sim time. Realtime: the plant paced at the factor, the CAN cycle and
the drives on its time (nodes/hil_realtime.py), the four control nodes as separate processes
(tools/hil_remote.py) unless --one-process. `run_hil(...)` is the harness of
test/hardware/test_hil_rehearsal.py and test_hil_realtime.py: the robot stands for `stand_s`,
then trots at vx until `duration_s` (the gait switch lands on a paused step, so lock-step
runs repeat exactly).
"""
import argparse
import os
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from typing import Optional

import yaml

import rclpy
from rclpy.parameter import Parameter

from ..nodes import conversions as cv
from ..nodes.bringup import Stack
from ..nodes.node_base import make_executor
from ..nodes.wiring import wiring
from ..resources import config_path
from .stack_demo import Probe, Record, _deliver, _record, summary

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@dataclass
class HilRun:
    """What happened: the trajectory record (stack_demo.Record), its summary (distance,
    speed, heights, falls, node timeouts...) and the plant's CAN figures."""

    record: Record
    summary: dict
    can: dict


def hardware_config_with_velocity_limit(robot: str, protocol: str, limit_radps: float,
                                        folder: str) -> str:
    """A copy of config/hardware/<robot>_<protocol>.yaml in `folder` with every joint's
    velocity_limit_radps set to limit_radps; returns its path."""
    with open(config_path('hardware', f'{robot}_{protocol}.yaml'), encoding='utf-8') as f:
        data = yaml.safe_load(f)
    data.setdefault('defaults', {})['velocity_limit_radps'] = float(limit_radps)
    for joint in data['joints'].values():
        joint.pop('velocity_limit_radps', None)
    path = os.path.join(folder, f'{robot}_{protocol}_hil.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(data, f)
    return path


def run_hil(duration_s: float = 10.0, vx: float = 0.3, stand_s: float = 1.0,
            protocol: str = 'cia402', rate_hz: float = 1000.0, robot: str = 'panther',
            velocity_limit_radps: Optional[float] = None,
            wall_limit_s: float = 1800.0, wait_s: Optional[float] = None,
            mode: str = 'lockstep', real_time_factor: float = 1.0,
            processes: bool = False) -> HilRun:
    """Run the rehearsal in its own rclpy context and return what happened.
    velocity_limit_radps: replace the hardware config's joint velocity limits (FAULT beyond).
    wait_s: wall seconds (<= 60) every lock-step wait allows before it gives up and counts a
    timeout (the stack nodes' input_wait_s, the plant's lockstep_timeout_s and
    feedback_timeout_s); None: their defaults. Tests on a loaded machine give it room.
    mode 'realtime': the plant paced at real_time_factor of the wall clock, the CAN cycle,
    the drives and the stack on its time, every node in its own executor thread (bringup's
    realtime layout); the pauses at stand_s and duration_s stop the plant's clock.
    processes: the four control nodes as separate processes (tools/hil_remote.py), this
    process holding the plant, the drives and the hardware node."""
    with tempfile.TemporaryDirectory(prefix='srbmpc_hil_') as folder:
        hardware = [Parameter('protocol', Parameter.Type.STRING, protocol)]
        if velocity_limit_radps is not None:
            hardware.append(Parameter('hardware_config', Parameter.Type.STRING,
                                      hardware_config_with_velocity_limit(
                                          robot, protocol, velocity_limit_radps, folder)))
        plant = []
        if mode == 'realtime':
            plant.append(Parameter('real_time_factor', Parameter.Type.DOUBLE,
                                   float(real_time_factor)))
        return _run(duration_s, vx, stand_s, hardware, rate_hz, robot, wall_limit_s, wait_s,
                    mode, plant, processes)


def _waits(wait_s: Optional[float]) -> dict:
    """Per-node parameter overrides giving every lock-step wait `wait_s` wall seconds."""
    if wait_s is None:
        return {}
    wait = Parameter('input_wait_s', Parameter.Type.DOUBLE, float(wait_s))
    plant = [Parameter(name, Parameter.Type.DOUBLE, float(wait_s))
             for name in ('lockstep_timeout_s', 'feedback_timeout_s')]
    return {'hil_plant': plant, **{name: [wait] for name in (
        'state_estimator_node', 'gait_scheduler_node', 'mpc_node', 'leg_controller_node')}}


class _LocalControl:
    """The control nodes in this process (bringup's Stack): commands checked on the nodes."""

    def __init__(self, stack: Stack, probe: Probe) -> None:
        self.stack, self.probe = stack, probe

    def command(self, executor, vx: float) -> None:
        stack = self.stack
        _deliver(executor, self.probe.cmd, cv.twist_msg(vx),
                 lambda: stack.mpc.command.vx == vx and stack.scheduler.command.vx == vx)

    def set_gait(self, executor, name: str) -> None:
        self.stack.scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING, name)])

    def tick(self) -> None:
        pass

    def counters(self, executor) -> dict:
        return {n.get_name(): dict(n.counters) for n in self.stack.nodes[1:]
                if hasattr(n, 'counters')}


def _run(duration_s, vx, stand_s, hardware, rate_hz, robot, wall_limit_s, wait_s, mode,
         plant_parameters, processes=False) -> HilRun:
    from ..nodes.bringup import ExecutorThread
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = remote = None
    threads = []
    realtime = mode == 'realtime'
    channels = [f'hil-{uuid.uuid4().hex[:8]}-{i}' for i in range(4)]   # private buses
    try:
        first_gait = 'stand' if stand_s > 0 else 'trot'
        waits = {} if realtime else _waits(wait_s)
        overrides = {
            'hil_plant': [Parameter('stop_after_s', Parameter.Type.DOUBLE, 1e-9 if realtime
                                    else 1e-6), *plant_parameters],
            'hardware': [*hardware, Parameter('channels', Parameter.Type.STRING_ARRAY,
                                              channels)],
            'gait_scheduler_node': [Parameter('gait', Parameter.Type.STRING, first_gait)]}
        for name, extra in waits.items():
            overrides[name] = [*overrides.get(name, []), *extra]
        executor = make_executor('events', context)
        if processes:            # started first: their start-up loads the machine for a while
            from .hil_remote import RemoteControl
            remote = RemoteControl(context, wiring('hardware', mode, robot, hil=True),
                                   {'gait_scheduler_node': {'gait': first_gait}})
            executor.add_node(remote)
            remote.start(executor)
        stack = Stack('hardware', robot, context=context, hil=True, hil_rate_hz=rate_hz,
                      overrides=overrides, mode=mode, control=not processes)
        probe = Probe(context)
        groups = stack.executor_groups()
        for node in [*groups[0], probe]:
            executor.add_node(node)
        threads = [ExecutorThread(group, 'events', context).start() for group in groups[1:]]
        plant = stack.plant
        control = remote if processes else _LocalControl(stack, probe)

        def spin():
            executor.spin_once(timeout_sec=0.05)
            control.tick()
            if plant.pacer is not None and plant.pacer.error is not None:
                raise plant.pacer.error

        start = time.monotonic()
        while not plant._ready:                      # preroll: drives to operation enabled
            spin()
            if time.monotonic() - start > 60.0:
                raise TimeoutError('the HIL plant did not start within 60 s')
        stops = [(stand_s, 'trot')] if 0 < stand_s < duration_s else []
        control.command(executor, 0.0 if stops else vx)
        start = time.monotonic()
        for stop, gait in [*stops, (duration_s, None)]:
            plant.set_parameters([Parameter('stop_after_s', Parameter.Type.DOUBLE, stop)])
            if not realtime:
                plant.advance()
            while plant.t_ns < cv.seconds_to_ns(stop) - plant.dt_ns // 2:
                spin()
                if time.monotonic() - start > wall_limit_s:
                    raise TimeoutError(f'HIL run exceeded {wall_limit_s} s of wall time')
            if gait is not None:
                control.set_gait(executor, gait)
                control.command(executor, vx)
        wall = time.monotonic() - start
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        counters = {plant.get_name(): dict(plant.counters), **control.counters(executor)}
        record = _record(probe, wall, counters)
        s = summary(record, stack.plant.world.robot.nominal_height_m)
        trot = record.t_s >= stand_s
        if stops and trot.sum() > 1:               # the trot phase alone
            t, p = record.t_s[trot], record.p[trot]
            s['trot_mean_vx_mps'] = float((p[-1, 0] - p[0, 0]) / (t[-1] - t[0]))
        else:
            s['trot_mean_vx_mps'] = s['mean_vx_mps']
        return HilRun(record, s, plant.can_stats())
    finally:
        if remote is not None:
            remote.stop()
        for thread in threads:
            thread.stop()
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)


def report(run: HilRun, vx: float) -> str:
    s, c = run.summary, run.can
    lines = [
        f"  simulated {s['sim_s']:.2f} s in {s['wall_s']:.1f} s wall (real-time factor "
        f"{s['real_time_factor']:.3f}); load average {os.getloadavg()[0]:.1f}",
        f"  distance {s['distance_m']:.3f} m, mean forward speed {s['mean_vx_mps']:.3f} m/s "
        f"overall, {s['trot_mean_vx_mps']:.3f} m/s trotting (command {vx})",
        f"  body height mean {s['height_mean_m']:.3f} m, min {s['height_min_m']:.3f} m; max "
        f"|roll|,|pitch| {s['max_roll_pitch_deg']:.1f} deg; falls: "
        f"{'YES' if s['fell'] else 'none'}; fastest joint {c['max_joint_speed_radps']:.1f} "
        f"rad/s ({c['fastest_joint']}), read by the host {c['max_host_speed_radps']:.1f} "
        f"rad/s ({c['host_fastest_joint']})",
        f"  stack: timeouts {s['timeouts']}, QP failures {s['qp_failures']}, "
        f"rejected {s['rejected']}, safe stances {s['safe_stance']}, damped steps "
        f"{s['damping']}"]
    if c['mode'] == 'lockstep':
        lines.append(
            f"  CAN ({c['protocol']}, {c['rate_hz']:g} Hz): {c['cycles']} cycles, "
            f"{c['cycle_timeouts']} answer timeouts, {c['missed_feedback_total']} missed "
            f"drive answers, wall per cycle p50 {c['cycle_wall_p50_ms']:.2f} ms p99 "
            f"{c['cycle_wall_p99_ms']:.2f} ms max {c['cycle_wall_max_ms']:.1f} ms")
    else:
        lines += [
            f"  plant: factor {c['requested_factor']:g} requested, {c['achieved_factor']:.3f} "
            f"achieved ({c['plant_s']:.2f} plant s in {c['wall_s']:.1f} wall s), "
            f"{c['overruns']} overruns ({c['slipped_s']:.3f} s slipped); waited for the CAN "
            f"cycle at {c['cycle_wait_ticks']} readings, {c['cycle_wait_s']:.1f} wall s in "
            f"all, gave up {c['cycle_waits_exceeded']} times",
            f"  CAN ({c['protocol']}, {c['rate_hz']:g} Hz, realtime on the plant's time): "
            f"{c['cycles']} cycles at {c['cycle_rate_hz']:.1f} Hz, period p50 "
            f"{c['period_p50_ms']:.2f} p99 {c['period_p99_ms']:.2f} max "
            f"{c['period_max_ms']:.2f} ms, {c['cycle_overruns']} overruns, "
            f"{c['missed_feedback_total']} missed drive answers; cycle "
            f"{c['cycle_fault'] or 'alive'}",
            f"  CAN cycle step on the wall clock: p50 {c['step_wall_p50_ms']:.2f} p99 "
            f"{c['step_wall_p99_ms']:.2f} max {c['step_wall_max_ms']:.1f} ms, waits for "
            f"the GIL and the physics included (1 kHz on the wall clock leaves 1 ms)"]
    lines.append(f"  frames tx {c['tx_frames']} rx {c['rx_frames']}; commands accepted "
                 f"{c['commands_accepted']} rejected {c['commands_rejected']}; drives "
                 f"{c['state']} ({c['reason']})")
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--protocol', default='cia402', choices=('cia402', 'mit'))
    parser.add_argument('--rate', type=float, default=1000.0, help='CAN cycle (Hz): 500 or 1000')
    parser.add_argument('--stand', type=float, default=0.0, help='sim seconds standing (gait '
                        'stand) before the trot; 0: trot from the standing start')
    parser.add_argument('--duration', type=float, default=10.0, help='sim seconds in all')
    parser.add_argument('--vx', type=float, default=0.3, help='forward speed command (m/s)')
    parser.add_argument('--velocity-limit', type=float, default=None,
                        help="joint velocity limit (rad/s) replacing the hardware config's")
    parser.add_argument('--realtime', type=float, default=None, metavar='FACTOR',
                        help='realtime at this real_time_factor (the control nodes as '
                        'separate processes); default: lock-step')
    parser.add_argument('--one-process', action='store_true',
                        help='realtime with every node in this process (its CAN cycle then '
                        'shares the GIL with the controllers)')
    args = parser.parse_args(argv)
    mode = 'lockstep' if args.realtime is None else 'realtime'
    print(f'HIL rehearsal: panther, {args.protocol} drives at {args.rate:g} Hz on the virtual '
          f'bus, {mode}' + ('' if args.realtime is None else f' at {args.realtime:g}') +
          f'; stand {args.stand} s, trot at {args.vx} m/s until {args.duration} s', flush=True)
    run = run_hil(args.duration, args.vx, args.stand, args.protocol, args.rate,
                  velocity_limit_radps=args.velocity_limit, mode=mode,
                  real_time_factor=args.realtime or 1.0,
                  processes=mode == 'realtime' and not args.one_process, wall_limit_s=7200.0)
    print(report(run, args.vx))
    s, c = run.summary, run.can
    return 1 if s['fell'] or s['timeouts'] or c['state'] != 'enabled' else 0


if __name__ == '__main__':
    sys.exit(main())

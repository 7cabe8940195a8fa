"""Hardware-in-the-loop rehearsal: the node stack trots panther in PyBullet with every joint
going through hardware_interface_node, the virtual CAN bus and the emulated drives.

`python -m srbmpc_ros.tools.hil_demo [--protocol cia402|mit] [--rate 1000] [--stand 0]
[--duration 10] [--vx 0.3] [--velocity-limit 30]`. One process: bringup's Stack with backend
hardware and hil (nodes/hil_plant.py), lock-step on sim time. `run_hil(...)` is the harness of
test/hardware/test_hil_rehearsal.py: the robot stands for `stand_s`, then trots at vx until
`duration_s` (the gait switch lands on a paused step, so runs repeat exactly).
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
            wall_limit_s: float = 1800.0, wait_s: Optional[float] = None) -> HilRun:
    """Run the rehearsal in its own rclpy context and return what happened.
    velocity_limit_radps: replace the hardware config's joint velocity limits (FAULT beyond).
    wait_s: wall seconds (<= 60) every lock-step wait allows before it gives up and counts a
    timeout (the stack nodes' input_wait_s, the plant's lockstep_timeout_s and
    feedback_timeout_s); None: their defaults. Tests on a loaded machine give it room."""
    with tempfile.TemporaryDirectory(prefix='srbmpc_hil_') as folder:
        hardware = [Parameter('protocol', Parameter.Type.STRING, protocol)]
        if velocity_limit_radps is not None:
            hardware.append(Parameter('hardware_config', Parameter.Type.STRING,
                                      hardware_config_with_velocity_limit(
                                          robot, protocol, velocity_limit_radps, folder)))
        return _run(duration_s, vx, stand_s, hardware, rate_hz, robot, wall_limit_s, wait_s)


def _waits(wait_s: Optional[float]) -> dict:
    """Per-node parameter overrides giving every lock-step wait `wait_s` wall seconds."""
    if wait_s is None:
        return {}
    wait = Parameter('input_wait_s', Parameter.Type.DOUBLE, float(wait_s))
    plant = [Parameter(name, Parameter.Type.DOUBLE, float(wait_s))
             for name in ('lockstep_timeout_s', 'feedback_timeout_s')]
    return {'hil_plant': plant, **{name: [wait] for name in (
        'state_estimator_node', 'gait_scheduler_node', 'mpc_node', 'leg_controller_node')}}


def _run(duration_s, vx, stand_s, hardware, rate_hz, robot, wall_limit_s, wait_s) -> HilRun:
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = None
    channels = [f'hil-{uuid.uuid4().hex[:8]}-{i}' for i in range(4)]   # private buses
    try:
        first_gait = 'stand' if stand_s > 0 else 'trot'
        waits = _waits(wait_s)
        overrides = {
            'hil_plant': [Parameter('stop_after_s', Parameter.Type.DOUBLE, 1e-6)],
            'hardware': [*hardware, Parameter('channels', Parameter.Type.STRING_ARRAY,
                                              channels)],
            'gait_scheduler_node': [Parameter('gait', Parameter.Type.STRING, first_gait)]}
        for name, extra in waits.items():
            overrides[name] = [*overrides.get(name, []), *extra]
        stack = Stack('hardware', robot, context=context, hil=True, hil_rate_hz=rate_hz,
                      overrides=overrides)
        probe = Probe(context)
        executor = make_executor('events', context)
        for node in [*stack.nodes, probe]:
            executor.add_node(node)
        plant = stack.plant
        start = time.monotonic()
        while not plant._ready:                      # preroll: drives to operation enabled
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - start > 60.0:
                raise TimeoutError('the HIL plant did not start within 60 s')
        stops = [(stand_s, 'trot')] if 0 < stand_s < duration_s else []
        _deliver(executor, probe.cmd, cv.twist_msg(0.0 if stops else vx),
                 lambda: stack.mpc.command.vx == (0.0 if stops else vx))
        start = time.monotonic()
        for stop, gait in [*stops, (duration_s, None)]:
            plant.set_parameters([Parameter('stop_after_s', Parameter.Type.DOUBLE, stop)])
            plant.advance()
            while plant.t_ns < cv.seconds_to_ns(stop) - plant.dt_ns // 2:
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() - start > wall_limit_s:
                    raise TimeoutError(f'HIL run exceeded {wall_limit_s} s of wall time')
            if gait is not None:
                stack.scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING, gait)])
                _deliver(executor, probe.cmd, cv.twist_msg(vx),
                         lambda: stack.mpc.command.vx == vx and stack.scheduler.command.vx == vx)
        wall = time.monotonic() - start
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        counters = {n.get_name(): dict(n.counters) for n in stack.nodes if hasattr(n, 'counters')}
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
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)


def report(run: HilRun, vx: float) -> str:
    s, c = run.summary, run.can
    return '\n'.join([
        f"  simulated {s['sim_s']:.2f} s in {s['wall_s']:.1f} s wall (real-time factor "
        f"{s['real_time_factor']:.2f})",
        f"  distance {s['distance_m']:.3f} m, mean forward speed {s['mean_vx_mps']:.3f} m/s "
        f"overall, {s['trot_mean_vx_mps']:.3f} m/s trotting (command {vx})",
        f"  body height mean {s['height_mean_m']:.3f} m, min {s['height_min_m']:.3f} m; max "
        f"|roll|,|pitch| {s['max_roll_pitch_deg']:.1f} deg; falls: "
        f"{'YES' if s['fell'] else 'none'}",
        f"  stack: lock-step timeouts {s['timeouts']}, QP failures {s['qp_failures']}, "
        f"rejected {s['rejected']}, damped steps {s['damping']}",
        f"  CAN ({c['protocol']}, {c['rate_hz']:g} Hz): {c['cycles']} cycles, "
        f"{c['cycle_timeouts']} answer timeouts, {c['missed_feedback_total']} missed drive "
        f"answers, wall per cycle p50 {c['cycle_wall_p50_ms']:.2f} ms p99 "
        f"{c['cycle_wall_p99_ms']:.2f} ms max {c['cycle_wall_max_ms']:.1f} ms",
        f"  frames tx {c['tx_frames']} rx {c['rx_frames']}; commands accepted "
        f"{c['commands_accepted']} rejected {c['commands_rejected']}; drives {c['state']} "
        f"({c['reason']})"])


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
    args = parser.parse_args(argv)
    print(f'HIL rehearsal: panther, {args.protocol} drives at {args.rate:g} Hz on the virtual '
          f'bus; stand {args.stand} s, trot at {args.vx} m/s until {args.duration} s', flush=True)
    run = run_hil(args.duration, args.vx, args.stand, args.protocol, args.rate,
                  velocity_limit_radps=args.velocity_limit)
    print(report(run, args.vx))
    s, c = run.summary, run.can
    return 1 if s['fell'] or s['timeouts'] or c['state'] != 'enabled' else 0


if __name__ == '__main__':
    sys.exit(main())

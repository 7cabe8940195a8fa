"""`make demo`: the node stack in PyBullet (headless, lock-step), a trot then a gait switch,
recorded, plotted, summarized.

    srbmpc_stack_demo [--record DIR] [--overwrite] [--duration 8] [--switch-at S]
                      [--vx 0.3] [--yaw-rate 0] [--gait trot] [--then stand] [--robot panther]

(or `python -m srbmpc_ros.tools.demo_stack`). Prints the calibration figure
(tools/calibration), then a progress line (sim and wall seconds) every --progress-s wall
seconds, then one summary line (distance, speed, falls, QP failures, estimator error,
real-time factor). Timeline: `--gait` at `--vx` m/s and `--yaw-rate` rad/s from 0, the
command set to zero at --switch-at (default 5/8 of --duration) and the gait switched to
`--then` (a gait_scheduler_node `gait` change, as `ros2 param set`); --duration simulated
seconds in all.

Leaves in DIR (default out/demo): bag/ (a rosbag2 bag, MCAP, of every stack topic, with
parameters.yaml, robot.yaml, version.yaml, recording.yaml: tools/recorder), the PNGs of
srbmpc_plot (body_pose, grf, contacts, joint_torques, mpc_solve_time, estimator) and
notes.txt, and summary.json (the figures of tools/run_metrics, the calibration, wall
times). An existing DIR/bag is refused unless --overwrite, which removes only what the demo
writes. Exit 0; 1 on a fall, a lock-step timeout, a refused DIR or no figure drawn.
"""
import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

from ..core.gait import GAIT_NAMES
from ..errors import ConfigError

BAG = 'bag'
SWITCH_FRACTION = 5.0 / 8.0        # of --duration: trot 5 s, stand 3 s by default
SUMMARY = 'summary.json'


def _clear(out: Path) -> None:
    """Remove what an earlier demo wrote into out (nothing else)."""
    from .plot import NOTES_FILE
    from .run_plots import FIGURES
    if (out / BAG).is_dir():
        shutil.rmtree(out / BAG)
    for name in [name for name, _draw in FIGURES] + [NOTES_FILE, SUMMARY]:
        if (out / name).is_file():
            (out / name).unlink()


def summary_line(m: dict, vx: float, gait: str, then: str, switch_at: float,
                 rtf: float, wall_s: float) -> str:
    """The demo's one line from the run_metrics figures."""
    def f(value, spec):
        return '-' if value is None else format(value, spec)
    fell = 'none' if m['fell'] is False else (
        f"FELL at {m['fell_at_s']:.2f} s" if m['fell'] else 'unknown')
    return (f"demo: {f(m['distance_m'], '.2f')} m in {f(m['sim_s'], '.1f')} s "
            f"({gait} at {vx:g} m/s, then {then} at {switch_at:g} s), mean speed "
            f"{f(m['speed_mps'], '.3f')} m/s (command {f(m['cmd_speed_mps'], '.3f')}), "
            f"falls: {fell}, QP failures: {f(m['qp_failures'], 'd')}, lock-step timeouts: "
            f"{m['timeouts']}, estimator error {f(m['est_pos_rms_m'], '.4f')} m / "
            f"{f(m['est_vel_rms_mps'], '.3f')} m/s RMS, real-time factor {rtf:.2f}, "
            f'{wall_s:.0f} s wall')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='srbmpc_stack_demo',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--record', default='out/demo', metavar='DIR',
                        help='output folder: DIR/bag, the PNGs, summary.json (out/demo)')
    parser.add_argument('--overwrite', action='store_true',
                        help="replace an earlier demo's outputs in DIR")
    parser.add_argument('--robot', default='panther')
    parser.add_argument('--duration', type=float, default=8.0,
                        help='sim seconds (8: about 40-90 s of stepping here)')
    parser.add_argument('--switch-at', type=float, default=None,
                        help='sim time of the stop and the gait switch (s; default 5/8 of '
                        '--duration: 5 s of 8)')
    parser.add_argument('--vx', type=float, default=0.3, help='forward speed command (m/s)')
    parser.add_argument('--yaw-rate', type=float, default=0.0, help='yaw rate command (rad/s)')
    parser.add_argument('--gait', default='trot', choices=GAIT_NAMES, help='gait from t 0')
    parser.add_argument('--then', default='stand', choices=GAIT_NAMES,
                        help='gait after --switch-at')
    parser.add_argument('--progress-s', type=float, default=10.0,
                        help='wall seconds between progress lines')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out = Path(args.record)
    if args.switch_at is None:
        args.switch_at = round(SWITCH_FRACTION * args.duration, 3)
    try:
        if not 0.0 < args.switch_at < args.duration:
            raise ConfigError(f'--switch-at must be in (0, --duration = {args.duration:g}), '
                              f'got {args.switch_at:g}')
        from ..core.robot import load_robot
        nominal = load_robot(args.robot).nominal_height_m
        if args.overwrite:
            _clear(out)
        if (out / BAG).exists():
            raise ConfigError(f'{out / BAG} exists (an earlier demo?): give --overwrite or '
                              f'another --record DIR')
    except ConfigError as err:
        print(f'stack demo: {err}', file=sys.stderr)
        return 1
    from .calibration import calibration_s
    calibration = calibration_s()
    load = ', '.join(f'{x:.2f}' for x in os.getloadavg())
    print(f'stack demo: calibration_s {calibration:.2f} (CPU s of a 10M-iteration Python '
          f'loop), load {load}', flush=True)
    from . import plot
    from .bag_data import load_bag
    from .run_metrics import run_metrics
    from .stack_demo import Scenario, run_stack
    commands = [(0.0, args.vx, 0.0, args.yaw_rate), (args.switch_at, 0.0, 0.0, 0.0)]
    print(f'stack demo: {args.robot} {args.gait} at {args.vx:g} m/s, {args.yaw_rate:g} rad/s,'
          f' then {args.then} at {args.switch_at:g} s, {args.duration:g} s in all '
          f'(lock-step, PyBullet DIRECT), recording into {out / BAG}', flush=True)
    start = time.monotonic()

    def progress(sim_s: float, wall_s: float) -> None:
        print(f'  sim {sim_s:5.2f} / {args.duration:g} s, wall {wall_s:5.1f} s', flush=True)

    try:
        record = run_stack(Scenario(robot=args.robot, duration_s=args.duration,
                                    commands=commands,
                                    gaits=[(0.0, args.gait), (args.switch_at, args.then)]),
                           record_dir=out / BAG, progress=progress,
                           progress_period_s=args.progress_s)
        metrics = run_metrics(load_bag(out / BAG), commands, nominal, record.counters)
    except ConfigError as err:
        print(f'stack demo: {err}', file=sys.stderr)
        return 1
    plotted = plot.main([str(out / BAG), '--out', str(out)])
    wall = time.monotonic() - start
    rtf = float(record.t_s[-1]) / record.wall_s if record.wall_s > 0 else 0.0
    line = summary_line(metrics, args.vx, args.gait, args.then, args.switch_at, rtf, wall)
    (out / SUMMARY).write_text(json.dumps({
        'metrics': metrics, 'calibration_s': calibration, 'load_average': os.getloadavg(),
        'real_time_factor': rtf, 'run_wall_s': record.wall_s, 'total_wall_s': wall,
        'recording_counts': record.recording.counts if record.recording else {},
        'summary': line}, indent=1) + '\n', encoding='utf-8')
    print(line)
    print(f'stack demo: outputs in {out}/ (bag/ with {BAG}.mcap, the PNGs, {SUMMARY})')
    return 1 if metrics['fell'] is not False or metrics['timeouts'] or plotted else 0


if __name__ == '__main__':
    sys.exit(main())

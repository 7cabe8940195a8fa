"""`make demo-srb`: the paper's scenarios in the single-rigid-body simulator (trot, bound,
the flip under MPC and open loop) and issue 9's (a fast trot, a ramp, run-time gait
switches), printing what happened; with --stack, the ROS 2 node stack in PyBullet instead
(what `make demo` runs: srbmpc_ros.tools.stack_demo)."""
import argparse
import sys
from pathlib import Path

from ..sim.scenario import load_scenario
from ..sim.srb_output import write_outputs
from ..sim.srb_sim import run
from ..resources import config_path

PAPER_SCENARIOS = ('trot', 'bound', 'flip_twist', 'flip_twist_perturbed',
                   'flip_twist_perturbed_open_loop', 'trot_speed_1_0', 'trot_slope_up',
                   'gait_transitions')


def _line(name, summary):
    err = summary['max_abs_position_error_m']
    text = (f'{name:32s} fell={str(summary["fell"]):5s} QP solved/no-QP/failed='
            f'{summary["qp_solved"]}/{summary["no_qp_ticks"]}/{summary["qp_failures"]} '
            f'|e_p|max=({err[0]:.3f}, {err[1]:.3f}, {err[2]:.3f}) m '
            f'e_R max={summary["max_orientation_error_deg"]:6.2f} deg '
            f'v_last2s={summary["mean_velocity_last_2s_mps"][0]:+.3f} m/s '
            f'solve median={summary["solve_ms_median"]:.2f} ms')
    if 'landing_orientation_error_deg' in summary:
        text += f' landing e_R={summary["landing_orientation_error_deg"]:.1f} deg'
    return text


def run_paper_scenarios(out_dir: Path) -> int:
    print("srbmpc_ros demo: the paper's Sec. III-A scenarios in the single-rigid-body sim")
    for name in PAPER_SCENARIOS:
        if not config_path('scenarios', f'{name}.yaml').is_file():
            continue
        summary = write_outputs(run(load_scenario(name)), out_dir / name)
        print(_line(name, summary))
    print(f'outputs (trajectory.csv, summary.json, plots): {out_dir}/<scenario>/')
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', default='out', help='output folder')
    parser.add_argument('--stack', action='store_true',
                        help='run the ROS 2 stack in PyBullet instead')
    args = parser.parse_args(argv)
    if args.stack:
        from .stack_demo import main as stack_main
        return stack_main([])
    return run_paper_scenarios(Path(args.out))


if __name__ == '__main__':
    sys.exit(main())

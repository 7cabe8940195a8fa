"""Print the README's table of SRB-simulation figures: every paper scenario with both
formulations (python -m srbmpc_ros.tools.paper_report [--out DIR])."""
import argparse
import sys
from pathlib import Path

from ..sim.scenario import load_scenario
from ..sim.srb_output import write_outputs
from ..sim.srb_sim import run

SCENARIOS = ('trot', 'trot_table2', 'bound', 'bound_table2', 'stand_push', 'pace', 'gallop',
             'pronk', 'flip_twist', 'flip_twist_perturbed', 'flip_twist_open_loop',
             'flip_twist_perturbed_open_loop')


def row(name, formulation, s):
    e = s['max_abs_position_error_m']
    extra = ''
    if 'touchdown_pitch_max_step_rad' in s:
        extra = f'touchdown pitch step {s["touchdown_pitch_max_step_rad"]:.4f} rad'
    if 'landing_orientation_error_deg' in s:
        extra = (f'landing {s["landing_orientation_error_deg"]:.1f} deg, take-off '
                 f'{s["takeoff_orientation_error_deg"]:.1f} deg / '
                 f'{s["takeoff_body_rate_error_radps"]:.2f} rad/s; ticks: QP solved '
                 f'{s["qp_solved"]}, no QP {s["no_qp_ticks"]}, failed '
                 f'{s["qp_failures"]}')
    return (f'| {name} | {formulation} | {"yes" if s["fell"] else "no"} | {s["qp_failures"]} | '
            f'{100 * e[0]:.2f} / {100 * e[1]:.2f} / {100 * e[2]:.2f} | '
            f'{s["max_orientation_error_deg"]:.2f} | '
            f'{s["mean_velocity_last_2s_mps"][0]:.3f} | {s["solve_ms_median"]:.2f} / '
            f'{s["solve_ms_p99"]:.2f} | {extra} |')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', default=None, help="also write each run's outputs here")
    parser.add_argument('--scenarios', nargs='*', default=list(SCENARIOS))
    args = parser.parse_args(argv)
    print('| scenario | formulation | fell | QP failures | max abs e_p x / y / z (cm) | '
          'max e_R (deg) | mean vx last 2 s (m/s) | solve median / p99 (ms) | notes |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name in args.scenarios:
        for formulation in ('vecR', 'eta'):
            scenario = load_scenario(name, formulation=formulation)
            result = run(scenario)
            if args.out:
                summary = write_outputs(result, Path(args.out) / f'{name}_{formulation}',
                                        plots=False)
            else:
                from ..sim.srb_output import summarize
                summary = summarize(result)
            print(row(name, formulation, summary), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""The table of single-rigid-body figures: every shipped scenario with both formulations
(python -m srbmpc_ros.tools.paper_report [--out DIR] [--markdown FILE] [--scenarios ...]).

--markdown writes docs/srb_figures.md: the date, the machine's load average before and after
the runs, and the table (the README's columns plus the attitude and height errors and the
roll of issue 9).
"""
import argparse
import datetime
import os
import platform
import sys
from pathlib import Path

from ..sim.scenario import load_scenario
from ..sim.srb_output import summarize, write_outputs
from ..sim.srb_sim import run

PAPER = ('trot', 'trot_table2', 'bound', 'bound_table2', 'stand_push', 'pace', 'gallop',
         'pronk', 'flip_twist', 'flip_twist_perturbed', 'flip_twist_open_loop',
         'flip_twist_perturbed_open_loop')
ISSUE_9 = ('trot_speed_1_0', 'trot_speed_1_5', 'trot_speed_2_0', 'trot_slope_up',
           'trot_slope_down', 'trot_mu04', 'stand_push_mu04', 'trot_mini_cheetah',
           'stand_rolled', 'bound_push', 'gait_transitions')
SCENARIOS = PAPER + ISSUE_9
HEADER = ('| scenario | formulation | fell | QP failures | max abs e_p x / y / z (cm) | '
          'max e_R (deg) | max attitude error (deg) | max height error (cm) | max roll (deg) '
          '| mean vx last 2 s (m/s) | solve median / p99 (ms) | notes |\n'
          '|---|---|---|---|---|---|---|---|---|---|---|---|')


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
    elif s.get('no_qp_ticks'):
        extra += ('; ' if extra else '') + f'{s["no_qp_ticks"]} ticks without a QP'
    return (f'| {name} | {formulation} | {"yes" if s["fell"] else "no"} | {s["qp_failures"]} | '
            f'{100 * e[0]:.2f} / {100 * e[1]:.2f} / {100 * e[2]:.2f} | '
            f'{s["max_orientation_error_deg"]:.2f} | {s["max_attitude_error_deg"]:.2f} | '
            f'{100 * s["max_height_error_m"]:.2f} | {s["max_abs_roll_deg"]:.2f} | '
            f'{s["mean_velocity_last_2s_mps"][0]:.3f} | {s["solve_ms_median"]:.2f} / '
            f'{s["solve_ms_p99"]:.2f} | {extra} |')


def _load() -> str:
    return ' / '.join(f'{x:.2f}' for x in os.getloadavg())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', default=None, help="also write each run's outputs here")
    parser.add_argument('--markdown', default=None, help='write the table to this file')
    parser.add_argument('--scenarios', nargs='*', default=list(SCENARIOS))
    parser.add_argument('--formulations', nargs='*', default=['vecR', 'eta'])
    args = parser.parse_args(argv)
    load_before = _load()
    started = datetime.datetime.now().astimezone()
    print(HEADER, flush=True)
    rows = []
    for name in args.scenarios:
        for formulation in args.formulations:
            scenario = load_scenario(name, formulation=formulation)
            result = run(scenario)
            if args.out:
                summary = write_outputs(result, Path(args.out) / f'{name}_{formulation}',
                                        plots=False)
            else:
                summary = summarize(result)
            rows.append(row(name, formulation, summary))
            print(rows[-1], flush=True)
    if args.markdown:
        text = MARKDOWN.format(
            date=started.strftime('%d %B %Y, %H:%M %Z'), load_before=load_before,
            load_after=_load(), cpus=os.cpu_count(), python=platform.python_version(),
            command='python -m srbmpc_ros.tools.paper_report --markdown ' + args.markdown,
            table=HEADER + '\n' + '\n'.join(rows))
        Path(args.markdown).write_text(text, encoding='utf-8')
    return 0


MARKDOWN = """# Single-rigid-body figures

Produced by `{command}` on {date}, on this machine ({cpus} CPUs, Python {python}, shared with
other jobs; load average 1 / 5 / 15 min before the runs {load_before}, after {load_after}).
Both formulations (vecR: the paper's 18-state form, the default; eta: the 12-state error
form) on every shipped scenario. Errors are maxima after `metrics_after_s` (1 s; 0 for the
flips): e_p against the MPC reference (integrated from the start, never reset), e_R =
|log(R_d^T R)| against the reference attitude (gait profile and ground included), attitude
error = angle of R_d^T R with R_d the commanded heading, level, height error = height above
the simulated ground under the CoM minus the commanded height, roll = the ZYX roll (these
three say nothing for the flips, which turn over). "solve" is the QP part of the tick
(MpcOutput.solve_ms), on a loaded machine.

What the issue-9 scenarios are (config/scenarios/):
- trot_speed_1_0 / 1_5 / 2_0: trot from rest at 1 m/s^2 to 1.0, 1.5, 2.0 m/s;
- trot_slope_up / trot_slope_down: trot at 0.3 m/s from flat ground onto a 10 degree ramp
  (up; down), the references following the ground plane estimated from the feet (the
  attitude error is against level, so it includes the ramp's 10 degrees);
- trot_mu04, stand_push_mu04: trot and stand_push at friction coefficient 0.4;
- trot_mini_cheetah: trot.yaml with only `robot: mini_cheetah`;
- stand_rolled: standing start rolled 25 degrees, the feet on the ground under the shoulders
  of the rolled body;
- bound_push: the bound at 1 m/s with a 50 N, 0.1 s lateral push at t = 3 s;
- gait_transitions: stand -> trot -> bound -> trot -> stand switched at run time while
  walking (the bound's errors are against its own reference profile).

{table}

## What limited the trot's speed

Measured on the vecR form while finding out (single runs, same simulator):
- **Footholds.** The offset of a foothold from its hip, k T_stance v_d (k = 0.5), was
  clipped to +-0.15 m for every robot. At 1 m/s with the trot's 0.4 s stance that offset is
  0.2 m: the foot landed 0.15 m ahead of the hip and left it 0.25 m behind, so both feet of a
  diagonal stood behind the CoM for most of the stance, a nose-down moment the vertical
  forces cannot cancel: 9 deg pitch and 2.8 cm sag at 1 m/s; at 1.5 m/s (0.15 ahead, 0.45
  behind) it fell. With the clip lifted: 3.1 deg and 0.2 cm at 1 m/s; 1.5 and 2.0 m/s walk.
- **Swing timing.** A clip is right, though: it is the legs' reach (the Panther's
  horizontal reach at its nominal height is 0.196 m). The cause is a stance whose stride
  v T_stance outgrows it. The scheduler now shortens the cycle (duty kept) so that
  k T_stance |v_d| stays within the robot's foothold limit (by default 0.75 of its reach:
  Panther 0.147 m, Mini Cheetah 0.193 m): the Panther's trot stance is 0.29 s at 1 m/s and
  0.15 s at 2 m/s. At 1 m/s: 2.9 deg, 0.1 cm.
- **Weights and horizon.** What remained is a steady nose-down pitch that grows with speed
  and falls as 1/Q_R (a 0.24 s horizon also removes it): the model is linearized at the
  current CoM and held over the horizon, so a leg that lands within the horizon acts, in the
  model, from where the CoM is now, up to 0.1 m ahead of where it will be. The trot's Q_R is
  now 2e3 (terminal 1e4; it was 1e3 / 5e3): 1.6 deg at 1 m/s. Tried and not kept: moving a
  landing leg's lever arm back by the CoM's travel (trot at 2 m/s 1.5 -> 0.6 deg, but the
  bound's and the gallop's largest e_R went from 15 to 19 deg). The trot's height weight is
  2e5 (it was 5e4): with 5e4 a 3 cm sag after a bound -> trot switch took a second to
  recover.
- **Reference.** Not a limit: integrated from the command, it was tracked to 2-3 cm in x
  at every speed.

## The Mini Cheetah's lean

The issue measured 7 deg of roll and 8 cm of drift with the MPC's footholds about the hips.
With every foothold about the shoulders (one model for the MPC and the legs): 1.1 deg and
2.1 cm. The rest: the Mini Cheetah of pybullet_data has its CoM 1.3 cm left of its body's
centre line (its leg links' CoMs are off-centre), so the support lines of both trot
diagonals pass 1.1 to 1.5 cm right of the CoM. The shoulders are now centred under the CoM
(core.footholds.shoulders_body): 0.05 deg and 0.2 cm.

## Gait switches

The scheduler hands the legs over one by one: a swing finishes as announced, a stance is
only ever extended, and the switch time (now, or one of the legs' next lift-offs or
touchdowns within a cycle) and the new gait's phase are chosen so the legs join soonest
without standing on a pattern that does not hold the body (three or four legs, or a trot
diagonal, or a pattern of the new gait). Through the transitions scenario (and six switch
times 0.05 s apart, tried while tuning) the body stays above 0.16 m and tilts at most 22 to
24 deg, in the bound phases; the trot -> bound handover sags about 3 cm. During a handover
each leg's profile phase is read from its own stance or swing: leaving the legs that still
finish the old gait out of the profile, or fading the profile in, pitched more (up to 35
deg).
"""


if __name__ == '__main__':
    sys.exit(main())

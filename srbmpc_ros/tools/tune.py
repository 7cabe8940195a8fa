"""srbmpc_tune: lock-step trials of the node stack over a grid of parameter values.

    srbmpc_tune --config FILE [--out DIR] [--dry-run]

FILE is a YAML file (or the name of one in config/tune/, e.g. `example`). Every trial is a
fresh Stack (nodes/bringup.Stack, PyBullet headless, lock-step, in this process) built with
the fixed parameters and one combination of the grid values, run through the scenario by
tools/stack_demo.run_stack and recorded with tools/recorder.Recorder into
DIR/trial_NN/bag. DIR/results.csv and DIR/results.md get one row per trial (rewritten
after each): the grid values, then the figures of tools/run_metrics (speed against the
command, max |roll| / |pitch|, min height, fell, lateral and height tracking errors,
estimator errors, MPC solve time median / p99, QP failures, no-QP ticks, safe stances,
lock-step timeouts), the real-time factor and the trial's wall time. One progress line per
trial. DIR defaults to out/tune/<FILE stem>-<date>-<time>; an existing non-empty DIR is
refused.

The file:

    scenario:                      # what every trial runs
      robot: panther               # config/robots/<robot>.yaml (default panther)
      duration_s: 3.0              # simulated seconds per trial
      commands:                    # cmd_vel keyframes [t_s, vx m/s, vy m/s, yaw_rate
        - [0.0, 0.3, 0.0, 0.0]     #   rad/s], body frame, held until the next; first at 0
      gaits: [[2.0, stand]]        # optional gait switches [t_s, gait] after t 0
      pushes: [[1.0, 0, 30, 0]]    # optional [t_s, fx, fy, fz] world N (sim_node
                                   #   push_duration_s long)
    parameters:                    # optional: fixed overrides for every trial
      sim_node: {seed: 1}          # node: {parameter: value}
    grid:                          # one trial per combination (the product), in file order,
      mpc_node:                    #   the last parameter varying fastest
        weights.stage.R: [[300, 300, 300], [1000, 1000, 1000]]   # an array: list of lists
      gait_scheduler_node:
        gait: [trot, crawl]        # the gait at t 0
    topics: []                     # optional: what to record (default every stack topic)
    wall_limit_s: 900              # optional: a trial stopped after this many wall seconds

Nodes: sim_node, state_estimator_node, gait_scheduler_node, mpc_node, leg_controller_node;
parameters: any of docs/parameters.md (read-only ones too: each trial builds its nodes)
except robot, mode, use_sim_time (scenario.robot and the wiring set them) and sim_node
stop_after_s (the harness's). Before any trial runs, every value is checked against the
node's table (type, range, choices) and every trial's Stack is built once, so what a node
itself refuses (e.g. a weight array that is not 3 values) is refused too. Exit 0 when every
trial ran; 1 when the config is refused (the reason on stderr; nothing run); 2 when a
trial could not run to the end (its row says why; the others still run).
"""
import argparse
import os
import sys
import time
from pathlib import Path
from typing import Dict, List

from ..errors import ConfigError, SrbMpcError
from ..nodes import parameters as P
from .tune_config import TuneConfig, Trial, load_config

GAIT_DEFAULT = next(p.default for p in P.SCHEDULER if p.name == 'gait')


def to_parameters(overrides: Dict[str, Dict[str, object]]) -> Dict[str, list]:
    """{node: {name: value}} -> {node: [rclpy Parameter]} (values already typed)."""
    from rclpy.parameter import Parameter
    return {node: [Parameter(name, value=value) for name, value in params.items()]
            for node, params in overrides.items()}


def describe(config: TuneConfig, trial: Trial) -> str:
    from .tune_table import format_value
    return ' '.join(f'{config.label(node, name)}={format_value(value)}'
                    for node, name, value in trial.values)


def preflight(config: TuneConfig) -> None:
    """Build (and destroy) every trial's Stack: what the nodes refuse is refused now."""
    import rclpy

    from ..nodes.bringup import Stack
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        for trial in config.trials:
            try:
                stack = Stack('sim', config.scenario.robot, context=context,
                              overrides=to_parameters(trial.overrides))
            except (SrbMpcError, ValueError, TypeError) as err:
                raise ConfigError(f'trial {trial.number} ({describe(config, trial)}): '
                                  f'{err}') from err
            stack.destroy()
    finally:
        rclpy.shutdown(context=context)


def run_trial(config: TuneConfig, trial: Trial, folder: Path, nominal_height_m: float,
              log=print) -> Dict[str, object]:
    """Run, record and measure one trial; its table row (error: why it did not finish)."""
    from .bag_data import load_bag
    from .run_metrics import run_metrics
    from .stack_demo import Scenario, run_stack
    start = time.monotonic()
    s = config.scenario
    row: Dict[str, object] = {'trial': trial.number}
    row.update({config.label(node, name): value for node, name, value in trial.values})
    gait0 = trial.overrides.get('gait_scheduler_node', {}).get('gait', GAIT_DEFAULT)
    scenario = Scenario(robot=s.robot, duration_s=s.duration_s, commands=list(s.commands),
                        gaits=[(0.0, gait0), *s.gaits], pushes=list(s.pushes),
                        overrides=to_parameters(trial.overrides))
    counters: dict = {}

    def report(sim_s: float, wall_s: float) -> None:
        if sim_s < s.duration_s - 0.01:        # the trial's own line reports the end
            log(f'  trial {trial.number}: sim {sim_s:.2f} / {s.duration_s:g} s, '
                f'{wall_s:.0f} s wall', flush=True)

    bag = folder / 'bag'
    try:
        record = run_stack(scenario, config.wall_limit_s, record_dir=bag,
                           record_topics=list(config.topics) or None, progress=report,
                           progress_period_s=30.0)
        counters = record.counters
        if record.wall_s > 0 and len(record.t_s):
            row['rtf'] = float(record.t_s[-1]) / record.wall_s
    except (TimeoutError, SrbMpcError, RuntimeError) as err:
        row['error'] = f'{type(err).__name__}: {err}'
    if (bag / 'metadata.yaml').is_file():
        try:
            height = trial.overrides.get('mpc_node', {}).get('height_m', 0.0)
            row.update(run_metrics(load_bag(bag), s.commands, nominal_height_m, counters,
                                   height))
        except ConfigError as err:
            row['error'] = f"{row.get('error', '')} bag not readable: {err}".strip()
    elif 'error' not in row:
        row['error'] = 'no bag was written'
    row['wall_s'] = time.monotonic() - start
    return row


def progress_line(config: TuneConfig, trial: Trial, row: dict) -> str:
    from .tune_table import format_value as f
    head = f'trial {trial.number}/{len(config.trials)}: {describe(config, trial)}'
    if row.get('speed_mps') is None:
        return f"{head}: {row.get('error') or 'no data'}, {row['wall_s']:.0f} s"
    text = (f"{head}: speed {f(row['speed_mps'])}/{f(row['cmd_speed_mps'])} m/s, "
            f"max roll/pitch {f(row['max_roll_deg'])}/{f(row['max_pitch_deg'])} deg, "
            f"fell {f(row['fell'])}, lateral rms {f(row['lateral_rms_m'])} m, "
            f"solve median/p99 {f(row['solve_median_ms']) or '-'}/"
            f"{f(row['solve_p99_ms']) or '-'} ms, QP failures {f(row['qp_failures'])}, "
            f"{row['wall_s']:.0f} s")
    return text + (f" ({row['error']})" if row.get('error') else '')


def run_sweep(config: TuneConfig, out: Path, nominal_height_m: float, log=print) -> int:
    """Every trial in turn; the tables rewritten after each. 0, or 2 if a trial failed."""
    from .calibration import calibration_s
    from .tune_table import write_tables
    out.mkdir(parents=True, exist_ok=True)
    (out / 'config.yaml').write_text(config.text, encoding='utf-8')
    calibration = calibration_s()
    load = ', '.join(f'{x:.2f}' for x in os.getloadavg())
    log(f'srbmpc_tune: {len(config.trials)} trials of {config.scenario.duration_s:g} s '
        f'({config.path}) into {out}; calibration_s {calibration:.2f}, load {load}',
        flush=True)
    columns = [config.label(node, name) for node, name, _ in config.grid]
    s = config.scenario
    preamble = [f'Config `{config.path}`, {len(config.trials)} trials, robot {s.robot}, '
                f'{s.duration_s:g} s each, commands {[list(c) for c in s.commands]}, gait '
                f'switches {[list(g) for g in s.gaits]}, pushes {len(s.pushes)}.',
                f'calibration_s {calibration:.2f} (CPU s of a 10M-iteration Python loop), '
                f'load average at start {load}.']
    rows: List[dict] = []
    start = time.monotonic()
    for trial in config.trials:
        row = run_trial(config, trial, out / f'trial_{trial.number:02d}', nominal_height_m,
                        log)
        rows.append(row)
        write_tables(out, columns, rows, preamble)
        log(progress_line(config, trial, row), flush=True)
    total = time.monotonic() - start
    preamble.append(f'Sweep wall time {total:.0f} s.')
    write_tables(out, columns, rows, preamble)
    failed = sum(1 for row in rows if row.get('error'))
    log(f'srbmpc_tune: {len(rows)} trials in {total:.0f} s wall'
        f"{f', {failed} did not finish' if failed else ''}; tables: {out / 'results.csv'}, "
        f"{out / 'results.md'}", flush=True)
    return 2 if failed else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='srbmpc_tune', description=__doc__.splitlines()[0])
    parser.add_argument('--config', required=True,
                        help='tune YAML file, or a name in config/tune/ (e.g. example)')
    parser.add_argument('--out', help='output folder (default out/tune/<config>-<time>)')
    parser.add_argument('--dry-run', action='store_true',
                        help='validate the config (and build every Stack once), list the '
                        'trials, run nothing')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        config = load_config(args.config)
        from ..core.robot import load_robot
        nominal = load_robot(config.scenario.robot).nominal_height_m
        out = Path(args.out) if args.out else Path('out', 'tune', config.path.stem + '-' +
                                                    time.strftime('%Y%m%d-%H%M%S'))
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ConfigError(f'--out {str(out)!r} already exists and is not empty; srbmpc_'
                              f'tune never overwrites a sweep (choose a new folder)')
        preflight(config)
    except ConfigError as err:
        print(f'srbmpc_tune: {err}', file=sys.stderr)
        return 1
    if args.dry_run:
        for trial in config.trials:
            print(f'trial {trial.number}/{len(config.trials)}: {describe(config, trial)}')
        return 0
    return run_sweep(config, out, nominal)


if __name__ == '__main__':
    sys.exit(main())

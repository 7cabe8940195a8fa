"""Benchmark (not a test): the node stack's speed and timing, issue 8 item 5.

`srbmpc_bench_stack [--json FILE] [--duration S] [--baseline PATH] [--quick] ...` (or
`python -m srbmpc_ros.tools.bench_stack`); docs/benchmark_stack.md has the protocol. Prints
and writes

    {"load_average": [..], "calibration_s": float, "results": [{"setup": "one_process" |
     "separate_processes" | "core_only", "mode": "lockstep" | "realtime", "rtf": float,
     "latency_median_ms": float, "latency_p99_ms": float, "deadline_miss_fraction": float,
     "design": "working tree" | "baseline 9509d1a", ...}, ...], "targets": [..], ...}

for the working tree, offline. The first row of each (design, setup, mode) is the default
configuration; further rows say what differs in `variant`. rtf = sim seconds / wall seconds
from the first physics step; calibration_s = CPU seconds of `s = 0; for i in
range(10_000_000): s += i` in this process (at the start; calibration_end_s at the end).
Realtime rows: the row at real_time_factor 1.0 (the default), then factors downwards until
one meets the criterion (bench_report.CRITERION), then one geometric step between it and the
failed factor above. `--baseline PATH`: a git worktree of today's design
(`git worktree add /tmp/baseline 9509d1a`) measured back to back by its own harness
(bench_baseline.py in a child with PYTHONPATH=PATH). Rows that failed carry `error` and null
figures; nothing optional is run past --budget wall seconds (listed under `skipped`).
"""
import argparse
import atexit
import json
import math
import os
import platform
import shutil
import signal
import subprocess
import sys
import random
import tempfile
import time
from pathlib import Path
from typing import Callable, List, Optional

from .calibration import calibration_s
from . import bench_report as report

DEFAULT_FACTORS = (1.0, 0.5, 0.25, 0.1, 0.05, 0.02)
BASELINE_COMMIT = '9509d1a'
FIGURES = ('rtf', 'latency_median_ms', 'latency_p99_ms', 'deadline_miss_fraction')
#: wall seconds a run needs beyond its sim time (start-up and shut-down), for the budget
STARTUP_S = {'one_process': 4.0, 'separate_processes': 12.0, 'core_only': 3.0,
             'baseline': 15.0}


class Bench:
    """Runs the rows in order of importance within a wall budget."""

    def __init__(self, args) -> None:
        self.args = args
        self.began = time.monotonic()
        self.rows: List[dict] = []
        self.skipped: List[dict] = []
        self.realtime = {}

    def left_s(self) -> float:
        return self.args.budget - (time.monotonic() - self.began)

    def fits(self, what: str, estimate_s: float) -> bool:
        if estimate_s <= self.left_s():
            return True
        self.skipped.append({'what': what, 'reason': f'needs ~{estimate_s:.0f} s, '
                             f'{max(self.left_s(), 0.0):.0f} s of the budget left'})
        print(f'  skipped {what}: over the budget', flush=True)
        return False

    def measure(self, keys: dict, run: Callable[[], dict]) -> dict:
        """One row: keys (design, setup, mode, ...) + the run's figures, or its error."""
        row = {'design': report.WORKING_TREE, **keys}
        t0 = time.monotonic()
        try:
            row.update(run())
        except Exception as err:  # noqa: BLE001  (a failed run is a row that says so)
            row.update({name: None for name in FIGURES})
            text = f'{type(err).__name__}: {err}'
            row['error'] = text if len(text) <= 2000 else '...' + text[-2000:]
        row['run_wall_s'] = time.monotonic() - t0
        if row.get('cpu_s') and row.get('wall_s') and row.get('sim_s'):
            # on a shared machine the CPU the run got says as much as the wall clock
            row['cpu_share'] = row['cpu_s'] / row['wall_s']
            row['sim_s_per_cpu_s'] = row['sim_s'] / row['cpu_s']
        if row['mode'] == 'realtime':
            row['sustained'] = report.sustained(row)
        self.rows.append(row)
        print('  ' + report.row_line(row), flush=True)
        return row

    def timeout(self, estimate_s: float) -> float:
        return max(self.args.run_timeout, 3.0 * estimate_s)

    # ---- the rows ------------------------------------------------------------------------
    def core_only(self) -> None:
        from .bench_core import run_core
        self.measure({'setup': 'core_only', 'mode': 'lockstep'},
                     lambda: run_core(self.args.duration))

    def lockstep(self, setup: str, variant: Optional[str] = None, duration_s=None,
                 **options) -> Optional[dict]:
        duration = duration_s or self.args.duration
        keys = {'setup': setup, 'mode': 'lockstep', **({'variant': variant} if variant else {})}
        previous = report.default_row(self.rows, setup)
        rtf = (previous or {}).get('rtf') or 0.1
        estimate = duration / rtf + STARTUP_S[setup]
        if variant and not self.fits(f'{setup} lockstep {variant}', estimate * 1.5):
            return None
        if setup == 'one_process':
            from .bench_one_process import run_one_process
            return self.measure(keys, lambda: run_one_process(
                'lockstep', duration, wall_limit_s=self.timeout(estimate), **options))
        from .bench_processes import run_separate
        return self.measure(keys, lambda: run_separate(
            'lockstep', duration, wall_limit_s=self.timeout(estimate)))

    def _trial_duration(self, factor: float) -> float:
        """Sim seconds of a realtime trial: factor x --realtime-wall, within the bounds."""
        a = self.args
        return min(a.realtime_duration, max(a.realtime_min_duration, factor * a.realtime_wall))

    def _trial(self, setup: str, factor: float) -> dict:
        duration = self._trial_duration(factor)
        estimate = duration / factor + STARTUP_S[setup]
        keys = {'setup': setup, 'mode': 'realtime', 'real_time_factor': factor}
        if factor != 1.0:
            keys['variant'] = f'real_time_factor {factor:g}'
        if setup == 'one_process':
            from .bench_one_process import run_one_process
            return self.measure(keys, lambda: run_one_process(
                'realtime', duration, factor, wall_limit_s=self.timeout(estimate)))
        from .bench_processes import run_separate
        return self.measure(keys, lambda: run_separate(
            'realtime', duration, factor, wall_limit_s=self.timeout(estimate)))

    def _trial_fits(self, setup: str, factor: float) -> bool:
        return self.fits(f'{setup} realtime at {factor:g}',
                         self._trial_duration(factor) / factor + STARTUP_S[setup])

    def realtime_search(self, setup: str) -> None:
        """1.0 first (the default), then downwards until sustained, then one refinement."""
        tried, passed, failed_above = [], None, None
        for factor in self.args.factors:
            if factor != 1.0 and not self._trial_fits(setup, factor):
                break
            tried.append(factor)
            if self._trial(setup, factor)['sustained']:
                passed = factor
                break
            failed_above = factor
        if (passed is not None and failed_above is not None and passed < failed_above
                and not self.args.quick):
            middle = float(f'{math.sqrt(passed * failed_above):.2g}')
            if passed < middle < failed_above and self._trial_fits(setup, middle):
                tried.append(middle)
                if self._trial(setup, middle)['sustained']:
                    passed = middle
        self.realtime[setup] = {'sustained_factor': passed, 'tried': tried}

    def floor(self, factors) -> List[dict]:
        """The rclpy answer-latency floor (tools/bench_floor: an empty answer in bringup's
        thread layout) at each factor's wall sample rate, --floor-seconds each."""
        from .bench_floor import measure_floor
        rows = []
        for factor in factors:
            seconds = self.args.floor_seconds
            if seconds <= 0.0 or not self.fits(f'floor at {factor:g}', seconds + 2.0):
                break
            rate = 500.0 * factor
            try:
                row = {'real_time_factor': factor, **measure_floor(seconds, rate)}
            except Exception as err:  # noqa: BLE001  (reported, the bench goes on)
                row = {'real_time_factor': factor, 'error': f'{type(err).__name__}: {err}'}
            rows.append(row)
            print('  ' + report.floor_line(row), flush=True)
        return rows

    def baseline(self, path: str, label: str, setup: str) -> None:
        keys = {'design': label, 'setup': setup, 'mode': 'lockstep'}
        estimate = self.args.duration / 0.02 + STARTUP_S['baseline']
        limit = self.timeout(estimate)

        def run():
            from .processes import Children, child_environment, tail
            script = Path(__file__).resolve().with_name('bench_baseline.py')
            children = Children()
            with tempfile.TemporaryDirectory(prefix='srbmpc_bench_') as folder:
                out = Path(folder) / 'row.json'
                process = children.start(
                    [sys.executable, str(script), 'run', '--setup', setup, '--duration',
                     str(self.args.duration), '--wall-limit', str(limit), '--json', str(out)],
                    child_environment(fresh_domain=True, pythonpath=str(Path(path).resolve())),
                    cwd=Path(path).resolve())      # its node processes' `python -m` too
                try:
                    process.wait(timeout=limit + 60.0)
                except subprocess.TimeoutExpired:
                    raise TimeoutError(f'the baseline run exceeded {limit + 60.0:.0f} s')
                finally:
                    children.stop()
                if process.returncode != 0 or not out.exists():
                    raise RuntimeError(f'baseline run failed ({process.returncode}): '
                                       f'{tail(process)}')
                return json.loads(out.read_text())
        self.measure(keys, run)


def baseline_label(path: str) -> str:
    """'baseline <commit>' of the worktree at path (SystemExit if it is not one)."""
    if not (Path(path) / 'srbmpc_ros' / 'tools' / 'stack_demo.py').exists():
        raise SystemExit(f'--baseline {path}: no srbmpc_ros/tools/stack_demo.py there; make '
                         f'it with `git worktree add {path} {BASELINE_COMMIT}`')
    head = subprocess.run(['git', '-C', path, 'rev-parse', 'HEAD'], capture_output=True,
                          text=True).stdout.strip()
    if head and not head.startswith(BASELINE_COMMIT):
        print(f'warning: --baseline {path} is at {head[:7]}, not {BASELINE_COMMIT}',
              file=sys.stderr)
    return f'baseline {head[:7] or "unknown"}'


def _parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', help='write the report to this file')
    parser.add_argument('--duration', type=float, default=2.0,
                        help='sim seconds of each lock-step run and of core_only (default 2)')
    parser.add_argument('--realtime-duration', type=float, default=2.0,
                        help='sim seconds of a realtime trial at most (default 2)')
    parser.add_argument('--realtime-min-duration', type=float, default=1.0,
                        help='sim seconds of a realtime trial at least (default 1)')
    parser.add_argument('--realtime-wall', type=float, default=15.0,
                        help='wall seconds a realtime trial aims at (sim s = factor x this, '
                        'within the two bounds above; default 15)')
    parser.add_argument('--factors', type=float, nargs='+', default=list(DEFAULT_FACTORS),
                        help='real_time_factor values to try, 1.0 first (default %(default)s)')
    parser.add_argument('--baseline', help=f'a git worktree of {BASELINE_COMMIT} '
                        f'(git worktree add /tmp/baseline {BASELINE_COMMIT})')
    parser.add_argument('--setups', nargs='+', default=['core_only', 'one_process',
                                                        'separate_processes'],
                        choices=['core_only', 'one_process', 'separate_processes'])
    parser.add_argument('--no-variants', action='store_true',
                        help='only the default rows and the realtime search')
    parser.add_argument('--floor-seconds', type=float, default=10.0,
                        help='wall seconds of each rclpy-floor run (tools/bench_floor) at the '
                        'realtime factors tried; 0: none')
    parser.add_argument('--budget', type=float, default=840.0,
                        help='wall seconds after which optional runs are skipped (default 840)')
    parser.add_argument('--run-timeout', type=float, default=300.0,
                        help='wall seconds per run at least (default 300)')
    parser.add_argument('--quick', action='store_true',
                        help='schema check: 0.3 s runs, realtime at 1.0 only, no variants')
    parser.add_argument('--profile', type=int, metavar='N', default=0,
                        help='only profile a one-process lock-step run: the top N functions')
    args = parser.parse_args(argv)
    args.factors = sorted(set(args.factors), reverse=True)
    if args.quick:
        args.duration, args.realtime_duration, args.realtime_min_duration = 0.3, 0.3, 0.3
        args.factors, args.no_variants = [1.0], True
        args.floor_seconds = min(args.floor_seconds, 1.0)
    if not args.factors or args.factors[0] != 1.0 or not all(0 < f <= 1 for f in args.factors):
        parser.error('--factors: values in (0, 1], 1.0 among them (the default row)')
    return args


def _terminate(signum, frame):
    raise SystemExit(128 + signum)      # the runs' finally blocks stop their children


def main(argv=None) -> int:
    args = _parse(argv)
    # this process's own runs (before numpy and rclpy load): as every child's environment
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', OPENBLAS_NUM_THREADS='1',
                      OMP_NUM_THREADS='1',
                      ROS_DOMAIN_ID=str(random.SystemRandom().randint(1, 100)))
    if not os.environ.get('ROS_LOG_DIR'):
        logs = tempfile.mkdtemp(prefix='srbmpc_bench_logs_')
        atexit.register(shutil.rmtree, logs, True)
        os.environ['ROS_LOG_DIR'] = logs
    from .processes import PROFILE
    if PROFILE.exists():
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(PROFILE)
    from rclpy.parameter import Parameter
    signal.signal(signal.SIGTERM, _terminate)
    if args.profile:
        from .bench_one_process import profile_one_process
        profile_one_process(args.duration, args.profile)
        return 0
    label = baseline_label(args.baseline) if args.baseline else None
    load, calibration = list(os.getloadavg()), calibration_s()
    print(f'stack benchmark: panther trot 0.3 m/s at the declared default rates; load average '
          f'{[round(v, 2) for v in load]}, calibration {calibration:.2f} s CPU', flush=True)
    bench = Bench(args)
    setups = args.setups
    if 'core_only' in setups:
        bench.core_only()
    for setup in ('one_process', 'separate_processes'):
        if setup in setups:
            bench.lockstep(setup)
    if label:
        for setup in ('one_process', 'separate_processes'):
            if setup in setups:
                bench.baseline(args.baseline, label, setup)
    for setup in ('one_process', 'separate_processes'):
        if setup in setups:
            bench.realtime_search(setup)
    floor = bench.floor(bench.realtime.get('one_process', {}).get('tried', []))
    if not args.no_variants and 'one_process' in setups:
        half = args.duration / 2.0
        kilohertz = [Parameter('joint_state_rate_hz', value=1000.0),
                     Parameter('imu_rate_hz', value=1000.0)]
        bench.lockstep('one_process', 'sensors at 1 kHz', half, common=kilohertz)
        bench.lockstep('one_process', 'SingleThreadedExecutor', half, executor='single')
    out = {'load_average': load, 'calibration_s': calibration,
           'load_average_end': list(os.getloadavg()), 'calibration_end_s': calibration_s(),
           'results': _ordered(bench.rows), 'realtime': bench.realtime, 'floor': floor,
           'criterion': report.CRITERION, 'skipped': bench.skipped,
           'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                       'platform': platform.platform()},
           'settings': {k: v for k, v in vars(args).items() if k not in ('json', 'profile')},
           'wall_s': time.monotonic() - bench.began}
    out['targets'] = report.targets(out['results'], label, bench.realtime)
    out = report.clean(out)
    report.print_report(out)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(out, stream, indent=1, allow_nan=False)
        print(f'wrote {args.json}')
    return 0


def _ordered(rows: List[dict]) -> List[dict]:
    """Working tree first, then by setup and mode, keeping the run order within each (the
    default configuration first)."""
    designs = [report.WORKING_TREE] + sorted({r['design'] for r in rows} - {report.WORKING_TREE})
    setups = ['one_process', 'separate_processes', 'core_only']
    key = {id(r): (designs.index(r['design']), setups.index(r['setup']),
                   r['mode'] != 'lockstep', i) for i, r in enumerate(rows)}
    return sorted(rows, key=lambda r: key[id(r)])


if __name__ == '__main__':
    sys.exit(main())

"""srbmpc_bench: time the whole MPC tick as the node runs it (issue 3's protocol).

Operating points come from closed-loop runs of the single-rigid-body simulator (the trot and
bound scenarios), recorded by a hook on GaitMpc.update; for every horizon and formulation
the GaitMpc loop is re-run over them to build that horizon's MPC inputs (untimed). A tick is
`MpcController.update`: linearize, update the QP values, solve, extract the first GRF.

Protocol: pinned to one core (os.sched_setaffinity), single-threaded BLAS (the process
re-executes itself with OPENBLAS_NUM_THREADS=1 when needed), the other core idle and then
busy (a busy-loop process pinned to it), the median of three repeats of every statistic.
The first-step GRF of every solved tick is compared with a high-accuracy solve of the same QP
(`reference_solution`: loop-built condensing over all forces, DAQP at primal tolerance
1e-9; OSQP at eps 1e-10 failed to converge on a third of the ticks). Solvers: the shipped
default first, then the others; 'osqp_rebuild' is the baseline that builds and sets up the
sparse QP from scratch every tick. Besides wall time, each tick's CPU time is reported: on a
shared machine it leaves out the time the tick waited for other processes.

    srbmpc_bench --horizons 7 10 16 20 --json out/bench.json
    srbmpc_bench --quick            (CI smoke run: 200 ticks, one repeat, horizon 7)
"""
import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import time

SINGLE_THREAD_ENV = {'OPENBLAS_NUM_THREADS': '1', 'OMP_NUM_THREADS': '1',
                     'MKL_NUM_THREADS': '1'}
SOLVERS = ('osqp', 'daqp', 'osqp_rebuild')
FORMULATIONS = ('vecR', 'eta')
SCENARIOS = ('trot', 'bound')
RECORDED_TICKS = 1000            # 500 trot ticks (10 s at 0.02 s) + 500 bound (5 s at 0.01 s)
# The busy load: spins on its core and exits by itself once the benchmark process is gone.
BUSY_LOOP = ('import os, sys\n'
             'os.sched_setaffinity(0, {int(sys.argv[1])})\n'
             'parent = os.getppid()\n'
             'while os.getppid() == parent:\n'
             '    for _ in range(200000):\n'
             '        pass\n')


def _ensure_single_threaded_blas(argv) -> None:
    """Re-execute with single-threaded BLAS unless numpy would already start that way."""
    if all(os.environ.get(k) == v for k, v in SINGLE_THREAD_ENV.items()):
        return
    os.environ.update(SINGLE_THREAD_ENV)
    os.execv(sys.executable, [sys.executable, '-m', 'srbmpc_ros.tools.bench', *argv])


# Everything below runs with the environment set (numpy is imported after the re-exec).
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

from ..core.gait import load_gait  # noqa: E402
from ..core.locomotion import GaitMpc, GaitMpcConfig, mpc_settings_for  # noqa: E402
from ..core.mpc import MpcController, MpcSettings, _structural_masks  # noqa: E402
from ..core.qp_problem import M, SparseMpcQp  # noqa: E402
from ..core.robot import load_robot  # noqa: E402
from ..errors import ConfigError  # noqa: E402
from ..sim import srb_sim  # noqa: E402
from ..sim.scenario import load_scenario  # noqa: E402

try:
    import daqp  # noqa: E402  (the reference solver; optional for the package)
except ImportError:  # pragma: no cover
    daqp = None



# -- operating points ---------------------------------------------------------------------------
@dataclasses.dataclass
class Recording:
    """A closed-loop run: per MPC tick (t, LocomotionInputs) as GaitMpc saw them."""

    scenario: object
    records: list


def record_closed_loop(name: str, **overrides) -> Recording:
    """Run a scenario in the SRB simulator and record every GaitMpc.update call."""
    scenario = load_scenario(name, **overrides)
    records = []
    original = GaitMpc.update

    def hook(self, t, inputs):
        # the simulator updates its feet array in place: keep this tick's copy
        records.append((t, dataclasses.replace(inputs, feet_world=np.array(
            inputs.feet_world, dtype=float))))
        return original(self, t, inputs)

    GaitMpc.update = hook
    try:
        srb_sim.run(scenario)
    finally:
        GaitMpc.update = original
    return Recording(scenario, records)


@dataclasses.dataclass
class Segment:
    """One recording's MPC inputs for a horizon and formulation: ready to replay."""

    name: str
    robot: object
    settings: MpcSettings
    weights: object
    ticks: list          # [(t, MpcInputs)]


def mpc_inputs(recording: Recording, horizon: int, formulation: str,
               count: int | None = None) -> Segment:
    """Re-run the GaitMpc loop (reference, contact plan, footholds) over the recorded
    states to get this horizon's MpcInputs; the MPC itself is not called."""
    sc = recording.scenario
    robot = load_robot(sc.robot)
    gait = load_gait(sc.gait, sc.gait_overrides)
    settings = mpc_settings_for(gait, horizon=horizon, dt_s=sc.mpc_dt_s,
                                formulation=formulation, vecr_variant=sc.vecr_variant,
                                mu=sc.mu, fz_max_factor=sc.fz_max_factor)
    core = GaitMpc(robot, gait, GaitMpcConfig(settings, settings.horizon, settings.dt_s,
                                              sc.weights))
    records = recording.records[:count]
    core.reset(0.0, records[0][1].state)
    ticks = []
    core.mpc.update = lambda t, inputs: ticks.append((t, inputs))
    for t, inputs in records:
        core.update(t, inputs)
    return Segment(sc.name, robot, settings, core.weights, ticks)


# -- controllers --------------------------------------------------------------------------------
class RebuiltOsqp:
    """Baseline: a new SparseMpcQp (pattern, CSC matrices, OSQP setup) every tick, cold."""

    def __init__(self, factory):
        self._factory = factory
        self._last_z = None

    def solve_tick(self, *args):
        return self._factory().solve_tick(*args)

    def shift_warm_start(self, dx_shift) -> None:
        """Nothing is kept between ticks."""


def make_controller(segment: Segment, solver: str) -> MpcController:
    """The MpcController of a segment for a benchmark solver name."""
    backend = 'osqp' if solver == 'osqp_rebuild' else solver
    settings = dataclasses.replace(segment.settings, solver=backend)
    controller = MpcController(segment.robot, settings, segment.weights)
    if solver == 'osqp_rebuild':
        masks = qp_masks(controller)
        controller.qp = RebuiltOsqp(lambda: SparseMpcQp(controller.n, settings.horizon,
                                                        *masks, settings.osqp))
    return controller


def timed_replay(controllers, segments):
    """Replay every segment once. Returns per tick (wall ms, linearize ms, solve ms,
    iterations, status, CPU ms of this thread: unlike wall time, CPU time leaves out the
    time the tick waited for other processes on its core)."""
    rows = []
    clock, cpu_clock = time.perf_counter, time.thread_time
    for controller, segment in zip(controllers, segments):
        controller.reset(0.0)
        for t, inputs in segment.ticks:
            cpu = cpu_clock()
            start = clock()
            out = controller.update(t, inputs)
            total = 1e3 * (clock() - start)
            cpu = 1e3 * (cpu_clock() - cpu)
            rows.append((total, out.linearize_ms, out.solve_ms, out.iterations, out.status,
                         cpu))
    return np.array(rows)


def reference_solution(A, B, c, P_blocks, q, input_diag, rows_per_foot, u_op, f_min, f_max):
    """High-accuracy solve of a tick's QP (same arguments as solve_tick), independent of the
    shipped backends: explicit loop-built condensing over all 12 N forces, the 6 sparse rows
    per foot step, DAQP cold with tight tolerances. Returns z in the sparse layout or None."""
    N, n = f_min.shape[0], A.shape[0]
    powers = [np.eye(n)]
    for _ in range(N):
        powers.append(A @ powers[-1])
    S = np.zeros((N * n, N * M))
    free = np.zeros(N * n)
    for k in range(N):
        free[k * n:(k + 1) * n] = sum(powers[i] @ c for i in range(k + 1))
        for j in range(k + 1):
            S[k * n:(k + 1) * n, j * M:(j + 1) * M] = powers[k - j] @ B
    P = scipy.linalg.block_diag(*P_blocks)
    H = S.T @ P @ S + np.diag(input_diag)
    f = S.T @ (P @ free + q[:N * n]) + q[N * n:]
    C = np.kron(np.eye(N), scipy.linalg.block_diag(*rows_per_foot))
    base = np.einsum('irc,ic->ir', rows_per_foot, u_op.reshape(4, 3))
    upper = np.empty((N, 4, 6))
    upper[:, :, :4] = -base[None, :, :4]
    upper[:, :, 4] = f_max - base[None, :, 4]
    upper[:, :, 5] = -f_min - base[None, :, 5]
    x, _fval, exitflag, _info = daqp.solve(H, f, C, upper.ravel(), np.full(C.shape[0], -1e30),
                                          np.zeros(C.shape[0], dtype=np.int32),
                                          primal_tol=1e-9, iter_limit=100000)
    if exitflag != 1:
        return None
    return np.concatenate([S @ x + free, x])


def qp_masks(controller):
    """The structural masks MpcController built its QP from."""
    s = controller.settings
    A_mask, B_mask = _structural_masks(s.formulation, controller.robot, s.dt_s)
    P_mask = np.eye(controller.n, dtype=bool)
    if s.formulation == 'eta':
        P_mask[6:9, 6:9] = True
    return A_mask, B_mask, P_mask


def capture_qps(controller, ticks) -> list:
    """Replay ticks and keep every solve_tick call: [(args, z or None)]."""
    captured = []
    solve = controller.qp.solve_tick

    def capture(*args):
        result = solve(*args)
        captured.append((args, result[0]))
        return result

    controller.qp.solve_tick = capture
    controller.reset(0.0)
    for t, inputs in ticks:
        controller.update(t, inputs)
    del controller.qp.solve_tick
    return captured


def grf_errors(segments, solver: str) -> tuple:
    """First-step GRF deviation (N, max over the 12 components) of every solved tick from the
    high-accuracy solve of the same QP. Returns (errors, reference solves that failed)."""
    errors, failed = [], 0
    for segment in segments:
        controller = make_controller(segment, solver)
        first = slice(controller.settings.horizon * controller.n,
                      controller.settings.horizon * controller.n + M)
        for args, z in capture_qps(controller, segment.ticks):
            if z is None:
                continue
            z_ref = reference_solution(*args)
            if z_ref is None:
                failed += 1
                continue
            errors.append(np.abs(z[first] - z_ref[first]).max())
    return np.array(errors), failed


# -- protocol -----------------------------------------------------------------------------------
def start_busy_load(core: int):
    """A busy-loop process pinned to `core` (stopped by the caller, by its pid)."""
    return subprocess.Popen([sys.executable, '-c', BUSY_LOOP, str(core)])


def machine_info(core: int) -> dict:
    model = platform.processor()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    versions = {}
    for module in ('numpy', 'scipy', 'osqp', 'daqp'):
        try:
            from importlib.metadata import version
            versions[module] = version(module)
        except Exception:  # noqa: BLE001  (a missing optional package)
            versions[module] = None
    return {'cpu': model, 'cores': os.cpu_count(), 'pinned_core': core,
            'python': platform.python_version(), 'platform': platform.platform(),
            'blas_threads': os.environ.get('OPENBLAS_NUM_THREADS'), 'versions': versions}


def summarize(repeats, errors, failed, size) -> dict:
    """Median over the repeats of each statistic."""
    def stat(fn):
        return float(np.median([fn(r) for r in repeats]))
    return {
        'median_ms': stat(lambda r: np.median(r[:, 0])),
        'p99_ms': stat(lambda r: np.percentile(r[:, 0], 99)),
        'max_ms': stat(lambda r: r[:, 0].max()),
        'linearize_ms_median': stat(lambda r: np.median(r[:, 1])),
        'solve_ms_median': stat(lambda r: np.median(r[:, 2])),
        'iterations_median': stat(lambda r: np.median(r[:, 3])),
        'cpu_median_ms': stat(lambda r: np.median(r[:, 5])),
        'cpu_p99_ms': stat(lambda r: np.percentile(r[:, 5], 99)),
        'max_grf_error_N': float(errors.max()) if len(errors) else None,
        'p99_grf_error_N': float(np.percentile(errors, 99)) if len(errors) else None,
        'failures': int(np.median([np.count_nonzero(r[:, 4]) for r in repeats])),
        'ticks': int(len(repeats[0])),
        'failed_references': int(failed),
        'qp_size': size,
    }


def ordered_solvers(solvers) -> list:
    """The shipped default (MpcSettings().solver) first."""
    default = MpcSettings().solver
    return sorted(solvers, key=lambda s: (s != default, SOLVERS.index(s)))


def run_benchmark(args) -> dict:
    per_scenario = args.ticks // len(SCENARIOS)
    print(f'recording closed-loop runs: {", ".join(SCENARIOS)}', flush=True)
    recordings = [record_closed_loop(name) for name in SCENARIOS]
    for r in recordings:
        if len(r.records) < per_scenario:
            raise ConfigError(f'{r.scenario.name}: recorded {len(r.records)} ticks, '
                              f'need {per_scenario}')
    solvers = ordered_solvers(args.solvers)
    configs = []
    for horizon in args.horizons:
        for formulation in args.formulations:
            segments = [mpc_inputs(r, horizon, formulation, per_scenario) for r in recordings]
            for solver in solvers:
                configs.append((horizon, formulation, solver, segments))
    accuracy = {}
    print('high-accuracy reference solves', flush=True)
    for horizon, formulation, solver, segments in configs:
        errors, failed = grf_errors(segments, solver)
        accuracy[(horizon, formulation, solver)] = (errors, failed)
    results = []
    for load in args.loads:
        busy = start_busy_load(args.busy_core) if load == 'busy' else None
        try:
            time.sleep(0.2 if busy else 0.0)
            for horizon, formulation, solver, segments in configs:
                controllers = [make_controller(s, solver) for s in segments]
                repeats = [timed_replay(controllers, segments) for _ in range(args.repeats)]
                errors, failed = accuracy[(horizon, formulation, solver)]
                qp = controllers[0].qp
                qp = qp._factory() if solver == 'osqp_rebuild' else qp
                size = {'variables': qp.num_vars, 'equalities': qp.num_eq,
                        'inequalities': qp.num_ineq}
                entry = {'horizon': horizon, 'formulation': formulation, 'solver': solver,
                         'load': load, **summarize(repeats, errors, failed, size)}
                results.append(entry)
                print(format_row(entry), flush=True)
        finally:
            if busy is not None:
                busy.terminate()
                busy.wait(timeout=5)
    return {'machine': machine_info(args.core), 'command': ' '.join(['srbmpc_bench'] +
                                                                     args.argv),
            'protocol': {'ticks': args.ticks, 'repeats': args.repeats,
                         'scenarios': list(SCENARIOS),
                         'reference': 'reference_solution: DAQP, all forces, tol 1e-9'},
            'default_solver': MpcSettings().solver, 'results': results}


HEADER = (f'{"load":5} {"form":4} {"N":>3} {"solver":12} {"median":>7} {"p99":>7} {"max":>7} '
          f'{"lin":>6} {"solve":>6} {"iter":>5} {"grf_max":>9} {"grf_p99":>9} {"fail":>4} '
          f'{"cpu_med":>7} {"cpu_p99":>7}')


def format_row(e: dict) -> str:
    def grf(v):
        return f'{v:9.2e}' if v is not None else f'{"-":>9}'
    return (f'{e["load"]:5} {e["formulation"]:4} {e["horizon"]:3d} {e["solver"]:12} '
            f'{e["median_ms"]:7.3f} {e["p99_ms"]:7.3f} {e["max_ms"]:7.3f} '
            f'{e["linearize_ms_median"]:6.3f} {e["solve_ms_median"]:6.3f} '
            f'{e["iterations_median"]:5.0f} {grf(e["max_grf_error_N"])} '
            f'{grf(e["p99_grf_error_N"])} {e["failures"]:4d} {e["cpu_median_ms"]:7.3f} '
            f'{e["cpu_p99_ms"]:7.3f}')


def print_report(report: dict) -> None:
    results = report['results']
    print('\nms per tick (median of repeats); lin = linearize + cost, solve = QP update + solve'
          '; grf = first-step GRF error vs the high-accuracy solve (N); cpu = CPU time of the'
          ' tick (ms)')
    print(HEADER)
    for e in results:
        print(format_row(e))
    horizons = sorted({e['horizon'] for e in results})
    if len(horizons) > 1:
        lo, hi = horizons[0], horizons[-1]
        print(f'\nmedian tick ratio horizon {lo} -> {hi}')
        for e in results:
            if e['horizon'] != lo:
                continue
            match = [f for f in results if f['horizon'] == hi and f['load'] == e['load']
                     and f['formulation'] == e['formulation'] and f['solver'] == e['solver']]
            if match:
                print(f'  {e["load"]:5} {e["formulation"]:4} {e["solver"]:12} '
                      f'{match[0]["median_ms"] / e["median_ms"]:5.2f}x '
                      f'(solve {match[0]["solve_ms_median"] / e["solve_ms_median"]:5.2f}x)')


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='srbmpc_bench', description=__doc__.split('\n')[0])
    parser.add_argument('--horizons', type=int, nargs='+', default=[7, 10, 16, 20])
    parser.add_argument('--formulations', nargs='+', choices=FORMULATIONS,
                        default=list(FORMULATIONS))
    parser.add_argument('--solvers', nargs='+', choices=SOLVERS, default=list(SOLVERS))
    parser.add_argument('--loads', nargs='+', choices=('idle', 'busy'),
                        default=['idle', 'busy'])
    parser.add_argument('--ticks', type=int, default=RECORDED_TICKS,
                        help=f'replayed ticks, half trot, half bound (<= {RECORDED_TICKS})')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--core', type=int, default=0, help='core the benchmark runs on')
    parser.add_argument('--json', help='write the figures to this file')
    parser.add_argument('--quick', action='store_true',
                        help='smoke run: 200 ticks, one repeat, horizon 7')
    args = parser.parse_args(argv)
    if args.quick:
        args.ticks, args.repeats, args.horizons = 200, 1, [7]
    if not 2 <= args.ticks <= RECORDED_TICKS:
        parser.error(f'--ticks must be in [2, {RECORDED_TICKS}]')
    args.argv = list(argv)
    return args


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    _ensure_single_threaded_blas(argv)
    args = parse_args(argv)
    cores = sorted(os.sched_getaffinity(0))
    if args.core not in cores:
        print(f'srbmpc_bench: core {args.core} not available ({cores})', file=sys.stderr)
        return 2
    others = [c for c in cores if c != args.core]
    args.busy_core = others[0] if others else None
    if args.busy_core is None and 'busy' in args.loads:
        print('srbmpc_bench: one core only, skipping the busy load', file=sys.stderr)
        args.loads = [x for x in args.loads if x != 'busy']
    os.sched_setaffinity(0, {args.core})
    report = run_benchmark(args)
    print_report(report)
    if args.json:
        folder = os.path.dirname(os.path.abspath(args.json))
        os.makedirs(folder, exist_ok=True)
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(report, stream, indent=1)
        print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

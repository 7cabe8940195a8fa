"""Benchmark: the hardware interface's cycle with 12 emulated drives on 4 virtual buses.

For each protocol (CiA 402, MIT) and rate (500 Hz, 1 kHz) it brings the shipped panther
config up on python-can virtual buses with in-process emulators, enables, feeds commands at
500 Hz from another thread (as the node's subscription would), runs the cycle thread on the
wall clock sleeping to absolute deadlines, and prints the achieved rate, the period p50/p99/
max, overruns and the share of drive replies missing in their cycle. A no-op cycle at the
same rate, measured in the same run, is the baseline of what this machine's scheduler allows.

    python -m srbmpc_ros.tools.bench_hardware [--duration 3] [--rates 500 1000]
        [--switch-interval 0.0005]   # sys.setswitchinterval (s) for this process
"""
import argparse
import sys
import threading
import time
import uuid

import numpy as np

from ..hardware.cycle import CycleRunner
from ..hardware.emulators import EmulatedRobot
from ..hardware.interface import HardwareInterface, InterfaceSettings
from ..hardware.joint_config import load_hardware_config
from ..hardware.motor_models import ExternalMotor
from ..hardware.safety import RobotState
from ..resources import config_path


def _row(label, stats, missed_share=None, cost_s=None, state=''):
    missed = '' if missed_share is None else f'{100 * missed_share:6.2f}'
    cost = '' if cost_s is None else f'{1e3 * cost_s[0]:.3f}/{1e3 * cost_s[1]:.3f}'
    return (f'{label:<22} {stats.rate_hz:9.1f} {1e3 * stats.period_p50_s:8.3f} '
            f'{1e3 * stats.period_p99_s:8.3f} {1e3 * stats.period_max_s:8.3f} '
            f'{stats.overruns:8d} {missed:>8} {cost:>12} {state}')


def baseline(rate_hz: float, duration_s: float):
    runner = CycleRunner(lambda t: None, rate_hz)
    runner.start()
    time.sleep(duration_s)
    runner.stop()
    return runner.stats()


def bench(protocol: str, rate_hz: float, duration_s: float):
    """Returns (LoopStats, missed reply share, (p50, p99) cycle cost s, final robot state,
    worst bus load)."""
    config = load_hardware_config(config_path('hardware', f'panther_{protocol}.yaml'))
    tag = uuid.uuid4().hex[:8]
    config = config.with_buses([f'bench-{tag}-{i}' for i in range(len(config.buses))])
    robot = EmulatedRobot(config, motor_factory=lambda joint: ExternalMotor())
    hw = HardwareInterface.open(config, 'virtual', InterfaceSettings(
        rate_hz=rate_hz, command_timeout_s=0.1)).start()
    costs = []

    def step(t_s):
        start = time.perf_counter()
        hw.cycle(t_s)
        costs.append(time.perf_counter() - start)

    runner = CycleRunner(step, rate_hz)
    stop = threading.Event()

    def feed():
        zeros = [0.0] * len(hw.names)
        while not stop.is_set():
            hw.submit_command(hw.names, [], [], zeros)
            hw.set_orientation(0.0, 0.0)              # a level IMU (needed while enabled)
            stop.wait(0.002)

    feeder = threading.Thread(target=feed, daemon=True)
    try:
        runner.start()
        time.sleep(0.2)
        deadline = time.monotonic() + 3.0
        hw.set_orientation(0.0, 0.0)                  # enabling needs an IMU orientation
        ok, message = hw.enable()
        while not ok and time.monotonic() < deadline:  # a stall can leave feedback stale
            time.sleep(0.05)
            hw.set_orientation(0.0, 0.0)
            ok, message = hw.enable()
        if not ok:
            raise SystemExit(f'{protocol} {rate_hz:g} Hz: enable refused: {message}')
        feeder.start()
        hw.wait_state([RobotState.ENABLED], 2.0)
        runner.recorder = type(runner.recorder)()           # measure the steady state only
        missed_before, cycles_before = hw.backend.missed_total.sum(), hw.cycles
        costs.clear()
        time.sleep(duration_s)
        stats = runner.stats()
        cycles = hw.cycles - cycles_before
        missed = (hw.backend.missed_total.sum() - missed_before) / max(1, cycles * hw.n)
        cost = (float(np.percentile(costs, 50)), float(np.percentile(costs, 99)))
        return stats, float(missed), cost, hw.state.value, max(hw.bus_loads.values())
    finally:
        stop.set()
        runner.stop()
        hw.close()
        robot.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=3.0, help='seconds per case')
    parser.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0])
    parser.add_argument('--protocols', nargs='+', default=['cia402', 'mit'])
    parser.add_argument('--switch-interval', type=float, default=None,
                        help="Python's GIL switch interval (s); default: leave it (5 ms)")
    args = parser.parse_args(argv)
    if args.switch_interval:
        sys.setswitchinterval(args.switch_interval)
    print(f'12 emulated drives, 4 virtual buses, {args.duration:g} s per case, wall clock, '
          f'GIL switch interval {1e3 * sys.getswitchinterval():g} ms')
    print(f'{"case":<22} {"rate_Hz":>9} {"p50_ms":>8} {"p99_ms":>8} {"max_ms":>8} '
          f'{"overrun":>8} {"missed%":>8} {"cost_ms p50/p99":>12} state')
    for rate in args.rates:
        print(_row(f'baseline no-op {rate:g} Hz', baseline(rate, args.duration)))
        for protocol in args.protocols:
            stats, missed, cost, state, load = bench(protocol, rate, args.duration)
            print(_row(f'{protocol} {rate:g} Hz', stats, missed, cost,
                       f'{state} (bus load {100 * load:.1f} %)'))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

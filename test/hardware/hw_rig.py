"""Helpers of the hardware tier's test bench.

The `rig(protocol, ...)` fixture (conftest.py) builds: the shipped panther config
(optionally edited), renamed onto unique virtual channels; an EmulatedRobot on them; a
HardwareInterface whose buses are FaultInjectingBus wrappers (kept in `rig.fault[channel]`,
the newest per channel); the drives brought up.

Time belongs to the test: one injected clock (`rig.clock`) is the interface's, the emulated
drives' (heartbeats, dead-man timeouts) and the fault buses' (delays). `rig.step(n)` runs n
control cycles: a cycle at clock time t, then a wait (wall clock, WAIT_S at most) for every
answering drive's reply, then t += one period. So no test depends on how fast this machine
is: a slow step only takes longer, it never misses a frame or a heartbeat. Joints the test
has silenced are listed in `rig.impaired` (their replies are not waited for). A level IMU
orientation is fed before every cycle unless `rig.imu` is set to None.
"""
import time
import uuid
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Set, Tuple

import yaml

from srbmpc_ros.hardware.emulators import EmulatedRobot
from srbmpc_ros.hardware.fault_bus import FaultInjectingBus
from srbmpc_ros.hardware.interface import HardwareInterface
from srbmpc_ros.resources import config_path

#: Wall-clock budget (s) for a drive's reply or a background thread's turn; only ever
#: reached when something is broken, so it can be generous for a loaded machine.
WAIT_S = 10.0


def shipped_config_dict(protocol: str) -> dict:
    with open(config_path('hardware', f'panther_{protocol}.yaml'), encoding='utf-8') as f:
        return yaml.safe_load(f)


def unique_channels(count: int) -> List[str]:
    tag = uuid.uuid4().hex[:8]
    return [f'test-{tag}-{i}' for i in range(count)]


def wait_until(predicate: Callable[[], bool], timeout_s: float = WAIT_S) -> bool:
    """Wall-clock wait for something a background thread does (never for a duration)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.002)
    return predicate()


class InjectedClock:
    """The test's time (s); starts at t0 and only moves when the test moves it."""

    def __init__(self, t0_s: float = 100.0):
        self.t = t0_s

    def __call__(self) -> float:
        return self.t


@dataclass
class Rig:
    config: object
    robot: EmulatedRobot
    hw: HardwareInterface
    clock: InjectedClock
    period_s: float
    fault: Dict[str, FaultInjectingBus] = field(default_factory=dict)
    impaired: Set[str] = field(default_factory=set)
    imu: Optional[Tuple[float, float]] = (0.0, 0.0)

    def drive(self, name: str):
        return self.robot.drives[name]

    def step(self, n: int = 1) -> None:
        """n control cycles on the injected clock (see the module docstring)."""
        for _ in range(n):
            for bus in self.fault.values():     # delayed frames now due reach the host first
                assert wait_until(lambda b=bus: b.held_due(self.clock.t) == 0), 'held frames'
            if self.imu is not None:
                self.hw.set_orientation(*self.imu)
            self.hw.cycle(self.clock.t)
            answering = [name for name in self.hw.names if name not in self.impaired]
            assert self.hw.wait_feedback(WAIT_S, answering), \
                f'no reply within {WAIT_S} s wall from {answering}'
            self.clock.t += self.period_s

    def run(self, seconds: float) -> None:
        """Cycles covering `seconds` of injected time."""
        self.step(max(1, round(seconds / self.period_s)))

    def until(self, predicate: Callable[[], bool], max_s: float = 5.0) -> bool:
        """Step until predicate() holds (checked before each cycle), at most max_s of
        injected time; returns whether it held."""
        for _ in range(int(round(max_s / self.period_s)) + 1):
            if predicate():
                return True
            self.step()
        return predicate()

    def command(self, effort, position=(), velocity=(), names=None, gains=None):
        """Submit a joint command (JointState fields) arriving now; gains=(kp, kd) per joint
        add the `<joint>/gains` entries."""
        names = list(names or self.hw.names)
        position, velocity, effort = list(position), list(velocity), list(effort)
        if gains is not None:
            kp, kd = gains
            names += [f'{n}/gains' for n in self.hw.names]
            position += list(kp)
            velocity += list(kd)
            effort += [0.0] * len(self.hw.names)
        return self.hw.submit_command(names, position, velocity, effort)

    def enable(self) -> None:
        """A few cycles for fresh feedback, then enable and cycle until ENABLED."""
        self.step(3)
        ok, message = self.hw.enable()
        assert ok, message
        assert self.until(lambda: self.hw.state is self.hw.state.ENABLED, 1.0), \
            self.hw.safety.reason

    def reset_ok(self) -> None:
        ok, why = self.hw.reset()
        assert ok, why
        assert self.until(lambda: self.hw.reset_result is not None, 1.0)
        assert self.hw.reset_result[0], self.hw.reset_result
        assert self.hw.state is self.hw.state.DISABLED

"""Helpers of the hardware tier's test bench.

The `rig(protocol, ...)` fixture (conftest.py) builds: the shipped panther config
(optionally edited), renamed onto unique virtual channels; an EmulatedRobot on them; a
HardwareInterface whose buses are FaultInjectingBus wrappers (kept in `rig.fault[channel]`,
the newest per channel); the drives brought up and a CycleRunner at `rate_hz` on the wall
clock.
"""
import time
import uuid
from dataclasses import dataclass, field
from typing import Callable, Dict, List

import yaml

from srbmpc_ros.hardware.cycle import CycleRunner
from srbmpc_ros.hardware.emulators import EmulatedRobot
from srbmpc_ros.hardware.fault_bus import FaultInjectingBus
from srbmpc_ros.hardware.interface import HardwareInterface
from srbmpc_ros.resources import config_path

#: Wall-clock budget (s) for conditions that take a few cycles; generous for a busy host.
WAIT_S = 3.0


def shipped_config_dict(protocol: str) -> dict:
    with open(config_path('hardware', f'panther_{protocol}.yaml'), encoding='utf-8') as f:
        return yaml.safe_load(f)


def unique_channels(count: int) -> List[str]:
    tag = uuid.uuid4().hex[:8]
    return [f'test-{tag}-{i}' for i in range(count)]


def wait_until(predicate: Callable[[], bool], timeout_s: float = WAIT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


@dataclass
class Rig:
    config: object
    robot: EmulatedRobot
    hw: HardwareInterface
    runner: CycleRunner
    fault: Dict[str, FaultInjectingBus] = field(default_factory=dict)

    def drive(self, name: str):
        return self.robot.drives[name]

    def command(self, effort, position=(), velocity=(), names=None):
        return self.hw.submit_command(list(names or self.hw.names), list(position),
                                      list(velocity), list(effort))

    def enable(self) -> None:
        assert wait_until(lambda: self.hw.cycles > 3)
        ok, message = self.hw.enable()
        assert ok, message
        assert self.hw.wait_state([self.hw.state.ENABLED], WAIT_S), self.hw.safety.reason

"""The `rig` fixture of the hardware tier (helpers in hw_rig.py, imported by name so that
other folders' conftest modules cannot shadow them)."""
from typing import Callable, Dict

import can
import pytest

from srbmpc_ros.hardware.emulators import EmulatedRobot
from srbmpc_ros.hardware.fault_bus import FaultInjectingBus
from srbmpc_ros.hardware.interface import HardwareInterface, InterfaceSettings
from srbmpc_ros.hardware.joint_config import hardware_config_from_dict
from srbmpc_ros.hardware.motor_models import ExternalMotor

from hw_rig import InjectedClock, Rig, shipped_config_dict, unique_channels


@pytest.fixture
def rig():
    made = []

    def make(protocol: str = 'cia402', edit: Callable[[dict], None] = None,
             rate_hz: float = 200.0, motor_factory=None, start: bool = True,
             **settings) -> Rig:
        """The shipped config (edit(data) may change it), on injected time (hw_rig.py)."""
        data = shipped_config_dict(protocol)
        if edit is not None:
            edit(data)
        config = hardware_config_from_dict(data, f'panther_{protocol} (test)')
        config = config.with_buses(unique_channels(len(config.buses)))
        clock = InjectedClock()
        robot = EmulatedRobot(config, motor_factory=motor_factory or (lambda j: ExternalMotor()),
                              clock=clock)
        wrappers: Dict[str, FaultInjectingBus] = {}

        def factory(channel: str) -> FaultInjectingBus:
            wrappers[channel] = FaultInjectingBus(can.Bus(interface='virtual', channel=channel),
                                                  clock=clock)
            return wrappers[channel]

        settings.setdefault('command_timeout_s', 1.0)   # one command lasts a test's steps
        settings.setdefault('damping_hold_s', 0.3)
        hw = HardwareInterface(config, factory, InterfaceSettings(rate_hz=rate_hz, **settings),
                               clock=clock)
        made.append((robot, hw))
        if start:
            hw.start()
        return Rig(config, robot, hw, clock, 1.0 / rate_hz, wrappers)

    yield make
    for robot, hw in made:
        hw.close()
        robot.close()

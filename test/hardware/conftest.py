"""The `rig` fixture of the hardware tier (helpers in hw_rig.py, imported by name so that
other folders' conftest modules cannot shadow them)."""
from typing import Callable, Dict

import can
import pytest

from srbmpc_ros.hardware.cycle import CycleRunner
from srbmpc_ros.hardware.emulators import EmulatedRobot
from srbmpc_ros.hardware.fault_bus import FaultInjectingBus
from srbmpc_ros.hardware.interface import HardwareInterface, InterfaceSettings
from srbmpc_ros.hardware.joint_config import hardware_config_from_dict
from srbmpc_ros.hardware.motor_models import ExternalMotor

from hw_rig import Rig, shipped_config_dict, unique_channels


@pytest.fixture
def rig():
    made = []

    def make(protocol: str = 'cia402', edit: Callable[[dict], None] = None,
             rate_hz: float = 200.0, motor_factory=None, start: bool = True,
             **settings) -> Rig:
        data = shipped_config_dict(protocol)
        # this host is shared and busy (stalls of 0.1 s seen): loss thresholds with margin
        data['feedback_loss_cycles'] = 20
        if protocol == 'cia402':
            data['heartbeat'].update(drive_consumer_timeout_s=0.5, host_timeout_s=0.6)
        if edit is not None:
            edit(data)
        config = hardware_config_from_dict(data, f'panther_{protocol} (test)')
        config = config.with_buses(unique_channels(len(config.buses)))
        robot = EmulatedRobot(config, motor_factory=motor_factory or (lambda j: ExternalMotor()))
        wrappers: Dict[str, FaultInjectingBus] = {}

        def factory(channel: str) -> FaultInjectingBus:
            wrappers[channel] = FaultInjectingBus(can.Bus(interface='virtual', channel=channel))
            return wrappers[channel]

        settings.setdefault('command_timeout_s', 1.0)   # one command lasts through stalls
        settings.setdefault('damping_hold_s', 0.3)
        settings.setdefault('enable_timeout_s', 2.0)
        hw = HardwareInterface(config, factory, InterfaceSettings(rate_hz=rate_hz, **settings))
        runner = CycleRunner(hw.cycle, rate_hz)
        made.append((robot, hw, runner))
        if start:
            hw.start()
            runner.start()
        return Rig(config, robot, hw, runner, wrappers)

    yield make
    for robot, hw, runner in made:
        runner.stop()
        hw.close()
        robot.close()

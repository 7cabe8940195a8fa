"""Per-joint YAML: the shipped configs load; invalid entries are refused naming the joint."""
import pytest

from srbmpc_ros.errors import ConfigError
from srbmpc_ros.hardware.joint_config import (JOINT_NAMES, hardware_config_from_dict,
                                              load_hardware_config)
from srbmpc_ros.resources import config_path

from hw_rig import shipped_config_dict

pytestmark = pytest.mark.hardware


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_shipped_config_has_the_stack_joint_names_on_four_buses(protocol):
    config = load_hardware_config(config_path('hardware', f'panther_{protocol}.yaml'))
    assert config.joint_names == JOINT_NAMES
    assert JOINT_NAMES[:3] == ('FL_hip_abad', 'FL_hip_pitch', 'FL_knee')
    assert [len(config.joints_on(b)) for b in config.buses] == [3, 3, 3, 3]
    assert config.protocol == protocol


@pytest.mark.parametrize('protocol, joint, change, message', [
    ('cia402', 'FR_knee', {'sign': 2}, 'joint FR_knee: sign must be 1 or -1'),
    ('cia402', 'HL_hip_abad', {'gear_ratio': 0}, 'joint HL_hip_abad: gear_ratio must be > 0'),
    ('cia402', 'FL_knee', {'position_limits_rad': [1, -1]}, 'joint FL_knee: position_limits'),
    ('cia402', 'HR_hip_pitch', {'bus': 'can9'}, 'joint HR_hip_pitch: bus'),
    ('cia402', 'FL_hip_pitch', {'id': 1}, 'FL_hip_abad and FL_hip_pitch share bus can0 id 1'),
    ('cia402', 'FR_hip_abad', {'rated_torque_nm': 0.0001}, 'joint FR_hip_abad: torque_limit'),
    ('cia402', 'HL_knee', {'colour': 'red'}, "joint HL_knee: unknown keys ['colour']"),
    ('mit', 'HR_knee', {'mit_ranges': {'p': [-1.0, 1.0]}}, 'joint HR_knee: position limit'),
    ('mit', 'FL_knee', {'damping_kd': float('nan')}, 'joint FL_knee: damping_kd must be finite'),
])
def test_invalid_joint_entries_name_the_joint(protocol, joint, change, message):
    data = shipped_config_dict(protocol)
    data['joints'][joint].update(change)
    with pytest.raises(ConfigError, match=message.replace('[', r'\[').replace(']', r'\]')):
        hardware_config_from_dict(data, 'test.yaml')


def test_missing_joint_and_bad_channel_count_are_refused():
    data = shipped_config_dict('mit')
    del data['joints']['HR_knee']
    with pytest.raises(ConfigError, match=r"missing \['HR_knee'\]"):
        hardware_config_from_dict(data)
    config = hardware_config_from_dict(shipped_config_dict('mit'))
    with pytest.raises(ConfigError, match='2 channels'):
        config.with_buses(['a', 'b'])


def test_hardware_layer_imports_without_rclpy():
    """srbmpc_ros.hardware stays pure: importable with rclpy blocked."""
    import subprocess
    import sys
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'import srbmpc_ros.hardware.interface, srbmpc_ros.hardware.emulators\n'
            'import srbmpc_ros.hardware.fault_bus, srbmpc_ros.hardware.bus_load\n'
            'assert not any(m.startswith("rclpy") and sys.modules[m] for m in sys.modules)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_shipped_drive_timeouts_stop_the_drives_within_20_ms(protocol):
    config = load_hardware_config(config_path('hardware', f'panther_{protocol}.yaml'))
    assert 0 < config.drive_timeout_s <= 0.02
    if protocol == 'cia402':
        assert config.abort_connection_option in (1, 2, 3)
        assert config.master_heartbeat_period_s <= config.drive_timeout_s / 2


@pytest.mark.parametrize('protocol, change, message', [
    ('cia402', {'heartbeat': {'drive_consumer_timeout_s': 0.05}},
     'drive_consumer_timeout_s 0.05 s is longer than 0.02 s'),
    ('cia402', {'heartbeat': {'master_period_s': 0.015}},
     'master_period_s 0.015 s must be at most half'),
    ('cia402', {'abort_connection_option': 0}, 'abort_connection_option 0 \\(no reaction\\)'),
    ('cia402', {'can_timeout_s': 0.01}, 'can_timeout_s is the MIT firmware timeout'),
    ('mit', {'can_timeout_s': 0.025}, 'can_timeout_s 0.025 s is longer than 0.02 s'),
    ('mit', {'can_timeout_s': 0.0}, 'can_timeout_s must be > 0'),
])
def test_drive_side_timeouts_longer_than_20_ms_are_refused(protocol, change, message):
    data = shipped_config_dict(protocol)
    for key, value in change.items():
        if isinstance(value, dict):
            data.setdefault(key, {}).update(value)
        else:
            data[key] = value
    with pytest.raises(ConfigError, match=message):
        hardware_config_from_dict(data, 'test.yaml')


@pytest.mark.parametrize('protocol, rate_hz', [('cia402', 80.0), ('mit', 60.0)])
def test_a_rate_that_cannot_keep_the_drives_alive_is_refused(protocol, rate_hz):
    """Two keep-alives (CiA 402 master heartbeat, MIT command) must fit in the drives'
    20 ms timeout: below 100 Hz they do not."""
    from srbmpc_ros.hardware.interface import HardwareInterface, InterfaceSettings
    config = load_hardware_config(config_path('hardware', f'panther_{protocol}.yaml'))
    with pytest.raises(ConfigError, match=rf'rate_hz {rate_hz:g} Hz keeps the drives alive'):
        HardwareInterface(config, lambda ch: pytest.fail('opened a bus'),
                          InterfaceSettings(rate_hz=rate_hz))

"""Settings of the hardware interface and the checks of a configuration against them
(pure: no buses opened)."""
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..errors import ConfigError
from .bus_load import DEFAULT_MAX_BUS_LOAD
from .joint_config import HardwareConfig


@dataclass(frozen=True)
class InterfaceSettings:
    """Rates in Hz, times in s, tilt in rad, bus load as a share of the bitrate."""

    rate_hz: float = 1000.0
    command_timeout_s: float = 0.1
    damping_hold_s: float = 2.0
    enable_timeout_s: float = 1.0
    max_bus_load: float = DEFAULT_MAX_BUS_LOAD
    max_tilt_rad: float = 0.8
    imu_timeout_s: float = 0.2
    estop_action: str = 'damp'
    reset_timeout_s: float = 0.5

    def __post_init__(self):
        if not 1.0 <= self.rate_hz <= 4000.0:
            raise ConfigError(f'rate_hz must be in [1, 4000] Hz, got {self.rate_hz}')
        if self.estop_action not in ('damp', 'disable'):
            raise ConfigError(f"estop_action must be 'damp' or 'disable', got "
                              f"{self.estop_action!r}")
        for name in ('command_timeout_s', 'damping_hold_s', 'enable_timeout_s', 'max_bus_load',
                     'max_tilt_rad', 'imu_timeout_s', 'reset_timeout_s'):
            if not getattr(self, name) > 0:
                raise ConfigError(f'{name} must be > 0, got {getattr(self, name)}')


def check_drive_timeout(config: HardwareConfig, rate_hz: float) -> None:
    """The cycle must keep the drives alive: at least two keep-alives (CiA 402 master
    heartbeat, sent at the first cycle after each heartbeat period; MIT a command per cycle)
    within the drives' own timeout. Raises ConfigError naming the rate and the timeout."""
    period_s = 1.0 / rate_hz
    keepalive_s = np.ceil(config.keepalive_period_s / period_s - 1e-6) * period_s if \
        config.keepalive_period_s > 0 else period_s
    if keepalive_s > config.drive_timeout_s / 2 + 1e-9:
        raise ConfigError(f'rate_hz {rate_hz:g} Hz keeps the drives alive every '
                          f'{keepalive_s * 1e3:.1f} ms, more than half their own timeout '
                          f'{config.drive_timeout_s * 1e3:g} ms ({config.source}): raise rate_hz')


def command_gains(config: HardwareConfig, robot_joints: Optional[dict] = None
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kp, kd, tau_max) of the command law, shape (n,), in the config's joint order.

    The robot description's `joints.<name>.command_kp / command_kd / torque_limit_nm` (the
    law's source for every backend, see core.joint_command) win where given; otherwise the
    hardware YAML's values. tau_max never exceeds the hardware's torque_limit_nm.
    """
    robot_joints = robot_joints or {}
    kp, kd, limit = [], [], []
    for joint in config.joints:
        entry = robot_joints.get(joint.name) or {}
        if not isinstance(entry, dict):
            raise ConfigError(f'robot description joints.{joint.name} must be a mapping')
        try:
            kp.append(float(entry.get('command_kp', joint.command_kp)))
            kd.append(float(entry.get('command_kd', joint.command_kd)))
            limit.append(min(float(entry.get('torque_limit_nm', joint.torque_limit_nm)),
                             joint.torque_limit_nm))
        except (TypeError, ValueError) as err:
            raise ConfigError(f'robot description joints.{joint.name}: {err}') from err
    gains = tuple(np.array(v) for v in (kp, kd, limit))
    if not all(np.all(np.isfinite(g)) and np.all(g >= 0) for g in gains):
        raise ConfigError(f'command gains must be finite and >= 0, got {gains}')
    return gains

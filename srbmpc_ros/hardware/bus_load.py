"""Worst-case CAN bus load of a drive layout (classical CAN, 11-bit ids, HARDWARE.md).

A data frame with DLC bytes costs 47 + 8 DLC bits plus at most floor((33 + 8 DLC) / 4) stuff
bits. Load = bits per second / bitrate, a share in [0, inf).
"""
from typing import Dict, List

from ..errors import ConfigError
from .joint_config import HardwareConfig

DEFAULT_MAX_BUS_LOAD = 0.8
#: MIT replies are 6 bytes (mbed firmware) or 7 (fw 2.0): budget the longer one.
MIT_REPLY_BUDGET_BYTES = 7


def frame_bits_worst_case(dlc: int) -> int:
    """Bits on the wire of one 11-bit-id data frame of `dlc` bytes, worst-case stuffing."""
    if not 0 <= dlc <= 8:
        raise ConfigError(f'CAN DLC must be 0..8, got {dlc}')
    return 47 + 8 * dlc + (33 + 8 * dlc) // 4


def cycle_frames(protocol: str, drives: int, feedback_layout: str = 'compact') -> List[int]:
    """DLCs of the frames one control cycle puts on one bus with `drives` drives."""
    if protocol == 'mit':
        return [8, MIT_REPLY_BUDGET_BYTES] * drives
    per_drive = [4, 8] if feedback_layout == 'compact' else [4, 4, 8]  # RPDO1, TPDO1(, TPDO2)
    return [0] + per_drive * drives                                      # SYNC first


def background_bits_per_s(config: HardwareConfig, drives: int) -> float:
    """Heartbeats (1-byte frames): the master's and, for CiA 402, each drive's."""
    if config.protocol == 'mit':
        return 0.0
    bits = frame_bits_worst_case(1)
    return bits / config.master_heartbeat_period_s + drives * bits / \
        config.drive_heartbeat_period_s


def bus_loads(config: HardwareConfig, rate_hz: float) -> Dict[str, float]:
    """Worst-case load share of each configured bus at the cycle rate `rate_hz` (Hz)."""
    loads = {}
    for bus in config.buses:
        drives = len(config.joints_on(bus))
        bits = sum(frame_bits_worst_case(d) for d in
                   cycle_frames(config.protocol, drives, config.feedback_layout))
        loads[bus] = (bits * rate_hz + background_bits_per_s(config, drives)) / config.bitrate
    return loads


def check_bus_load(config: HardwareConfig, rate_hz: float,
                   max_share: float = DEFAULT_MAX_BUS_LOAD) -> Dict[str, float]:
    """Return the loads; raise ConfigError giving the load if any bus exceeds `max_share`."""
    loads = bus_loads(config, rate_hz)
    over = {bus: load for bus, load in loads.items() if load > max_share}
    if over:
        text = ', '.join(f'{bus} {100 * load:.1f} %' for bus, load in over.items())
        raise ConfigError(
            f'bus load too high at {rate_hz:g} Hz ({config.protocol}, '
            f'{config.feedback_layout} layout, {config.bitrate} bit/s, worst-case bit '
            f'stuffing): {text} > allowed {100 * max_share:.0f} %; lower rate_hz, spread the '
            f'drives over more buses or use the compact PDO layout')
    return loads

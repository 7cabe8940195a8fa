"""MIT Mini Cheetah motor protocol (bgkatz/motorcontrol firmware 2.0), motor-side SI units.

Command (standard id = motor id, 8 bytes, big-endian bit fields):
    [p15:8][p7:0][v11:4][v3:0|kp11:8][kp7:0][kd11:4][kd3:0|t11:8][t7:0]
Reply (id = master id): [motor id, p15:8, p7:0, v11:4, v3:0|t11:8, t7:0] plus one byte on
firmware 2.0 (6 or 7 bytes, both accepted). p rad, v rad/s, kp N m/rad, kd N m s/rad, t N m.
The firmware does not clamp: pack_command clamps to the ranges first.
"""
from dataclasses import dataclass
from typing import Tuple

from ..errors import MessageError
from .joint_config import MitRanges

DEFAULT_RANGES = MitRanges()

ENTER_MOTOR_MODE = bytes([0xFF] * 7 + [0xFC])
EXIT_MOTOR_MODE = bytes([0xFF] * 7 + [0xFD])
SET_ZERO = bytes([0xFF] * 7 + [0xFE])      # writes flash: not used, keep offsets on the host
SPECIAL_FRAMES = {ENTER_MOTOR_MODE: 'enter', EXIT_MOTOR_MODE: 'exit', SET_ZERO: 'zero'}


def float_to_uint(x: float, low: float, high: float, bits: int) -> int:
    """The firmware's quantization: int((x - low) * (2^bits - 1) / (high - low)), x clamped."""
    x = min(max(x, low), high)
    return int((x - low) * ((1 << bits) - 1) / (high - low))


def uint_to_float(value: int, low: float, high: float, bits: int) -> float:
    """Inverse of float_to_uint (to within one quantum)."""
    return value * (high - low) / ((1 << bits) - 1) + low


@dataclass(frozen=True)
class MitCommand:
    """One motor command, motor side: p_des rad, v_des rad/s, kp, kd, t_ff N m."""

    p_des_rad: float = 0.0
    v_des_radps: float = 0.0
    kp: float = 0.0
    kd: float = 0.0
    t_ff_nm: float = 0.0


@dataclass(frozen=True)
class MitReply:
    """A motor's reply, motor side: position rad, velocity rad/s, torque N m."""

    motor_id: int
    position_rad: float
    velocity_radps: float
    torque_nm: float


def pack_command(command: MitCommand, ranges: MitRanges = DEFAULT_RANGES) -> bytes:
    """The 8 data bytes of a command, each field clamped to its range before packing."""
    p = float_to_uint(command.p_des_rad, *ranges.p, 16)
    v = float_to_uint(command.v_des_radps, *ranges.v, 12)
    kp = float_to_uint(command.kp, *ranges.kp, 12)
    kd = float_to_uint(command.kd, *ranges.kd, 12)
    t = float_to_uint(command.t_ff_nm, *ranges.t, 12)
    return bytes([p >> 8, p & 0xFF, v >> 4, ((v & 0xF) << 4) | (kp >> 8), kp & 0xFF,
                  kd >> 4, ((kd & 0xF) << 4) | (t >> 8), t & 0xFF])


def unpack_command(data: bytes, ranges: MitRanges = DEFAULT_RANGES) -> MitCommand:
    """Decode a command's 8 bytes (the motor's side). Raises MessageError on a bad length."""
    if len(data) != 8:
        raise MessageError(f'MIT command must be 8 bytes, got {len(data)}')
    p = (data[0] << 8) | data[1]
    v = (data[2] << 4) | (data[3] >> 4)
    kp = ((data[3] & 0xF) << 8) | data[4]
    kd = (data[5] << 4) | (data[6] >> 4)
    t = ((data[6] & 0xF) << 8) | data[7]
    return MitCommand(uint_to_float(p, *ranges.p, 16), uint_to_float(v, *ranges.v, 12),
                      uint_to_float(kp, *ranges.kp, 12), uint_to_float(kd, *ranges.kd, 12),
                      uint_to_float(t, *ranges.t, 12))


def pack_reply(motor_id: int, position_rad: float, velocity_radps: float, torque_nm: float,
               ranges: MitRanges = DEFAULT_RANGES, extra_byte: int = None) -> bytes:
    """A motor's reply: 6 bytes, or 7 with `extra_byte` (firmware 2.0: voltage/debug)."""
    p = float_to_uint(position_rad, *ranges.p, 16)
    v = float_to_uint(velocity_radps, *ranges.v, 12)
    t = float_to_uint(torque_nm, *ranges.t, 12)
    data = bytes([motor_id & 0xFF, p >> 8, p & 0xFF, v >> 4, ((v & 0xF) << 4) | (t >> 8),
                  t & 0xFF])
    return data if extra_byte is None else data + bytes([extra_byte & 0xFF])


def unpack_reply(data: bytes, ranges: MitRanges = DEFAULT_RANGES) -> MitReply:
    """Decode a 6- or 7-byte reply. Raises MessageError on any other length."""
    if len(data) not in (6, 7):
        raise MessageError(f'MIT reply must be 6 or 7 bytes, got {len(data)}')
    p = (data[1] << 8) | data[2]
    v = (data[3] << 4) | (data[4] >> 4)
    t = ((data[4] & 0xF) << 8) | data[5]
    return MitReply(data[0], uint_to_float(p, *ranges.p, 16), uint_to_float(v, *ranges.v, 12),
                    uint_to_float(t, *ranges.t, 12))


def reply_motor_id(data: bytes) -> int:
    """The motor id a reply carries in byte 0 (-1 for an empty frame)."""
    return data[0] if data else -1


def special_frame(data: bytes) -> str:
    """'enter', 'exit', 'zero' for the special frames, '' for an ordinary command."""
    return SPECIAL_FRAMES.get(bytes(data), '')


def motor_from_joint(joint_q_rad: float, sign: int, gear_ratio: float,
                     zero_offset_rad: float) -> float:
    """Motor position (rad) of a joint position: offset + sign N q."""
    return zero_offset_rad + sign * gear_ratio * joint_q_rad


def joint_from_motor(p_rad: float, v_radps: float, t_nm: float, sign: int,
                     gear_ratio: float, zero_offset_rad: float) -> Tuple[float, float, float]:
    """Joint q rad, qd rad/s, tau N m from motor p, v, t."""
    return (sign * (p_rad - zero_offset_rad) / gear_ratio, sign * v_radps / gear_ratio,
            sign * t_nm * gear_ratio)

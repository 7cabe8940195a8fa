"""CiA 402 / CiA 301 codec for a torque-controlled joint (HARDWARE.md "CiA 402").

Pure functions and a host-side, non-blocking state machine: one controlword per cycle,
computed from the last statusword (feedback lags one cycle). Cyclic frames are hand-packed
with struct: RPDO1 = controlword 0x6040 + target torque 0x6071 (4 B); TPDO1/TPDO2 per layout:
    compact:  TPDO1 = statusword 0x6041, position 0x6064 (counts), torque 0x6077 (per mille)
    velocity: TPDO1 = 0x6041 + 0x6077 (4 B), TPDO2 = 0x6064 + velocity 0x606C (counts/s)
Torques in frames are per mille of the motor rated torque 0x6076 (motor side).
"""
import enum
import math
import struct
from dataclasses import dataclass
from typing import List, Optional, Tuple

from ..errors import MessageError
from .joint_config import HardwareConfig, JointConfig

NMT, SYNC, EMCY_BASE, HEARTBEAT_BASE = 0x000, 0x080, 0x080, 0x700
TPDO_BASE = (0x180, 0x280, 0x380, 0x480)
RPDO_BASE = (0x200, 0x300, 0x400, 0x500)
NMT_START, NMT_STOP, NMT_PRE_OPERATIONAL, NMT_RESET_NODE, NMT_RESET_COMM = \
    0x01, 0x02, 0x80, 0x81, 0x82
#: Heartbeat payloads (NMT state of the producer).
HB_BOOTUP, HB_STOPPED, HB_OPERATIONAL, HB_PRE_OPERATIONAL = 0x00, 0x04, 0x05, 0x7F
CW_DISABLE_VOLTAGE, CW_QUICK_STOP, CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION = \
    0x00, 0x02, 0x06, 0x07, 0x0F
CW_FAULT_RESET = 0x80
MODE_CST = 10
DEVICE_TYPE_402 = 0x0192          # low 16 bits of 0x1000
PDO_DISABLED = 0x80000000         # bit 31 of a PDO COB-ID
EMCY_TEXT = {0x0000: 'error cleared', 0x2310: 'over-current', 0x3210: 'DC-link over-voltage',
             0x3220: 'DC-link under-voltage', 0x4210: 'over-temperature',
             0x8130: 'heartbeat / life guard error', 0x8140: 'recovered from bus-off',
             0x8250: 'RPDO timeout'}


class DriveState(enum.Enum):
    """The CiA 402 power state machine's states (decoded from the statusword)."""

    NOT_READY = 'not ready to switch on'
    SWITCH_ON_DISABLED = 'switch on disabled'
    READY_TO_SWITCH_ON = 'ready to switch on'
    SWITCHED_ON = 'switched on'
    OPERATION_ENABLED = 'operation enabled'
    QUICK_STOP_ACTIVE = 'quick stop active'
    FAULT_REACTION_ACTIVE = 'fault reaction active'
    FAULT = 'fault'
    UNKNOWN = 'unknown'


_STATUS_PATTERNS = ((0x4F, 0x00, DriveState.NOT_READY),
                    (0x4F, 0x40, DriveState.SWITCH_ON_DISABLED),
                    (0x6F, 0x21, DriveState.READY_TO_SWITCH_ON),
                    (0x6F, 0x23, DriveState.SWITCHED_ON),
                    (0x6F, 0x27, DriveState.OPERATION_ENABLED),
                    (0x6F, 0x07, DriveState.QUICK_STOP_ACTIVE),
                    (0x4F, 0x0F, DriveState.FAULT_REACTION_ACTIVE), (0x4F, 0x08, DriveState.FAULT))
STATUSWORD_OF = {DriveState.NOT_READY: 0x00, DriveState.SWITCH_ON_DISABLED: 0x40,
                 DriveState.READY_TO_SWITCH_ON: 0x21, DriveState.SWITCHED_ON: 0x23,
                 DriveState.OPERATION_ENABLED: 0x27, DriveState.QUICK_STOP_ACTIVE: 0x07,
                 DriveState.FAULT_REACTION_ACTIVE: 0x0F, DriveState.FAULT: 0x08}


def decode_statusword(statusword: int) -> DriveState:
    """The drive state a statusword reports (mask/value table of CiA 402)."""
    for mask, value, state in _STATUS_PATTERNS:
        if statusword & mask == value:
            return state
    return DriveState.UNKNOWN


class HostStateMachine:
    """Host side of one drive's power state machine; never blocks.

    Each cycle call `controlword(state)` with the state decoded from the latest statusword;
    it returns the one controlword that moves the drive one step towards the target
    (`enabled` True: operation enabled; False: switch on disabled). A fault reset is sent
    only after `request_fault_reset()`, as a rising edge of bit 7 (0x00, then 0x80).
    """

    def __init__(self):
        self.enabled = False
        self._reset_phase = 0      # 0 idle, 1 send 0x00, 2 send 0x80
        self.last_controlword = CW_DISABLE_VOLTAGE

    def request_fault_reset(self) -> None:
        self._reset_phase = 1

    @property
    def reset_pending(self) -> bool:
        return self._reset_phase != 0

    def controlword(self, state: DriveState) -> int:
        if state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
            word = CW_DISABLE_VOLTAGE
            if state is DriveState.FAULT and self._reset_phase == 1:
                self._reset_phase = 2
            elif state is DriveState.FAULT and self._reset_phase == 2:
                word, self._reset_phase = CW_FAULT_RESET, 0
        elif not self.enabled:
            word = CW_DISABLE_VOLTAGE
        elif state in (DriveState.SWITCH_ON_DISABLED, DriveState.NOT_READY, DriveState.UNKNOWN):
            word = CW_SHUTDOWN
        elif state is DriveState.READY_TO_SWITCH_ON:
            word = CW_SWITCH_ON
        elif state in (DriveState.SWITCHED_ON, DriveState.OPERATION_ENABLED):
            word = CW_ENABLE_OPERATION
        else:                                    # quick stop active: back through disabled
            word = CW_DISABLE_VOLTAGE
        if state not in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE,
                         DriveState.UNKNOWN):
            self._reset_phase = 0                # nothing to reset (unknown: wait and see)
        self.last_controlword = word
        return word


# --- frames ------------------------------------------------------------------------------

def nmt_frame(command: int, node_id: int = 0) -> Tuple[int, bytes]:
    """(arbitration id, data) of an NMT command; node 0 addresses every node."""
    return NMT, bytes([command, node_id])


def sync_frame() -> Tuple[int, bytes]:
    return SYNC, b''


def heartbeat_frame(node_id: int, nmt_state: int) -> Tuple[int, bytes]:
    return HEARTBEAT_BASE + node_id, bytes([nmt_state])


@dataclass(frozen=True)
class Emcy:
    """An emergency message: CiA 301 error code, error register, 5 vendor bytes."""

    code: int
    register: int
    vendor: bytes = bytes(5)

    @property
    def text(self) -> str:
        return f'EMCY 0x{self.code:04X} ({EMCY_TEXT.get(self.code, "vendor specific")})'


def encode_emcy(emcy: Emcy) -> bytes:
    return struct.pack('<HB5s', emcy.code, emcy.register, emcy.vendor)


def decode_emcy(data: bytes) -> Emcy:
    if len(data) != 8:
        raise MessageError(f'EMCY frame must be 8 bytes, got {len(data)}')
    code, register, vendor = struct.unpack('<HB5s', data)
    return Emcy(code, register, vendor)


_RPDO1 = struct.Struct('<Hh')
_TPDO1_COMPACT = struct.Struct('<Hih')
_TPDO1_VELOCITY = struct.Struct('<Hh')
_TPDO2_VELOCITY = struct.Struct('<ii')


def pack_rpdo1(controlword: int, target_torque_permille: int) -> bytes:
    return _RPDO1.pack(controlword, target_torque_permille)


def unpack_rpdo1(data: bytes) -> Tuple[int, int]:
    return _RPDO1.unpack(data)


@dataclass(frozen=True)
class Feedback:
    """Raw drive feedback: statusword, position counts, velocity counts/s (None if not
    mapped), torque per mille of rated torque."""

    statusword: int
    position_counts: int
    torque_permille: int
    velocity_counts_per_s: Optional[int] = None


def unpack_tpdo1(data: bytes, layout: str) -> Tuple[int, Optional[int], int]:
    """(statusword, position counts or None, torque per mille). Raises MessageError."""
    try:
        if layout == 'compact':
            return _TPDO1_COMPACT.unpack(data)
        statusword, torque = _TPDO1_VELOCITY.unpack(data)
        return statusword, None, torque
    except struct.error as err:
        raise MessageError(f'TPDO1 of {len(data)} bytes does not match the {layout} '
                           f'layout') from err


def unpack_tpdo2(data: bytes) -> Tuple[int, int]:
    """(position counts, velocity counts/s). Raises MessageError."""
    try:
        return _TPDO2_VELOCITY.unpack(data)
    except struct.error as err:
        raise MessageError(f'TPDO2 of {len(data)} bytes is not 8') from err


# --- units -------------------------------------------------------------------------------

def joint_position(joint: JointConfig, counts: int) -> float:
    """q (rad) = sign (counts - zero_offset) / counts_per_joint_rad."""
    return joint.sign * (counts - joint.zero_offset_counts) / joint.counts_per_joint_rad


def joint_velocity(joint: JointConfig, counts_per_s: float) -> float:
    """qd (rad/s) from an encoder rate (counts/s)."""
    return joint.sign * counts_per_s / joint.counts_per_joint_rad


def joint_torque(joint: JointConfig, permille: int) -> float:
    """tau_joint (N m) = sign N tau_motor, tau_motor = permille / 1000 rated."""
    return joint.sign * joint.gear_ratio * permille * joint.rated_torque_nm / 1000.0


def max_torque_permille(joint: JointConfig) -> int:
    """0x6072: the joint torque limit expressed at the motor, per mille of rated torque."""
    return int(math.ceil(1000.0 * joint.torque_limit_nm / joint.gear_ratio /
                         joint.rated_torque_nm))


def target_torque_permille(joint: JointConfig, tau_joint_nm: float) -> int:
    """0x6071 = clamp(round(1000 tau_motor / rated), +-0x6072), tau_motor = s tau / N."""
    limit = max_torque_permille(joint)
    value = round(1000.0 * joint.sign * tau_joint_nm / joint.gear_ratio / joint.rated_torque_nm)
    return int(min(max(value, -limit), limit))


# --- bring-up ----------------------------------------------------------------------------

@dataclass(frozen=True)
class SdoWrite:
    """One object download of the bring-up plan."""

    index: int
    sub: int
    value: int
    size: int
    signed: bool = False
    why: str = ''


def _mapping(index: int, sub: int, bits: int) -> int:
    return (index << 16) | (sub << 8) | bits


def pdo_mapping_plan(node_id: int, layout: str) -> List[SdoWrite]:
    """Disable all 8 PDOs, map RPDO1 and TPDO1(/TPDO2) per layout, sync type 1, re-enable."""
    rpdo = {0: [(0x6040, 16), (0x6071, 16)]}
    tpdo = {0: [(0x6041, 16), (0x6064, 32), (0x6077, 16)]} if layout == 'compact' else \
        {0: [(0x6041, 16), (0x6077, 16)], 1: [(0x6064, 32), (0x606C, 32)]}
    plan: List[SdoWrite] = []
    for number in range(4):        # everything off first (Elmo maps its interpreter on PDO2)
        plan.append(SdoWrite(0x1400 + number, 1, PDO_DISABLED | (RPDO_BASE[number] + node_id),
                             4, why=f'disable RPDO{number + 1}'))
        plan.append(SdoWrite(0x1800 + number, 1, PDO_DISABLED | (TPDO_BASE[number] + node_id),
                             4, why=f'disable TPDO{number + 1}'))
    for comm, mapping, bases, table, kind in ((0x1400, 0x1600, RPDO_BASE, rpdo, 'RPDO'),
                                              (0x1800, 0x1A00, TPDO_BASE, tpdo, 'TPDO')):
        for number, entries in table.items():
            plan.append(SdoWrite(mapping + number, 0, 0, 1, why=f'clear {kind}{number + 1} map'))
            for sub, (index, bits) in enumerate(entries, start=1):
                plan.append(SdoWrite(mapping + number, sub, _mapping(index, 0, bits), 4,
                                     why=f'map 0x{index:04X} into {kind}{number + 1}'))
            plan.append(SdoWrite(mapping + number, 0, len(entries), 1,
                                 why=f'{kind}{number + 1} has {len(entries)} entries'))
            plan.append(SdoWrite(comm + number, 2, 1, 1, why=f'{kind}{number + 1} on every SYNC'))
            plan.append(SdoWrite(comm + number, 1, bases[number] + node_id, 4,
                                 why=f'enable {kind}{number + 1}'))
    return plan


#: Drive-side position limits 0x607D lie this far (rad, joint side) outside the host's soft
#: limits, so the host's limit check (damping, FAULT) acts first and the drive's is a backstop.
DRIVE_LIMIT_MARGIN_RAD = 0.05


def drive_position_limits_counts(joint: JointConfig) -> Tuple[int, int]:
    """0x607D:1/2 (min, max position, counts) of the joint limits plus the margin."""
    ends = [joint.zero_offset_counts + joint.sign * q * joint.counts_per_joint_rad
            for q in (joint.position_min_rad - DRIVE_LIMIT_MARGIN_RAD,
                      joint.position_max_rad + DRIVE_LIMIT_MARGIN_RAD)]
    return int(math.floor(min(ends))), int(math.ceil(max(ends)))


def bring_up_plan(config: HardwareConfig, joint: JointConfig, period_s: float) -> List[SdoWrite]:
    """Everything downloaded in pre-operational at every boot, in order (after the checks
    of 0x1000 / 0x6076 done by the caller): PDO mapping, CST mode, torque limit, position
    limits [verify on Elmo], interpolation period (= SYNC period), heartbeat producer and
    master-heartbeat consumer with its abort-connection reaction 0x6007."""
    period_100us = max(1, round(period_s * 1e4))
    low_counts, high_counts = drive_position_limits_counts(joint)
    plan = pdo_mapping_plan(joint.node_id, config.feedback_layout)
    plan += [
        SdoWrite(0x607D, 1, low_counts, 4, signed=True, why='software position limit min'),
        SdoWrite(0x607D, 2, high_counts, 4, signed=True, why='software position limit max'),
        SdoWrite(0x6060, 0, MODE_CST, 1, signed=True, why='cyclic synchronous torque'),
        SdoWrite(0x6072, 0, min(max_torque_permille(joint), 0xFFFF), 2,
                 why='max torque (per mille)'),
        SdoWrite(0x6071, 0, 0, 2, signed=True, why='zero target torque'),
        SdoWrite(0x60C2, 1, period_100us, 1, why='interpolation period (x 1e-4 s)'),
        SdoWrite(0x60C2, 2, -4, 1, signed=True, why='interpolation period exponent'),
        SdoWrite(0x1017, 0, max(1, round(config.drive_heartbeat_period_s * 1000)), 2,
                 why='heartbeat producer (ms)'),
        SdoWrite(0x1016, 1, (config.master_id << 16) |
                 max(1, round(config.drive_consumer_timeout_s * 1000)), 4,
                 why='consume the master heartbeat (id << 16 | ms)'),
        SdoWrite(0x6007, 0, config.abort_connection_option, 2, signed=True,
                 why='reaction to heartbeat loss'),
    ]
    return plan

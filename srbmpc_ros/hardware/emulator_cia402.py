"""A CiA 402 drive emulator (CANopen: NMT, SDO, SYNC-driven PDOs, EMCY, heartbeat producer
and master-heartbeat consumer with its 0x6007 reaction), a pure frame handler.

`handle(arbitration_id, data, t_s)` and `tick(t_s)` return the frames to send; t_s is the
emulator's clock (emulators.EmulatedBus passes it: the wall clock, or a simulator's time in
lock-step). Motor state is motor side (rad, rad/s, N m) in a motor model from motor_models.
At each SYNC the motor model advances by the time since the previous SYNC on that clock (as a
motor moves in real time between two samples; at most MAX_SYNC_GAP_PERIODS interpolation
periods, the first SYNC one period), so a host that differentiates positions over its SYNC
times reads the model's speed also when its cycle jitters.
"""
import math
import struct
from typing import Dict, List, Optional, Tuple

from . import cia402 as c
from . import sdo
from .motor_models import SimpleMotor

Frame = Tuple[int, bytes]
#: the longest step (interpolation periods) a motor model takes between two SYNCs
MAX_SYNC_GAP_PERIODS = 10
#: states in which the power stage gives no torque (the safe states of a lost host)
SAFE_STATES = (c.DriveState.FAULT, c.DriveState.SWITCH_ON_DISABLED,
               c.DriveState.READY_TO_SWITCH_ON, c.DriveState.SWITCHED_ON)

# (index, sub): (default, size, signed). Objects 0x1000-0x1FFF are communication objects.
_OD_SPEC: Dict[Tuple[int, int], Tuple[int, int, bool]] = {
    (0x1000, 0): (0x00020192, 4, False), (0x1017, 0): (0, 2, False),
    (0x1016, 0): (1, 1, False), (0x1016, 1): (0, 4, False),
    (0x1018, 0): (4, 1, False), (0x1018, 1): (0x0000009A, 4, False),
    (0x1018, 2): (0x00030924, 4, False), (0x6007, 0): (1, 2, True),
    (0x6040, 0): (0, 2, False), (0x6041, 0): (0x40, 2, False), (0x6060, 0): (0, 1, True),
    (0x6061, 0): (0, 1, True), (0x6064, 0): (0, 4, True), (0x606C, 0): (0, 4, True),
    (0x6071, 0): (0, 2, True), (0x6072, 0): (50000, 2, False), (0x6076, 0): (0, 4, False),
    (0x6077, 0): (0, 2, True), (0x60C2, 1): (10, 1, False), (0x60C2, 2): (-4, 1, True),
    (0x607D, 0): (2, 1, False), (0x607D, 1): (-2**31, 4, True), (0x607D, 2): (2**31 - 1, 4, True),
    (0x2012, 0): (0, 4, False),   # stands for Elmo's binary interpreter, mapped on PDO2
}
for _n in range(4):
    _OD_SPEC[(0x1400 + _n, 1)] = ((0 if _n < 2 else c.PDO_DISABLED) | c.RPDO_BASE[_n], 4, False)
    _OD_SPEC[(0x1400 + _n, 2)] = (255, 1, False)
    _OD_SPEC[(0x1800 + _n, 1)] = ((0 if _n < 2 else c.PDO_DISABLED) | c.TPDO_BASE[_n], 4, False)
    _OD_SPEC[(0x1800 + _n, 2)] = (1, 1, False)
    for _m in (0x1600, 0x1A00):
        _OD_SPEC[(_m + _n, 0)] = (0, 1, False)
        for _s in range(1, 9):
            _OD_SPEC[(_m + _n, _s)] = (0, 4, False)
_DEFAULT_MAPS = {(0x1600, 0): [0x60400010], (0x1601, 0): [0x20120020],
                 (0x1A00, 0): [0x60410010], (0x1A01, 0): [0x20120020]}
_READ_ONLY = {(0x1000, 0), (0x1018, 1), (0x1018, 2), (0x6041, 0), (0x6061, 0), (0x6064, 0),
              (0x606C, 0), (0x6077, 0)}
_NMT_HEARTBEAT = {'pre-operational': c.HB_PRE_OPERATIONAL, 'operational': c.HB_OPERATIONAL,
                  'stopped': c.HB_STOPPED}


class Cia402DriveEmulator:
    """A CiA 402 drive (Elmo-like defaults: 0x6076 = 0, binary interpreter on PDO2).

    counts_per_motor_rad: encoder counts per motor radian; encoder_offset_counts: raw count at
    motor position 0. Fault injection: `inject_fault(code)` (EMCY, FAULT until
    `clear_fault_cause()` and a fault reset), `silent = True` (stops answering).

    Dead man: once the master's heartbeat was seen, no heartbeat for the 0x1016 consumer
    time triggers the 0x6007 reaction (1 fault + EMCY 0x8130; 2, 3 power stage off) at the
    first `tick` after it, judged on the emulator's clock; `heartbeat_lost_at_s` records
    when. Without a SYNC the last torque would otherwise stay latched: every transition to
    a state without torque also zeroes the motor's torque.
    """

    def __init__(self, node_id: int, motor=None, counts_per_motor_rad: float = 16384 / math.tau,
                 encoder_offset_counts: int = 0, rated_torque_mnm: int = 0):
        self.node_id = node_id
        self.motor = motor if motor is not None else SimpleMotor()
        self.counts_per_motor_rad = counts_per_motor_rad
        self.encoder_offset_counts = encoder_offset_counts
        self._rated_default = rated_torque_mnm
        self.silent = False
        self.fault_cause: Optional[int] = None
        self.nmt = 'pre-operational'
        self.fsa = c.DriveState.SWITCH_ON_DISABLED
        self.sync_count = 0
        self._last_sync_s: Optional[float] = None     # emulator clock
        self._od: Dict[Tuple[int, int], int] = {}
        self._layout_cache = None
        self._pending_rpdo: Dict[int, bytes] = {}
        self._last_cw = 0
        self._last_master_hb: Optional[float] = None
        self._hb_lost = False
        self.heartbeat_lost_at_s: Optional[float] = None
        self._last_hb_sent = -1e9
        self._outbox: List[Frame] = []
        self._reset_od(communication_only=False)
        self._outbox.append(c.heartbeat_frame(node_id, c.HB_BOOTUP))

    # --- object dictionary -----------------------------------------------------------------
    def _reset_od(self, communication_only: bool) -> None:
        self._layout_cache = None
        self._last_sync_s = None
        for key, (default, _size, _signed) in _OD_SPEC.items():
            if not communication_only or 0x1000 <= key[0] < 0x2000:
                self._od[key] = default
        for (index, _sub), entries in _DEFAULT_MAPS.items():
            self._od[(index, 0)] = len(entries)
            for sub, entry in enumerate(entries, start=1):
                self._od[(index, sub)] = entry
        if not communication_only:
            self._od[(0x6076, 0)] = self._rated_default

    def od(self, index: int, sub: int = 0) -> int:
        """Read an object (for tests and diagnostics)."""
        return self._od[(index, sub)]

    @property
    def commanded_torque_nm(self) -> float:
        return self.motor.commanded_torque_nm

    @property
    def last_master_heartbeat_s(self) -> Optional[float]:
        """When the master's heartbeat was last received (emulator clock, s), or None."""
        return self._last_master_hb

    @property
    def consumer_timeout_s(self) -> float:
        """The master-heartbeat consumer time 0x1016:1 (s; 0: not consumed)."""
        return (self._od[(0x1016, 1)] & 0xFFFF) / 1000.0

    @property
    def safe(self) -> bool:
        """No torque: the power stage is off (fault or not enabled) and the torque is 0."""
        return self.fsa in SAFE_STATES and self.motor.commanded_torque_nm == 0.0

    # --- fault injection -------------------------------------------------------------------
    def inject_fault(self, code: int = 0x2310) -> None:
        """Enter FAULT and send EMCY `code` (error register bit 0: generic error)."""
        self.fault_cause = code
        self._enter_fault(code)

    def clear_fault_cause(self) -> None:
        self.fault_cause = None

    def _enter_fault(self, code: int) -> None:
        self.fsa = c.DriveState.FAULT
        self._od[(0x6041, 0)] = c.STATUSWORD_OF[self.fsa] | 0x0200
        self._outbox.append((c.EMCY_BASE + self.node_id, c.encode_emcy(c.Emcy(code, 0x01))))
        self._power_off()

    def _power_off(self) -> None:
        """The power stage stops: no torque until the drive is enabled again."""
        self._od[(0x6077, 0)] = 0
        self.motor.step(0.0, 0.0)

    # --- frames ----------------------------------------------------------------------------
    def handle(self, arbitration_id: int, data: bytes, t_s: float) -> List[Frame]:
        if self.silent:
            return []
        nid = self.node_id
        if arbitration_id == c.NMT and len(data) == 2 and data[1] in (0, nid):
            self._nmt(data[0])
        elif arbitration_id == sdo.SDO_REQUEST_BASE + nid and self.nmt != 'stopped':
            self._outbox.append((sdo.SDO_RESPONSE_BASE + nid, self._sdo(data)))
        elif arbitration_id == c.SYNC and self.nmt == 'operational':
            self._sync(t_s)
        elif arbitration_id == c.HEARTBEAT_BASE + (self._od[(0x1016, 1)] >> 16 & 0x7F):
            self._last_master_hb, self._hb_lost = t_s, False
        elif self.nmt == 'operational':
            for number, (cob, _layout, _keys) in enumerate(self._layouts()['rpdo']):
                if arbitration_id == cob:
                    self._pending_rpdo[number] = data
        return self._flush()

    def tick(self, t_s: float) -> List[Frame]:
        """Timers: heartbeat producer (0x1017) and master-heartbeat consumer (0x1016)."""
        if self.silent:
            return []
        period_ms = self._od[(0x1017, 0)]
        if period_ms and t_s - self._last_hb_sent >= period_ms / 1000.0:
            self._last_hb_sent = t_s
            self._outbox.append(c.heartbeat_frame(self.node_id, _NMT_HEARTBEAT[self.nmt]))
        timeout_s = self.consumer_timeout_s
        if timeout_s and self._last_master_hb is not None and not self._hb_lost and \
                t_s - self._last_master_hb > timeout_s:
            self._hb_lost, self.heartbeat_lost_at_s = True, t_s
            option = self._od[(0x6007, 0)]
            if option == 1:
                self._enter_fault(0x8130)
            elif option in (2, 3) and self.fsa is not c.DriveState.FAULT:
                self.fsa = c.DriveState.SWITCH_ON_DISABLED
                self._power_off()
        return self._flush()

    def _flush(self) -> List[Frame]:
        out, self._outbox = self._outbox, []
        return out

    def _nmt(self, command: int) -> None:
        if command == c.NMT_START and self.nmt in ('pre-operational', 'stopped'):
            self.nmt = 'operational'
        elif command == c.NMT_STOP:
            self.nmt = 'stopped'
        elif command == c.NMT_PRE_OPERATIONAL:
            self.nmt = 'pre-operational'
        elif command in (c.NMT_RESET_NODE, c.NMT_RESET_COMM):
            self._reset_od(communication_only=command == c.NMT_RESET_COMM)
            if command == c.NMT_RESET_NODE and self.fsa is not c.DriveState.FAULT:
                self.fsa = c.DriveState.SWITCH_ON_DISABLED
            self.nmt, self._last_master_hb, self._pending_rpdo = 'pre-operational', None, {}
            self._outbox.append(c.heartbeat_frame(self.node_id, c.HB_BOOTUP))

    def _sdo(self, data: bytes) -> bytes:
        kind, index, sub, raw = sdo.parse_request(data)
        key = (index, sub)
        if key not in _OD_SPEC:
            code = 0x06090011 if any(k[0] == index for k in _OD_SPEC) else 0x06020000
            return sdo.abort_response(index, sub, code)
        _default, size, signed = _OD_SPEC[key]
        if kind == 'upload':
            return sdo.upload_response(index, sub, sdo.encode_value(self._od[key], size, signed))
        if kind != 'download':
            return sdo.abort_response(index, sub, 0x05040001)
        if key in _READ_ONLY:
            return sdo.abort_response(index, sub, 0x06010002)
        value = sdo.decode_value(raw.ljust(size, b'\0'), size, signed)
        if key == (0x6060, 0):
            self._od[(0x6061, 0)] = value if value in (c.MODE_CST, 8, 9) else self._od[(0x6061, 0)]
        self._od[key] = value
        if 0x1400 <= index < 0x1C00:
            self._layout_cache = None
        return sdo.download_response(index, sub)

    def _layouts(self):
        """Compiled PDO layouts [(cob-id, struct, object keys)] for enabled RPDOs and sync
        TPDOs, rebuilt only after a communication-object write or an NMT reset."""
        if self._layout_cache is None:
            layouts = {}
            for kind, comm, mapping in (('rpdo', 0x1400, 0x1600), ('tpdo', 0x1800, 0x1A00)):
                layouts[kind] = []
                for number in range(4):
                    cob = self._od[(comm + number, 1)]
                    if cob & c.PDO_DISABLED or (kind == 'tpdo' and
                                                not 1 <= self._od[(comm + number, 2)] <= 240):
                        continue
                    keys = [(index, sub) for index, sub, _bits in self._mapped(mapping + number)]
                    fmt = '<' + ''.join(sdo.STRUCT_FORMATS[(bits // 8, _OD_SPEC[(i, s)][2])][1]
                                        for i, s, bits in self._mapped(mapping + number))
                    layouts[kind].append((cob & 0x7FF, struct.Struct(fmt), keys))
            self._layout_cache = layouts
        return self._layout_cache

    def _mapped(self, mapping_index: int) -> List[Tuple[int, int, int]]:
        entries = []
        for sub in range(1, self._od[(mapping_index, 0)] + 1):
            entry = self._od[(mapping_index, sub)]
            entries.append((entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF))
        return entries

    def _sync(self, t_s: float) -> None:
        self.sync_count += 1
        layouts = self._layouts()
        for number, data in sorted(self._pending_rpdo.items()):
            _cob, layout, keys = layouts['rpdo'][number]
            if len(data) >= layout.size:
                self._od.update(zip(keys, layout.unpack_from(data), strict=True))
        self._pending_rpdo = {}
        self._apply_controlword(self._od[(0x6040, 0)])
        period_s = self._od[(0x60C2, 1)] * 10.0 ** self._od[(0x60C2, 2)]
        permille = 0
        if self.fsa is c.DriveState.OPERATION_ENABLED and self._od[(0x6061, 0)] == c.MODE_CST:
            limit = self._od[(0x6072, 0)]
            permille = max(-limit, min(limit, self._od[(0x6071, 0)]))
        last, self._last_sync_s = self._last_sync_s, t_s
        dt_s = period_s if last is None else \
            min(max(t_s - last, 0.0), MAX_SYNC_GAP_PERIODS * period_s)
        self.motor.step(permille * self._od[(0x6076, 0)] / 1e6, dt_s)
        self._od[(0x6077, 0)] = permille
        self._od[(0x6064, 0)] = int(round(self.encoder_offset_counts +
                                          self.motor.position_rad * self.counts_per_motor_rad))
        self._od[(0x606C, 0)] = int(round(self.motor.velocity_radps * self.counts_per_motor_rad))
        self._od[(0x6041, 0)] = c.STATUSWORD_OF[self.fsa] | 0x0200   # bit 9: remote
        od = self._od
        for cob, layout, keys in layouts['tpdo']:
            self._outbox.append((cob, layout.pack(*[od[key] for key in keys])))

    def _apply_controlword(self, cw: int) -> None:
        s, S = self.fsa, c.DriveState
        rising_reset = cw & 0x80 and not self._last_cw & 0x80
        self._last_cw = cw
        if s is S.FAULT:
            if rising_reset and self.fault_cause is None:
                self.fsa = S.SWITCH_ON_DISABLED
                self._outbox.append((c.EMCY_BASE + self.node_id, c.encode_emcy(c.Emcy(0, 0))))
        elif s is S.FAULT_REACTION_ACTIVE:
            self.fsa = S.FAULT
        elif cw & 0x82 == 0x00:                               # disable voltage
            self.fsa = S.SWITCH_ON_DISABLED
        elif cw & 0x86 == 0x02:                               # quick stop
            self.fsa = S.QUICK_STOP_ACTIVE if s is S.OPERATION_ENABLED else S.SWITCH_ON_DISABLED
        elif cw & 0x87 == 0x06:                               # shutdown
            if s in (S.SWITCH_ON_DISABLED, S.SWITCHED_ON, S.OPERATION_ENABLED):
                self.fsa = S.READY_TO_SWITCH_ON
        elif cw & 0x8F == 0x07:                               # switch on / disable operation
            if s in (S.READY_TO_SWITCH_ON, S.OPERATION_ENABLED):
                self.fsa = S.SWITCHED_ON
        elif cw & 0x8F == 0x0F and s is S.SWITCHED_ON:        # enable operation
            self.fsa = S.OPERATION_ENABLED

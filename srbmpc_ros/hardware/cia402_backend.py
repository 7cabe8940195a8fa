"""CiA 402 master: bring-up over SDO, then SYNC-driven cyclic exchange with hand-packed PDOs.

Per cycle and bus: RPDO1 (controlword + target torque) of each drive, the master heartbeat
(0x700 + master_id, every master_heartbeat_period_s, before the SYNC so that a drive sees it
before it answers), then SYNC; the drives answer with TPDO1(/TPDO2) read in the next cycle
(one cycle of lag), sampled at the SYNC. Each drive's heartbeat is consumed. With the
compact layout the joint velocity is differentiated on the host from successive positions
over the time between the SYNCs they answer (the host's cycle times: a late or skipped cycle
spans what the joint really moved over, not a nominal period). Which SYNC an answer answers is
told by its bus timestamp (DriveBackend._answered), not by the cycle that happens to read it:
an answer the receive thread filed late is still labelled with its own SYNC.
"""
import time
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..errors import HardwareError, HardwareTimeout
from . import cia402 as c
from .bus import BusWorker
from .drive_backend import DriveBackend, Feedback, JointTargets
from .safety import JointMode
from .sdo import SDO_RESPONSE_BASE, SdoClient


def classifier(node_ids: Sequence[int]):
    """BusWorker classifier: TPDO1/2 -> latest by id; EMCY, heartbeat, SDO -> events."""
    latest = {base + nid for nid in node_ids for base in c.TPDO_BASE[:2]}
    events = {base + nid for nid in node_ids
              for base in (c.EMCY_BASE, c.HEARTBEAT_BASE, SDO_RESPONSE_BASE)}

    def classify(msg):
        if msg.arbitration_id in latest:
            return msg.arbitration_id, False
        if msg.arbitration_id in events:
            return msg.arbitration_id, True
        return None, False
    return classify


class Cia402Backend(DriveBackend):
    """12 (or any number of) CiA 402 drives on the configured buses, CST mode."""

    pd_on_drive = False

    def __init__(self, config, open_worker, period_s: float, sdo_timeout_s: float = 0.5):
        super().__init__(config, open_worker, period_s)
        self._sdo_timeout_s = sdo_timeout_s
        self.machines = [c.HostStateMachine() for _ in range(self.n)]
        self.statusword = np.zeros(self.n, dtype=int)
        self.drive_state = [c.DriveState.UNKNOWN] * self.n
        self.counts = np.zeros(self.n, dtype=np.int64)
        self._prev_counts: List[Optional[int]] = [None] * self.n
        #: the SYNC time (host clock, s) each joint's last decoded position answered
        self._prev_sample_s: List[Optional[float]] = [None] * self.n
        self.last_emcy: List[str] = [''] * self.n
        self._emcy_fault: List[Optional[str]] = [None] * self.n
        self._rebooted: List[Optional[str]] = [None] * self.n
        self.last_heartbeat_s = np.full(self.n, np.nan)
        self.vendor_id = [0] * self.n
        self._last_master_hb_s = -1e9

    # --- bring-up --------------------------------------------------------------------------
    def bring_up_bus(self, channel: str) -> None:
        """NMT reset comm, boot-up of every id, identity/rated-torque checks, mapping and
        limits in pre-operational, CST confirmed, NMT start. Raises HardwareError/Timeout."""
        worker, joints = self.workers[channel], self.config.joints_on(channel)
        for joint in joints:
            worker.clear_waiting(c.HEARTBEAT_BASE + joint.node_id)
        worker.send_or_raise(*c.nmt_frame(c.NMT_RESET_COMM, 0))
        deadline = time.monotonic() + self.config.boot_timeout_s
        missing = [j for j in joints if not self._wait_bootup(worker, j.node_id, deadline)]
        if missing:
            raise HardwareTimeout(
                f'no boot-up on {channel} within {self.config.boot_timeout_s:g} s from '
                + ', '.join(f'{j.name} (id {j.node_id})' for j in missing))
        for joint in joints:
            self._configure(worker, joint)
        for joint in joints:
            worker.send_or_raise(*c.nmt_frame(c.NMT_START, joint.node_id))
            j = self.index[joint.name]
            self.machines[j] = c.HostStateMachine()
            self.drive_state[j] = c.DriveState.UNKNOWN    # until its first TPDO says
            self._prev_counts[j] = self._prev_sample_s[j] = None
            self.last_heartbeat_s[j] = np.nan     # set to the first read's time
            self._rebooted[j] = None
        worker.take_events()                      # boot-up frames and SDO answers
        worker.take_latest()

    @staticmethod
    def _wait_bootup(worker: BusWorker, node_id: int, deadline: float) -> bool:
        while True:
            remaining = max(0.0, deadline - time.monotonic())
            data = worker.wait_for(c.HEARTBEAT_BASE + node_id, remaining)
            if data is None:
                return False
            if data == bytes([c.HB_BOOTUP]):
                return True

    def _configure(self, worker: BusWorker, joint) -> None:
        label = f'{joint.name} (id {joint.node_id} on {joint.bus})'
        sdo = SdoClient(joint.node_id, worker.send_or_raise, worker.wait_for,
                        self._sdo_timeout_s, label)
        device = sdo.upload(0x1000, 0, 4)
        if device & 0xFFFF != c.DEVICE_TYPE_402:
            raise HardwareError(f'{label}: device type 0x{device:08X} is not a CiA 402 drive')
        self.vendor_id[self.index[joint.name]] = sdo.upload(0x1018, 1, 4)
        rated_mnm = sdo.upload(0x6076, 0, 4)
        wanted = int(round(joint.rated_torque_nm * 1000.0))
        if rated_mnm == 0:       # Elmo's EDS default: use the configured scaling
            sdo.download(0x6076, 0, wanted, 4)
            rated_mnm = sdo.upload(0x6076, 0, 4)
        if rated_mnm == 0 or abs(rated_mnm - wanted) > 0.01 * wanted:
            raise HardwareError(f'{label}: drive rated torque 0x6076 = {rated_mnm} mN m, '
                                f'configured rated_torque_nm {joint.rated_torque_nm} N m: '
                                f'refusing to enable with an unknown torque scaling')
        for write in c.bring_up_plan(self.config, joint, self.period_s):
            sdo.download(write.index, write.sub, write.value, write.size, write.signed)
        mode = sdo.upload(0x6061, 0, 1, signed=True)
        if mode != c.MODE_CST:
            raise HardwareError(f'{label}: mode display 0x6061 = {mode} after requesting '
                                f'cyclic synchronous torque ({c.MODE_CST})')

    # --- cycle -----------------------------------------------------------------------------
    def read(self, t_s: float) -> Feedback:
        fresh = np.zeros(self.n, dtype=bool)
        layout = self.config.feedback_layout
        for channel, worker in self.workers.items():
            latest = worker.take_latest()
            for joint in self.config.joints_on(channel):
                j = self.index[joint.name]
                tpdo1 = latest.get(c.TPDO_BASE[0] + joint.node_id)
                tpdo2 = latest.get(c.TPDO_BASE[1] + joint.node_id)
                if tpdo1 is None or (layout == 'velocity' and tpdo2 is None):
                    continue
                try:
                    statusword, counts, permille = c.unpack_tpdo1(tpdo1.data, layout)
                    velocity = None
                    if layout == 'velocity':
                        counts, velocity = c.unpack_tpdo2(tpdo2.data)
                except ValueError:
                    continue                   # malformed: treated as missing
                fresh[j] = True
                sample_s = self._answered(channel, tpdo1)
                self._decode(j, joint, statusword, counts, permille, velocity,
                             self._written_s if sample_s is None else sample_s)
            for item in worker.take_events():
                self._event(channel, item)
        sample_t_s = self._count_fresh(fresh, t_s)
        bus_faults = self._bus_faults_per_joint()
        faults: List[Optional[str]] = []
        for j in range(self.n):
            faults.append(bus_faults[j] or self._drive_fault(j, t_s))
            self._emcy_fault[j] = None         # an EMCY is an event: reported once
        enabled = np.array([s is c.DriveState.OPERATION_ENABLED for s in self.drive_state])
        return Feedback(self.q.copy(), self.qd.copy(), self.tau.copy(), fresh, faults, enabled,
                        sample_t_s)

    def _decode(self, j, joint, statusword, counts, permille, velocity, sample_s) -> None:
        """sample_s: the host time of the SYNC this answer sampled at (None: unknown)."""
        self.statusword[j] = statusword
        self.drive_state[j] = c.decode_statusword(statusword)
        self.counts[j] = counts
        self.q[j] = c.joint_position(joint, counts)
        self.tau[j] = c.joint_torque(joint, permille)
        if velocity is not None:
            self.qd[j] = c.joint_velocity(joint, velocity)
        elif self._prev_counts[j] is not None and self._prev_sample_s[j] is not None \
                and sample_s is not None:        # host-side differentiation (documented)
            dt = sample_s - self._prev_sample_s[j]
            # dt <= 0: two SYNCs at one reading of a stepped clock (a simulator's): nothing
            # moved in between, the velocity stands
            if dt > 0.0:
                self.qd[j] = c.joint_velocity(joint, (counts - self._prev_counts[j]) / dt)
        self._prev_counts[j] = counts
        self._prev_sample_s[j] = sample_s

    def _event(self, channel: str, item) -> None:
        if item.is_error_frame:
            self._bus_event(channel, item)
            return
        base, node_id = item.arbitration_id & 0x780, item.arbitration_id & 0x7F
        joint = next((jc for jc in self.config.joints_on(channel) if jc.node_id == node_id),
                     None)
        if joint is None:
            return
        j = self.index[joint.name]
        if base == c.EMCY_BASE:
            try:
                emcy = c.decode_emcy(item.data)
            except ValueError:
                return
            self.last_emcy[j] = f'{emcy.text}, error register 0x{emcy.register:02X}'
            if emcy.code != 0:
                self._emcy_fault[j] = self.last_emcy[j]
        elif base == c.HEARTBEAT_BASE and item.data:
            self.last_heartbeat_s[j] = item.t_s
            if item.data[0] == c.HB_BOOTUP:
                self._rebooted[j] = 'drive rebooted (boot-up seen): mapping lost'

    def _drive_fault(self, j: int, t_s: float) -> Optional[str]:
        state = self.drive_state[j]
        if self._emcy_fault[j]:
            return self._emcy_fault[j]
        if state in (c.DriveState.FAULT, c.DriveState.FAULT_REACTION_ACTIVE):
            emcy = f', last {self.last_emcy[j]}' if self.last_emcy[j] else ''
            return f'drive {state.value} (statusword 0x{self.statusword[j]:04X}{emcy})'
        if self._rebooted[j]:
            return self._rebooted[j]
        lost = self._feedback_lost(j)
        if lost:
            return lost
        if np.isnan(self.last_heartbeat_s[j]):
            self.last_heartbeat_s[j] = t_s        # just brought up: the clock starts now
        age = t_s - self.last_heartbeat_s[j]
        if age > self.config.host_heartbeat_timeout_s:
            return f'no heartbeat for {age:.3f} s'
        return None

    def write(self, t_s: float, modes: Sequence[JointMode], targets: JointTargets) -> None:
        # (a microsecond of slack: cycle times summed in floating point)
        heartbeat = t_s - self._last_master_hb_s >= self.config.master_heartbeat_period_s - 1e-6
        if heartbeat:
            self._last_master_hb_s = t_s
        for channel in self.workers:
            for joint in self.config.joints_on(channel):
                j = self.index[joint.name]
                machine = self.machines[j]
                machine.enabled = modes[j] is not JointMode.OFF
                word = machine.controlword(self.drive_state[j])
                torque = c.target_torque_permille(joint, targets.effort_nm[j]) \
                    if modes[j] is not JointMode.OFF else 0
                self._send(channel, c.RPDO_BASE[0] + joint.node_id, c.pack_rpdo1(word, torque))
            if heartbeat:
                self._send(channel, *c.heartbeat_frame(self.config.master_id, c.HB_OPERATIONAL))
            self._mark_sampling(channel, t_s)
            self._send(channel, *c.sync_frame())
        self._end_write(t_s)

    def feedback_keys(self, joint) -> List[object]:
        tpdos = c.TPDO_BASE[:1] if self.config.feedback_layout == 'compact' else c.TPDO_BASE[:2]
        return [base + joint.node_id for base in tpdos]

    def request_fault_reset(self) -> None:
        for machine in self.machines:
            machine.request_fault_reset()
        self._rebooted = [None] * self.n

    def healthy(self) -> List[bool]:
        return [self.missed[j] < 3 and self.drive_state[j] not in
                (c.DriveState.FAULT, c.DriveState.FAULT_REACTION_ACTIVE, c.DriveState.UNKNOWN)
                and not self.bus_fault[self.bus_of[j]] for j in range(self.n)]

    def reset_settled(self) -> bool:
        return not any(m.reset_pending for m in self.machines)

    def joint_diagnostics(self, j: int) -> Dict[str, object]:
        return {'drive_state': self.drive_state[j].value,
                'statusword': f'0x{int(self.statusword[j]):04X}',
                'position_counts': int(self.counts[j]), 'last_emcy': self.last_emcy[j],
                'missed_feedback_total': int(self.missed_total[j]),
                'vendor_id': f'0x{self.vendor_id[j]:08X}'}

    def shutdown(self) -> None:
        """Disable voltage on every drive, one last SYNC, NMT pre-operational, close."""
        for channel, worker in self.workers.items():
            for joint in self.config.joints_on(channel):
                worker.send(c.RPDO_BASE[0] + joint.node_id, c.pack_rpdo1(c.CW_DISABLE_VOLTAGE, 0))
            worker.send(*c.sync_frame())
            worker.send(*c.nmt_frame(c.NMT_PRE_OPERATIONAL, 0))
        super().shutdown()

"""MIT motor master: one command per motor per cycle, the reply read in the next cycle.

Mode changes send the special frames (enter motor mode when a joint leaves OFF, exit when it
returns to OFF). While OFF, zero-gain commands keep replies (and so feedback) flowing.
Joint-side targets are converted to the motor side (p = offset + s N q, v = s N qd,
kp_m = kp / N^2, kd_m = kd / N^2, t_m = s tau / N); the motor runs the PD law at 40 kHz.
The gains are clamped to the joint's mit_ranges kp / kd (motor side) before packing, so the
command in diagnostics is the one the motor runs.
"""
import time
from typing import Dict, List, Sequence

import numpy as np

from ..errors import HardwareTimeout
from . import mit_motor as mit
from .drive_backend import DriveBackend, Feedback, JointTargets
from .safety import JointMode


def classifier(master_id: int, motor_ids: Sequence[int]):
    """BusWorker classifier: replies (id = master, 6 or 7 bytes) -> latest by motor id."""
    ids = set(motor_ids)

    def classify(msg):
        if msg.arbitration_id == master_id and len(msg.data) in (6, 7) and msg.data[0] in ids:
            return ('reply', msg.data[0]), False
        return None, False
    return classify


class MitBackend(DriveBackend):
    """MIT-protocol motors on the configured buses."""

    pd_on_drive = True

    def __init__(self, config, open_worker, period_s: float, reply_timeout_s: float = 0.5):
        super().__init__(config, open_worker, period_s)
        self._reply_timeout_s = reply_timeout_s
        self.motor_mode = np.zeros(self.n, dtype=bool)
        self._mode_sent = np.zeros(self.n, dtype=bool)     # enter sent, waiting for a reply
        self.reply_bytes = [0] * self.n
        self.motor_p = np.zeros(self.n)

    def bring_up_bus(self, channel: str) -> None:
        """Exit motor mode on every motor (safe state) and require each to answer."""
        worker = self.workers[channel]
        missing = []
        for joint in self.config.joints_on(channel):
            worker.take_latest()
            worker.send_or_raise(joint.node_id, mit.EXIT_MOTOR_MODE)
            deadline = time.monotonic() + self._reply_timeout_s
            reply = None
            while reply is None and time.monotonic() < deadline:
                data = worker.wait_for(self.config.master_id, deadline - time.monotonic())
                if data is not None and len(data) in (6, 7) and data[0] == joint.node_id:
                    reply = data
            if reply is None:
                missing.append(f'{joint.name} (id {joint.node_id})')
                continue
            j = self.index[joint.name]
            self._decode(j, joint, reply)
            self.motor_mode[j] = self._mode_sent[j] = False
        worker.take_latest()
        if missing:
            raise HardwareTimeout(f'no MIT reply on {channel} within {self._reply_timeout_s:g} s '
                                  f'from ' + ', '.join(missing))

    def _decode(self, j: int, joint, data: bytes) -> None:
        reply = mit.unpack_reply(data, joint.mit_ranges)
        self.reply_bytes[j] = len(data)
        self.motor_p[j] = reply.position_rad
        self.q[j], self.qd[j], self.tau[j] = mit.joint_from_motor(
            reply.position_rad, reply.velocity_radps, reply.torque_nm, joint.sign,
            joint.gear_ratio, joint.zero_offset_rad)

    def read(self, t_s: float) -> Feedback:
        fresh = np.zeros(self.n, dtype=bool)
        for channel, worker in self.workers.items():
            latest = worker.take_latest()
            for joint in self.config.joints_on(channel):
                item = latest.get(('reply', joint.node_id))
                if item is None:
                    continue
                j = self.index[joint.name]
                fresh[j] = True
                self._decode(j, joint, item.data)
                if self._mode_sent[j]:
                    self.motor_mode[j] = True
            for item in worker.take_events():
                self._bus_event(channel, item)
        sample_t_s = self._count_fresh(fresh, t_s)
        bus_faults = self._bus_faults_per_joint()
        faults = [bus_faults[j] or self._feedback_lost(j) for j in range(self.n)]
        return Feedback(self.q.copy(), self.qd.copy(), self.tau.copy(), fresh, faults,
                        self.motor_mode.copy(), sample_t_s)

    def write(self, t_s: float, modes: Sequence[JointMode], targets: JointTargets) -> None:
        for channel in self.workers:
            for joint in self.config.joints_on(channel):
                j = self.index[joint.name]
                on = modes[j] is not JointMode.OFF
                if on and not self._mode_sent[j]:
                    self._mode_sent[j] = True
                    self._send(channel, joint.node_id, mit.ENTER_MOTOR_MODE)
                    continue
                if not on and self._mode_sent[j]:
                    self._mode_sent[j] = False
                    self.motor_mode[j] = False
                    self._send(channel, joint.node_id, mit.EXIT_MOTOR_MODE)
                    continue
                self._send(channel, joint.node_id,
                           mit.pack_command(self._motor_command(j, joint, on, targets),
                                            joint.mit_ranges))
        self._end_write(t_s)

    def _motor_command(self, j: int, joint, on: bool, targets: JointTargets) -> mit.MitCommand:
        if not on:
            return mit.MitCommand(self.motor_p[j], 0.0, 0.0, 0.0, 0.0)
        s, n, ranges = joint.sign, joint.gear_ratio, joint.mit_ranges
        kp, kd = targets.kp[j], targets.kd[j]
        p_des = mit.motor_from_joint(targets.q_des_rad[j], s, n, joint.zero_offset_rad) \
            if kp > 0 else self.motor_p[j]
        kp_motor = min(max(kp / n ** 2, ranges.kp[0]), ranges.kp[1])
        kd_motor = min(max(kd / n ** 2, ranges.kd[0]), ranges.kd[1])
        return mit.MitCommand(p_des, s * n * targets.qd_des_radps[j] if kd > 0 else 0.0,
                              kp_motor, kd_motor, s * targets.effort_nm[j] / n)

    def feedback_keys(self, joint) -> List[object]:
        return [('reply', joint.node_id)]

    def healthy(self) -> List[bool]:
        return [self.missed[j] < 3 and not self.bus_fault[self.bus_of[j]]
                for j in range(self.n)]

    def reset_settled(self) -> bool:
        return True

    def joint_diagnostics(self, j: int) -> Dict[str, object]:
        return {'drive_state': 'motor mode' if self.motor_mode[j] else 'rest',
                'reply_bytes': self.reply_bytes[j],
                'missed_feedback_total': int(self.missed_total[j])}

    def shutdown(self) -> None:
        """Exit motor mode on every motor (gate driver off), then close."""
        for channel, worker in self.workers.items():
            for joint in self.config.joints_on(channel):
                worker.send(joint.node_id, mit.EXIT_MOTOR_MODE)
        super().shutdown()



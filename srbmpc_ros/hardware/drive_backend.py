"""What the CiA 402 and MIT backends share: buses, joint arrays, bus-error bookkeeping.

A backend turns one control cycle into frames: `read(t_s)` drains the buses (latest values
and events) into a Feedback; `write(t_s, modes, targets)` sends the cycle's frames. Faults it
reports are *present conditions or new events* per joint; the safety supervisor latches them.
"""
import collections
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ..errors import HardwareError
from .bus import CAN_ERR_ACK, CAN_ERR_BUSOFF, CAN_ERR_CRTL, CAN_ERR_RESTARTED, BusWorker
from .joint_config import HardwareConfig
from .safety import JointMode


@dataclass(frozen=True)
class Feedback:
    """One cycle's joint state (joint side: rad, rad/s, N m; arrays shape (n,))."""

    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray
    fresh: np.ndarray                       # bool: a frame arrived this cycle
    faults: List[Optional[str]]             # present fault condition / new event per joint
    enabled: np.ndarray                     # bool: drive powered (op enabled / motor mode)
    sample_t_s: float = 0.0                 # when the drives sampled it (backend clock, s)


@dataclass(frozen=True)
class JointTargets:
    """What a cycle asks of each joint (joint side, arrays shape (n,)): feed-forward torque
    N m, and for drives that run the PD law themselves (MIT) position/velocity targets with
    their gains (kp N m/rad, kd N m s/rad; 0 = term unused)."""

    effort_nm: np.ndarray
    q_des_rad: np.ndarray
    qd_des_radps: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


#: sampling frames remembered per bus to tell which one an answer answered
SAMPLE_MARKS = 16


class DriveBackend:
    """Base class. `open_worker(channel) -> BusWorker` opens (or reopens) one bus."""

    #: True where the drive evaluates kp/kd itself (MIT); False: torque only (CiA 402).
    pd_on_drive = False

    def __init__(self, config: HardwareConfig, open_worker: Callable[[str], BusWorker],
                 period_s: float):
        self.config, self.period_s = config, period_s
        self._open_worker = open_worker
        self.names = config.joint_names
        self.n = len(self.names)
        self.index = {name: j for j, name in enumerate(self.names)}
        self.workers: Dict[str, BusWorker] = {}
        try:
            for channel in config.buses:
                self.workers[channel] = open_worker(channel)
        except HardwareError:
            for worker in self.workers.values():       # no receive threads left behind
                worker.close()
            raise
        self.bus_of = [j.bus for j in config.joints]
        self.q = np.zeros(self.n)
        self.qd = np.zeros(self.n)
        self.tau = np.zeros(self.n)
        self.missed = np.zeros(self.n, dtype=int)
        self.missed_total = np.zeros(self.n, dtype=int)
        self.bus_fault: Dict[str, Optional[str]] = {ch: None for ch in config.buses}
        self.bus_warnings: Dict[str, Dict[str, int]] = {
            ch: {'error_passive_or_warning': 0, 'ack_errors': 0, 'restarted': 0,
                 'bus_off': 0} for ch in config.buses}
        self._tx_fail_streak = {ch: 0 for ch in config.buses}
        self._tx_failed_cycle = {ch: False for ch in config.buses}
        self._written_s: Optional[float] = None     # time of the last cycle's frames
        self._sample_t_s = 0.0
        #: per bus, (time.time() just before, host clock t_s) of the last frames that the
        #: drives sample at (CiA 402 SYNC), oldest first
        self._sampled_at = {ch: collections.deque(maxlen=SAMPLE_MARKS) for ch in config.buses}
        #: lock-step: the time of the write whose answers wait_feedback saw complete (the
        #: frames the next read takes answer it); None outside lock-step, before the wait,
        #: and for good once a wait missed an answer (a late one may then come any time)
        self._waited_s: Optional[float] = None
        self._sequenced = True

    # --- bus events ------------------------------------------------------------------------
    def _bus_event(self, channel: str, item) -> None:
        """Error frames / receive failures: bus-off and receive errors are bus faults."""
        warnings = self.bus_warnings[channel]
        if item.arbitration_id < 0:
            self.bus_fault[channel] = self.workers[channel].receive_error or 'receive failed'
            return
        bits = item.arbitration_id
        if bits & CAN_ERR_BUSOFF:
            warnings['bus_off'] += 1
            self.bus_fault[channel] = f'bus-off on {channel} (error frame 0x{bits:03X})'
        if bits & CAN_ERR_CRTL:
            warnings['error_passive_or_warning'] += 1
        if bits & CAN_ERR_ACK:
            warnings['ack_errors'] += 1
        if bits & CAN_ERR_RESTARTED:
            warnings['restarted'] += 1

    def _send(self, channel: str, arbitration_id: int, data: bytes) -> None:
        if not self.workers[channel].send(arbitration_id, data):
            self._tx_failed_cycle[channel] = True

    def _mark_sampling(self, channel: str, t_s: float) -> None:
        """Called just before the frame the drives sample at (SYNC) goes out on channel."""
        self._sampled_at[channel].append((time.time(), t_s))

    def _answered(self, channel: str, item) -> Optional[float]:
        """Host time t_s of the sampling frame (SYNC) that a received answer (bus.Received)
        answers: the last one sent on its bus before the answer's bus timestamp (the
        kernel's receive time, or the virtual bus's send time), whenever the receive
        thread got to it; None without a bus timestamp or a SYNC before it. Lock-step, while
        every wait_feedback has seen all answers: the write they answered (what the bus
        timestamps say unless the wall clock steps; no comparison of two threads' wall-clock
        readings decides a value there)."""
        if self._waited_s is not None:
            return self._waited_s
        if not item.bus_s:
            return None
        label = None
        for wall_s, t_s in self._sampled_at[channel]:
            if wall_s > item.bus_s:
                break
            label = t_s
        return label

    def _end_write(self, t_s: float) -> None:
        """Per bus: a transmit failure in N consecutive cycles is a bus fault. Records t_s as
        the time the drives' next answers sample (CiA 402 SYNC, MIT command)."""
        self._written_s = t_s
        self._waited_s = None
        for channel, failed in self._tx_failed_cycle.items():
            self._tx_fail_streak[channel] = self._tx_fail_streak[channel] + 1 if failed else 0
            self._tx_failed_cycle[channel] = False
            if self._tx_fail_streak[channel] >= self.config.feedback_loss_cycles and \
                    not self.bus_fault[channel]:
                self.bus_fault[channel] = (f'transmit queue full (ENOBUFS) or send failing on '
                                           f'{channel} for {self._tx_fail_streak[channel]} cycles')

    def _bus_faults_per_joint(self) -> List[Optional[str]]:
        return [self.bus_fault[self.bus_of[j]] for j in range(self.n)]

    def _count_fresh(self, fresh: np.ndarray, t_s: float) -> float:
        """Count misses; returns the sample time of this read's feedback: the time of the
        frames the drives answered (the previous write), kept while nothing fresh came."""
        self.missed = np.where(fresh, 0, self.missed + 1)
        self.missed_total += ~fresh
        if fresh.any():
            self._sample_t_s = t_s if self._written_s is None else self._written_s
        return self._sample_t_s

    def _feedback_lost(self, j: int) -> Optional[str]:
        if self.missed[j] >= self.config.feedback_loss_cycles:
            return f'no feedback for {int(self.missed[j])} cycles'
        return None

    # --- reset -----------------------------------------------------------------------------
    def recover_buses(self) -> List[str]:
        """Reopen and reconfigure every bus in fault (blocking). Returns what was done."""
        done = []
        for channel, fault in list(self.bus_fault.items()):
            if not fault:
                continue
            self.workers[channel].close()
            self.workers[channel] = self._open_worker(channel)
            self.bring_up_bus(channel)
            self.bus_fault[channel] = None
            self._tx_fail_streak[channel] = 0
            done.append(f'reopened {channel}')
        return done

    def bring_up(self) -> None:
        """Bring every bus up (blocking, before the cycle starts)."""
        for channel in self.config.buses:
            self.bring_up_bus(channel)

    def bring_up_bus(self, channel: str) -> None:
        raise NotImplementedError

    def read(self, t_s: float) -> Feedback:
        raise NotImplementedError

    def write(self, t_s: float, modes: Sequence[JointMode], targets: JointTargets) -> None:
        raise NotImplementedError

    def feedback_keys(self, joint) -> List[object]:
        """The latest-value keys one cycle's feedback of `joint` (a JointConfig) fills."""
        raise NotImplementedError

    def wait_feedback(self, timeout_s: float, names: Optional[Sequence[str]] = None) -> bool:
        """Block (wall clock, up to timeout_s) until this cycle's feedback from every drive
        (or from the joints `names`) has arrived (lock-step)."""
        deadline = time.monotonic() + timeout_s
        wanted = set(self.names if names is None else names)
        for channel, worker in self.workers.items():
            keys = [key for joint in self.config.joints_on(channel) if joint.name in wanted
                    for key in self.feedback_keys(joint)]
            if keys and not worker.wait_latest(keys, max(0.0, deadline - time.monotonic())):
                self._sequenced, self._waited_s = False, None
                return False
        if wanted >= set(self.names) and self._sequenced:
            self._waited_s = self._written_s
        return True

    def request_fault_reset(self) -> None:
        """Ask faulted drives to reset (rising edge etc.); outcome seen in later reads."""

    def healthy(self) -> List[bool]:
        raise NotImplementedError

    def joint_diagnostics(self, j: int) -> Dict[str, object]:
        raise NotImplementedError

    def shutdown(self) -> None:
        """Leave every drive without torque, then close the buses."""
        for worker in self.workers.values():
            worker.close()

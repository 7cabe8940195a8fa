"""A fault-injecting wrapper around a python-can bus (tests and rehearsals).

Faults, all switchable at run time from another thread:
    drop_rx_ids / drop_rx_all: received frames silently lost (a drive "stops answering");
    delay_rx_s: received frames held back this long on `clock` (late feedback; the wall
        clock by default, the test's injected time when a test owns the time);
    duplicate_rx: every received frame delivered twice;
    fail_recv: recv raises CanOperationError (a dead adapter / interface gone down);
    enobufs_sends: the next N sends raise CanOperationError(ENOBUFS) as SocketCAN does when
        the transmit queue is full (-1: every send);
    inject_error_frame(class_bits): the next recv returns an error frame (0x40 bus-off,
        0x04 controller problem, 0x20 ACK error, 0x100 restarted).
"""
import errno
import heapq
import itertools
import threading
import time
from typing import Callable, Optional, Set, Tuple

import can

from .bus import CAN_ERR_BUSOFF


class FaultInjectingBus(can.BusABC):
    """Wraps `inner`; everything not faulted passes through unchanged."""

    def __init__(self, inner: can.BusABC, clock: Callable[[], float] = time.monotonic,
                 **kwargs):
        self.inner = inner
        self._clock = clock
        self.channel_info = f'fault-injecting({getattr(inner, "channel_info", "?")})'
        self._lock = threading.Lock()
        self.drop_rx_ids: Set[int] = set()
        self.drop_rx_all = False
        self.delay_rx_s = 0.0
        self.duplicate_rx = False
        self.fail_recv = False
        self.duplicated = 0
        self.enobufs_sends = 0
        self.dropped = self.delayed = self.refused_sends = 0
        self._held: list = []                   # heap of (due_s, seq, msg)
        self._seq = itertools.count()
        self._error_frames: list = []
        super().__init__(channel=getattr(inner, 'channel_info', None), **kwargs)

    def inject_error_frame(self, class_bits: int = CAN_ERR_BUSOFF) -> None:
        frame = can.Message(arbitration_id=class_bits, is_error_frame=True, dlc=8,
                            data=bytes(8), is_extended_id=False)
        with self._lock:
            self._error_frames.append(frame)

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        with self._lock:
            if self.enobufs_sends:
                if self.enobufs_sends > 0:
                    self.enobufs_sends -= 1
                self.refused_sends += 1
                raise can.CanOperationError('Failed to transmit: [Errno 105] No buffer space '
                                            'available', errno.ENOBUFS)
        self.inner.send(msg, timeout)

    def held_due(self, t_s: float) -> int:
        """How many delayed frames due by t_s (on `clock`) are still held back."""
        with self._lock:
            return sum(1 for due, _seq, _msg in self._held if due <= t_s)

    def _due(self) -> Optional[can.Message]:
        with self._lock:
            if self._error_frames:
                return self._error_frames.pop(0)
            if self._held and self._held[0][0] <= self._clock():
                return heapq.heappop(self._held)[2]
        return None

    def _recv_internal(self, timeout: Optional[float]) -> Tuple[Optional[can.Message], bool]:
        if self.fail_recv:
            raise can.CanOperationError('Error receiving: [Errno 100] Network is down',
                                        errno.ENETDOWN)
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            msg = self._due()
            if msg is not None:
                return msg, False
            wait = 0.002 if deadline is None else max(0.0, min(0.002, deadline - time.monotonic()))
            msg = self.inner.recv(timeout=wait)
            if msg is not None:
                with self._lock:
                    if self.drop_rx_all or msg.arbitration_id in self.drop_rx_ids:
                        self.dropped += 1
                        msg = None
                    elif self.delay_rx_s > 0:
                        self.delayed += 1
                        heapq.heappush(self._held, (self._clock() + self.delay_rx_s,
                                                    next(self._seq), msg))
                        msg = None
                    elif self.duplicate_rx:
                        self.duplicated += 1
                        heapq.heappush(self._held, (-float('inf'), next(self._seq), msg))
                if msg is not None:
                    return msg, False
            if deadline is not None and time.monotonic() >= deadline:
                return None, False

    def shutdown(self) -> None:
        super().shutdown()
        self.inner.shutdown()

"""python-can transports: opening buses, one receive thread per bus, latest-value hand-over.

The cyclic code never waits on a queue that can back up: a BusWorker's thread files each
received frame either as the latest value of its key (cyclic feedback: a newer frame
replaces an older one) or as an event (EMCY, heartbeat, SDO, error frames) in a bounded
deque. `take_latest()` swaps the latest-value table out under a short lock, so each frame is
seen at most once and a missing key means "no fresh frame since the last take".
"""
import collections
import errno
import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, Hashable, List, Optional, Tuple

import can

from ..errors import HardwareError

#: SocketCAN error-frame classes (linux/can/error.h), in the arbitration id.
CAN_ERR_CRTL, CAN_ERR_ACK, CAN_ERR_BUSOFF, CAN_ERR_RESTARTED = 0x04, 0x20, 0x40, 0x100


def probe_socketcan() -> Optional[str]:
    """None if this kernel offers socket(AF_CAN, SOCK_RAW, CAN_RAW), else the reason."""
    try:
        family, kind, proto = socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW
    except AttributeError as err:
        return f'this Python has no AF_CAN support ({err})'
    try:
        sock = socket.socket(family, kind, proto)
    except OSError as err:
        return f'socket(AF_CAN, SOCK_RAW, CAN_RAW) failed: {err}'
    sock.close()
    return None


def open_bus(interface: str, channel: str, bitrate: int = 1_000_000) -> can.BusABC:
    """Open one python-can bus. Raises HardwareError naming the interface and channel."""
    if interface == 'socketcan':
        reason = probe_socketcan()
        if reason:
            raise HardwareError(f"CAN interface 'socketcan' is not available on this machine "
                                f"({reason}); cannot open channel {channel!r}. Set the "
                                f"'interface' parameter (e.g. 'virtual' with emulated drives) "
                                f"or run where SocketCAN exists (docs/hardware.md)")
        if not os.path.exists(f'/sys/class/net/{channel}'):
            raise HardwareError(f"CAN network interface {channel!r} does not exist (socketcan); "
                                f"bring it up with 'ip link set {channel} up type can bitrate "
                                f"{bitrate}'")
    kwargs = {} if interface in ('socketcan', 'virtual') else {'bitrate': bitrate}
    try:
        return can.Bus(interface=interface, channel=channel, **kwargs)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as err:
        raise HardwareError(f'cannot open CAN interface {interface!r} channel {channel!r}: '
                            f'{err}') from err


@dataclass(frozen=True)
class Received:
    """A received frame, its arrival time on the worker's clock (s) and the bus's own
    timestamp (python-can's Message.timestamp, epoch s as time.time(): the kernel's receive
    time on SocketCAN, the send time on the virtual bus; 0 when the interface gives none).
    The bus timestamp does not depend on when the receive thread got its turn."""

    arbitration_id: int
    data: bytes
    t_s: float
    is_error_frame: bool = False
    bus_s: float = 0.0


#: classify(msg) -> (key, is_event): key None drops the frame; is_event files it as an event.
Classifier = Callable[[can.Message], Tuple[Optional[Hashable], bool]]


class BusWorker:
    """Owns one bus: a daemon receive thread, latest-value table, event deque, counters.

    `send` is called from the cycle thread (python-can buses send thread-safely); it returns
    False instead of raising when the transmit queue is full (ENOBUFS) or the send fails,
    and counts it.
    """

    def __init__(self, bus: can.BusABC, channel: str, classify: Classifier,
                 clock: Callable[[], float] = time.monotonic, max_events: int = 512):
        self.bus, self.channel, self._classify, self._clock = bus, channel, classify, clock
        self._lock = threading.Condition()
        self._latest: Dict[Hashable, Received] = {}
        self._events: collections.deque = collections.deque(maxlen=max_events)
        self._waiting: Dict[int, Received] = {}
        self.rx_frames = self.tx_frames = self.error_frames = 0
        self.tx_queue_full = self.tx_errors = self.events_dropped = 0
        self.receive_error: Optional[str] = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f'can-rx-{channel}', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.02)
            except (can.CanError, OSError, ValueError) as err:
                with self._lock:
                    self.receive_error = f'receive failed on {self.channel}: {err}'
                    self._events.append(Received(-1, b'', self._clock(), True))
                self._stop.wait(0.01)
                continue
            if msg is None:
                continue
            now = self._clock()
            item = Received(msg.arbitration_id, bytes(msg.data), now, msg.is_error_frame,
                            float(msg.timestamp or 0.0))
            key, is_event = (None, True) if msg.is_error_frame else self._classify(msg)
            with self._lock:
                self.rx_frames += 1
                if msg.is_error_frame:
                    self.error_frames += 1
                if key is None and not is_event:
                    continue
                if is_event:
                    if len(self._events) == self._events.maxlen:
                        self.events_dropped += 1
                    self._events.append(item)
                else:
                    self._latest[key] = item
                self._waiting[item.arbitration_id] = item
                self._lock.notify_all()

    def send(self, arbitration_id: int, data: bytes) -> bool:
        msg = can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)
        try:
            self.bus.send(msg, timeout=0.0)
        except can.CanOperationError as err:
            if getattr(err, 'error_code', None) == errno.ENOBUFS or 'No buffer space' in str(err):
                self.tx_queue_full += 1
            else:
                self.tx_errors += 1
            return False
        except (can.CanError, OSError) as err:
            del err
            self.tx_errors += 1
            return False
        self.tx_frames += 1
        return True

    def send_or_raise(self, arbitration_id: int, data: bytes) -> None:
        """send() for bring-up, where a failure is an error. Raises HardwareError."""
        if not self.send(arbitration_id, data):
            raise HardwareError(f'cannot transmit 0x{arbitration_id:03X} on {self.channel} '
                                f'(transmit queue full or bus error)')

    def take_latest(self) -> Dict[Hashable, Received]:
        """The latest frame of each key since the previous call (swapped out)."""
        with self._lock:
            latest, self._latest = self._latest, {}
        return latest

    def wait_latest(self, keys, timeout_s: float) -> bool:
        """Block until every key has a latest frame not yet taken (lock-step use)."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while not all(key in self._latest for key in keys):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._lock.wait(remaining)
            return True

    def take_events(self) -> List[Received]:
        with self._lock:
            events = list(self._events)
            self._events.clear()
        return events

    def clear_waiting(self, arbitration_id: int) -> None:
        with self._lock:
            self._waiting.pop(arbitration_id, None)

    def wait_for(self, arbitration_id: int, timeout_s: float) -> Optional[bytes]:
        """Data of the next frame with this id (after the last clear), or None on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while arbitration_id not in self._waiting:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._lock.wait(remaining)
            return self._waiting.pop(arbitration_id).data

    def request(self, arbitration_id: int, data: bytes, reply_id: int,
                timeout_s: float) -> Optional[bytes]:
        """Send and wait for the reply with `reply_id` (bring-up only)."""
        self.clear_waiting(reply_id)
        self.send_or_raise(arbitration_id, data)
        return self.wait_for(reply_id, timeout_s)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        try:
            self.bus.shutdown()
        except (can.CanError, OSError):
            pass

"""CANopen expedited SDO (CiA 301): request/response codec and a blocking client for bring-up.

Only expedited transfers (<= 4 bytes) are needed for CiA 402 bring-up. Requests go to
0x600 + id, responses come from 0x580 + id. The client blocks (with a timeout) and is used
before the cyclic exchange starts, never inside it.
"""
import struct
from typing import Callable, Optional, Tuple

from ..errors import HardwareError, HardwareTimeout

SDO_RESPONSE_BASE = 0x580
SDO_REQUEST_BASE = 0x600
ABORT = 0x80
ABORT_TEXT = {0x05040000: 'SDO protocol timed out', 0x06010002: 'object is read only',
              0x06020000: 'object does not exist', 0x06090011: 'sub-index does not exist',
              0x06090030: 'value out of range', 0x08000000: 'general error'}
STRUCT_FORMATS = {(1, False): '<B', (1, True): '<b', (2, False): '<H', (2, True): '<h',
            (4, False): '<I', (4, True): '<i'}


def encode_value(value: int, size: int, signed: bool = False) -> bytes:
    """`value` as `size` little-endian bytes (size 1, 2 or 4)."""
    try:
        return struct.pack(STRUCT_FORMATS[(size, signed)], value)
    except (KeyError, struct.error) as err:
        raise HardwareError(f'cannot encode {value!r} in {size} bytes '
                            f'({"signed" if signed else "unsigned"})') from err


def decode_value(raw: bytes, size: int, signed: bool = False) -> int:
    return struct.unpack(STRUCT_FORMATS[(size, signed)], raw[:size])[0]


def download_request(index: int, sub: int, raw: bytes) -> bytes:
    """Expedited download (write) of 1..4 bytes, size indicated."""
    command = 0x23 | ((4 - len(raw)) << 2)
    return struct.pack('<BHB', command, index, sub) + raw.ljust(4, b'\0')


def upload_request(index: int, sub: int) -> bytes:
    return struct.pack('<BHB', 0x40, index, sub) + bytes(4)


def abort_response(index: int, sub: int, code: int) -> bytes:
    return struct.pack('<BHBI', ABORT, index, sub, code)


def parse_request(data: bytes) -> Tuple[str, int, int, bytes]:
    """Server side: ('download', index, sub, raw bytes) or ('upload', index, sub, b'')."""
    command, index, sub = struct.unpack_from('<BHB', data)
    if command & 0xE0 == 0x20 and command & 0x02:   # expedited download
        size = 4 - ((command >> 2) & 0x3) if command & 0x01 else 4
        return 'download', index, sub, bytes(data[4:4 + size])
    if command == 0x40:
        return 'upload', index, sub, b''
    return 'unsupported', index, sub, b''


def upload_response(index: int, sub: int, raw: bytes) -> bytes:
    command = 0x43 | ((4 - len(raw)) << 2)
    return struct.pack('<BHB', command, index, sub) + raw.ljust(4, b'\0')


def download_response(index: int, sub: int) -> bytes:
    return struct.pack('<BHB', 0x60, index, sub) + bytes(4)


class SdoClient:
    """Blocking expedited SDO client for one node.

    `send(arbitration_id, data)` transmits; `wait(arbitration_id, timeout_s)` returns the data
    of the next frame with that id, or None on timeout (both from bus.BusWorker).
    """

    def __init__(self, node_id: int, send: Callable[[int, bytes], None],
                 wait: Callable[[int, float], Optional[bytes]], timeout_s: float = 0.1,
                 label: str = ''):
        self.node_id = node_id
        self._send, self._wait, self._timeout = send, wait, timeout_s
        self._label = label or f'node {node_id}'

    def _exchange(self, request: bytes, index: int, sub: int) -> bytes:
        self._send(SDO_REQUEST_BASE + self.node_id, request)
        response = self._wait(SDO_RESPONSE_BASE + self.node_id, self._timeout)
        if response is None:
            raise HardwareTimeout(f'{self._label}: no SDO answer for 0x{index:04X}:{sub} within '
                                  f'{self._timeout:g} s')
        if response[0] == ABORT:
            code = struct.unpack_from('<I', response, 4)[0]
            raise HardwareError(f'{self._label}: SDO 0x{index:04X}:{sub} aborted with '
                                f'0x{code:08X} ({ABORT_TEXT.get(code, "unknown")})')
        got_index, got_sub = struct.unpack_from('<HB', response, 1)
        if (got_index, got_sub) != (index, sub):
            raise HardwareError(f'{self._label}: SDO answer for 0x{got_index:04X}:{got_sub}, '
                                f'expected 0x{index:04X}:{sub}')
        return bytes(response)

    def download(self, index: int, sub: int, value: int, size: int, signed: bool = False):
        """Write an object (1, 2 or 4 bytes). Raises HardwareError / HardwareTimeout."""
        response = self._exchange(download_request(index, sub,
                                                   encode_value(value, size, signed)),
                                  index, sub)
        if response[0] != 0x60:
            raise HardwareError(f'{self._label}: unexpected SDO download answer '
                                f'0x{response[0]:02X}')

    def upload(self, index: int, sub: int, size: int, signed: bool = False) -> int:
        """Read an object (expedited). Raises HardwareError / HardwareTimeout."""
        response = self._exchange(upload_request(index, sub), index, sub)
        if response[0] & 0xE3 != 0x43 and response[0] != 0x42:
            raise HardwareError(f'{self._label}: unexpected SDO upload answer '
                                f'0x{response[0]:02X}')
        return decode_value(response[4:8], size, signed)

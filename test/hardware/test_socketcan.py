"""SocketCAN: a virtual CAN (vcan0) round trip where the kernel has it; skips here with the
concrete reason, fails instead when SRBMPC_REQUIRE_SOCKETCAN=1 (a runner with vcan)."""
import os

import pytest

from srbmpc_ros.errors import HardwareError
from srbmpc_ros.hardware.bus import open_bus, probe_socketcan

pytestmark = pytest.mark.hardware

CHANNEL = os.environ.get('SRBMPC_SOCKETCAN_CHANNEL', 'vcan0')


def test_socketcan_round_trip_on_vcan():
    reason = probe_socketcan()
    if reason is None and not os.path.exists(f'/sys/class/net/{CHANNEL}'):
        reason = (f'no {CHANNEL} interface (ip link add dev {CHANNEL} type vcan && '
                  f'ip link set up {CHANNEL})')
    if reason is not None:
        if os.environ.get('SRBMPC_REQUIRE_SOCKETCAN') == '1':
            pytest.fail(f'SocketCAN required but unavailable: {reason}')
        pytest.skip(f'SocketCAN unavailable: {reason}')
    import can
    sender, receiver = open_bus('socketcan', CHANNEL), open_bus('socketcan', CHANNEL)
    try:
        sender.send(can.Message(arbitration_id=0x123, data=b'\x01\x02', is_extended_id=False))
        msg = receiver.recv(timeout=1.0)
        assert msg is not None and msg.arbitration_id == 0x123 and bytes(msg.data) == b'\x01\x02'
    finally:
        sender.shutdown()
        receiver.shutdown()


def test_missing_socketcan_gives_a_clear_error_naming_the_interface():
    if probe_socketcan() is None:
        pytest.skip('SocketCAN present: the missing-interface path is not reachable here')
    with pytest.raises(HardwareError, match=r"CAN interface 'socketcan' is not available"):
        open_bus('socketcan', 'can0')

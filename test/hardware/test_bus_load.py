"""Worst-case bus load (bit stuffing included) and the refusal above the allowed share."""
import pytest

from srbmpc_ros.errors import ConfigError
from srbmpc_ros.hardware.bus_load import bus_loads, check_bus_load, frame_bits_worst_case
from srbmpc_ros.hardware.joint_config import hardware_config_from_dict
from srbmpc_ros.hardware.interface import HardwareInterface, InterfaceSettings

from hw_rig import shipped_config_dict

pytestmark = pytest.mark.hardware


def config(protocol, **changes):
    data = shipped_config_dict(protocol)
    data.update(changes)
    return hardware_config_from_dict(data)


def test_frame_bits_match_the_formula():
    assert [frame_bits_worst_case(d) for d in (0, 4, 7, 8)] == [55, 95, 125, 135]


def test_shipped_configs_loads():
    cia = bus_loads(config('cia402'), 1000.0)
    mit = bus_loads(config('mit'), 1000.0)
    # SYNC + 3 x (RPDO1 4 B + TPDO1 8 B) = 745 bit/cycle, + heartbeats 16.9 kbit/s: the
    # master's every 5 ms (65 bit, 13 kbit/s; the drives' 20 ms dead man needs it) and
    # three drives' every 50 ms (3.9 kbit/s)
    assert all(load == pytest.approx(0.7619) for load in cia.values())
    assert all(load == pytest.approx(0.780) for load in mit.values())      # 3 x (8 B + 7 B)
    assert all(v == pytest.approx(0.3894, abs=1e-4)
               for v in bus_loads(config('cia402'), 500.0).values())


def test_over_budget_layout_is_refused_with_its_load():
    with pytest.raises(ConfigError, match=r'can0 104\.7 %.* > allowed 80 %'):
        check_bus_load(config('cia402', feedback_layout='velocity'), 1000.0)
    one_bus = shipped_config_dict('mit')
    one_bus['buses'] = ['can0']
    for k, joint in enumerate(one_bus['joints'].values()):
        joint.update(bus='can0', id=k + 1)
    with pytest.raises(ConfigError, match=r'can0 156\.0 %'):
        check_bus_load(hardware_config_from_dict(one_bus), 500.0)
    # the interface refuses before it opens any bus
    with pytest.raises(ConfigError, match=r'bus load too high at 1000 Hz'):
        HardwareInterface(config('cia402'), lambda ch: pytest.fail('opened a bus'),
                          InterfaceSettings(rate_hz=1000.0, max_bus_load=0.7))

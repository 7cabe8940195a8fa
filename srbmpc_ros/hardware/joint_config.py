"""Per-joint hardware configuration (config/hardware/*.yaml) -> validated frozen dataclasses.

Units and conventions (HARDWARE.md "Units"):
    CiA 402:  q_rad = sign * (counts - zero_offset_counts) * 2 pi / (CPR * N)   (motor-side
              encoder; a joint-side encoder drops the N), tau_motor = sign * tau_joint / N.
    MIT:      q_rad = sign * (p_motor_rad - zero_offset_rad) / N, same torque law; N is the
              transmission between the MIT actuator's output and the joint (often 1).
Joint limits (position, velocity, torque) are joint-side. `mit_ranges` are the motor
firmware's packing ranges (motor side) and differ between vendor firmwares.
"""
import math
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Optional, Tuple

from ..core.legs import LEGS
from ..errors import ConfigError
from ..resources import load_yaml

PROTOCOLS = ('cia402', 'mit')
FEEDBACK_LAYOUTS = ('compact', 'velocity')
JOINT_SUFFIXES = ('hip_abad', 'hip_pitch', 'knee')
#: The joint order of the whole stack: legs in LEGS order, then abad, hip pitch, knee.
JOINT_NAMES = tuple(f'{leg}_{suffix}' for leg in LEGS for suffix in JOINT_SUFFIXES)
#: bgkatz/motorcontrol firmware 2.0 defaults (motor side): p rad, v rad/s, kp N m/rad,
#: kd N m s/rad, t N m.
MIT_DEFAULT_RANGES = {'p': (-12.5, 12.5), 'v': (-65.0, 65.0), 'kp': (0.0, 500.0),
                      'kd': (0.0, 5.0), 't': (-18.0, 18.0)}
#: The longest drive-side timeout accepted (s): without the host (no master heartbeat on
#: CiA 402, no command on MIT) every drive must reach its safe state within this.
MAX_DRIVE_TIMEOUT_S = 0.02


@dataclass(frozen=True)
class MitRanges:
    """MIT packing ranges (min, max) per field, motor side: p rad, v rad/s, kp, kd, t N m."""

    p: Tuple[float, float] = MIT_DEFAULT_RANGES['p']
    v: Tuple[float, float] = MIT_DEFAULT_RANGES['v']
    kp: Tuple[float, float] = MIT_DEFAULT_RANGES['kp']
    kd: Tuple[float, float] = MIT_DEFAULT_RANGES['kd']
    t: Tuple[float, float] = MIT_DEFAULT_RANGES['t']


@dataclass(frozen=True)
class JointConfig:
    """One joint's drive: where it is on the bus and how its units map to the joint's."""

    name: str
    bus: str
    node_id: int
    sign: int
    gear_ratio: float
    torque_limit_nm: float          # joint side, the command law's clamp
    position_min_rad: float
    position_max_rad: float
    velocity_limit_radps: float
    damping_kd_nms: float           # joint side, tau = -kd qd when damping
    command_kp: float = 0.0         # joint side N m/rad, used when commands carry q targets
    command_kd: float = 0.0         # joint side N m s/rad, used with qd targets
    counts_per_rev: int = 0         # CiA 402 only
    encoder_side: str = 'motor'     # CiA 402 only: 'motor' or 'joint'
    zero_offset_counts: int = 0     # CiA 402 only
    rated_torque_nm: float = 0.0    # CiA 402 only: 0x6076 (motor side)
    zero_offset_rad: float = 0.0    # MIT only, motor side
    mit_ranges: MitRanges = field(default_factory=MitRanges)

    @property
    def counts_per_joint_rad(self) -> float:
        """Encoder counts per joint radian (CiA 402)."""
        ratio = self.gear_ratio if self.encoder_side == 'motor' else 1.0
        return self.counts_per_rev * ratio / (2.0 * math.pi)


@dataclass(frozen=True)
class HardwareConfig:
    """A robot's drives: protocol, buses, per-joint configs in JOINT_NAMES order, timing."""

    protocol: str
    buses: Tuple[str, ...]
    joints: Tuple[JointConfig, ...]
    bitrate: int = 1_000_000
    master_id: int = 0
    feedback_layout: str = 'compact'
    feedback_loss_cycles: int = 5
    master_heartbeat_period_s: float = 0.005
    drive_heartbeat_period_s: float = 0.05
    drive_consumer_timeout_s: float = 0.02      # CiA 402: 0x1016, drive side
    host_heartbeat_timeout_s: float = 0.25
    abort_connection_option: int = 1            # CiA 402: 0x6007 reaction (1 fault)
    mit_can_timeout_s: float = 0.02             # MIT: the firmware's CAN_TIMEOUT, drive side
    boot_timeout_s: float = 1.0
    source: str = '<dict>'

    @property
    def joint_names(self) -> Tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def drive_timeout_s(self) -> float:
        """How long a drive runs without the host before it goes to its safe state (s):
        CiA 402 the master-heartbeat consumer time (then the 0x6007 reaction), MIT the
        firmware's CAN timeout (then kp = kd = t = 0, limp)."""
        return self.drive_consumer_timeout_s if self.protocol == 'cia402' else \
            self.mit_can_timeout_s

    @property
    def keepalive_period_s(self) -> float:
        """The host's keep-alive period for the drive timeout (s): CiA 402 the master
        heartbeat; MIT a command every cycle (0: the cycle period)."""
        return self.master_heartbeat_period_s if self.protocol == 'cia402' else 0.0

    def joints_on(self, bus: str) -> Tuple[JointConfig, ...]:
        """The joints on one bus, in joint order."""
        return tuple(j for j in self.joints if j.bus == bus)

    def with_buses(self, channels) -> 'HardwareConfig':
        """The same config with its buses renamed positionally (e.g. unique virtual channels)."""
        channels = tuple(str(c) for c in channels)
        if len(channels) != len(self.buses):
            raise ConfigError(f'{self.source}: {len(channels)} channels {list(channels)} given '
                              f'for {len(self.buses)} buses {list(self.buses)}')
        rename = dict(zip(self.buses, channels, strict=True))
        joints = tuple(replace(j, bus=rename[j.bus]) for j in self.joints)
        return replace(self, buses=channels, joints=joints)


def _number(value: Any, what: str, low: Optional[float] = None, high: Optional[float] = None,
            integer: bool = False, strict_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{what} must be a number, got {value!r}')
    if integer and int(value) != value:
        raise ConfigError(f'{what} must be an integer, got {value!r}')
    if value != value or value in (float('inf'), float('-inf')):
        raise ConfigError(f'{what} must be finite, got {value!r}')
    if low is not None and (value <= low if strict_low else value < low):
        raise ConfigError(f'{what} must be {">" if strict_low else ">="} {low}, got {value!r}')
    if high is not None and value > high:
        raise ConfigError(f'{what} must be <= {high}, got {value!r}')
    return int(value) if integer else float(value)


def _pair(value: Any, what: str) -> Tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ConfigError(f'{what} must be [min, max], got {value!r}')
    low, high = (_number(v, what) for v in value)
    if not low < high:
        raise ConfigError(f'{what} must have min < max, got {value!r}')
    return low, high


_JOINT_KEYS = {'bus', 'id', 'sign', 'gear_ratio', 'torque_limit_nm', 'position_limits_rad',
               'velocity_limit_radps', 'damping_kd', 'command_kp', 'command_kd',
               'counts_per_rev', 'encoder_side', 'zero_offset_counts', 'rated_torque_nm',
               'zero_offset_rad', 'mit_ranges'}


def _joint(name: str, data: Any, protocol: str, buses: Tuple[str, ...],
           source: str) -> JointConfig:
    what = f'{source}: joint {name}'
    if not isinstance(data, dict):
        raise ConfigError(f'{what} must be a mapping, got {data!r}')
    unknown = sorted(set(data) - _JOINT_KEYS)
    if unknown:
        raise ConfigError(f'{what}: unknown keys {unknown}')
    for key in ('bus', 'id', 'gear_ratio', 'torque_limit_nm', 'position_limits_rad',
                'velocity_limit_radps', 'damping_kd'):
        if key not in data:
            raise ConfigError(f'{what}: missing key {key!r}')
    if data['bus'] not in buses:
        raise ConfigError(f'{what}: bus {data["bus"]!r} is not one of buses {list(buses)}')
    sign = data.get('sign', 1)
    if sign not in (1, -1):
        raise ConfigError(f'{what}: sign must be 1 or -1, got {sign!r}')
    max_id = 127 if protocol == 'cia402' else 255
    pos_min, pos_max = _pair(data['position_limits_rad'], f'{what}: position_limits_rad')
    kwargs: Dict[str, Any] = dict(
        name=name, bus=str(data['bus']), sign=int(sign),
        node_id=_number(data['id'], f'{what}: id', 1, max_id, integer=True),
        gear_ratio=_number(data['gear_ratio'], f'{what}: gear_ratio', 0.0, strict_low=True),
        torque_limit_nm=_number(data['torque_limit_nm'], f'{what}: torque_limit_nm', 0.0,
                                strict_low=True),
        position_min_rad=pos_min, position_max_rad=pos_max,
        velocity_limit_radps=_number(data['velocity_limit_radps'],
                                     f'{what}: velocity_limit_radps', 0.0, strict_low=True),
        damping_kd_nms=_number(data['damping_kd'], f'{what}: damping_kd', 0.0),
        command_kp=_number(data.get('command_kp', 0.0), f'{what}: command_kp', 0.0),
        command_kd=_number(data.get('command_kd', 0.0), f'{what}: command_kd', 0.0))
    if protocol == 'cia402':
        for key in ('counts_per_rev', 'rated_torque_nm'):
            if key not in data:
                raise ConfigError(f'{what}: missing key {key!r} (needed for cia402)')
        side = data.get('encoder_side', 'motor')
        if side not in ('motor', 'joint'):
            raise ConfigError(f'{what}: encoder_side must be motor or joint, got {side!r}')
        kwargs.update(
            counts_per_rev=_number(data['counts_per_rev'], f'{what}: counts_per_rev', 1,
                                   integer=True), encoder_side=side,
            zero_offset_counts=_number(data.get('zero_offset_counts', 0),
                                       f'{what}: zero_offset_counts', -2**31, 2**31 - 1,
                                       integer=True),
            rated_torque_nm=_number(data['rated_torque_nm'], f'{what}: rated_torque_nm', 0.0,
                                    strict_low=True))
        permille = 1000.0 * kwargs['torque_limit_nm'] / kwargs['gear_ratio'] / \
            kwargs['rated_torque_nm']
        if permille > 32767:
            raise ConfigError(f'{what}: torque_limit_nm {kwargs["torque_limit_nm"]} N m is '
                              f'{permille:.0f} per mille of the rated torque, above 32767')
    else:
        ranges = data.get('mit_ranges', {})
        if not isinstance(ranges, dict) or set(ranges) - set(MIT_DEFAULT_RANGES):
            raise ConfigError(f'{what}: mit_ranges must map a subset of '
                              f'{list(MIT_DEFAULT_RANGES)} to [min, max], got {ranges!r}')
        mit = MitRanges(**{k: _pair(v, f'{what}: mit_ranges.{k}') for k, v in ranges.items()})
        offset = _number(data.get('zero_offset_rad', 0.0), f'{what}: zero_offset_rad')
        kwargs.update(mit_ranges=mit, zero_offset_rad=offset)
        for limit, (low, high) in ((pos_min, mit.p), (pos_max, mit.p)):
            motor = offset + sign * kwargs['gear_ratio'] * limit
            if not low <= motor <= high:
                raise ConfigError(f'{what}: position limit {limit} rad is {motor:.3f} rad at the '
                                  f'motor, outside mit_ranges.p {list(mit.p)}')
    return JointConfig(**kwargs)


_TOP_KEYS = {'protocol', 'buses', 'joints', 'bitrate', 'master_id', 'feedback_layout',
             'feedback_loss_cycles', 'heartbeat', 'abort_connection_option', 'boot_timeout_s',
             'can_timeout_s', 'defaults'}
_HEARTBEAT_KEYS = {'master_period_s': 'master_heartbeat_period_s',
                   'drive_period_s': 'drive_heartbeat_period_s',
                   'drive_consumer_timeout_s': 'drive_consumer_timeout_s',
                   'host_timeout_s': 'host_heartbeat_timeout_s'}


def hardware_config_from_dict(data: Any, source: str = '<dict>') -> HardwareConfig:
    """Validate a hardware configuration mapping (the YAML's content). Raises ConfigError.

    `defaults` (optional) is merged under every joint's mapping. Every joint of JOINT_NAMES
    must appear once; (bus, id) pairs must be unique.
    """
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: a hardware configuration must be a mapping')
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f'{source}: unknown keys {unknown}')
    protocol = data.get('protocol')
    if protocol not in PROTOCOLS:
        raise ConfigError(f'{source}: protocol must be one of {PROTOCOLS}, got {protocol!r}')
    buses = data.get('buses')
    if not isinstance(buses, list) or not buses or len(set(map(str, buses))) != len(buses):
        raise ConfigError(f'{source}: buses must be a non-empty list of unique channel names, '
                          f'got {buses!r}')
    buses = tuple(str(b) for b in buses)
    joints_data = data.get('joints')
    if not isinstance(joints_data, dict):
        raise ConfigError(f'{source}: joints must map joint names to mappings')
    missing = [n for n in JOINT_NAMES if n not in joints_data]
    extra = sorted(set(joints_data) - set(JOINT_NAMES))
    if missing or extra:
        raise ConfigError(f'{source}: joints must be exactly {list(JOINT_NAMES)}; missing '
                          f'{missing}, unexpected {extra}')
    defaults = data.get('defaults', {}) or {}
    if not isinstance(defaults, dict):
        raise ConfigError(f'{source}: defaults must be a mapping')
    joints = tuple(_joint(n, {**defaults, **(joints_data[n] or {})}, protocol, buses, source)
                   for n in JOINT_NAMES)
    seen: Dict[Tuple[str, int], str] = {}
    for joint in joints:
        key = (joint.bus, joint.node_id)
        if key in seen:
            raise ConfigError(f'{source}: joints {seen[key]} and {joint.name} share bus '
                              f'{joint.bus} id {joint.node_id}')
        seen[key] = joint.name
    layout = data.get('feedback_layout', 'compact')
    if layout not in FEEDBACK_LAYOUTS:
        raise ConfigError(f'{source}: feedback_layout must be one of {FEEDBACK_LAYOUTS}, '
                          f'got {layout!r}')
    heartbeat = data.get('heartbeat', {}) or {}
    if not isinstance(heartbeat, dict) or set(heartbeat) - set(_HEARTBEAT_KEYS):
        raise ConfigError(f'{source}: heartbeat must map a subset of {list(_HEARTBEAT_KEYS)}')
    timing = {_HEARTBEAT_KEYS[k]: _number(v, f'{source}: heartbeat.{k}', 0.001, 60.0)
              for k, v in heartbeat.items()}
    master_id = _number(data.get('master_id', 0), f'{source}: master_id', 0, 127, integer=True)
    if protocol == 'cia402' and any(j.node_id == master_id for j in joints):
        raise ConfigError(f'{source}: master_id {master_id} collides with a drive id')
    drive_side = _drive_side_timeouts(data, protocol, timing, source)
    return HardwareConfig(
        protocol=protocol, buses=buses, joints=joints, source=source, master_id=master_id,
        bitrate=_number(data.get('bitrate', 1_000_000), f'{source}: bitrate', 10_000,
                        1_000_000, integer=True),
        feedback_layout=layout,
        feedback_loss_cycles=_number(data.get('feedback_loss_cycles', 5),
                                     f'{source}: feedback_loss_cycles', 1, 1000, integer=True),
        boot_timeout_s=_number(data.get('boot_timeout_s', 1.0), f'{source}: boot_timeout_s',
                               0.01, 60.0),
        **drive_side, **timing)


def _drive_side_timeouts(data: dict, protocol: str, timing: Dict[str, float],
                         source: str) -> Dict[str, Any]:
    """The drive-side dead man, validated: without the host every drive must reach its safe
    state within MAX_DRIVE_TIMEOUT_S. CiA 402: heartbeat.drive_consumer_timeout_s (0x1016)
    <= 20 ms, a reaction 0x6007 that leaves the drive without torque (1 fault, 2 disable
    voltage, 3 quick stop; 0 'no reaction' is refused) and a master heartbeat at most half
    the consumer time. MIT: can_timeout_s (the firmware's CAN_TIMEOUT) <= 20 ms."""
    limit = MAX_DRIVE_TIMEOUT_S
    if protocol == 'cia402':
        if 'can_timeout_s' in data:
            raise ConfigError(f'{source}: can_timeout_s is the MIT firmware timeout; a CiA 402 '
                              f'drive uses heartbeat.drive_consumer_timeout_s')
        option = _number(data.get('abort_connection_option', 1),
                         f'{source}: abort_connection_option', 0, 3, integer=True)
        if option == 0:
            raise ConfigError(f'{source}: abort_connection_option 0 (no reaction) leaves the '
                              f'drive powered when the host dies; use 1 (fault), 2 (disable '
                              f'voltage) or 3 (quick stop)')
        consumer = timing.get('drive_consumer_timeout_s',
                              HardwareConfig.drive_consumer_timeout_s)
        if consumer > limit:
            raise ConfigError(f'{source}: heartbeat.drive_consumer_timeout_s {consumer:g} s is '
                              f'longer than {limit:g} s: the drives must stop within '
                              f'{limit * 1000:g} ms of losing the host')
        master = timing.get('master_heartbeat_period_s',
                            HardwareConfig.master_heartbeat_period_s)
        if master > consumer / 2:
            raise ConfigError(f'{source}: heartbeat.master_period_s {master:g} s must be at '
                              f"most half the drives' consumer timeout {consumer:g} s")
        return {'abort_connection_option': option}
    timeout = _number(data.get('can_timeout_s', HardwareConfig.mit_can_timeout_s),
                      f'{source}: can_timeout_s', 0.0, strict_low=True)
    if timeout > limit:
        raise ConfigError(f'{source}: can_timeout_s {timeout:g} s is longer than {limit:g} s: '
                          f'the motors must go limp within {limit * 1000:g} ms of losing the '
                          f'host')
    if 'abort_connection_option' in data:
        raise ConfigError(f'{source}: abort_connection_option is CiA 402 only')
    return {'mit_can_timeout_s': timeout}


def load_hardware_config(path) -> HardwareConfig:
    """Load and validate a hardware YAML file. Raises ConfigError naming the file."""
    data = load_yaml(path, 'hardware configuration')
    return hardware_config_from_dict(data, str(path))

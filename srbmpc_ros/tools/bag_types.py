"""Message definitions for bags (rosbags): the ROS 2 Jazzy type store, extended on demand
from the .msg files of the installed interface packages. Only the tools import rosbags."""
import os
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Iterable, List, Tuple

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ..errors import ConfigError

_BUILTINS = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
             'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


@lru_cache(maxsize=1)
def typestore():
    """The rosbags type store of ROS 2 Jazzy (common_interfaces, rcl_interfaces, ...)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _share_dirs() -> List[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes += [sys.prefix, '/opt/ros/jazzy']
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def _msg_file(msgtype: str) -> Path:
    package, _, name = msgtype.split('/')
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    raise ConfigError(f'no definition of {msgtype!r}: {package}/msg/{name}.msg is not under '
                      f'{[str(s) for s in _share_dirs()]}')


def _dependencies(text: str, package: str) -> Iterable[str]:
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or '=' in line.split()[0]:
            continue
        field_type = re.sub(r'(\[.*\]|<=\d+)$', '', line.split()[0])
        if field_type in _BUILTINS or re.sub(r'<=\d+$', '', field_type) in _BUILTINS:
            continue
        if field_type == 'Header':
            yield 'std_msgs/msg/Header'
        elif '/' in field_type:
            pkg, name = field_type.split('/')[0], field_type.split('/')[-1]
            yield f'{pkg}/msg/{name}'
        else:
            yield f'{package}/msg/{field_type}'


def ensure_type(msgtype: str) -> None:
    """Make msgtype (and its nested types) known to the type store; raises ConfigError."""
    store = typestore()
    pending, seen = [msgtype], set()
    while pending:
        name = pending.pop()
        if name in seen or name in store.fielddefs:
            continue
        seen.add(name)
        text = _msg_file(name).read_text(encoding='utf-8')
        store.register(get_types_from_msg(text, name))
        pending.extend(_dependencies(text, name.split('/')[0]))


def definition(msgtype: str) -> Tuple[str, str]:
    """(message definition text, RIHS01 hash) of msgtype for a bag connection."""
    ensure_type(msgtype)
    store = typestore()
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)


def _time(duration) -> QosTime:
    ns = int(duration.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def bag_qos(profile) -> Qos:
    """rclpy QoSProfile (of a publisher) -> the rosbags Qos stored as offered_qos_profiles."""
    def enum(kind, policy):
        return kind[policy.name] if policy.name in kind.__members__ else kind.UNKNOWN
    return Qos(history=enum(QosHistory, profile.history), depth=int(profile.depth),
               reliability=enum(QosReliability, profile.reliability),
               durability=enum(QosDurability, profile.durability),
               deadline=_time(profile.deadline), lifespan=_time(profile.lifespan),
               liveliness=enum(QosLiveliness, profile.liveliness),
               liveliness_lease_duration=_time(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))

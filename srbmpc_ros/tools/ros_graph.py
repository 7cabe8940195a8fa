"""What the tools ask the ROS graph: a topic's type, its publishers' QoS, the message class.

Shared by srbmpc_record and srbmpc_echo (no rosbags here). A subscription gets a QoS
compatible with every publisher seen: reliable only where all of them are reliable (so
lock-step runs lose nothing), best effort otherwise; transient-local only where all of them
are (latched topics replay their last message).
"""
import importlib
import time
from typing import List, Optional, Tuple

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..errors import ConfigError
from ..nodes import topics as stack_topics


def split_type(type_name: str) -> Tuple[str, str, str]:
    """'pkg/msg/Type' -> ('pkg', 'msg', 'Type'); raises ConfigError on another form."""
    parts = type_name.split('/')
    if len(parts) != 3 or not all(parts) or parts[1] not in ('msg', 'srv', 'action'):
        raise ConfigError(f"message type {type_name!r} is not of the form 'pkg/msg/Type'")
    return parts[0], parts[1], parts[2]


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type'; raises ConfigError when it cannot be imported."""
    package, kind, name = split_type(type_name)
    try:
        module = importlib.import_module(f'{package}.{kind}')
        return getattr(module, name)
    except (ImportError, AttributeError) as err:
        raise ConfigError(f'message type {type_name!r} is not installed: {err}') from err


def contract_type(fqn: str) -> Optional[str]:
    """The type topics.TOPICS declares for a fully qualified name, or None."""
    for topic in stack_topics.TOPICS:
        if stack_topics.fully_qualified(topic.name) == fqn:
            return topic.type
    return None


def contract_names() -> List[str]:
    """Every topic of the stack's contract, fully qualified, in contract order."""
    return [stack_topics.fully_qualified(topic.name) for topic in stack_topics.TOPICS]


def graph_types(node, fqn: str) -> List[str]:
    """The types the graph knows for a topic (empty: not on the graph)."""
    for name, types in node.get_topic_names_and_types():
        if name == fqn:
            return list(types)
    return []


def wait_for_type(node, fqn: str, timeout_s: float, spin=None) -> Optional[str]:
    """Poll the graph for a topic's type for up to timeout_s wall seconds (spin: a callable
    run between polls, e.g. an executor's spin_once). None if it never appears."""
    deadline = time.monotonic() + timeout_s
    while True:
        types = graph_types(node, fqn)
        if types:
            return types[0]
        if time.monotonic() >= deadline:
            return None
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)


def compatible_qos(publishers, depth: int) -> QoSProfile:
    """A subscription QoS that matches every publisher in `publishers` (TopicEndpointInfo)."""
    profiles = [info.qos_profile for info in publishers]
    reliable = bool(profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def qos_label(qos: QoSProfile) -> str:
    """'reliable/volatile' and the like, for reports."""
    return f'{qos.reliability.name.lower()}/{qos.durability.name.lower()}'

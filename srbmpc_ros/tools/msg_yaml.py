"""ROS messages -> plain Python (dict, list, int, float, str, bool) -> YAML, the way
`ros2 topic echo` prints them; written from get_fields_and_field_types(), so it needs no
rosidl_runtime_py. Nested messages become dicts in field order, arrays (sequence, fixed
array, array.array, numpy) become lists, bytes become
ints (a single `byte` field) or lists of ints."""
import math

import yaml


def _is_message(value) -> bool:
    return hasattr(type(value), 'get_fields_and_field_types')


def to_plain(value):
    """A message (or a field value) as plain Python."""
    if _is_message(value):
        return {name: _octet(to_plain(getattr(value, name))) if kind == 'octet'
                else to_plain(getattr(value, name))
                for name, kind in type(value).get_fields_and_field_types().items()}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if hasattr(value, 'tolist'):                  # numpy arrays and array.array
        return [to_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if hasattr(value, 'item') and not isinstance(value, (str, int, float, bool)):
        return value.item()                       # numpy scalars
    return value


def _octet(value):
    """A single `byte` field (rclpy: bytes of length 1) as its integer."""
    return value[0] if isinstance(value, list) and len(value) == 1 else value


class _Dumper(yaml.SafeDumper):
    """Floats always with a decimal point (as ros2 topic echo), nan/inf readable."""


def _float(dumper, value):
    if math.isnan(value):
        text = '.nan'
    elif math.isinf(value):
        text = '.inf' if value > 0 else '-.inf'
    else:
        text = repr(value)
        if '.' not in text and 'e' not in text:
            text += '.0'
    return dumper.represent_scalar('tag:yaml.org,2002:float', text)


_Dumper.add_representer(float, _float)


def to_yaml(message) -> str:
    """The YAML text of a message (block style, fields in message order)."""
    return yaml.dump(to_plain(message), Dumper=_Dumper, sort_keys=False,
                     default_flow_style=False, allow_unicode=True)

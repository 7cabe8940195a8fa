"""Locate the package's data (config/, urdf/) in a source checkout, a pip or a colcon install."""
import sys
from pathlib import Path

from .errors import ConfigError

_PACKAGE = 'srbmpc_ros'


def share_dir() -> Path:
    """The folder holding config/ and urdf/: the source tree, or share/srbmpc_ros of an install."""
    source = Path(__file__).resolve().parents[1]
    if (source / 'config' / 'robots').is_dir():
        return source
    candidates = [Path(sys.prefix) / 'share' / _PACKAGE]
    try:  # a colcon / ROS install
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(_PACKAGE)))
    except Exception:  # noqa: BLE001  (ament_index is optional; any failure means "not there")
        pass
    for candidate in candidates:
        if (candidate / 'config' / 'robots').is_dir():
            return candidate
    raise ConfigError(f'cannot find the {_PACKAGE} data folder (config/); looked in '
                      f'{[str(c) for c in [source, *candidates]]}')


def config_path(*parts: str) -> Path:
    """Path of a file under config/, e.g. config_path('robots', 'panther.yaml')."""
    return share_dir().joinpath('config', *parts)


def load_yaml(path, what: str = 'file'):
    """Parse a YAML file (libyaml's C loader where PyYAML has it: ~10x faster); a missing
    file or invalid YAML raises ConfigError naming the file."""
    import yaml
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f'{what} {str(path)!r} does not exist')
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    with open(path, encoding='utf-8') as stream:
        try:
            return yaml.load(stream, Loader=loader)
        except yaml.YAMLError as err:
            raise ConfigError(f'{path}: invalid YAML: {err}') from err

"""What a recording keeps beside the bag: the parameters of every node on the graph (through
each node's list_parameters / get_parameters services, without blocking the executor), the
robot description used, and the project's version and git commit.

Files (all YAML):
- parameters.yaml: `ros2 param dump` layout, `/node: {ros__parameters: {name: value}}` with
  dotted names kept flat (mpc_node has both `weights` and `weights.stage.p`, which nesting
  cannot hold; `--params-file` reads either form). Values are those when each node was
  first seen, updated by every /parameter_events change seen while recording. A parameter
  declared without a value (a typed empty array) has none to store: it is left out and
  listed in recording.yaml (`parameters_uninitialized`).
- robot.yaml: the robot description (config/robots/<robot>.yaml) named by the nodes'
  `robot` parameter.
- version.yaml: package, version, git commit ('unknown' outside a checkout), dirty flag.
"""
import subprocess
from collections import Counter
from pathlib import Path
from typing import Dict, List, Optional

import yaml
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import qos_profile_parameter_events

from .. import __version__

PARAMETERS_FILE = 'parameters.yaml'
ROBOT_FILE = 'robot.yaml'
VERSION_FILE = 'version.yaml'


def _plain(value):
    """Parameter values as YAML-friendly Python (lists, not array.array / numpy)."""
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return [_plain(v) for v in (value.tolist() if hasattr(value, 'tolist') else value)]
    if isinstance(value, bytes):
        return list(value)
    return value


class _NodeQuery:
    """The two service calls that read one node's parameters."""

    def __init__(self, node, fqn: str) -> None:
        self.fqn = fqn
        self.list_client = node.create_client(ListParameters, f'{fqn}/list_parameters')
        self.get_client = node.create_client(GetParameters, f'{fqn}/get_parameters')
        self.state = 'waiting'          # waiting -> listing -> getting -> done | failed
        self.tries = 0
        self.names: List[str] = []


class ParameterSnapshot:
    """Reads the parameters of every node on `node`'s graph, asynchronously.

    Call poll() from a timer of `node` (it starts queries for nodes not seen yet); the
    answers arrive through the executor that spins `node`, so nothing blocks. values:
    {node fqn: {name: value}}; changes: [{t_ns, node, name, value}] from /parameter_events.
    """

    def __init__(self, node, max_tries: int = 40) -> None:
        self.node = node
        self.max_tries = max_tries
        self.values: Dict[str, Dict[str, object]] = {}
        self.changes: List[dict] = []
        self.uninitialized: Dict[str, List[str]] = {}     # declared without a value
        self._queries: Dict[str, _NodeQuery] = {}
        self.on_update = None           # called (no arguments) whenever values change
        self._events = node.create_subscription(ParameterEvent, '/parameter_events',
                                                self._on_event, qos_profile_parameter_events)

    @property
    def pending(self) -> List[str]:
        """Nodes whose parameters are still being read."""
        return [q.fqn for q in self._queries.values() if q.state not in ('done', 'failed')]

    @property
    def failed(self) -> List[str]:
        return [q.fqn for q in self._queries.values() if q.state == 'failed']

    def poll(self) -> None:
        own = self.node.get_fully_qualified_name()
        for name, namespace in self.node.get_node_names_and_namespaces():
            fqn = namespace.rstrip('/') + '/' + name
            if fqn == own or name.startswith('_') or fqn in self._queries:
                continue
            self._queries[fqn] = _NodeQuery(self.node, fqn)
        for query in self._queries.values():
            if query.state == 'waiting':
                self._start(query)

    def _start(self, query: _NodeQuery) -> None:
        query.tries += 1
        if not (query.list_client.service_is_ready() and query.get_client.service_is_ready()):
            if query.tries >= self.max_tries:
                query.state = 'failed'
            return
        query.state = 'listing'
        future = query.list_client.call_async(ListParameters.Request(depth=0))
        future.add_done_callback(lambda f, q=query: self._listed(q, f))

    def _listed(self, query: _NodeQuery, future) -> None:
        result = future.result()
        if result is None:
            query.state = 'failed'
            return
        query.names = sorted(result.result.names)
        query.state = 'getting'
        future = query.get_client.call_async(GetParameters.Request(names=query.names))
        future.add_done_callback(lambda f, q=query: self._got(q, f))

    def _got(self, query: _NodeQuery, future) -> None:
        result = future.result()
        if result is None:
            query.state = 'failed'
            return
        if len(result.values) == len(query.names):
            self._store(query, {name: _plain(parameter_value_to_python(value))
                                for name, value in zip(query.names, result.values)})
            return
        # rclpy answers nothing at all when one name is declared without a value (a typed
        # empty array): ask name by name and keep the ones that have a value.
        query.state = 'one_by_one'
        query.values, query.remaining = {}, list(query.names)
        self._ask_next(query)

    def _ask_next(self, query: _NodeQuery) -> None:
        """One request at a time (a client keeps only its last 10 responses)."""
        if not query.remaining:
            self._store(query, dict(query.values))
            return
        name = query.remaining.pop(0)
        future = query.get_client.call_async(GetParameters.Request(names=[name]))
        future.add_done_callback(lambda f, q=query, n=name: self._got_one(q, n, f))

    def _got_one(self, query: _NodeQuery, name: str, future) -> None:
        result = future.result()
        if result is not None and len(result.values) == 1:
            query.values[name] = _plain(parameter_value_to_python(result.values[0]))
        else:
            self.uninitialized.setdefault(query.fqn, []).append(name)
        self._ask_next(query)

    def _store(self, query: _NodeQuery, values: dict) -> None:
        self.values[query.fqn] = values
        query.state = 'done'
        self._destroy(query)
        if self.on_update:
            self.on_update()

    def _on_event(self, event: ParameterEvent) -> None:
        params = self.values.get(event.node)
        t_ns = event.stamp.sec * 1_000_000_000 + event.stamp.nanosec
        for kind, entries in (('new', event.new_parameters), ('changed',
                                                               event.changed_parameters)):
            for entry in entries:
                value = _plain(parameter_value_to_python(entry.value))
                if params is not None:
                    params[entry.name] = value
                if kind == 'changed':
                    self.changes.append({'t_ns': t_ns, 'node': event.node, 'name': entry.name,
                                         'value': value})
        for entry in event.deleted_parameters:
            if params is not None:
                params.pop(entry.name, None)
            self.changes.append({'t_ns': t_ns, 'node': event.node, 'name': entry.name,
                                 'value': None})
        if (event.changed_parameters or event.deleted_parameters) and self.on_update:
            self.on_update()

    def _destroy(self, query: _NodeQuery) -> None:
        for client in (query.list_client, query.get_client):
            self.node.destroy_client(client)
        query.list_client = query.get_client = None

    def close(self) -> None:
        for query in self._queries.values():
            if query.list_client is not None:
                self._destroy(query)
        self.node.destroy_subscription(self._events)

    def dump(self) -> dict:
        """The `ros2 param dump` layout of every node read."""
        return {fqn: {'ros__parameters': dict(sorted(values.items()))}
                for fqn, values in sorted(self.values.items())}

    def robot(self) -> Optional[str]:
        """The `robot` parameter most nodes agree on (None: no node has one)."""
        robots = Counter(str(v['robot']) for v in self.values.values() if v.get('robot'))
        return robots.most_common(1)[0][0] if robots else None


def write_parameters(folder: Path, snapshot: ParameterSnapshot) -> None:
    _write_yaml(Path(folder) / PARAMETERS_FILE, snapshot.dump())


def write_robot(folder: Path, robot: Optional[str]) -> Optional[str]:
    """Copy the description of `robot` (a name or a YAML path) as robot.yaml; returns the
    reason when it cannot (None on success)."""
    if not robot:
        return 'no node has a robot parameter'
    from ..core.robot import robot_file
    from ..errors import ConfigError
    try:
        path = robot_file(robot)
    except ConfigError as err:
        return str(err)
    text = path.read_text(encoding='utf-8')
    header = f'# robot description {robot!r} used by the recorded nodes (from {path})\n'
    (Path(folder) / ROBOT_FILE).write_text(header + text, encoding='utf-8')
    return None


def version_info() -> dict:
    """The project's version and git commit ('unknown' when not run from a checkout)."""
    root = Path(__file__).resolve().parents[2]
    commit, dirty = 'unknown', None
    if (root / '.git').exists():
        try:
            commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                                    capture_output=True, text=True, timeout=10,
                                    check=True).stdout.strip() or 'unknown'
            status = subprocess.run(['git', '-C', str(root), 'status', '--porcelain',
                                     '--untracked-files=no'], capture_output=True, text=True,
                                    timeout=10, check=True).stdout
            dirty = bool(status.strip())
        except (OSError, subprocess.SubprocessError):
            commit, dirty = 'unknown', None
    return {'package': 'srbmpc_ros', 'version': __version__, 'git_commit': commit,
            'git_dirty': dirty}


def write_version(folder: Path) -> dict:
    info = version_info()
    _write_yaml(Path(folder) / VERSION_FILE, info)
    return info


def _write_yaml(path: Path, data) -> None:
    tmp = path.with_suffix(path.suffix + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream, sort_keys=False, default_flow_style=False)
    tmp.replace(path)

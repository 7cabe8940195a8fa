"""The stack's nodes as separate processes, as `ros2 run srbmpc_ros <node>` starts them
(`python -m srbmpc_ros.nodes.<node> --ros-args ...` here, where ros2cli does not exist):
start, kill, restart one, stop all. Every child gets the discovery settings these machines
need (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the caller's ROS_DOMAIN_ID, the Fast DDS
profile of config/ros/) and single-threaded BLAS."""
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from ..nodes.node_base import PARENT_PID_ENV

#: the tree this package is in: node children start there, so that `python -m` (which puts
#: the current folder first on sys.path) runs the same code as the caller
TREE = Path(__file__).resolve().parents[2]
PROFILE = TREE / 'config' / 'ros' / 'fastdds_fast_discovery.xml'


def node_command(name: str, parameters: Optional[dict] = None) -> List[str]:
    """The command line of one node process with `-p name:=value` for each parameter."""
    command = [sys.executable, '-m', f'srbmpc_ros.nodes.{name}']
    if parameters:
        command.append('--ros-args')
        for key, value in parameters.items():
            text = str(value).lower() if isinstance(value, bool) else str(value)
            command += ['-p', f'{key}:={text}']
    return command


def child_environment(env: Optional[dict] = None, *, fresh_domain: bool = False,
                      pythonpath: Optional[str] = None) -> dict:
    """A child's environment: localhost discovery, the fast-discovery Fast DDS profile,
    single-threaded BLAS; fresh_domain: a random ROS_DOMAIN_ID (1..100) and logs in a
    temporary folder; pythonpath: replaces PYTHONPATH (another tree's package)."""
    env = dict(os.environ if env is None else env)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('OPENBLAS_NUM_THREADS', '1')
    env.setdefault('OMP_NUM_THREADS', '1')
    if fresh_domain:
        env['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))
        env['ROS_LOG_DIR'] = env.get('ROS_LOG_DIR') or tempfile.mkdtemp(prefix='srbmpc_')
    if PROFILE.is_file():
        env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(PROFILE))
    if pythonpath is not None:
        env['PYTHONPATH'] = pythonpath
    return env


class Children:
    """Child processes in their own sessions, started in `cwd` (default: this tree); stop()
    always ends them (SIGINT, then SIGKILL to the whole process group after a grace period).
    stderr goes to temporary files (tail() reads their end)."""

    def __init__(self) -> None:
        self.processes: List[subprocess.Popen] = []

    def start(self, command: Sequence[str], env: dict, cwd: Path = TREE) -> subprocess.Popen:
        """Start a child; a node child ends when this process does (node_base.PARENT_PID_ENV:
        the thread that calls start must live as long as the child should)."""
        log = tempfile.TemporaryFile()
        env = {**env, PARENT_PID_ENV: str(os.getpid())}
        process = subprocess.Popen(list(command), env=env, cwd=str(cwd),
                                   stdout=subprocess.DEVNULL, stderr=log,
                                   start_new_session=True)
        process.log = log
        self.processes.append(process)
        return process

    def check(self) -> None:
        """Raise with the child's last stderr when one exited by itself."""
        for process in self.processes:
            if process.poll() is not None:
                raise RuntimeError(f'{" ".join(process.args)} exited with '
                                   f'{process.returncode}: {tail(process)}')

    def cpu_s(self) -> float:
        """CPU seconds (user + system) the running children have used so far (/proc)."""
        total = 0
        for process in self.processes:
            try:
                with open(f'/proc/{process.pid}/stat', encoding='ascii') as stream:
                    fields = stream.read().rsplit(')', 1)[1].split()
            except OSError:
                continue
            total += int(fields[11]) + int(fields[12])
        return total / os.sysconf('SC_CLK_TCK')

    def end(self, process: subprocess.Popen, sig: int = signal.SIGKILL) -> None:
        """Signal one child's process group, wait for it and forget it."""
        _signal_group(process, sig)
        process.wait(timeout=10)
        self._close(process)
        self.processes.remove(process)

    def stop(self, grace_s: float = 10.0) -> None:
        for process in self.processes:
            if process.poll() is None:
                _signal_group(process, signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for process in self.processes:
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            _signal_group(process, signal.SIGKILL)   # stragglers, and their children
            process.wait()
            self._close(process)
        self.processes = []

    @staticmethod
    def _close(process: subprocess.Popen) -> None:
        process.log_tail = tail(process)
        process.log.close()


def _signal_group(process: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(process.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def tail(process: subprocess.Popen, chars: int = 2000) -> str:
    """The end of a child's stderr (kept when it is stopped)."""
    if process.log.closed:
        return process.log_tail[-chars:]
    process.log.seek(0)
    return process.log.read().decode(errors='replace')[-chars:]


class NodeProcesses:
    """Named node processes. parameters: {node: {name: value}} used at every (re)start."""

    def __init__(self, parameters: Optional[Dict[str, dict]] = None,
                 env: Optional[dict] = None) -> None:
        self.parameters = parameters or {}
        self.env = child_environment(env)
        self.children = Children()
        self.processes: Dict[str, subprocess.Popen] = {}

    def start(self, name: str) -> subprocess.Popen:
        process = self.children.start(node_command(name, self.parameters.get(name)), self.env)
        self.processes[name] = process
        return process

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Kill one node the hard way (a crash: no clean shutdown)."""
        self.children.end(self.processes.pop(name), sig)

    def check(self) -> None:
        """Raise with the node's last stderr when a node exited by itself."""
        self.children.check()

    def stop(self) -> None:
        """SIGINT every node (a clean shutdown), then kill what is left."""
        self.children.stop()
        self.processes = {}

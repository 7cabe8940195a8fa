"""The stack's nodes as separate processes, as `ros2 run srbmpc_ros <node>` starts them
(`python -m srbmpc_ros.nodes.<node> --ros-args ...` here, where ros2cli does not exist):
start, kill, restart one, stop all. Every child gets the discovery settings these machines
need (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the caller's ROS_DOMAIN_ID, the Fast DDS
profile of config/ros/) and single-threaded BLAS."""
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional

_PROFILE = Path(__file__).resolve().parents[2] / 'config' / 'ros' / 'fastdds_fast_discovery.xml'


def node_command(name: str, parameters: Optional[dict] = None) -> List[str]:
    """The command line of one node process with `-p name:=value` for each parameter."""
    command = [sys.executable, '-m', f'srbmpc_ros.nodes.{name}']
    if parameters:
        command.append('--ros-args')
        for key, value in parameters.items():
            text = str(value).lower() if isinstance(value, bool) else str(value)
            command += ['-p', f'{key}:={text}']
    return command


def child_environment(env: Optional[dict] = None) -> dict:
    env = dict(os.environ if env is None else env)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('OPENBLAS_NUM_THREADS', '1')
    if _PROFILE.is_file():
        env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(_PROFILE))
    return env


class NodeProcesses:
    """Named node processes. parameters: {node: {name: value}} used at every (re)start."""

    def __init__(self, parameters: Optional[Dict[str, dict]] = None,
                 env: Optional[dict] = None) -> None:
        self.parameters = parameters or {}
        self.env = child_environment(env)
        self.processes: Dict[str, subprocess.Popen] = {}

    def start(self, name: str) -> subprocess.Popen:
        process = subprocess.Popen(node_command(name, self.parameters.get(name)), env=self.env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.processes[name] = process
        return process

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Kill one node the hard way (a crash: no clean shutdown)."""
        process = self.processes.pop(name)
        process.send_signal(sig)
        process.wait(timeout=10)

    def check(self) -> None:
        """Raise with the node's last stderr when a node exited by itself."""
        for name, process in self.processes.items():
            if process.poll() is not None:
                error = process.stderr.read().decode(errors='replace')[-2000:]
                raise RuntimeError(f'{name} exited with {process.returncode}: {error}')

    def stop(self) -> None:
        """SIGINT every node (a clean shutdown), then kill what is left."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in self.processes.values():
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.processes = {}

"""Helpers for the CLI tests: run a tool as a subprocess of this interpreter (with this
checkout first on the path) while a publisher node in this process keeps publishing."""
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.node import Node

ROOT = Path(__file__).resolve().parents[2]


class Tool:
    """A tool subprocess whose stdout/stderr are read by threads (a chatty tool never blocks
    on a full pipe); `out` / `err` hold what it printed so far."""

    def __init__(self, module: str, *args: str) -> None:
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join([str(ROOT), env.get('PYTHONPATH', '')])
        self.process = subprocess.Popen(
            [sys.executable, '-m', f'srbmpc_ros.tools.{module}', *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self._out, self._err = [], []
        self._threads = [threading.Thread(target=self._drain, args=(stream, sink), daemon=True)
                         for stream, sink in ((self.process.stdout, self._out),
                                              (self.process.stderr, self._err))]
        for thread in self._threads:
            thread.start()

    @staticmethod
    def _drain(stream, sink) -> None:
        for line in stream:
            sink.append(line)

    @property
    def out(self) -> str:
        return ''.join(self._out)

    @property
    def err(self) -> str:
        return ''.join(self._err)

    def poll(self):
        return self.process.poll()

    def send_signal(self, signum) -> None:
        self.process.send_signal(signum)

    def finish(self, timeout_s: float = 10.0):
        """(rc, stdout, stderr) once it exited (killed after timeout_s)."""
        try:
            self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=10)
        for thread in self._threads:
            thread.join(timeout=10)
        return self.process.returncode, self.out, self.err


def tool(module: str, *args: str) -> Tool:
    return Tool(module, *args)


class Publishers:
    """A node in its own context publishing on wall-clock timers while we wait."""

    def __init__(self, name: str = 'cli_test_publisher') -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def every(self, period_s: float, publisher, make):
        self.node.create_timer(period_s, lambda: publisher.publish(make()))

    def spin_until(self, condition, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.002)
        return condition()

    def spin_for(self, duration_s: float) -> None:
        self.spin_until(lambda: False, duration_s)

    def wait_exit(self, process: Tool, timeout_s: float):
        """Keep publishing until the tool exits; (rc, stdout, stderr)."""
        self.spin_until(lambda: process.poll() is not None, timeout_s)
        return process.finish(timeout_s=0.1)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

"""Node processes started by the tools end with the process that started them, also when it
is killed outright (SIGKILL: no cleanup runs), so a stopped benchmark or test leaves no node
running on (they took the CPU of later runs on this shared machine)."""
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

PARENT = r"""
import sys, time
from srbmpc_ros.tools.processes import Children, child_environment, node_command
children = Children()
child = children.start(node_command('gait_scheduler_node'), child_environment())
print(child.pid, flush=True)
time.sleep(600)
"""
#: wall budget for the orphan to go: a slow machine only takes longer, never fails faster
BUDGET_S = 60.0


def _alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
            return stream.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_a_node_child_ends_when_its_parent_is_killed():
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE,
                              text=True, env=dict(os.environ))
    try:
        child = int(parent.stdout.readline())
        deadline = time.monotonic() + BUDGET_S
        # the node is up (its rclpy init ran, where it asks to end with its parent)
        while not os.path.exists(f'/proc/{child}') and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        assert _alive(child)
        parent.kill()
        parent.wait(timeout=10)
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(child), 'the node outlived the process that started it'
    finally:
        if parent.poll() is None:
            parent.kill()
        try:
            os.kill(child, signal.SIGKILL)
        except (OSError, UnboundLocalError):
            pass

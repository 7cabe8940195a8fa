"""One wiring per backend: which nodes run, under which names, on which clock and in which
mode. bringup (one process) and launch/srbmpc.launch.py (separate processes) both take it
from here, so the two cannot differ. Pure Python (no rclpy).

    backend sim       default mode lockstep (sim time from the sim's /clock); realtime:
                      sim_node paced by the wall clock at real_time_factor, the nodes on
                      sim time, nothing waits.
    backend hardware  realtime on wall time (use_sim_time false); lockstep is refused
                      except for the hardware-in-the-loop rehearsal (hil), whose PyBullet
                      plant publishes /clock.

A node's robot wiring by hand: `ros2 run srbmpc_ros <node> --ros-args -p mode:=realtime
-p use_sim_time:=false`.
"""
from dataclasses import dataclass
from typing import Dict, Tuple

from ..errors import ConfigError

BACKENDS = ('sim', 'hardware')
CONTROL_NODES = ('state_estimator_node', 'gait_scheduler_node', 'mpc_node',
                 'leg_controller_node')
BACKEND_NODES = {'sim': 'sim_node', 'hardware': 'hardware_interface_node'}


@dataclass(frozen=True)
class Wiring:
    """backend, mode, hil; nodes: executable (= node) names in start order; parameters:
    {node: {name: value}} that the wiring sets (use_sim_time, mode, robot)."""

    backend: str
    mode: str
    hil: bool
    nodes: Tuple[str, ...]
    parameters: Dict[str, Dict[str, object]]

    @property
    def use_sim_time(self) -> bool:
        return self.parameters[self.nodes[-1]]['use_sim_time']


def default_mode(backend: str, hil: bool = False) -> str:
    """lockstep for the simulators (sim, and the hil rehearsal's plant), realtime on a robot."""
    return 'lockstep' if backend == 'sim' or hil else 'realtime'


def wiring(backend: str = 'sim', mode: str = '', robot: str = 'panther',
           hil: bool = False) -> Wiring:
    """The wiring of a backend; mode '' means the backend's default. Raises ConfigError for
    an unknown backend or mode, hil without the hardware backend, and lockstep on hardware
    without hil."""
    if backend not in BACKENDS:
        raise ConfigError(f'backend must be one of {list(BACKENDS)}, got {backend!r}')
    mode = mode or default_mode(backend, hil)
    if mode not in ('lockstep', 'realtime'):
        raise ConfigError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
    if hil and backend != 'hardware':
        raise ConfigError("hil (the hardware-in-the-loop rehearsal) needs backend 'hardware'")
    if backend == 'hardware' and mode == 'lockstep' and not hil:
        raise ConfigError('backend hardware runs in realtime on the wall clock: a robot does '
                          'not wait for the controller (lockstep is only for the '
                          'hardware-in-the-loop rehearsal, hil:=true)')
    # sim time wherever a simulator owns the clock (the sim, or the hil plant)
    use_sim_time = backend == 'sim' or hil
    nodes = (BACKEND_NODES[backend],) + CONTROL_NODES
    parameters = {name: {'use_sim_time': use_sim_time, 'mode': mode, 'robot': robot}
                  for name in nodes}
    # in simulation the legs hold the standing angles while an input is missing, so the
    # stack resumes when the node comes back; a robot damps (and needs an explicit enable)
    parameters['leg_controller_node']['safe_behavior'] = 'hold' if backend == 'sim' else 'damp'
    return Wiring(backend, mode, hil, nodes, parameters)

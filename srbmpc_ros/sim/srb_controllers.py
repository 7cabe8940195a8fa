"""Controllers the single-rigid-body simulator drives: MPC or open loop, per reference kind.

Each has: contact(t) -> (4,) bool; touchdown_point(t, state, leg) -> (3,) world;
tick(t, state, feet) -> Tick; reference_at(t_tick, taus) -> (p, v, R, w) arrays;
normal(point) -> (3,) ground normal; ground.
"""
from dataclasses import dataclass

import numpy as np

from ..core.footholds import Ground
from ..core.gait import load_gait
from ..core.locomotion import GaitMpc, mpc_settings_for
from ..core.mpc import STATUS_NO_QP, project_forces
from ..core.qp_problem import contact_rows
from ..core.robot import RobotModel
from ..core.srb_dynamics import RigidBodyState
from .scenario import Scenario


@dataclass(frozen=True)
class Tick:
    """forces_world: (4, 3) held over the MPC step; status as MpcOutput (0 solved; open
    loop: -1, no QP)."""

    forces_world: np.ndarray
    status: int
    solve_ms: float
    iterations: int


class GaitController:
    """Velocity command + periodic gait, under MPC or open loop (reference forces)."""

    def __init__(self, scenario: Scenario, robot: RobotModel):
        self.scenario = scenario
        self.robot = robot
        self.ground = Ground(scenario.slope_rad, scenario.mu)
        gait = load_gait(scenario.gait, scenario.gait_overrides)
        settings = mpc_settings_for(gait, horizon=scenario.horizon, dt_s=scenario.mpc_dt_s,
                                    formulation=scenario.formulation,
                                    vecr_variant=scenario.vecr_variant, mu=scenario.mu,
                                    fz_max_factor=scenario.fz_max_factor,
                               fz_max_n=scenario.fz_max_n)
        self.dt_s = settings.dt_s
        self.core = GaitMpc(robot, gait, scenario.weights, settings, self.ground)
        self._last_output = None

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.core.reset(t, state)

    def contact(self, t: float) -> np.ndarray:
        return self.core.gait.contact_plan(t, self.dt_s, 1)[0]

    def touchdown_point(self, t: float, state: RigidBodyState, leg: int) -> np.ndarray:
        return self.core.footholds(t, state, self.scenario.command(t))[leg]

    def normal(self, point: np.ndarray) -> np.ndarray:
        return self.ground.normal(point[0])

    def tick(self, t: float, state: RigidBodyState, feet: np.ndarray) -> Tick:
        command = self.scenario.command(t)
        self._command = command
        out = self.core.update(t, state, feet, command)
        if self.scenario.controller == 'open_loop':
            contact = out.contact_plan[0]
            rows = contact_rows([self.normal(f) for f in feet], self.scenario.mu)
            f_max = np.where(contact, 1e9, 0.0)
            forces = project_forces(out.reference.u_world[0], contact, rows,
                                    np.zeros(4), f_max).reshape(4, 3)
            return Tick(forces, STATUS_NO_QP, 0.0, 0)
        return Tick(out.mpc.forces_world, out.mpc.status, out.mpc.solve_ms,
                    out.mpc.iterations)

    def reference_at(self, t_tick: float, taus: np.ndarray):
        return self.core.reference.sample(t_tick, self._command, taus)


def make_controller(scenario: Scenario, robot: RobotModel):
    """The controller for a scenario's reference kind."""
    if scenario.reference == 'flip':
        from .flip_controller import FlipController
        return FlipController(scenario, robot)
    return GaitController(scenario, robot)

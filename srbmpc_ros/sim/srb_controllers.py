"""Controllers the single-rigid-body simulator drives: MPC or open loop, per reference kind.

Each has: contact(t) -> (4,) bool; touchdown_point(t, state, leg) -> (3,) world;
tick(t, state, feet) -> Tick; reference_at(t_tick, taus) -> (p, v, R, w) arrays;
normal(point) -> (3,) ground normal; ground (the simulated one); dt_s (the current tick
period); optionally prepare(t, state) (called first each tick), initial_state(),
initial_feet(state).

The gait controller runs the path of the ROS node stack: core.gait_scheduler (plan and
footholds from the state, the command and the estimated ground) -> core.ground_plane (the
plane through the feet) -> core.locomotion.GaitMpc (which takes that plan, those footholds
and that ground). A landing foot goes down on the simulated ground below the scheduler's
foothold, so what the MPC predicted is what the legs do.
"""
from dataclasses import dataclass

import numpy as np

from ..core.contact_plan import NS_PER_S
from ..core.footholds import Ground
from ..core.gait import load_gait
from ..core.gait_scheduler import GaitScheduler, SchedulerInputs
from ..core.ground_plane import GroundPlaneEstimator
from ..core.locomotion import GaitMpc, GaitMpcConfig, LocomotionInputs
from ..core.mpc import STATUS_NO_QP, MpcSettings, project_forces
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


def gait_mpc_config(scenario: Scenario) -> GaitMpcConfig:
    """What the scenario fixes for every gait: structure, constraints, optional horizon,
    MPC step and weights (None: each gait's preset)."""
    settings = MpcSettings(formulation=scenario.formulation,
                           vecr_variant=scenario.vecr_variant, mu=scenario.mu,
                           fz_max_factor=scenario.fz_max_factor, fz_max_n=scenario.fz_max_n)
    return GaitMpcConfig(settings, scenario.horizon, scenario.mpc_dt_s, scenario.weights)


class GaitController:
    """Velocity command + gait scheduler, under MPC or open loop (reference forces)."""

    def __init__(self, scenario: Scenario, robot: RobotModel):
        self.scenario = scenario
        self.robot = robot
        self.ground = Ground(scenario.slope_rad, scenario.mu)
        gait = load_gait(scenario.gait, scenario.gait_overrides)
        self.core = GaitMpc(robot, gait, gait_mpc_config(scenario))
        self.scheduler = GaitScheduler(robot, gait)
        self.estimator = None
        self._pending = list(scenario.gait_switches)
        self._scheduled = None
        self._landing = None           # the footholds of the last tick, where legs land
        self._contact = None

    @property
    def dt_s(self) -> float:
        return self.core.dt_s

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.core.reset(t, state)
        self.scheduler.reset(t)

    def initial_feet(self, state: RigidBodyState) -> np.ndarray:
        feet = self.scenario.initial_feet(self.robot, state, self.ground)
        self.estimator = GroundPlaneEstimator(feet)
        return feet

    def prepare(self, t: float, state: RigidBodyState) -> None:
        """The scheduler's plan and footholds for this tick (and a due gait switch)."""
        while self._pending and self._pending[0][0] <= t + 1e-9:
            self.scheduler.request_gait(self._pending.pop(0)[1])
        command = self.scenario.command(t)
        if self._scheduled is not None:
            self._landing = self._scheduled.footholds_world
        self._scheduled = self.scheduler.update(t, SchedulerInputs(
            state.p_world, state.v_world, state.R_world_body, command, self.estimator.plane))
        if self._scheduled.plan.gait != self.core.gait.name:
            self.core.set_gait(self.scheduler.gait)
        t_ns = int(round(t * NS_PER_S))
        self._contact = self._scheduled.plan.contact_sequence(t_ns, self.dt_s, 1)[0]

    def contact(self, t: float) -> np.ndarray:
        return self._contact

    def touchdown_point(self, t: float, state: RigidBodyState, leg: int) -> np.ndarray:
        """A leg landing now goes down below the foothold the last tick planned for it (the
        one the MPC used for it while it swung), on the simulated ground."""
        points = self._scheduled.footholds_world if self._landing is None else self._landing
        return self.ground.project(points[leg])

    def normal(self, point: np.ndarray) -> np.ndarray:
        return self.ground.normal(point[0])

    def tick(self, t: float, state: RigidBodyState, feet: np.ndarray) -> Tick:
        plane = self.estimator.update(t, feet, self._contact)
        out = self.core.update(t, LocomotionInputs(
            state, feet, self.scenario.command(t), self._scheduled.plan,
            self._scheduled.footholds_world, plane))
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
        return self.core.reference_at(t_tick, taus)


def make_controller(scenario: Scenario, robot: RobotModel):
    """The controller for a scenario's reference kind."""
    if scenario.reference == 'flip':
        from .flip_controller import FlipController
        return FlipController(scenario, robot)
    return GaitController(scenario, robot)

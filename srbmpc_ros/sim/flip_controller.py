"""The back flip with twist (Sec. III-A-3) for the single-rigid-body simulator.

The reference (config/flip/*.csv) was optimized for a 45 degree ramp. The run may use a
different real ramp (flip.slope_deg); the robot starts at rest on the real ramp, and the MPC
knows the real ramp's normals. Open loop applies the optimized forces held fixed in the ramp
frame: u_real = F_real F_ref^T u_ref for feet on the ramp (F: the ramp's contact frame).
"""
import numpy as np

from ..core import flip_reference as flip
from ..core.footholds import Ground
from ..core.mpc import STATUS_NO_QP, MpcSettings, project_forces
from ..core.qp_problem import contact_rows
from ..core.robot import RobotModel
from ..core.srb_dynamics import RigidBodyState
from ..core.trajectory_mpc import TrajectoryMpc
from ..resources import config_path
from .scenario import Scenario
from .srb_controllers import Tick


class FlipController:
    """MPC or open loop on the flip reference; see srb_controllers for the interface."""

    def __init__(self, scenario: Scenario, robot: RobotModel):
        self.scenario = scenario
        self.robot = robot
        options = scenario.flip
        self.reference = flip.FlipReference.load(
            config_path(options.get('file', 'flip/flip_twist_45.csv')))
        self.alpha_real = float(np.radians(options.get('slope_deg',
                                                       np.degrees(self.reference.alpha_rad))))
        self.ground = Ground(self.alpha_real, scenario.mu)
        self.dt_s = scenario.mpc_dt_s or 0.005
        settings = MpcSettings(horizon=scenario.horizon or 3, dt_s=self.dt_s,
                               formulation=scenario.formulation,
                               vecr_variant=scenario.vecr_variant, mu=scenario.mu,
                               fz_max_factor=scenario.fz_max_factor,
                               fz_max_n=scenario.fz_max_n)
        self.core = TrajectoryMpc(robot, self.reference, scenario.weights, settings,
                                  self.ground)
        self.x_contact = float(self.reference.metadata.get('x_contact_m', 0.15))

    def initial_state(self) -> RigidBodyState:
        return flip.initial_state(self.alpha_real, self.robot, self.x_contact)[0]

    def initial_feet(self, state: RigidBodyState) -> np.ndarray:
        return flip.initial_state(self.alpha_real, self.robot, self.x_contact)[1]

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.core.reset(t, state)

    def contact(self, t: float) -> np.ndarray:
        return self.reference.at(t + 0.5 * self.dt_s).contact

    def touchdown_point(self, t: float, state: RigidBodyState, leg: int) -> np.ndarray:
        """A landing foot goes where the reference puts it relative to the body (its offset
        from the reference CoM, in the reference body frame, applied to the actual body),
        projected onto the real ground."""
        foot = self.reference.at(t + 0.5 * self.dt_s).feet[leg]   # the row that lands it
        pose = self.reference.at(t)
        offset_body = pose.R.T @ (foot - pose.p)
        return self.ground.project(state.p_world + state.R_world_body @ offset_body)

    def normal(self, point: np.ndarray) -> np.ndarray:
        return self.ground.normal(point[0])

    def tick(self, t: float, state: RigidBodyState, feet: np.ndarray) -> Tick:
        if self.scenario.controller == 'open_loop':
            return Tick(self._open_loop_forces(t, feet), STATUS_NO_QP, 0.0, 0)
        out = self.core.update(t, state, feet)
        return Tick(out.mpc.forces_world, out.mpc.status, out.mpc.solve_ms,
                    out.mpc.iterations)

    def _open_loop_forces(self, t: float, feet: np.ndarray) -> np.ndarray:
        sample = self.reference.at(t + 0.5 * self.dt_s)
        forces = np.zeros((4, 3))
        for i in range(4):
            if not sample.contact[i]:
                continue
            frame_ref = flip.ground_frame(sample.feet[i, 0], self.reference.alpha_rad)
            frame_real = flip.ground_frame(feet[i, 0], self.alpha_real)
            forces[i] = frame_real @ frame_ref.T @ sample.u[i]
        # the real ground still limits them (friction, unilateral contact)
        rows = contact_rows([self.normal(f) for f in feet], self.scenario.mu)
        return project_forces(forces.ravel(), sample.contact, rows, np.zeros(4),
                              np.full(4, 1e9)).reshape(4, 3)

    def reference_at(self, t_tick: float, taus: np.ndarray):
        samples = [self.reference.at(t_tick + tau) for tau in np.asarray(taus)]
        return (np.array([s.p for s in samples]), np.array([s.v for s in samples]),
                np.array([s.R for s in samples]), np.array([s.w_body for s in samples]))

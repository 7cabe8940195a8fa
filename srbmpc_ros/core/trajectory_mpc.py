"""MPC tracking a time-indexed reference trajectory (the flip of Sec. III-A-3).

The reference object provides `at(t)` with fields p, v, R, w_body, u (4, 3 world), contact
(4,), feet (4, 3 world) — e.g. core.flip_reference.FlipReference. The MPC is told the real
ground (its contact normals), as a robot would sense it.
"""
from dataclasses import dataclass

import numpy as np

from .footholds import Ground
from .mpc import MpcController, MpcInputs, MpcOutput, MpcReference, MpcSettings
from .robot import RobotModel
from .srb_dynamics import RigidBodyState
from .weights import MpcWeights


@dataclass(frozen=True)
class TrajectoryMpcOutput:
    mpc: MpcOutput
    contact_plan: np.ndarray
    reference: MpcReference


def reference_window(reference, t: float, dt_s: float, horizon: int):
    """MpcReference for states at t + k dt (k = 1..N) and forces / contacts at the interval
    midpoints t + (k + 1/2) dt (k = 0..N-1). Returns (MpcReference, contact (N, 4))."""
    states = [reference.at(t + k * dt_s) for k in range(1, horizon + 1)]
    inputs = [reference.at(t + (k + 0.5) * dt_s) for k in range(horizon)]
    ref = MpcReference(np.array([s.p for s in states]), np.array([s.v for s in states]),
                       np.array([s.R for s in states]), np.array([s.w_body for s in states]),
                       np.array([s.u.ravel() for s in inputs]))
    return ref, np.array([s.contact for s in inputs])


class TrajectoryMpc:
    """MPC on a reference trajectory with its own contact schedule and feet."""

    def __init__(self, robot: RobotModel, reference, weights: MpcWeights,
                 settings: MpcSettings, ground: Ground):
        self.robot, self.reference_source, self.ground = robot, reference, ground
        self.settings = settings
        self.mpc = MpcController(robot, settings, weights)

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.mpc.reset(t)

    def update(self, t: float, state: RigidBodyState, feet_world: np.ndarray):
        """feet_world (4, 3): contact points of stance legs; swing rows are replaced by the
        reference's feet (where the legs will land)."""
        s = self.settings
        ref, plan = reference_window(self.reference_source, t, s.dt_s, s.horizon)
        # a swing leg's lever arm in the model: where the reference will put it down
        landing = self.reference_source.at(t + s.horizon * s.dt_s).feet
        feet = np.where(plan[0][:, None], np.asarray(feet_world, dtype=float), landing)
        normals = np.array([self.ground.normal(f[0]) for f in feet])
        out = self.mpc.update(t, MpcInputs(state, feet, plan, ref, normals, self.ground.mu))
        return TrajectoryMpcOutput(out, plan, ref)

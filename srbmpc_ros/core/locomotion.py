"""Periodic locomotion with the MPC: gait plan + velocity reference + footholds -> GRFs.

`GaitMpc.update(t, state, feet_world, command)` is what both the single-rigid-body
simulator and the ROS mpc_node call each MPC tick.
"""
from dataclasses import dataclass

import numpy as np

from . import so3
from .footholds import Ground, hips_world, raibert_foothold
from .gait import Gait
from .mpc import MpcController, MpcOutput, MpcReference, MpcInputs, MpcSettings
from .reference import Command, GaitProfile, VelocityReference
from .robot import RobotModel
from .srb_dynamics import RigidBodyState
from .weights import MpcWeights


@dataclass(frozen=True)
class GaitMpcOutput:
    """mpc: the tick's result; contact_plan: (N, 4); footholds: (4, 3) world (the next
    touchdown point of each swing leg, the current contact point of a stance leg)."""

    mpc: MpcOutput
    contact_plan: np.ndarray
    footholds_world: np.ndarray
    reference: MpcReference


def profile_for(gait: Gait, robot: RobotModel) -> GaitProfile:
    """The gait's vertical/pitch profile: impulse scaling for gaits with flight phases."""
    mode = str(gait.options.get('vertical_reference', 'static'))
    return GaitProfile(gait, robot, mode, float(gait.options.get('alpha_theta', 0.0)),
                       bool(gait.options.get('horizontal_reference', False)))


def mpc_settings_for(gait: Gait, **overrides) -> MpcSettings:
    """MPC settings from the gait preset's step and horizon, with overrides."""
    values = dict(horizon=gait.horizon, dt_s=gait.mpc_dt_s)
    values.update({k: v for k, v in overrides.items() if v is not None})
    return MpcSettings(**values)


class GaitMpc:
    """One periodic gait under MPC on the ground model (slope and friction known)."""

    def __init__(self, robot: RobotModel, gait: Gait, weights: MpcWeights,
                 settings: MpcSettings, ground: Ground = Ground()):
        self.robot, self.gait, self.ground = robot, gait, ground
        self.settings = settings
        self.mpc = MpcController(robot, settings, weights)
        self.reference = VelocityReference(robot, profile_for(gait, robot))

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.mpc.reset(t)
        self.reference.reset(t, state.p_world, so3.yaw_of(state.R_world_body))

    def set_gait(self, gait: Gait) -> None:
        """Switch gait (same MPC step and horizon: the QP structure stays)."""
        self.gait = gait
        self.reference.set_profile(profile_for(gait, self.robot))

    def footholds(self, t: float, state: RigidBodyState, command: Command) -> np.ndarray:
        """(4, 3) predicted touchdown points for every leg, given its time to touchdown."""
        v_des = self.reference.velocity_world(command)
        hips = hips_world(state.p_world, state.R_world_body, self.robot.hip_positions_body)
        lead = self.gait.time_to_touchdown(t)
        points = np.empty((4, 3))
        for i in range(4):
            hip_at_touchdown = hips[i] + lead[i] * v_des
            points[i] = self.ground.project(raibert_foothold(
                hip_at_touchdown, state.v_world, v_des, self.gait.stance_s, command.height_m,
                self.robot.gravity_mps2, self.gait.foothold_gain))
        return points

    def update(self, t: float, state: RigidBodyState, feet_world: np.ndarray,
               command: Command) -> GaitMpcOutput:
        """One tick. feet_world (4, 3): contact points of the stance legs (rows of swing legs
        are replaced by their predicted footholds)."""
        s = self.settings
        self.reference.advance(t, command)
        plan = self.gait.contact_plan(t, s.dt_s, s.horizon)
        predicted = self.footholds(t, state, command)
        feet = np.where(plan[0][:, None], np.asarray(feet_world, dtype=float), predicted)
        ref = self.reference.preview(t, command, s.dt_s, s.horizon, plan)
        normals = np.array([self.ground.normal(f[0]) for f in feet])
        out = self.mpc.update(t, MpcInputs(state, feet, plan, ref, normals, self.ground.mu))
        return GaitMpcOutput(out, plan, np.where(plan[0][:, None], feet, predicted), ref)

"""Periodic locomotion with the MPC: contact plan + footholds + ground + command -> GRFs.

`GaitMpc.update(t, LocomotionInputs)` is what both the single-rigid-body simulator and the
ROS mpc_node call each MPC tick. It takes the plan and the footholds of core.gait_scheduler
(the same ones the legs follow): the contact sequence is the plan read at the midpoints of
the MPC's steps, a leg swinging now acts in the model at its foothold, a stance leg at its
contact point; the friction cones use the normal of the ground it is given and the
references follow that ground (core.reference).

A gait switch (the plan names another gait, or set_gait) loads that gait's preset: MPC step
and horizon (the QP workspace is rebuilt when they change; the operating-point force carries
over), weights preset and reference profile; the planar reference (position and heading)
carries on, so it stays continuous. GaitMpcConfig says what a switch keeps: structure and
constraints, and optionally a fixed horizon, step or weights and per-term weight overrides.
"""
from dataclasses import dataclass, field, replace

import numpy as np

from . import so3
from .contact_plan import ContactPlan
from .gait import Gait, load_gait
from .ground_plane import GroundPlane
from .mpc import MpcController, MpcInputs, MpcOutput, MpcReference, MpcSettings
from .reference import Command, GaitProfile, VelocityReference
from .robot import RobotModel
from .srb_dynamics import RigidBodyState
from .weights import MpcWeights, load_weights, weights_with_overrides


@dataclass(frozen=True)
class GaitMpcConfig:
    """settings: formulation, solver and constraints (its horizon and dt_s are replaced by
    the gait's); horizon / dt_s: fixed for every gait when given; weights: fixed for every
    gait when given (else the gait's preset); weight_overrides: terms set on top of either
    ({'stage.R': [...], 'input': [...]}, see core.weights.weights_with_overrides)."""

    settings: MpcSettings = field(default_factory=MpcSettings)
    horizon: int | None = None
    dt_s: float | None = None
    weights: MpcWeights | None = None
    weight_overrides: dict = field(default_factory=dict)

    def settings_for(self, gait: Gait) -> MpcSettings:
        return replace(self.settings, horizon=self.horizon or gait.horizon,
                       dt_s=self.dt_s or gait.mpc_dt_s)

    def weights_for(self, gait: Gait) -> MpcWeights:
        base = self.weights if self.weights is not None else load_weights(gait.weights)
        return weights_with_overrides(base, self.weight_overrides)


@dataclass(frozen=True)
class LocomotionInputs:
    """One tick: the state; feet_world (4, 3) contact points of the stance legs (other rows
    are not read); the command; the scheduler's plan and footholds_world (4, 3); the ground."""

    state: RigidBodyState
    feet_world: np.ndarray
    command: Command
    plan: ContactPlan
    footholds_world: np.ndarray
    ground: GroundPlane = GroundPlane()


@dataclass(frozen=True)
class GaitMpcOutput:
    """mpc: the tick's result; contact_plan: (N, 4) the contact sequence used; feet_world
    (4, 3): the lever-arm points used (stance: contact point, swing: foothold); reference."""

    mpc: MpcOutput
    contact_plan: np.ndarray
    feet_world: np.ndarray
    reference: MpcReference


def profile_for(gait: Gait, robot: RobotModel) -> GaitProfile:
    """The gait's vertical/pitch profile: impulse scaling for gaits with flight phases."""
    mode = str(gait.options.get('vertical_reference', 'static'))
    return GaitProfile(gait, robot, mode, float(gait.options.get('alpha_theta', 0.0)),
                       bool(gait.options.get('horizontal_reference', False)))


def mpc_settings_for(gait: Gait, **overrides) -> MpcSettings:
    """MPC settings from the gait preset's step and horizon, with overrides (None: skip)."""
    values = dict(horizon=gait.horizon, dt_s=gait.mpc_dt_s)
    values.update({k: v for k, v in overrides.items() if v is not None})
    return MpcSettings(**values)


class GaitMpc:
    """The MPC of a periodic gait: reset(t, state), update(t, inputs), set_gait(gait),
    configure(config)."""

    def __init__(self, robot: RobotModel, gait: Gait, config: GaitMpcConfig = GaitMpcConfig()):
        self.robot, self.gait, self.config = robot, gait, config
        self.settings = config.settings_for(gait)
        self.weights = config.weights_for(gait)
        self.mpc = MpcController(robot, self.settings, self.weights)
        self.reference = VelocityReference(robot, profile_for(gait, robot))
        self.gait_switches = 0
        self._last = None          # (command, plan, ground) of the last tick, for logs

    @property
    def dt_s(self) -> float:
        """The MPC step (s) = the tick period, the current gait's unless fixed."""
        return self.settings.dt_s

    def reset(self, t: float, state: RigidBodyState) -> None:
        self.mpc.reset(t)
        self.reference.reset(t, state.p_world, so3.yaw_of(state.R_world_body))

    def configure(self, config: GaitMpcConfig) -> None:
        """New configuration (e.g. weight overrides), applied from the next tick."""
        self.config = config
        self._apply(self.gait)

    def set_gait(self, gait: Gait) -> None:
        """Switch to `gait`'s preset now (see the module docstring)."""
        self._apply(gait)
        self.reference.set_profile(profile_for(gait, self.robot))
        self.gait = gait
        self.gait_switches += 1

    def _apply(self, gait: Gait) -> None:
        settings = self.config.settings_for(gait)
        weights = self.config.weights_for(gait)
        if settings != self.settings:
            u_last = self.mpc._u_last
            self.mpc = MpcController(self.robot, settings, weights)
            self.mpc._u_last = None if u_last is None else u_last.copy()
        else:
            self.mpc.set_weights(weights)
        self.settings, self.weights = settings, weights

    def update(self, t: float, inputs: LocomotionInputs) -> GaitMpcOutput:
        """One tick at t (s). A plan naming another gait switches to it first (ConfigError
        if that gait is unknown)."""
        if inputs.plan.gait != self.gait.name:
            self.set_gait(load_gait(inputs.plan.gait))
        s = self.settings
        command = inputs.command.for_robot(self.robot)
        self.reference.advance(t, command)
        ref, contact = self.reference.preview(t, command, s.dt_s, s.horizon, inputs.plan,
                                              inputs.ground)
        feet = np.where(contact[0][:, None], np.asarray(inputs.feet_world, dtype=float),
                        np.asarray(inputs.footholds_world, dtype=float))
        normals = np.tile(inputs.ground.normal_world, (4, 1))
        out = self.mpc.update(t, MpcInputs(inputs.state, feet, contact, ref, normals))
        self._last = (command, inputs.plan, inputs.ground)
        return GaitMpcOutput(out, contact, feet, ref)

    def reference_at(self, t_tick: float, taus: np.ndarray):
        """(p, v, R, w) of the last tick's reference at t_tick + taus (for logs)."""
        command, plan, ground = self._last
        return self.reference.sample(t_tick, command, taus, plan, ground)

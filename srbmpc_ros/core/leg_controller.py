"""The leg layer between the MPC and the joints (pure numpy): stance legs turn the MPC's
ground reaction forces into joint torques through the leg Jacobians, swing legs track a
smooth swing curve to their foothold with a Cartesian PD plus a joint PD on its IK.

Per leg i, with the body estimate (p, v world; R world <- body; w body), q, qd the leg's
joints, r = FK(q) and J = dFK/dq (body frame):
- stance: tau = -J^T R^T f_i - kd_stance qd                     (f_i world, from the MPC)
- swing:  p_d, v_d from core.swing (world frame, lift-off point -> foothold + foot radius);
          r_d = R^T (p_d - p),  v_rd = R^T (v_d - v) - w x r_d    (desired foot, body frame)
          tau = J^T (Kp (r_d - r) + Kd (v_rd - J qd)) + kp_j (IK(r_d) - q) - kd_j qd
The result is the `effort` of a joint command with no position or velocity targets, so the
executing node applies it unchanged (see core.joint_command): tau = clamp(effort).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .leg_kinematics import NUM_JOINTS, LegKinematics, leg_slice, stance_torques
from .legs import NUM_LEGS
from .robot import RobotModel
from .swing import SwingTrajectory


@dataclass(frozen=True)
class LegControllerGains:
    """Gains of the leg layer (robot description `leg_controller`). Cartesian gains (3,)
    N/m and N s/m in the body frame; joint gains N m/rad and N m s/rad."""

    swing_apex_height_m: float = 0.05
    swing_kp_cartesian_npm: tuple = (300.0, 300.0, 300.0)
    swing_kd_cartesian_nspm: tuple = (6.0, 6.0, 6.0)
    swing_joint_kp: float = 5.0
    swing_joint_kd: float = 0.2
    stance_joint_kd: float = 0.1

    @staticmethod
    def from_robot(robot: RobotModel) -> 'LegControllerGains':
        section = dict(robot.description.get('leg_controller', {}) or {})
        known = set(LegControllerGains.__dataclass_fields__)
        unknown = sorted(set(section) - known)
        if unknown:
            raise ConfigError(f'robot {robot.name!r}: unknown leg_controller settings '
                              f'{unknown}; known: {sorted(known)}')
        for key in ('swing_kp_cartesian_npm', 'swing_kd_cartesian_nspm'):
            if key in section:
                section[key] = tuple(float(x) for x in section[key])
        return LegControllerGains(**section)


@dataclass(frozen=True)
class LegInputs:
    """One tick's inputs. q, qd (12,) joint order; p_world, v_world, w_body (3,) and
    R_world_body (3, 3) from the estimate; contact (4,) bool; swing_progress (4,) in [0, 1];
    swing_duration_s (4,); footholds_world (4, 3) ground points; forces_world (4, 3) GRFs."""

    q_rad: np.ndarray
    qd_radps: np.ndarray
    p_world: np.ndarray
    v_world: np.ndarray
    R_world_body: np.ndarray
    w_body: np.ndarray
    contact: np.ndarray
    swing_progress: np.ndarray
    swing_duration_s: np.ndarray
    footholds_world: np.ndarray
    forces_world: np.ndarray


class LegController:
    """Stance and swing torques. Keeps the lift-off point of each swing (reset(t) forgets)."""

    def __init__(self, kinematics: LegKinematics, gains: LegControllerGains,
                 foot_radius_m: float, torque_limit_nm: np.ndarray) -> None:
        self.kinematics = kinematics
        self.gains = gains
        self.foot_radius_m = float(foot_radius_m)
        self.torque_limit_nm = np.asarray(torque_limit_nm, dtype=float)
        if self.torque_limit_nm.shape != (NUM_JOINTS,):
            raise ConfigError(f'torque_limit_nm must have {NUM_JOINTS} entries')
        self._kp = np.asarray(gains.swing_kp_cartesian_npm, dtype=float)
        self._kd = np.asarray(gains.swing_kd_cartesian_nspm, dtype=float)
        self.reset(0.0)

    def reset(self, t_s: float) -> None:
        self._lift_off = [None] * NUM_LEGS

    def damping(self, qd_radps: np.ndarray, kd: float) -> np.ndarray:
        """Safe output: joint damping torques -kd qd (12,), clamped."""
        return np.clip(-kd * np.asarray(qd_radps, float), -self.torque_limit_nm,
                       self.torque_limit_nm)

    def update(self, t_s: float, x: LegInputs) -> np.ndarray:
        """Joint torques (12,) N m, clamped to the torque limits; never NaN."""
        g = self.gains
        q = np.asarray(x.q_rad, float)
        qd = np.asarray(x.qd_radps, float)
        R = np.asarray(x.R_world_body, float)
        tau = np.zeros(NUM_JOINTS)
        for i in range(NUM_LEGS):
            s = leg_slice(i)
            J = self.kinematics.jacobian(i, q[s])
            r = self.kinematics.foot_position(i, q[s])
            if x.contact[i]:
                self._lift_off[i] = None
                tau[s] = stance_torques(J, R, x.forces_world[i]) - g.stance_joint_kd * qd[s]
                continue
            if self._lift_off[i] is None:
                self._lift_off[i] = x.p_world + R @ r
            target = np.asarray(x.footholds_world[i], float) + [0.0, 0.0, self.foot_radius_m]
            curve = SwingTrajectory(self._lift_off[i], target, g.swing_apex_height_m,
                                    max(float(x.swing_duration_s[i]), 1e-3))
            sample = curve.sample(float(np.clip(x.swing_progress[i], 0.0, 1.0)))
            r_d = R.T @ (sample.p_world - x.p_world)
            v_rd = R.T @ (sample.v_world_mps - x.v_world) - np.cross(x.w_body, r_d)
            force = self._kp * (r_d - r) + self._kd * (v_rd - J @ qd[s])
            q_ik = self.kinematics.inverse(i, r_d)
            tau[s] = J.T @ force + g.swing_joint_kp * (q_ik - q[s]) - g.swing_joint_kd * qd[s]
        tau = np.where(np.isfinite(tau), tau, 0.0)
        return np.clip(tau, -self.torque_limit_nm, self.torque_limit_nm)

"""The leg layer between the MPC and the joints (pure numpy): stance legs turn the MPC's
ground reaction forces into joint torques through the leg Jacobians, swing legs track a
smooth swing curve to their foothold. It runs at the sensor rate (e.g. 500 Hz) and sends a
joint command (core.joint_command) that the executing backend applies at its own, faster
rate (1 kHz physics or CAN cycle): feed-forward torques plus position/velocity targets with
gains chosen per leg.

Per leg i, with the body estimate (p, v world; R world <- body; w body), q, qd the leg's
joints, r = FK(q) and J = dFK/dq (body frame):
- stance: effort = -J^T R^T f_i (f_i world, from the MPC); gains kp = 0 and kd =
          stance_joint_kd towards the joint velocity that keeps the foot still on the ground
          while the body moves at its low-passed velocity (v, w through a first-order filter,
          stance_damping_filter_s, 0: none): qd_des = s J^-1 (-R^T v_f - w_f x r), s =
          stance_damping_no_slip (1: the backend's damping acts on slip only; 0: towards
          qd = 0, which brakes the leg as the body moves over it, about 1 N m at 10 rad/s, and
          bends the force out of the friction cone when the MPC's is small). Towards the
          unfiltered estimate it would damp nothing (the estimate's velocity is the legs' own
          odometry), and mini_cheetah's light body then rocked on its heavy legs and fell;
          a force beyond the torque limits is scaled down as a whole (all joints of the leg
          by the same factor), so it keeps its direction and stays in the friction cone;
- swing:  p_d, v_d from core.swing (world frame, lift-off point -> foothold + foot radius);
          r_d = R^T (p_d - p),  v_rd = R^T (v_d - v) - w x r_d    (desired foot, body frame)
          effort = J^T (Kp (r_d - r) + Kd (v_rd - J qd))          (Cartesian PD, this rate)
          targets q_des = IK(r_d), qd_des = J(q_des)^-1 v_rd with gains swing_joint_kp/kd (joint
          PD at the backend's rate).
The backend computes tau = clamp(effort + kp (q_des - q) + kd (qd_des - qd)).
"""
from dataclasses import dataclass, field, replace
import numpy as np

from ..errors import ConfigError
from . import so3
from .joint_command import JointCommand
from .leg_kinematics import JOINTS_PER_LEG, NUM_JOINTS, LegKinematics
from .legs import NUM_LEGS
from .robot import RobotModel
from .swing import swing_samples


#: bound (rad/s) on a stance leg's no-slip joint velocity target (a stretched leg is singular)
STANCE_QD_LIMIT_RADPS = 30.0


@dataclass(frozen=True)
class LegControllerGains:
    """Gains of the leg layer (robot description `leg_controller`). Cartesian gains (3,)
    N/m and N s/m in the body frame; joint gains N m/rad and N m s/rad (sent with the
    command, applied by the backend)."""

    swing_kp_cartesian_npm: tuple = (300.0, 300.0, 300.0)
    swing_kd_cartesian_nspm: tuple = (6.0, 6.0, 6.0)
    swing_joint_kp: float = 5.0
    swing_joint_kd: float = 0.2
    stance_joint_kd: float = 0.1
    # stance damping target: this fraction of the no-slip joint velocity (1: damping acts on
    # slip only; 0: towards qd = 0, which also damps the body's motion over the feet, as a
    # robot whose stand needs joint damping, e.g. mini_cheetah at stance_joint_kd 2.0, does)
    stance_damping_no_slip: float = 1.0
    # time constant (s) of the body velocity that target follows (0: unfiltered): a light
    # body rocking on heavy legs (mini_cheetah, ~10 Hz) needs it damped, the gait's speed
    # passes; panther's bound needs it unfiltered (0.1 s: estimator velocity error 0.12 m/s)
    stance_damping_filter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ('swing_kp_cartesian_npm', 'swing_kd_cartesian_nspm'):
            value = tuple(float(x) for x in getattr(self, name))
            if len(value) != 3 or not all(np.isfinite(value)) or min(value) < 0.0:
                raise ConfigError(f'leg controller {name} must be 3 finite values >= 0, '
                                  f'got {getattr(self, name)!r}')
            object.__setattr__(self, name, value)
        for name in ('swing_joint_kp', 'swing_joint_kd', 'stance_joint_kd'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ConfigError(f'leg controller {name} must be finite and >= 0, got '
                                  f'{value!r}')
        if not (np.isfinite(self.stance_damping_filter_s)
                and 0.0 <= self.stance_damping_filter_s <= 1.0):
            raise ConfigError(f'leg controller stance_damping_filter_s must be in [0, 1] s, '
                              f'got {self.stance_damping_filter_s!r}')
        if not 0.0 <= self.stance_damping_no_slip <= 1.0:
            raise ConfigError(f'leg controller stance_damping_no_slip must be in [0, 1], got '
                              f'{self.stance_damping_no_slip!r}')

    @staticmethod
    def from_robot(robot: RobotModel) -> 'LegControllerGains':
        section = dict(robot.description.get('leg_controller', {}) or {})
        known = set(LegControllerGains.__dataclass_fields__)
        unknown = sorted(set(section) - known)
        if unknown:
            raise ConfigError(f'robot {robot.name!r}: unknown leg_controller settings '
                              f'{unknown}; known: {sorted(known)}')
        return LegControllerGains(**section)

    def with_values(self, **values) -> 'LegControllerGains':
        """A copy with some gains changed (validated)."""
        return replace(self, **values)


@dataclass(frozen=True)
class LegInputs:
    """One tick's inputs. q, qd (12,) joint order; p_world, v_world, w_body (3,) and
    R_world_body (3, 3) from the estimate; contact (4,) bool; swing_progress (4,) in [0, 1];
    swing_duration_s (4,); footholds_world (4, 3) ground points; forces_world (4, 3) GRFs;
    swing_height_m: apex above the higher end point (m; the gait preset's)."""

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
    swing_height_m: float = 0.06


@dataclass(frozen=True)
class LegOutput:
    """The joint command, and which legs had a non-finite result that was replaced by joint
    damping (nonfinite (4,) bool: a bug or a degenerate input, counted by the node), and which
    joints' effort was clamped to the torque limit (saturated (12,) bool)."""

    command: JointCommand
    nonfinite: np.ndarray = field(default_factory=lambda: np.zeros(NUM_LEGS, dtype=bool))
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS, dtype=bool))


class LegController:
    """Stance and swing commands. Keeps the lift-off point of each swing (reset(t) forgets)."""

    def __init__(self, kinematics: LegKinematics, gains: LegControllerGains,
                 foot_radius_m: float, torque_limit_nm: np.ndarray) -> None:
        self.kinematics = kinematics
        self.foot_radius_m = float(foot_radius_m)
        self.torque_limit_nm = np.asarray(torque_limit_nm, dtype=float)
        if self.torque_limit_nm.shape != (NUM_JOINTS,):
            raise ConfigError(f'torque_limit_nm must have {NUM_JOINTS} entries')
        self.set_gains(gains)
        self.reset(0.0)

    def set_gains(self, gains: LegControllerGains) -> None:
        """Live-tunable: takes effect at the next update."""
        self.gains = gains
        self._kp = np.asarray(gains.swing_kp_cartesian_npm, dtype=float)
        self._kd = np.asarray(gains.swing_kd_cartesian_nspm, dtype=float)

    def reset(self, t_s: float) -> None:
        self._lift_off = np.zeros((NUM_LEGS, 3))
        self._swinging = np.zeros(NUM_LEGS, dtype=bool)
        self._filtered = None       # (t_s, v_world, w_body) of the stance damping's filter

    def _low_pass(self, t_s: float, v_world: np.ndarray, w_body: np.ndarray):
        """(v, w) through the first-order filter of gains.stance_damping_filter_s (0: passed
        unchanged; the first sample after reset passes unchanged; a step back in time
        restarts it)."""
        tau = self.gains.stance_damping_filter_s
        if tau <= 0.0 or self._filtered is None or not t_s >= self._filtered[0]:
            self._filtered = (t_s, v_world, w_body)
        else:
            t0, v0, w0 = self._filtered
            a = (t_s - t0) / (tau + t_s - t0)
            self._filtered = (t_s, v0 + a * (v_world - v0), w0 + a * (w_body - w0))
        return self._filtered[1], self._filtered[2]

    def damping(self, q_rad: np.ndarray, kd: float) -> JointCommand:
        """Safe output: joint damping tau = -kd qd, applied by the backend at its rate."""
        q = np.asarray(q_rad, dtype=float)
        return JointCommand(np.zeros(NUM_JOINTS), q.copy(), np.zeros(NUM_JOINTS),
                            np.zeros(NUM_JOINTS), np.full(NUM_JOINTS, float(kd)))

    @staticmethod
    def hold(q_stand_rad: np.ndarray, kp: float, kd: float) -> JointCommand:
        """Safe output: joint PD to the standing angles (kp N m/rad, kd N m s/rad)."""
        return JointCommand(np.zeros(NUM_JOINTS), np.asarray(q_stand_rad, float).copy(),
                            np.zeros(NUM_JOINTS), np.full(NUM_JOINTS, float(kp)),
                            np.full(NUM_JOINTS, float(kd)))

    def update(self, t_s: float, x: LegInputs) -> LegOutput:
        """The joint command (effort clamped to the torque limits); never NaN."""
        g = self.gains
        q = np.asarray(x.q_rad, dtype=float)
        qd = np.asarray(x.qd_radps, dtype=float).reshape(NUM_LEGS, JOINTS_PER_LEG)
        R = np.asarray(x.R_world_body, dtype=float)
        p = np.asarray(x.p_world, dtype=float)
        contact = np.asarray(x.contact, dtype=bool)
        feet, J = self.kinematics.kinematics(q)
        # stance: -J^T R^T f (f R = (R^T f)^T row-wise)
        f_body = np.asarray(x.forces_world, dtype=float) @ R
        effort = -np.einsum('lij,li->lj', J, f_body)
        kp = np.zeros((NUM_LEGS, 3))
        kd = np.full((NUM_LEGS, 3), g.stance_joint_kd)
        q_des = q.reshape(NUM_LEGS, 3).copy()
        qd_des = np.zeros((NUM_LEGS, 3))
        swing = ~contact
        if contact.any() and g.stance_damping_no_slip > 0.0:
            # stance damping towards the joint velocity that keeps the foot still on the
            # ground: v_foot,body = -R^T v - w x r (not towards zero joint velocity, which
            # brakes the leg and bends its force out of the friction cone at speed), times
            # stance_damping_no_slip
            legs = np.flatnonzero(contact)
            v, w = self._low_pass(t_s, np.asarray(x.v_world, dtype=float),
                                  np.asarray(x.w_body, dtype=float))
            still = -v @ R - feet[legs] @ so3.hat(w).T
            qd_des[legs] = np.clip(g.stance_damping_no_slip * so3.solve3(J[legs], still),
                                   -STANCE_QD_LIMIT_RADPS, STANCE_QD_LIMIT_RADPS)
        starting = swing & ~self._swinging
        if starting.any():
            self._lift_off[starting] = p + feet[starting] @ R.T
        self._swinging = swing
        if swing.any():
            legs = np.flatnonzero(swing)
            target = np.asarray(x.footholds_world, dtype=float)[legs] + \
                [0.0, 0.0, self.foot_radius_m]
            p_d, v_d, _ = swing_samples(self._lift_off[legs], target, x.swing_height_m,
                                        np.maximum(np.asarray(x.swing_duration_s)[legs], 1e-3),
                                        np.asarray(x.swing_progress)[legs])
            r_d = (p_d - p) @ R
            # v_rd = R^T (v_d - v) - w x r_d  (rows: r_d @ hat(w)^T = w x r_d)
            v_rd = (v_d - np.asarray(x.v_world, dtype=float)) @ R - \
                r_d @ so3.hat(np.asarray(x.w_body, dtype=float)).T
            J_s = J[legs]
            v_foot = np.einsum('lij,lj->li', J_s, qd[legs])
            force = self._kp * (r_d - feet[legs]) + self._kd * (v_rd - v_foot)
            effort[legs] = np.einsum('lij,li->lj', J_s, force)
            q_des[legs] = self.kinematics.ik(r_d, legs)[0]
            # the curve's joint velocity: the Jacobian at the target, not at the measurement
            qd_des[legs] = so3.solve3(self.kinematics.jacobians(q_des)[legs], v_rd)
            kp[legs] = g.swing_joint_kp
            kd[legs] = g.swing_joint_kd
        bad = ~np.isfinite(np.concatenate([effort, q_des, qd_des], axis=1)).all(axis=1)
        if bad.any():      # replaced by joint damping on that leg, and reported
            effort[bad], q_des[bad], qd_des[bad], kp[bad] = 0.0, 0.0, 0.0, 0.0
            q_des[bad] = q.reshape(NUM_LEGS, 3)[bad]
            kd[bad] = max(g.stance_joint_kd, g.swing_joint_kd)
        # stance legs: scale the leg's torques together, so a force the actuators cannot
        # reach keeps its direction (inside the friction cone); swing legs: clipped
        limit = self.torque_limit_nm.reshape(NUM_LEGS, 3)
        ratio = np.max(np.abs(effort) / limit, axis=1)
        scale = np.where(contact & (ratio > 1.0), 1.0 / np.maximum(ratio, 1.0), 1.0)
        effort = effort.reshape(-1)
        saturated = np.abs(effort) > self.torque_limit_nm
        effort = np.clip((effort.reshape(NUM_LEGS, 3) * scale[:, None]).reshape(-1),
                         -self.torque_limit_nm, self.torque_limit_nm)
        return LegOutput(JointCommand(effort, q_des.reshape(-1), qd_des.reshape(-1),
                                      kp.reshape(-1), kd.reshape(-1)), bad, saturated)

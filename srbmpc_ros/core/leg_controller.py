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
import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ConfigError
from . import so3
from .joint_command import JointCommand
from .leg_kinematics import NUM_JOINTS, LegKinematics
from .legs import NUM_LEGS
from .robot import RobotModel
from .swing import swing_samples


#: bound (rad/s) on a stance leg's no-slip joint velocity target (a stretched leg is singular)
STANCE_QD_LIMIT_RADPS = 30.0


# contact mask (4 bools) -> (stance legs, swing legs)
_STANCE_SWING = {mask: (tuple(leg for leg in range(NUM_LEGS) if mask[leg]),
                        tuple(leg for leg in range(NUM_LEGS) if not mask[leg]))
                 for mask in itertools.product((False, True), repeat=NUM_LEGS)}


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
        if not np.all(np.isfinite(self.torque_limit_nm) & (self.torque_limit_nm > 0.0)):
            raise ConfigError(f'torque_limit_nm must be finite and > 0, got '
                              f'{self.torque_limit_nm.tolist()}')
        self.set_gains(gains)
        self.reset(0.0)

    def set_gains(self, gains: LegControllerGains) -> None:
        """Live-tunable: takes effect at the next update."""
        self.gains = gains
        self._kp = tuple(float(k) for k in gains.swing_kp_cartesian_npm)
        self._kd = tuple(float(k) for k in gains.swing_kd_cartesian_nspm)

    def reset(self, t_s: float) -> None:
        self._lift_off = [[0.0, 0.0, 0.0] for _ in range(NUM_LEGS)]     # world (m), per leg
        self._swinging = ()         # the legs swinging at the last update
        self._filtered = None       # (t_s, v_world, w_body) of the stance damping's filter

    def _low_pass(self, t_s: float, v_world: list, w_body: list):
        """(v, w) (3 floats each) through the first-order filter of
        gains.stance_damping_filter_s (0: passed unchanged; the first sample after reset
        passes unchanged; a step back in time restarts it)."""
        tau = self.gains.stance_damping_filter_s
        if tau <= 0.0 or self._filtered is None or not t_s >= self._filtered[0]:
            self._filtered = (t_s, list(v_world), list(w_body))
        else:
            t0, v0, w0 = self._filtered
            a = (t_s - t0) / (tau + t_s - t0)
            self._filtered = (t_s, [v0[i] + a * (v_world[i] - v0[i]) for i in range(3)],
                              [w0[i] + a * (w_body[i] - w0[i]) for i in range(3)])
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
        """The joint command (effort clamped to the torque limits); never NaN. Plain float
        arithmetic per leg (numpy costs ~1.5-5 us per call on arrays this small): one
        kinematics pass, one swing-curve, IK and target-Jacobian pass for the swing legs,
        one 3x3 solve pass, the command's arrays built once at the end."""
        g = self.gains
        q_arr = np.asarray(x.q_rad, dtype=float)
        feet_arr, J_arr = self.kinematics.kinematics(q_arr)
        feet, J = feet_arr.tolist(), J_arr.tolist()
        q = q_arr.reshape(-1).tolist()
        (R00, R01, R02), (R10, R11, R12), (R20, R21, R22) = \
            np.asarray(x.R_world_body, dtype=float).tolist()
        px, py, pz = np.asarray(x.p_world, dtype=float).tolist()
        vx, vy, vz = np.asarray(x.v_world, dtype=float).tolist()
        wx, wy, wz = np.asarray(x.w_body, dtype=float).tolist()
        contact = tuple(np.asarray(x.contact, dtype=bool).tolist())
        forces = np.asarray(x.forces_world, dtype=float).tolist()
        stance, swing = _STANCE_SWING[contact]
        # per leg (abad, pitch, knee); stance defaults: kp 0, kd stance_joint_kd, q_des = q
        effort = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        q_des = [q[0:3], q[3:6], q[6:9], q[9:12]]
        qd_des = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        kp = [0.0] * NUM_LEGS
        kd = [g.stance_joint_kd] * NUM_LEGS
        # the 3x3 systems J qd_des = foot velocity, solved together at the end
        systems, rhs, solved_legs = [], [], []
        for leg in stance:      # -J^T R^T f
            fx, fy, fz = forces[leg]
            b0 = fx * R00 + fy * R10 + fz * R20
            b1 = fx * R01 + fy * R11 + fz * R21
            b2 = fx * R02 + fy * R12 + fz * R22
            (a0, a1, a2), (c0, c1, c2), (d0, d1, d2) = J[leg]
            effort[leg] = [-(a0 * b0 + c0 * b1 + d0 * b2), -(a1 * b0 + c1 * b1 + d1 * b2),
                           -(a2 * b0 + c2 * b1 + d2 * b2)]
        no_slip = g.stance_damping_no_slip
        if stance and no_slip > 0.0:
            # stance damping towards the joint velocity that keeps the foot still on the
            # ground: v_foot,body = -R^T v - w x r (not towards zero joint velocity, which
            # brakes the leg and bends its force out of the friction cone at speed), times
            # stance_damping_no_slip
            (fvx, fvy, fvz), (fwx, fwy, fwz) = self._low_pass(t_s, (vx, vy, vz), (wx, wy, wz))
            nx, ny, nz = -fvx, -fvy, -fvz
            b0 = nx * R00 + ny * R10 + nz * R20
            b1 = nx * R01 + ny * R11 + nz * R21
            b2 = nx * R02 + ny * R12 + nz * R22
            for leg in stance:
                rx, ry, rz = feet[leg]
                systems.append(J[leg])
                rhs.append((b0 - (fwy * rz - fwz * ry), b1 - (fwz * rx - fwx * rz),
                            b2 - (fwx * ry - fwy * rx)))
                solved_legs.append(leg)
        swinging = self._swinging
        for leg in swing:
            if leg not in swinging:      # lift-off: p + R r
                rx, ry, rz = feet[leg]
                self._lift_off[leg] = [px + (R00 * rx + R01 * ry + R02 * rz),
                                       py + (R10 * rx + R11 * ry + R12 * rz),
                                       pz + (R20 * rx + R21 * ry + R22 * rz)]
        self._swinging = swing
        if swing:
            qd = np.asarray(x.qd_radps, dtype=float).reshape(-1).tolist()
            holds = np.asarray(x.footholds_world, dtype=float).tolist()
            durations = np.asarray(x.swing_duration_s, dtype=float).tolist()
            progress = np.asarray(x.swing_progress, dtype=float).tolist()
            radius = self.foot_radius_m
            lifts, lands, durations_s, phases = [], [], [], []
            for leg in swing:
                hx, hy, hz = holds[leg]
                lifts.append(self._lift_off[leg])
                lands.append((hx + 0.0, hy + 0.0, hz + radius))
                durations_s.append(max(durations[leg], 1e-3))
                phases.append(progress[leg])
            p_d, v_d, _ = swing_samples(lifts, lands, x.swing_height_m, durations_s, phases)
            (kx, ky, kz), (dx, dy, dz) = self._kp, self._kd
            targets, velocities = [], []
            for leg, (ax, ay, az), (ux, uy, uz) in zip(swing, p_d.tolist(), v_d.tolist()):
                ax, ay, az = ax - px, ay - py, az - pz
                ux, uy, uz = ux - vx, uy - vy, uz - vz
                # r_d = R^T (p_d - p), v_rd = R^T (v_d - v) - w x r_d
                r0 = ax * R00 + ay * R10 + az * R20
                r1 = ax * R01 + ay * R11 + az * R21
                r2 = ax * R02 + ay * R12 + az * R22
                s0 = (ux * R00 + uy * R10 + uz * R20) - (wy * r2 - wz * r1)
                s1 = (ux * R01 + uy * R11 + uz * R21) - (wz * r0 - wx * r2)
                s2 = (ux * R02 + uy * R12 + uz * R22) - (wx * r1 - wy * r0)
                (a0, a1, a2), (c0, c1, c2), (d0, d1, d2) = J[leg]
                rx, ry, rz = feet[leg]
                q0, q1, q2 = qd[3 * leg:3 * leg + 3]
                # Cartesian PD force, then J^T
                f0 = kx * (r0 - rx) + dx * (s0 - (a0 * q0 + a1 * q1 + a2 * q2))
                f1 = ky * (r1 - ry) + dy * (s1 - (c0 * q0 + c1 * q1 + c2 * q2))
                f2 = kz * (r2 - rz) + dz * (s2 - (d0 * q0 + d1 * q1 + d2 * q2))
                effort[leg] = [a0 * f0 + c0 * f1 + d0 * f2, a1 * f0 + c1 * f1 + d1 * f2,
                               a2 * f0 + c2 * f1 + d2 * f2]
                targets.append((r0, r1, r2))
                velocities.append((s0, s1, s2))
                kp[leg], kd[leg] = g.swing_joint_kp, g.swing_joint_kd
            for leg, angles in zip(swing, self.kinematics.ik(targets, swing)[0].tolist()):
                q_des[leg] = angles
            # the curve's joint velocity: the Jacobian at the target, not at the measurement
            J_des = self.kinematics.kinematics(q_des[0] + q_des[1] + q_des[2]
                                               + q_des[3])[1].tolist()
            for leg in swing:
                systems.append(J_des[leg])
            rhs += velocities
            solved_legs += swing
        if systems:
            limit = STANCE_QD_LIMIT_RADPS
            solution = so3.solve3_rows(systems, rhs)
            for n, leg in enumerate(solved_legs):
                e0, e1, e2 = solution[3 * n:3 * n + 3]
                if contact[leg]:
                    e0, e1, e2 = no_slip * e0, no_slip * e1, no_slip * e2
                    qd_des[leg] = [min(max(e0, -limit), limit), min(max(e1, -limit), limit),
                                   min(max(e2, -limit), limit)]
                else:
                    qd_des[leg] = [e0, e1, e2]
        # a non-finite leg is replaced by joint damping on that leg, and reported; stance
        # legs: the leg's torques scaled together, so a force the actuators cannot reach
        # keeps its direction (inside the friction cone); swing legs: clipped
        limits = self.torque_limit_nm.tolist()
        isfinite = math.isfinite
        bad, saturated, effort_out, kp_out, kd_out = [], [], [], [], []
        for leg in range(NUM_LEGS):
            e0, e1, e2 = effort[leg]
            values = effort[leg] + q_des[leg] + qd_des[leg]
            if not isfinite(sum(values)) and not all(map(isfinite, values)):
                bad.append(True)
                e0 = e1 = e2 = 0.0
                q_des[leg], qd_des[leg] = q[3 * leg:3 * leg + 3], [0.0, 0.0, 0.0]
                kp[leg], kd[leg] = 0.0, max(g.stance_joint_kd, g.swing_joint_kd)
            else:
                bad.append(False)
            l0, l1, l2 = limits[3 * leg:3 * leg + 3]
            sat = (abs(e0) > l0, abs(e1) > l1, abs(e2) > l2)
            saturated += sat
            if True in sat:         # else |e| / limit <= 1: neither scaled nor clipped
                if contact[leg]:
                    ratio = max(abs(e0) / l0, abs(e1) / l1, abs(e2) / l2)
                    if ratio > 1.0:
                        scale = 1.0 / ratio
                        e0, e1, e2 = e0 * scale, e1 * scale, e2 * scale
                e0, e1, e2 = min(max(e0, -l0), l0), min(max(e1, -l1), l1), min(max(e2, -l2), l2)
            effort_out += (e0, e1, e2)
            kp_out += (kp[leg],) * 3
            kd_out += (kd[leg],) * 3
        return LegOutput(
            JointCommand(np.array(effort_out, dtype=float),
                         np.array(q_des[0] + q_des[1] + q_des[2] + q_des[3], dtype=float),
                         np.array(qd_des[0] + qd_des[1] + qd_des[2] + qd_des[3], dtype=float),
                         np.array(kp_out, dtype=float), np.array(kd_out, dtype=float)),
            np.array(bad, dtype=bool), np.array(saturated, dtype=bool))

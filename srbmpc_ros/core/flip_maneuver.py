"""The back flip as a maneuver of the node stack (pure numpy): its contact plan and footholds
for the scheduler, its MPC settings, and its joint targets for the legs.

Time: the maneuver's clock tau = t - t0 (s), t0 the stamp of the first contact plan named
FLIP_GAIT (every consumer takes it from there: `FlipClock`); tau indexes the reference
(core.flip_reference.FlipReference, world frame = the simulator's world, the robot reset
to the reference's initial state). After the reference ends (tau >= duration) the
scheduler goes back to a stand.

Legs (per leg, by the plan's contact flag and tau):
- stance: the MPC's force through -J^T R^T f (core.leg_controller, unchanged) plus a joint
  PD: on the ramp (tau < touchdown) towards the IK of the reference's foot point in the
  actual body frame (`takeoff_kp`, `takeoff_kd`; kp 0 by default: in PyBullet any stiffness
  there, 1-5 N m/rad, doubled the orientation error at take-off), on the landing stance
  towards the landing angles (`landing_kp`, `landing_kd`: the landing impedance);
- flight: joint PD targets: the tucked pose, then from `extend_lead_s` before the
  touchdown a smooth blend to the landing angles (the IK of the reference's landing feet in
  the reference's body frame at touchdown).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .contact_plan import NS_PER_S, ContactPlan
from .flip_reference import FlipReference, ground_normal
from .footholds import Ground
from .joint_command import JointCommand
from .leg_kinematics import JOINTS_PER_LEG, NUM_JOINTS, LegKinematics
from .legs import NUM_LEGS
from .mpc import MpcSettings
from .robot import RobotModel

#: the gait name of the flip's contact plans
FLIP_GAIT = 'flip'
#: the flip's MPC (as the single-rigid-body scenarios flip_twist*.yaml): step, horizon,
#: normal force bound per foot as a multiple of m g (the optimization kept 2.5 m g)
FLIP_MPC_DT_S = 0.005
FLIP_MPC_HORIZON = 3
FLIP_FZ_MAX_WEIGHTS = 4.0
#: after the reference's end, the plan's last stance lasts this long (s; the stand follows)
_LAST_STANCE_S = 1.0


@dataclass(frozen=True)
class FlipLegSettings:
    """Joint targets of the flip's legs. tuck_rad (3,): ab/ad, hip pitch, knee of every leg
    in flight (URDF angles); extend_lead_s: the blend to the landing angles starts this long
    before touchdown and ends extend_end_s before it; gains in N m/rad and N m s/rad."""

    tuck_rad: tuple = (0.0, 1.3, -2.6)
    extend_lead_s: float = 0.06
    extend_end_s: float = 0.01
    flight_kp: float = 15.0
    flight_kd: float = 0.4
    takeoff_kp: float = 0.0
    takeoff_kd: float = 0.1
    landing_kp: float = 5.0
    landing_kd: float = 0.3

    def __post_init__(self) -> None:
        if len(self.tuck_rad) != JOINTS_PER_LEG or not np.all(np.isfinite(self.tuck_rad)):
            raise ConfigError(f'flip tuck_rad must be 3 finite angles, got {self.tuck_rad!r}')
        if not 0.0 <= self.extend_end_s < self.extend_lead_s:
            raise ConfigError(f'flip extend_lead_s ({self.extend_lead_s}) must exceed '
                              f'extend_end_s ({self.extend_end_s}) >= 0')
        for name in ('flight_kp', 'flight_kd', 'takeoff_kp', 'takeoff_kd', 'landing_kp',
                     'landing_kd'):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f'flip {name} must be >= 0, got {getattr(self, name)!r}')


def foot_centres_body(reference: FlipReference, k: int, foot_radius_m: float) -> np.ndarray:
    """(4, 3) foot-sphere centres of row k in the reference's body frame: the contact point
    plus the radius along its ground's normal, R_k^T (foot + r n - p_k)."""
    centres = reference.feet[k] + foot_radius_m * reference.normals_at_row(k)
    return (centres - reference.p[k]) @ reference.R[k]


def reference_joint_angles(reference: FlipReference, k: int, kinematics: LegKinematics,
                           foot_radius_m: float) -> np.ndarray:
    """(12,) joint angles putting the feet of row k where the reference has them (leg IK in
    the reference's body frame). Raises ConfigError if a foot is out of reach."""
    feet = foot_centres_body(reference, k, foot_radius_m)
    reach = kinematics.reachable_all(feet)
    if not np.all(reach):
        raise ConfigError(f'flip reference row {k}: legs {np.flatnonzero(~reach).tolist()} '
                          f'cannot reach their feet')
    return np.asarray(kinematics.inverse_all(feet), dtype=float)


def flip_mpc_settings(reference: FlipReference, robot: RobotModel, formulation: str = 'vecR',
                      solver: str = 'daqp') -> MpcSettings:
    """The flip's MPC: step FLIP_MPC_DT_S, horizon FLIP_MPC_HORIZON, the reference's mu,
    FLIP_FZ_MAX_WEIGHTS m g per foot."""
    return MpcSettings(horizon=FLIP_MPC_HORIZON, dt_s=FLIP_MPC_DT_S, formulation=formulation,
                       solver=solver, mu=reference.mu,
                       fz_max_n=FLIP_FZ_MAX_WEIGHTS * robot.weight_n)


class FlipClock:
    """t0 of the flip from the contact plans: the stamp of the first plan named FLIP_GAIT
    after one that was not (None while no flip runs)."""

    def __init__(self) -> None:
        self.t0_ns = None

    def observe(self, plan) -> None:
        """Take the plan in force (a ContactPlan or None)."""
        if plan is None or plan.gait != FLIP_GAIT:
            self.t0_ns = None
        elif self.t0_ns is None:
            self.t0_ns = int(plan.t_ns)

    def tau(self, t_ns: int) -> float:
        """tau (s) at t_ns; raises ConfigError when no flip runs."""
        if self.t0_ns is None:
            raise ConfigError('no flip is running (no contact plan named flip)')
        return (int(t_ns) - self.t0_ns) / NS_PER_S


class FlipManeuver:
    """The flip's plan, footholds and leg targets from its reference."""

    def __init__(self, reference: FlipReference, robot: RobotModel,
                 kinematics: LegKinematics, foot_radius_m: float,
                 legs: FlipLegSettings = FlipLegSettings()) -> None:
        self.reference = reference
        self.robot = robot
        self.legs = legs
        self.ground = Ground(reference.alpha_rad, reference.mu)
        contact = reference.contact
        flight = np.flatnonzero(~contact.any(axis=1))
        if flight.size == 0:
            raise ConfigError('flip reference has no flight phase')
        self.k_touchdown = int(flight[-1] + 1)
        if self.k_touchdown >= len(reference.t):
            raise ConfigError('flip reference ends in flight')
        self.t_touchdown_s = float(reference.t[self.k_touchdown])
        self.t_liftoff_s = float(reference.t[flight[0]])
        self.kinematics = kinematics
        self.foot_radius_m = float(foot_radius_m)
        self.q_landing = reference_joint_angles(reference, self.k_touchdown, kinematics,
                                                foot_radius_m)
        self.q_tuck = np.tile(np.asarray(legs.tuck_rad, dtype=float), NUM_LEGS)
        # per leg: the [start, end) of each constant-contact segment, on the rows' times
        self._segments = []
        dt = reference.dt
        for leg in range(NUM_LEGS):
            column = contact[:, leg]
            edges = [0] + [k for k in range(1, len(column)) if column[k] != column[k - 1]]
            starts = [float(reference.t[k]) for k in edges]
            ends = starts[1:] + [reference.duration + dt + _LAST_STANCE_S]
            self._segments.append([(a, b, bool(column[k]))
                                   for a, b, k in zip(starts, ends, edges)])

    @property
    def duration_s(self) -> float:
        return self.reference.duration

    def finished(self, tau_s: float) -> bool:
        return tau_s >= self.reference.duration

    # ---- the scheduler's side -------------------------------------------------------------
    def contact_at(self, tau_s: float):
        """(stance (4,) bool, progress (4,), duration_s (4,)) at tau (row convention of the
        reference: row k's contacts act on [t_k, t_k+1))."""
        stance, progress, duration = np.zeros(NUM_LEGS, bool), np.zeros(NUM_LEGS), \
            np.ones(NUM_LEGS)
        for leg, segments in enumerate(self._segments):
            for a, b, down in segments:
                if tau_s < b - 1e-9 or (a, b, down) == segments[-1]:
                    stance[leg], duration[leg] = down, b - a
                    progress[leg] = min(max((tau_s - a) / (b - a), 0.0), 1.0)
                    break
        return stance, progress, duration

    def plan(self, t0_ns: int, t_ns: int, step_ns: int, points: int) -> ContactPlan:
        """The flip's contact plan stamped t_ns (K = points samples step_ns apart)."""
        rows = [self.contact_at((t_ns + k * step_ns - t0_ns) / NS_PER_S)
                for k in range(points)]
        return ContactPlan(int(t_ns), FLIP_GAIT, int(step_ns),
                           np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                           np.array([r[2] for r in rows]))

    def footholds(self, tau_s: float, p_world: np.ndarray,
                  R_world_body: np.ndarray) -> np.ndarray:
        """(4, 3) ground points: a stance leg's reference foot; a leg before touchdown, the
        reference's landing foot relative to the body (its offset from the reference CoM in
        the reference body frame at touchdown, applied to the actual body), on the ground."""
        stance = self.contact_at(tau_s)[0]
        k = min(int(np.floor(max(tau_s, 0.0) / self.reference.dt + 1e-9)),
                len(self.reference.t) - 1)
        points = self.reference.feet[k].copy()
        if tau_s < self.t_touchdown_s:
            kt = self.k_touchdown
            offsets = (self.reference.feet[kt] - self.reference.p[kt]) @ self.reference.R[kt]
            landing = np.asarray(p_world, float) + offsets @ np.asarray(R_world_body, float).T
            for leg in np.flatnonzero(~stance):
                points[leg] = self.ground.project(landing[leg])
        return points

    def normals(self, feet_world: np.ndarray) -> np.ndarray:
        """(4, 3) ground normals under the feet (the ramp or the flat)."""
        return np.array([ground_normal(f[0], self.reference.alpha_rad) for f in feet_world])

    # ---- the legs' side -------------------------------------------------------------------
    def flight_targets(self, tau_s: float) -> np.ndarray:
        """(12,) joint targets of legs in flight: tuck, then the blend to the landing angles
        over [t_td - extend_lead_s, t_td - extend_end_s] (smoothstep)."""
        legs = self.legs
        a = self.t_touchdown_s - legs.extend_lead_s
        b = self.t_touchdown_s - legs.extend_end_s
        s = min(max((tau_s - a) / (b - a), 0.0), 1.0)
        s = s * s * (3.0 - 2.0 * s)
        return self.q_tuck + s * (self.q_landing - self.q_tuck)

    def takeoff_targets(self, tau_s: float, p_world: np.ndarray, R_world_body: np.ndarray,
                        q_rad: np.ndarray) -> np.ndarray:
        """(12,) joint angles putting each foot-sphere centre on the reference's foot point
        of tau's row (plus the radius along the ground normal) from the actual body pose; a
        leg that cannot reach keeps q_rad."""
        k = min(int(np.floor(max(tau_s, 0.0) / self.reference.dt + 1e-9)),
                len(self.reference.t) - 1)
        centres = self.reference.feet[k] + self.foot_radius_m * self.reference.normals_at_row(k)
        body = (centres - np.asarray(p_world, float)) @ np.asarray(R_world_body, float)
        q = np.array(q_rad, dtype=float).reshape(NUM_LEGS, JOINTS_PER_LEG)
        reach = self.kinematics.reachable_all(body)
        if np.any(reach):
            legs = np.flatnonzero(reach)
            q[legs] = self.kinematics.ik(body[legs], legs)[0]
        return q.reshape(-1)

    def leg_command(self, tau_s: float, stance: np.ndarray, command: JointCommand,
                    q_rad: np.ndarray, p_world: np.ndarray,
                    R_world_body: np.ndarray) -> JointCommand:
        """The leg controller's command with the flip's legs: flight legs get the flight
        targets (no feed-forward, flight gains); stance legs add the take-off or the landing
        impedance (see the module docstring)."""
        stance = np.asarray(stance, dtype=bool)
        per_joint = np.repeat(stance, JOINTS_PER_LEG)
        effort = np.array(command.effort_nm, dtype=float)
        q_des = np.array(command.q_des_rad if command.q_des_rad is not None
                         else q_rad, dtype=float)
        qd_des = np.array(command.qd_des_radps, dtype=float)
        kp = np.array(command.kp, dtype=float) if command.kp is not None \
            else np.zeros(NUM_JOINTS)
        kd = np.array(command.kd, dtype=float) if command.kd is not None \
            else np.zeros(NUM_JOINTS)
        flight = ~per_joint
        effort[flight] = 0.0
        q_des[flight] = self.flight_targets(tau_s)[flight]
        qd_des[flight] = 0.0
        kp[flight], kd[flight] = self.legs.flight_kp, self.legs.flight_kd
        if tau_s >= self.t_touchdown_s:
            q_des[per_joint] = self.q_landing[per_joint]
            kp[per_joint], kd[per_joint] = self.legs.landing_kp, self.legs.landing_kd
        else:
            q_des[per_joint] = self.takeoff_targets(tau_s, p_world, R_world_body,
                                                    q_rad)[per_joint]
            kp[per_joint], kd[per_joint] = self.legs.takeoff_kp, self.legs.takeoff_kd
        qd_des[per_joint] = 0.0
        return JointCommand(effort, q_des, qd_des, kp, kd)

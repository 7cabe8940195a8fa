"""References from a commanded body velocity and height (Sec. III-A), and gait profiles.

The planar reference is integrated from the start state and never reset from the measured
state: p_d(t) = p_0 + int Rz(yaw_d) [vx, vy] dt, yaw_d(t) = yaw_0 + int yaw_rate dt. It
follows the ground it is given (core.ground_plane.GroundPlane, estimated from the feet):
z_d = the ground's height under (x_d, y_d) + the commanded height (+ the gait's vertical
profile), R_d = the heading frame laid on the ground (x along the heading, z the ground
normal) times the gait's pitch profile. On flat ground z_d = height and R_d = Rz(yaw_d).

Gait profiles are read from the contact plan (each leg's own phase in its cycle: progress x
duty in stance, duty + progress x (1 - duty) in swing), not from absolute time, so they
follow the schedule through speed changes and gait switches. For gaits with flight phases
the vertical force reference comes from impulse scaling (Park, Wensing & Kim 2017): each
leg's stance carries m g T / 4 of impulse per cycle with a half-sine profile; for the bound a
pitch torque profile scaled by alpha_theta (our reading: a half-sine torque of peak
alpha_theta I_yy pi / 2 per leg pair, nose-up in the front stance and nose-down in the hind
stance) is integrated, like the vertical force, into periodic, zero-mean pitch and height
profiles. The integrals are linear, so they are tabulated per leg and summed over the legs.
"""
from dataclasses import dataclass, replace

import numpy as np

from .contact_plan import NS_PER_S, ContactPlan, PlanSamples
from .gait import Gait
from .ground_plane import GroundPlane
from .mpc import MpcReference
from .robot import RobotModel


@dataclass(frozen=True)
class Command:
    """Commanded body velocity: vx, vy in the heading frame (m/s), yaw rate (rad/s), and the
    body height above the ground under the robot (m; None: the robot's nominal height)."""

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    height_m: float | None = None

    def for_robot(self, robot: RobotModel) -> 'Command':
        """This command with the height filled in from the robot when it is None."""
        if self.height_m is not None:
            return self
        return replace(self, height_m=robot.nominal_height_m)


def ground_heading_frames(yaws: np.ndarray, normal_world: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations whose x axis is the heading (cos yaw, sin yaw, 0) laid on the
    plane of `normal_world` and whose z axis is that normal (Rz(yaw) on flat ground)."""
    n = np.asarray(normal_world, dtype=float)
    n = n / np.linalg.norm(n)
    yaws = np.atleast_1d(np.asarray(yaws, dtype=float))
    h = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
    x = h - (h @ n)[:, None] * n
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.column_stack([n[1] * x[:, 2] - n[2] * x[:, 1], n[2] * x[:, 0] - n[0] * x[:, 2],
                         n[0] * x[:, 1] - n[1] * x[:, 0]])
    return np.stack([x, y, np.broadcast_to(n, x.shape)], axis=2)


def rotations_y(angles: np.ndarray) -> np.ndarray:
    """(K, 3, 3) Ry(angle) for each angle (rad)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(c), 3, 3))
    out[:, 0, 0], out[:, 0, 2], out[:, 1, 1], out[:, 2, 0], out[:, 2, 2] = c, s, 1.0, -s, c
    return out


class GaitProfile:
    """Periodic vertical force, height and pitch profiles of a gait, tabulated per leg over
    the leg's own cycle phase.

    mode 'static': weight split over the stance feet, flat height and pitch.
    mode 'impulse': half-sine vertical impulses (and, for alpha_theta > 0, the pitch profile);
    horizontal: also a forward-force reference that makes each stance wrench produce the
    pitch torque profile (off by default: in our bound runs it made the orbit less regular).
    """

    def __init__(self, gait: Gait, robot: RobotModel, mode: str, alpha_theta: float = 0.0,
                 horizontal: bool = False, resolution_s: float = 5e-4):
        self.gait, self.robot, self.mode = gait, robot, mode
        self.alpha_theta = alpha_theta
        self.horizontal = horizontal
        if mode != 'impulse':
            return
        T = gait.period_s
        steps = len(np.arange(0.0, T, resolution_s))
        dt = T / steps
        phase = np.arange(steps) / steps
        stance = phase < gait.duty - 1e-9
        s = phase / gait.duty
        peak = robot.weight_n * T / 4.0 * np.pi / (2.0 * gait.stance_s)
        self._fz = np.where(stance, peak * np.sin(np.pi * s), 0.0)
        self._z, self._zdot = self._periodic_integral(
            self._fz / robot.mass_kg - robot.gravity_mps2 / 4.0, dt)
        # per-leg share of the pair's pitch torque; sign: front legs nose-up (-), hind (+)
        shape = alpha_theta * robot.inertia_body[1, 1] * np.pi / 2.0
        self._tau = np.where(stance, 0.5 * shape * np.sin(np.pi * s), 0.0)
        self._sign = np.where(robot.nominal_feet_body[:, 0] > 0.0, -1.0, 1.0)
        self._pitch, self._pitch_rate = self._periodic_integral(
            self._tau / robot.inertia_body[1, 1], dt)

    @staticmethod
    def _periodic_integral(acceleration, dt):
        """Zero-mean periodic position and velocity whose derivative is `acceleration`."""
        acceleration = acceleration - acceleration.mean()   # exact impulse balance
        velocity = np.cumsum(acceleration) * dt
        velocity -= velocity.mean()
        position = np.cumsum(velocity) * dt
        return position - position.mean(), velocity

    def leg_phase(self, samples: PlanSamples) -> np.ndarray:
        """(M, 4) each leg's phase in [0, 1) of its cycle (0 touchdown, duty lift-off)."""
        duty = self.gait.duty
        return np.where(samples.stance, samples.progress * duty,
                        duty + samples.progress * (1.0 - duty)) % 1.0

    def _lookup(self, table, samples):
        index = np.floor(self.leg_phase(samples) * len(table)).astype(int) % len(table)
        return table[index]

    def vertical_forces(self, samples: PlanSamples) -> np.ndarray:
        """(M, 4) reference normal forces (N)."""
        contact = np.asarray(samples.stance, dtype=bool)
        if self.mode != 'impulse':
            count = np.maximum(contact.sum(axis=1, keepdims=True), 1)
            return np.where(contact, self.robot.weight_n / count, 0.0)
        return np.where(contact, self._lookup(self._fz, samples), 0.0)

    def horizontal_forces(self, samples: PlanSamples) -> np.ndarray:
        """(M, 4) reference forward forces (N, heading frame): with `horizontal`, the forces
        that make each stance wrench produce the pitch torque profile (foot at (x, ., -h)
        from the CoM: tau_y = -h f_x - x f_z per foot)."""
        contact = np.asarray(samples.stance, dtype=bool)
        if self.mode != 'impulse' or not self.horizontal:
            return np.zeros(contact.shape)
        fz = self.vertical_forces(samples)
        torque = (self._sign * self._lookup(self._tau, samples)).sum(axis=1, keepdims=True)
        count = np.maximum(contact.sum(axis=1, keepdims=True), 1)
        x_feet = self.robot.nominal_feet_body[:, 0]
        return np.where(contact, -(torque / count + x_feet * fz) / self.robot.nominal_height_m,
                        0.0)

    def height_offset(self, samples: PlanSamples):
        """(z offset m, z rate m/s), each (M,)."""
        if self.mode != 'impulse':
            return np.zeros(len(samples.stance)), np.zeros(len(samples.stance))
        return (self._lookup(self._z, samples).sum(axis=1),
                self._lookup(self._zdot, samples).sum(axis=1))

    def pitch(self, samples: PlanSamples):
        """(pitch rad, pitch rate rad/s), each (M,); positive pitch is nose down."""
        if self.mode != 'impulse' or self.alpha_theta <= 0.0:
            return np.zeros(len(samples.stance)), np.zeros(len(samples.stance))
        return ((self._sign * self._lookup(self._pitch, samples)).sum(axis=1),
                (self._sign * self._lookup(self._pitch_rate, samples)).sum(axis=1))


class VelocityReference:
    """Integrates the command into the planar reference; builds the MPC reference."""

    def __init__(self, robot: RobotModel, profile: GaitProfile):
        self.robot = robot
        self.profile = profile
        self.reset(0.0, np.zeros(3), 0.0)

    def reset(self, t: float, p_world: np.ndarray, yaw: float) -> None:
        """Start the reference at the start state's planar position and heading."""
        self._t = t
        self._xy = np.array(p_world[:2], dtype=float)
        self._yaw = float(yaw)

    def set_profile(self, profile: GaitProfile) -> None:
        """A new gait's profile (a gait switch). During the handover each leg's phase is read
        from its own stance or swing as if it were the new gait's: of the ways tried (legs
        still in the old gait's stance or swing left out of the profile, or only legs that
        have stood a stance of the new gait), this one pitched and sagged least through
        trot -> bound -> trot switches at six switch times."""
        self.profile = profile

    def advance(self, t: float, command: Command) -> None:
        """Integrate the planar position and yaw to time t under `command` (midpoint rule)."""
        dt = t - self._t
        if dt <= 0.0:
            return
        yaw_mid = self._yaw + 0.5 * dt * command.yaw_rate
        c, s = np.cos(yaw_mid), np.sin(yaw_mid)
        self._xy += dt * np.array([c * command.vx - s * command.vy,
                                   s * command.vx + c * command.vy])
        self._yaw += dt * command.yaw_rate
        self._t = t

    @property
    def t(self) -> float:
        """The time (s) the planar reference was advanced to."""
        return self._t

    @property
    def yaw(self) -> float:
        return self._yaw

    def sample(self, t: float, command: Command, taus: np.ndarray, plan: ContactPlan,
               ground: GroundPlane):
        """Reference (p, v, R, w) at times t + taus (taus >= 0), the command held constant
        (its height filled in), the plan read at those times (held past its end), on
        `ground`. Call advance(t, command) first. Shapes: (K, 3), (K, 3), (K, 3, 3), (K, 3)."""
        command = command.for_robot(self.robot)
        tau = np.asarray(taus, dtype=float)
        yaw = self._yaw + command.yaw_rate * tau
        if abs(command.yaw_rate) > 1e-9:
            # exact integral of the rotating velocity
            r = command.yaw_rate
            sin_d = np.sin(yaw) - np.sin(self._yaw)
            cos_d = np.cos(yaw) - np.cos(self._yaw)
            dx = (command.vx * sin_d + command.vy * cos_d) / r
            dy = (-command.vx * cos_d + command.vy * sin_d) / r
        else:
            c, s = np.cos(self._yaw), np.sin(self._yaw)
            dx = tau * (c * command.vx - s * command.vy)
            dy = tau * (s * command.vx + c * command.vy)
        samples = plan.sample(int(round(t * NS_PER_S)) + np.round(tau * NS_PER_S), clamp=True)
        z_off, z_rate = self.profile.height_offset(samples)
        pitch, pitch_rate = self.profile.pitch(samples)
        xy = np.column_stack([self._xy[0] + dx, self._xy[1] + dy])
        vxy = np.column_stack([np.cos(yaw) * command.vx - np.sin(yaw) * command.vy,
                               np.sin(yaw) * command.vx + np.cos(yaw) * command.vy])
        gradient = np.array([ground.slope_x, ground.slope_y])
        p = np.column_stack([xy, ground.heights_at(xy) + command.height_m + z_off])
        v = np.column_stack([vxy, vxy @ gradient + z_rate])
        R = ground_heading_frames(yaw, ground.normal_world)
        if np.any(pitch != 0.0):
            R = R @ rotations_y(pitch)
        # body rate of R = A(yaw) Ry(pitch) (A: the ground heading frame), the yaw rate about
        # the world vertical: w = Ry^T A^T [0, 0, yaw_rate] + [0, pitch_rate, 0]
        up = np.einsum('kji,j->ki', R, np.array([0.0, 0.0, command.yaw_rate]))
        w = up + np.column_stack([np.zeros_like(pitch_rate), pitch_rate,
                                  np.zeros_like(pitch_rate)])
        return p, v, R, w

    def preview(self, t: float, command: Command, dt_s: float, horizon: int,
                plan: ContactPlan, ground: GroundPlane):
        """(MpcReference, contact (N, 4) bool): states at t + k dt (k = 1..N), forces and
        contact over the steps 0..N-1 read from the plan at their midpoints, the command held
        constant over the horizon. Call advance(t, command) first."""
        p, v, R, w = self.sample(t, command, np.arange(1, horizon + 1) * dt_s, plan, ground)
        samples = plan.sample(plan.step_times_ns(int(round(t * NS_PER_S)), dt_s, horizon),
                              clamp=True)
        fz = self.profile.vertical_forces(samples)
        fx = self.profile.horizontal_forces(samples)
        u = np.zeros((horizon, 4, 3))
        u[:, :, 0] = np.cos(self._yaw) * fx
        u[:, :, 1] = np.sin(self._yaw) * fx
        u[:, :, 2] = fz
        return MpcReference(p, v, R, w, u.reshape(horizon, 12)), samples.stance

"""References from a commanded body velocity and height (Sec. III-A), and gait profiles.

The planar reference is integrated from the start state and never reset from the measured
state: p_d(t) = p_0 + int Rz(yaw_d) [vx, vy] dt, yaw_d(t) = yaw_0 + int yaw_rate dt,
z_d = commanded height (+ the gait's vertical profile). For gaits with flight phases the
vertical force reference comes from impulse scaling (Park, Wensing & Kim 2017): each leg's
stance carries m g T / 4 of impulse per cycle with a half-sine profile; for the bound a pitch
torque profile scaled by alpha_theta (our reading: a half-sine torque of peak
alpha_theta I_yy pi / 2, nose-up in the front stance and nose-down in the hind stance, so the
pitch rate changes by alpha_theta T_stance per stance) is integrated, like the vertical force,
into periodic, zero-mean pitch and height profiles.
"""
from dataclasses import dataclass

import numpy as np

from . import so3
from .gait import Gait
from .mpc import MpcReference
from .robot import RobotModel


@dataclass(frozen=True)
class Command:
    """Commanded body velocity: vx, vy in the heading frame (m/s), yaw rate (rad/s), height."""

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    height_m: float = 0.2


class GaitProfile:
    """Periodic vertical force, height and pitch profiles of a gait, tabulated over a period.

    mode 'static': weight split over the stance feet, flat height and pitch.
    mode 'impulse': half-sine vertical impulses (and, for alpha_theta > 0, the pitch profile);
    horizontal: also a forward-force reference that makes each stance wrench produce the
    pitch torque profile (off by default: in our bound runs it made the orbit less regular).
    """

    def __init__(self, gait: Gait, robot: RobotModel, mode: str, alpha_theta: float = 0.0,
                 horizontal: bool = False, resolution_s: float = 5e-4):
        self.gait, self.robot, self.mode = gait, robot, mode
        self.alpha_theta = alpha_theta
        T = gait.period_s
        self._times = np.arange(0.0, T, resolution_s)
        steps = len(self._times)
        dt = T / steps
        fz = np.zeros((steps, 4))
        pitch_torque = np.zeros(steps)
        if mode == 'impulse':
            for k, t in enumerate(self._times):
                contact = gait.contact(t)
                s = gait.stance_progress(t)
                peak = robot.weight_n * T / 4.0 * np.pi / (2.0 * gait.stance_s)
                fz[k] = np.where(contact, peak * np.sin(np.pi * s), 0.0)
                if alpha_theta > 0.0:
                    front = contact[0] or contact[1]
                    hind = contact[2] or contact[3]
                    shape = alpha_theta * robot.inertia_body[1, 1] * np.pi / 2.0
                    if front and not hind:
                        pitch_torque[k] = -shape * np.sin(np.pi * s[0])
                    elif hind and not front:
                        pitch_torque[k] = shape * np.sin(np.pi * s[2])
            self._fz = fz
            # horizontal force making the stance wrench match the pitch torque profile:
            # tau_y = -h f_x - x f_z per foot (foot at (x, ., -h) from the CoM)
            count = np.maximum(fz.astype(bool).sum(axis=1, keepdims=True), 1)
            x_feet = robot.nominal_feet_body[:, 0]
            h = robot.nominal_height_m
            self._fx = np.where(fz > 0.0, -(pitch_torque[:, None] / count + x_feet * fz) / h,
                                0.0) if horizontal else np.zeros_like(fz)
            self._z, self._zdot = self._periodic_integral(fz.sum(axis=1) / robot.mass_kg
                                                          - robot.gravity_mps2, dt)
            self._pitch, self._pitch_rate = self._periodic_integral(
                pitch_torque / robot.inertia_body[1, 1], dt)
        else:
            self._fz = None

    @staticmethod
    def _periodic_integral(acceleration, dt):
        """Zero-mean periodic position and velocity whose derivative is `acceleration`."""
        acceleration = acceleration - acceleration.mean()   # exact impulse balance
        velocity = np.cumsum(acceleration) * dt
        velocity -= velocity.mean()
        position = np.cumsum(velocity) * dt
        return position - position.mean(), velocity

    def _lookup(self, table, t):
        index = np.floor(np.mod(np.asarray(t), self.gait.period_s) / self.gait.period_s
                         * len(self._times)).astype(int) % len(self._times)
        return table[index]

    def vertical_forces(self, times, contact) -> np.ndarray:
        """(len(times), 4) reference normal forces (N)."""
        contact = np.asarray(contact, dtype=bool)
        if self._fz is None:
            count = np.maximum(contact.sum(axis=1, keepdims=True), 1)
            return np.where(contact, self.robot.weight_n / count, 0.0)
        return np.where(contact, self._lookup(self._fz, times), 0.0)

    def horizontal_forces(self, times, contact) -> np.ndarray:
        """(len(times), 4) reference forward forces (N, heading frame)."""
        if self._fz is None:
            return np.zeros((len(times), 4))
        return np.where(np.asarray(contact, dtype=bool), self._lookup(self._fx, times), 0.0)

    def height_offset(self, times):
        """(z offset m, z rate m/s) at the given times."""
        if self._fz is None:
            return np.zeros(len(times)), np.zeros(len(times))
        return self._lookup(self._z, times), self._lookup(self._zdot, times)

    def pitch(self, times):
        """(pitch rad, pitch rate rad/s) at the given times; positive pitch is nose down."""
        if self._fz is None:
            return np.zeros(len(times)), np.zeros(len(times))
        return self._lookup(self._pitch, times), self._lookup(self._pitch_rate, times)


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
    def yaw(self) -> float:
        return self._yaw

    def velocity_world(self, command: Command) -> np.ndarray:
        c, s = np.cos(self._yaw), np.sin(self._yaw)
        return np.array([c * command.vx - s * command.vy, s * command.vx + c * command.vy, 0.0])

    def sample(self, t: float, command: Command, taus: np.ndarray):
        """Reference (p, v, R, w) at times t + taus (taus >= 0), the command held constant.
        Call advance(t, command) first. Shapes: (K, 3), (K, 3), (K, 3, 3), (K, 3)."""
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
        times = t + tau
        z_off, z_rate = self.profile.height_offset(times)
        pitch, pitch_rate = self.profile.pitch(times)
        p = np.column_stack([self._xy[0] + dx, self._xy[1] + dy, command.height_m + z_off])
        v = np.column_stack([np.cos(yaw) * command.vx - np.sin(yaw) * command.vy,
                             np.sin(yaw) * command.vx + np.cos(yaw) * command.vy, z_rate])
        R = np.array([so3.rot_z(a) @ so3.rot_y(b) for a, b in zip(yaw, pitch)])
        # body rate of R = Rz(yaw) Ry(pitch): w = Ry^T [0, 0, yaw_rate] + [0, pitch_rate, 0]
        w = np.column_stack([-np.sin(pitch) * command.yaw_rate, pitch_rate,
                             np.cos(pitch) * command.yaw_rate])
        return p, v, R, w

    def preview(self, t: float, command: Command, dt_s: float, horizon: int,
                contact: np.ndarray) -> MpcReference:
        """Reference at t + k dt (states k = 1..N) and forces over steps 0..N-1, assuming the
        command stays constant over the horizon. Call advance(t, command) first."""
        p, v, R, w = self.sample(t, command, np.arange(1, horizon + 1) * dt_s)
        force_times = t + (np.arange(horizon) + 0.5) * dt_s
        fz = self.profile.vertical_forces(force_times, contact)
        fx = self.profile.horizontal_forces(force_times, contact)
        u = np.zeros((horizon, 4, 3))
        u[:, :, 0] = np.cos(self._yaw) * fx
        u[:, :, 1] = np.sin(self._yaw) * fx
        u[:, :, 2] = fz
        return MpcReference(p, v, R, w, u.reshape(horizon, 12))

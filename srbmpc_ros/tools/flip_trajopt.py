"""Trajectory optimization of the back flip with twist off a slope (paper Sec. III-A-3).

Single-rigid-body model of srbmpc_ros/core/srb_dynamics.py (eq. 3, R as its 9 entries),
multiple shooting with one RK4 step per 5 ms interval and forces constant per interval,
solved with casadi + IPOPT (MUMPS); deterministic. Writes the reference CSV read by
srbmpc_ros.core.flip_reference.FlipReference and a metadata YAML next to it.

Schedule: four feet on the ramp [0, 0.1) s, hind feet [0.1, 0.2) s, flight [0.2, 0.5) s,
touchdown at 0.5 s on the flat ground with R = Rz(pi) (upright, facing away from the ramp),
CoM at nominal height over feet placed under the hips, then four feet on the flat ground
[0.5, 0.6) s, optimized too (braking the landing; not a hold), so every row satisfies the
dynamics. Constraints: friction pyramid and 0 <= f_n <= f_max in each foot's ground frame
(ramp frame for ramp feet), swing forces zero, stance feet fixed, hip-to-foot distance
<= reach, stance feet not above their hip along body z, CoM clearance above the ground in
flight, R(0.5) = Rz(pi).

Flight about the pitch axis: a torque-free body whose angular momentum stays near its
largest-inertia (pitch) axis keeps that axis near the fixed world momentum, so the body y
axis, which ends at -y world (R = Rz(pi)), must already point near -y at take-off: the half
twist is made on the ramp (mostly on the hind feet, which end up crossed under the body) and
the flight is a somersault with a bounded wobble. Stage 2 constrains the pitch share of the
body momentum, |L_y| >= pitch_fraction |L| (0.85), at every flight node. The normal force is
bounded at 2.5 m g per foot, below the 4 m g a controller may use, to leave it authority to
correct (with 2 m g a share of 0.85 is infeasible; with 4 m g, 0.9 is the limit and puts the
hind forces on both bounds, 0.95 is infeasible). The cost charges the off-pitch momentum in
flight, the force effort and its rate, and the residual motion at 0.6 s.

Usage: python -m srbmpc_ros.tools.flip_trajopt [--alpha-deg 45] [--out config/flip/...csv]
"""
import argparse
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from ..core import so3
from ..core.flip_reference import (csv_columns, initial_state, nominal_feet_world,
                                   ramp_normal, ramp_tangent)
from ..core.legs import LEGS, NUM_LEGS
from ..core.robot import DEFAULT_ROBOT, load_robot
from ..core.srb_dynamics import continuous_dynamics
from ..errors import ConfigError, SolverError

HIND = (2, 3)  # HL, HR in LEGS order


@dataclass(frozen=True)
class FlipProblem:
    """Parameters of the flip optimization (SI units, angles in rad)."""

    alpha_rad: float = float(np.radians(45.0))
    x_contact_m: float = 0.15
    dt_s: float = 0.005
    t_front_liftoff_s: float = 0.1
    t_hind_liftoff_s: float = 0.2
    t_touchdown_s: float = 0.5
    t_end_s: float = 0.6
    mu: float = 0.8
    fn_max_factor: float = 2.5        # f_n <= factor * m g per foot (below a 4 m g limit)
    reach_m: float = 0.27             # hip-to-foot distance bound
    leg_below_m: float = 0.0          # stance feet at least this far below the hip (body z)
    clearance_m: float = 0.1          # CoM above ground (ramp plane and flat) in flight
    landing_x_max_m: float = -0.02    # landing feet at x <= this (on the flat ground)
    w_max_radps: float = 40.0         # box bound on each body rate component
    weight_effort: float = 1.0        # sum dt |u / m g|^2
    weight_rate: float = 0.5          # sum |du / m g|^2 within a phase
    weight_axis: float = 10.0         # flight: off-pitch body momentum / reference momentum
    pitch_fraction: float = 0.85      # flight: |L_y| >= this |L| (body momentum), stage 2
    weight_final_v: float = 10.0      # |v(t_end)|^2
    weight_final_w: float = 0.5       # |w(t_end)|^2
    weight_final_R: float = 1.0       # 3 - tr(Rz(pi)^T R(t_end))

    def intervals(self) -> dict:
        """Interval index ranges of the phases."""
        def k(t):
            return int(round(t / self.dt_s))
        return {'four_ramp': (0, k(self.t_front_liftoff_s)),
                'hind_ramp': (k(self.t_front_liftoff_s), k(self.t_hind_liftoff_s)),
                'flight': (k(self.t_hind_liftoff_s), k(self.t_touchdown_s)),
                'four_flat': (k(self.t_touchdown_s), k(self.t_end_s))}

    def contact_schedule(self) -> np.ndarray:
        """(N, 4) bool: stance per interval, LEGS order."""
        ph = self.intervals()
        contact = np.zeros((ph['four_flat'][1], NUM_LEGS), dtype=bool)
        contact[slice(*ph['four_ramp'])] = True
        contact[slice(*ph['hind_ramp']), HIND[0]:HIND[1] + 1] = True
        contact[slice(*ph['four_flat'])] = True
        return contact


def _smooth(s):
    """Smoothstep 3 s^2 - 2 s^3 clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def guess_orientation(problem: FlipProblem, t: np.ndarray) -> np.ndarray:
    """Initial guess R(t) = R0 Rz(pi s(t)) Ry(beta(t)): twist on the ramp, pitch mostly in flight.

    R0 Rz(pi) Ry(2 pi - alpha) = Rz(pi) at touchdown; held after it.
    """
    a = problem.alpha_rad
    t1, t2, t3 = problem.t_front_liftoff_s, problem.t_hind_liftoff_s, problem.t_touchdown_s
    total = 2.0 * np.pi - a
    rate = total / ((t3 - t2) + 0.5 * (t2 - t1))     # quadratic spin-up on the hind feet
    beta = np.where(t < t1, 0.0, np.where(t < t2, 0.5 * rate * (t - t1) ** 2 / (t2 - t1),
                                          0.5 * rate * (t2 - t1) + rate * (t - t2)))
    beta = np.minimum(beta, total)
    twist = np.pi * _smooth(t / t2)
    return np.array([so3.rot_y(-a) @ so3.rot_z(tw) @ so3.rot_y(b) for tw, b in zip(twist, beta)])


def _hermite(p0, v0, p1, v1, T, tau):
    """Cubic Hermite position and acceleration at tau in [0, T]."""
    s = tau / T
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, \
        s**3 - s**2
    a00, a10, a01, a11 = (12 * s - 6) / T**2, (6 * s - 4) / T, (6 - 12 * s) / T**2, \
        (6 * s - 2) / T
    pos = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    acc = a00 * p0 + a10 * v0 + a01 * p1 + a11 * v1
    return pos, acc


def initial_guess(problem: FlipProblem, robot, x0, feet_ramp):
    """States (N+1, 18) and forces (N, 12) of a smooth, roughly consistent first guess."""
    ph = problem.intervals()
    n = ph['four_flat'][1]
    t = np.arange(n + 1) * problem.dt_s
    g = np.array([0.0, 0.0, robot.gravity_mps2])
    p0 = x0[0:3]
    p_to = p0 + np.array([-0.05, 0.0, 0.05])
    p_land = np.array([-0.3, 0.0, robot.nominal_height_m])
    t_fl = problem.t_touchdown_s - problem.t_hind_liftoff_s
    v_to = (p_land - p_to) / t_fl + 0.5 * g * t_fl
    v_land = v_to - g * t_fl
    t_land = problem.t_end_s - problem.t_touchdown_s
    p_rest = p_land + 0.5 * v_land * t_land * np.array([1.0, 1.0, 0.0])
    pos, acc = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    for k, tk in enumerate(t):
        if tk <= problem.t_hind_liftoff_s:
            pos[k], acc[k] = _hermite(p0, np.zeros(3), p_to, v_to, problem.t_hind_liftoff_s, tk)
        elif tk <= problem.t_touchdown_s:
            tau = tk - problem.t_hind_liftoff_s
            pos[k], acc[k] = p_to + v_to * tau - 0.5 * g * tau**2, -g
        else:
            v_land_xy = v_land * np.array([1.0, 1.0, 0.0])
            pos[k], acc[k] = _hermite(p_land, v_land_xy, p_rest, np.zeros(3), t_land,
                                      tk - problem.t_touchdown_s)
    vel = np.gradient(pos, problem.dt_s, axis=0)
    R = guess_orientation(problem, t)
    w = np.zeros((n + 1, 3))
    for k in range(n):
        w[k] = so3.log(R[k].T @ R[k + 1]) / problem.dt_s
    X = np.column_stack([pos, vel, np.array([so3.vec(Rk) for Rk in R]), w])
    X[0] = x0
    contact = problem.contact_schedule()
    U = np.zeros((n, 12))
    for k in range(n):
        legs = np.flatnonzero(contact[k])
        if legs.size:
            per_foot = np.maximum(robot.mass_kg * (acc[k] + g), 0.0) / legs.size
            for i in legs:
                U[k, 3 * i:3 * i + 3] = per_foot
    return X, U


def _casadi_dynamics(ca, robot):
    """casadi Function f(x, u, feet) of eq. (3), entry for entry as srb_dynamics does it."""
    x, u, feet = ca.SX.sym('x', 18), ca.SX.sym('u', 12), ca.SX.sym('feet', 12)
    p, v, w = x[0:3], x[3:6], x[15:18]
    R = ca.reshape(x[6:15], 3, 3)  # column-major, as so3.vec
    force, torque = ca.SX.zeros(3), ca.SX.zeros(3)
    for i in range(NUM_LEGS):
        ui = u[3 * i:3 * i + 3]
        force += ui
        torque += ca.cross(feet[3 * i:3 * i + 3] - p, ui)
    inertia = ca.DM(robot.inertia_body)
    w_dot = ca.solve(inertia, R.T @ torque - ca.cross(w, inertia @ w))
    v_dot = force / robot.mass_kg - ca.vertcat(0, 0, robot.gravity_mps2)
    hat_w = ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]),
                       ca.horzcat(-w[1], w[0], 0))
    xdot = ca.vertcat(v, v_dot, ca.reshape(R @ hat_w, 9, 1), w_dot)
    return ca.Function('srb', [x, u, feet], [xdot])


def _casadi_rk4(ca, f, dt):
    """One RK4 step of f with u and feet held: the integrator the unit test replays."""
    x, u, feet = ca.SX.sym('x', 18), ca.SX.sym('u', 12), ca.SX.sym('feet', 12)
    k1 = f(x, u, feet)
    k2 = f(x + 0.5 * dt * k1, u, feet)
    k3 = f(x + 0.5 * dt * k2, u, feet)
    k4 = f(x + dt * k3, u, feet)
    return ca.Function('rk4', [x, u, feet], [x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])


def landing_feet(p_touchdown, robot):
    """Landing feet: under the hips of the touchdown pose Rz(pi), on z = 0 (casadi too)."""
    R_land = so3.rot_z(np.pi)
    hips = robot.hip_positions_body @ R_land.T
    return [[p_touchdown[0] + hips[i, 0], p_touchdown[1] + hips[i, 1], 0.0]
            for i in range(NUM_LEGS)]


def solve(problem: FlipProblem, robot, verbose: bool = False, pitch_fraction=None,
          warm_start=None) -> dict:
    """Build and solve the NLP; returns nodes X (N+1, 18), forces U (N, 12), feet, stats."""
    try:
        import casadi as ca
    except ImportError as err:
        raise SolverError('flip_trajopt needs casadi (pip install -e .[trajopt])') from err
    state0, feet_ramp = initial_state(problem.alpha_rad, robot, problem.x_contact_m)
    x0 = state0.to_vector()
    ph = problem.intervals()
    n = ph['four_flat'][1]
    contact = problem.contact_schedule()
    mg = robot.weight_n
    f = _casadi_dynamics(ca, robot)
    step = _casadi_rk4(ca, f, problem.dt_s)

    opti = ca.Opti()
    X, U = opti.variable(18, n + 1), opti.variable(12, n)
    k_td = ph['four_flat'][0]
    feet_land = [ca.vertcat(*row) for row in landing_feet(X[0:3, k_td], robot)]
    frame_ramp = np.column_stack([ramp_tangent(problem.alpha_rad), [0, 1, 0],
                                  ramp_normal(problem.alpha_rad)])
    hips_b = robot.hip_positions_body
    fn_max = problem.fn_max_factor * mg

    def feet_of(k):
        if k < ph['hind_ramp'][1]:
            return [ca.DM(feet_ramp[i]) for i in range(NUM_LEGS)], frame_ramp
        if k >= k_td:
            return feet_land, np.eye(3)
        return [ca.DM.zeros(3) for _ in range(NUM_LEGS)], None

    opti.subject_to(X[:, 0] == x0)
    cost = 0
    for k in range(n):
        feet_k, frame = feet_of(k)
        opti.subject_to(X[:, k + 1] == step(X[:, k], U[:, k], ca.vertcat(*feet_k)))
        cost += problem.weight_effort * problem.dt_s * ca.sumsqr(U[:, k] / mg)
        if k > 0 and all(contact[k] == contact[k - 1]):
            cost += problem.weight_rate * ca.sumsqr((U[:, k] - U[:, k - 1]) / mg)
        for i in range(NUM_LEGS):
            ui = U[3 * i:3 * i + 3, k]
            if not contact[k, i]:
                opti.subject_to(ui == 0)
                continue
            local = ca.DM(frame.T) @ ui
            opti.subject_to(opti.bounded(0, local[2], fn_max))
            for j in (0, 1):
                opti.subject_to(opti.bounded(-problem.mu * local[2], local[j],
                                             problem.mu * local[2]))
            for node in (k, k + 1):
                R = ca.reshape(X[6:15, node], 3, 3)
                leg = feet_k[i] - (X[0:3, node] + R @ ca.DM(hips_b[i]))
                opti.subject_to(ca.sumsqr(leg) <= problem.reach_m ** 2)
                opti.subject_to(ca.dot(R[:, 2], leg) <= -problem.leg_below_m)

    normal = ramp_normal(problem.alpha_rad)
    ref_momentum = robot.inertia_body[1, 1] * (2 * np.pi - problem.alpha_rad) / \
        (problem.t_touchdown_s - problem.t_hind_liftoff_s)
    for k in range(ph['flight'][0] + 1, ph['flight'][1] + 1):
        p = X[0:3, k]
        opti.subject_to(p[2] >= problem.clearance_m)
        opti.subject_to(ca.dot(ca.DM(normal), p) >= problem.clearance_m)
        w = X[15:18, k]
        off_axis = ca.vertcat(robot.inertia_body[0, 0] * w[0], robot.inertia_body[2, 2] * w[2])
        cost += problem.weight_axis * problem.dt_s * ca.sumsqr(off_axis / ref_momentum)
    # Flight about the pitch axis: the pitch share of the body angular momentum stays above
    # pitch_fraction at every flight node (torque-free polhode kept near the stable y axis).
    if pitch_fraction is not None:
        for k in range(ph['flight'][0], ph['flight'][1] + 1):
            L = ca.DM(robot.inertia_body) @ X[15:18, k]
            opti.subject_to(L[1] ** 2 >= pitch_fraction ** 2 * ca.sumsqr(L))
    opti.subject_to(opti.bounded(-problem.w_max_radps, ca.vec(X[15:18, :]),
                                 problem.w_max_radps))

    # Touchdown: upright facing away from the ramp, nominal height, feet on the flat ground.
    R_d = ca.DM(so3.rot_z(np.pi))
    E = R_d.T @ ca.reshape(X[6:15, k_td], 3, 3)
    opti.subject_to(ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]) == 0)
    opti.subject_to(ca.trace(E) >= 2.9)
    opti.subject_to(X[2, k_td] == robot.nominal_height_m)
    for foot in feet_land:
        opti.subject_to(foot[0] <= problem.landing_x_max_m)

    E_end = R_d.T @ ca.reshape(X[6:15, n], 3, 3)
    cost += problem.weight_final_v * ca.sumsqr(X[3:6, n])
    cost += problem.weight_final_w * ca.sumsqr(X[15:18, n])
    cost += problem.weight_final_R * (3 - ca.trace(E_end))
    opti.minimize(cost)

    if warm_start is None:
        X_guess, U_guess = initial_guess(problem, robot, x0, feet_ramp)
        U_guess[~np.repeat(contact, 3, axis=1)] = 0.0
    else:
        X_guess, U_guess = warm_start
    opti.set_initial(X, X_guess.T)
    opti.set_initial(U, U_guess.T)
    opti.solver('ipopt', {'expand': True, 'print_time': False},
                {'max_iter': 3000, 'tol': 1e-9, 'constr_viol_tol': 1e-10,
                 'print_level': 5 if verbose else 0, 'sb': 'yes', 'linear_solver': 'mumps'})
    start = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError as err:
        stats = opti.stats()
        raise SolverError(f'IPOPT failed: {stats.get("return_status")} after '
                          f'{stats.get("iter_count")} iterations') from err
    wall = time.perf_counter() - start
    stats = sol.stats()
    X_sol, U_sol = np.array(sol.value(X)).T, np.array(sol.value(U)).T
    return {'X': X_sol, 'U': U_sol, 'feet_ramp': feet_ramp,
            'feet_land': np.array(landing_feet(X_sol[k_td, 0:3], robot)),
            'contact': contact, 'cost': float(sol.value(cost)),
            'stats': {'return_status': str(stats['return_status']),
                      'iterations': int(stats['iter_count']), 'wall_time_s': round(wall, 3),
                      'objective': float(sol.value(cost)),
                      'variables': int(opti.nx), 'constraints': int(opti.ng)}}


def solve_flip(problem: FlipProblem, robot, verbose: bool = False) -> dict:
    """Two deterministic stages: (1) from the smooth guess with the pitch axis only charged in
    the cost, (2) warm-started from (1) with the flight pitch-momentum share constrained to
    >= problem.pitch_fraction (a cold start with that constraint stalls as locally infeasible).
    """
    first = solve(problem, robot, verbose=verbose)
    second = solve(problem, robot, verbose=verbose, pitch_fraction=problem.pitch_fraction,
                   warm_start=(first['X'], first['U']))
    s1, s2 = first['stats'], second['stats']
    second['stats'] = {**s2, 'iterations': s1['iterations'] + s2['iterations'],
                       'wall_time_s': round(s1['wall_time_s'] + s2['wall_time_s'], 3),
                       'stage1': s1, 'stage2': dict(s2)}
    return second


def reference_table(problem: FlipProblem, robot, result: dict) -> np.ndarray:
    """Rows of the CSV (csv_columns order) from the solution."""
    X, U, contact = result['X'], result['U'].copy(), result['contact']
    U[~np.repeat(contact, 3, axis=1)] = 0.0  # swing forces: exactly 0 (IPOPT gives ~1e-15)
    n = U.shape[0]
    k_hind_off = problem.intervals()['hind_ramp'][1]
    rows = []
    for k in range(n + 1):
        ki = min(k, n - 1)
        R = so3.unvec(X[k, 6:15])
        feet = nominal_feet_world(X[k, 0:3], R, robot)
        for i in range(NUM_LEGS):
            if contact[ki, i]:
                feet[i] = result['feet_ramp'][i] if ki < k_hind_off else result['feet_land'][i]
        rows.append(np.concatenate([[k * problem.dt_s], X[k, 0:6], R.reshape(-1), X[k, 15:18],
                                    U[ki], contact[ki].astype(float), feet.reshape(-1)]))
    return np.array(rows)


def flight_sensitivity(problem: FlipProblem, robot, table: np.ndarray,
                       rate_error_radps: float = 0.1) -> list:
    """Touchdown orientation error (deg) after a take-off body-rate error of +-rate_error on
    each body axis, torque-free flight replayed with the numpy model (RK4 per interval)."""
    k_to, k_td = problem.intervals()['flight']
    R_td = table[k_td, 7:16].reshape(3, 3)  # row-major columns R11..R33
    x_to = np.concatenate([table[k_to, 1:7], so3.vec(table[k_to, 7:16].reshape(3, 3)),
                           table[k_to, 16:19]])
    no_force, no_feet = np.zeros(12), np.zeros((NUM_LEGS, 3))

    def f(x):
        return continuous_dynamics(x, no_force, no_feet, robot)
    errors = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            x = x_to.copy()
            x[15 + axis] += sign * rate_error_radps
            for _ in range(k_td - k_to):
                k1 = f(x)
                k2 = f(x + 0.5 * problem.dt_s * k1)
                k3 = f(x + 0.5 * problem.dt_s * k2)
                k4 = f(x + problem.dt_s * k3)
                x = x + problem.dt_s / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            R = so3.project(so3.unvec(x[6:15]))
            errors.append(round(float(np.degrees(so3.angle_between(R, R_td))), 3))
    return errors


def summary(problem: FlipProblem, robot, table: np.ndarray) -> dict:
    """Peak forces, rates, take-off and landing states, flight momentum axis."""
    ph = problem.intervals()
    u = table[:-1, 19:31].reshape(-1, NUM_LEGS, 3)
    w = table[:, 16:19]
    k_to, k_td = ph['flight']
    L = table[k_to + 1:k_td, 16:19] @ robot.inertia_body
    return {
        'peak_force_per_leg_n': {leg: round(float(np.linalg.norm(u[:, i], axis=1).max()), 2)
                                 for i, leg in enumerate(LEGS)},
        'peak_body_rate_radps': round(float(np.linalg.norm(w, axis=1).max()), 3),
        'takeoff_velocity_mps': np.round(table[k_to, 4:7], 4).tolist(),
        'takeoff_w_body_radps': np.round(table[k_to, 16:19], 4).tolist(),
        'touchdown_position_m': np.round(table[k_td, 1:4], 4).tolist(),
        'touchdown_velocity_mps': np.round(table[k_td, 4:7], 4).tolist(),
        'touchdown_w_body_radps': np.round(table[k_td, 16:19], 4).tolist(),
        'final_velocity_mps': np.round(table[-1, 4:7], 4).tolist(),
        'final_w_body_radps': np.round(table[-1, 16:19], 4).tolist(),
        'touchdown_error_deg_for_0p1_radps_takeoff_rate_error_+x-x+y-y+z-z':
            flight_sensitivity(problem, robot, table),
        'flight_min_pitch_momentum_fraction': round(float(
            np.min(np.abs(L[:, 1]) / np.linalg.norm(L, axis=1))), 4),
    }


def _git_revision() -> str:
    try:
        out = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, check=False, timeout=5)
        return out.stdout.strip() or 'unknown'
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def metadata(problem: FlipProblem, robot, result: dict, table: np.ndarray, argv) -> dict:
    """The YAML written next to the CSV."""
    import casadi as ca
    ph = problem.intervals()
    params = {k: (float(v) if isinstance(v, (float, np.floating)) else v)
              for k, v in asdict(problem).items()}
    return {
        'description': 'Back flip with twist off a slope (Ding, Pandala & Park 2019, '
                       'Sec. III-A-3): SRB trajectory optimization, srbmpc_ros.tools.flip_trajopt',
        'robot': robot.name,
        'alpha_deg': float(np.degrees(problem.alpha_rad)), 'alpha_rad': float(problem.alpha_rad),
        'mu': problem.mu, 'fn_max_n': problem.fn_max_factor * robot.weight_n,
        'reach_m': problem.reach_m, 'x_contact_m': problem.x_contact_m, 'dt_s': problem.dt_s,
        'geometry': {
            'frame': 'world x forward/uphill, y left, z up; R = R_world_body; w in body frame',
            'ramp': 'z = x tan(alpha) for x >= 0; flat ground z = 0 for x < 0',
            'ramp_normal': 'n = (-sin a, 0, cos a); tangents t = (cos a, 0, sin a), e_y',
            'initial_pose': 'R0 = Ry(-alpha), at rest; CoM = c + h_nom n, c = (x_c, 0, x_c tan a);'
                            ' feet c + hx t + hy e_y (hip x/y offsets)',
            'touchdown_pose': 'R(t_touchdown) = Rz(pi); CoM at h_nom; feet under the hips, z = 0',
            'contact_normal': 'ramp feet (t < t_hind_liftoff): n; landing feet: (0, 0, 1)',
        },
        'phases_s': {'four_feet_ramp': [0.0, problem.t_front_liftoff_s],
                     'hind_feet_ramp': [problem.t_front_liftoff_s, problem.t_hind_liftoff_s],
                     'flight': [problem.t_hind_liftoff_s, problem.t_touchdown_s],
                     'four_feet_flat': [problem.t_touchdown_s, problem.t_end_s]},
        'phase_intervals': {k: list(v) for k, v in ph.items()},
        'landing_phase': 'optimized (braking on four fixed feet), not a hold',
        'row_convention': 'u, contact, feet of row k act on [t_k, t_k+1); last row repeats; '
                          'swing feet = nominal body-frame feet, zero force',
        'initial_foot_positions_m': np.round(result['feet_ramp'], 12).tolist(),
        'landing_foot_positions_m': np.round(result['feet_land'], 12).tolist(),
        'solver': {**result['stats'], 'casadi': ca.__version__, 'nlp': 'ipopt + mumps',
                   'transcription': 'multiple shooting, one RK4 step per interval, '
                                    'piecewise-constant world-frame forces'},
        'summary': summary(problem, robot, table),
        'parameters': params,
        'made_by': ' '.join(['python -m srbmpc_ros.tools.flip_trajopt', *argv]),
        'git_revision': _git_revision(),
    }


def write_outputs(out_csv: Path, table: np.ndarray, meta: dict) -> None:
    """CSV (full double precision, %.17g) and YAML metadata with the same stem."""
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(out_csv, table, delimiter=',', fmt='%.17g', header=','.join(csv_columns()),
               comments='')
    with open(out_csv.with_suffix('.yaml'), 'w', encoding='utf-8') as stream:
        yaml.safe_dump(meta, stream, sort_keys=False, default_flow_style=None, width=100)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--alpha-deg', type=float, default=45.0, help='ramp slope (deg)')
    parser.add_argument('--x-contact', type=float, default=FlipProblem.x_contact_m,
                        help='ramp point under the CoM at the start, x (m)')
    parser.add_argument('--robot', default=DEFAULT_ROBOT)
    parser.add_argument('--out', default='config/flip/flip_twist_45.csv', help='output CSV')
    parser.add_argument('--verbose', action='store_true', help='print the IPOPT log')
    args = parser.parse_args(argv)
    argv = list(sys.argv[1:] if argv is None else argv)
    if not 0.0 < args.alpha_deg < 90.0:
        raise ConfigError(f'--alpha-deg must be in (0, 90), got {args.alpha_deg}')
    robot = load_robot(args.robot)
    problem = FlipProblem(alpha_rad=float(np.radians(args.alpha_deg)),
                          x_contact_m=args.x_contact)
    result = solve_flip(problem, robot, verbose=args.verbose)
    table = reference_table(problem, robot, result)
    meta = metadata(problem, robot, result, table, argv)
    write_outputs(Path(args.out), table, meta)
    print(yaml.safe_dump({'out': args.out, 'solver': meta['solver'],
                          'summary': meta['summary']}, sort_keys=False))
    return 0


if __name__ == '__main__':
    sys.exit(main())

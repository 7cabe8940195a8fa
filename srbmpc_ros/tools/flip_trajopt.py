"""Trajectory optimization of the back flip with twist off a slope (paper Sec. III-A-3).

Single-rigid-body model of srbmpc_ros/core/srb_dynamics.py (eq. 3, R as its 9 entries),
multiple shooting with one RK4 step per 5 ms interval and forces constant per interval,
solved with casadi + IPOPT (MUMPS); deterministic. Writes the reference CSV read by
srbmpc_ros.core.flip_reference.FlipReference and a metadata YAML next to it
(srbmpc_ros/tools/flip_trajopt_output.py).

Schedule: four feet on the ramp [0, 0.1) s, hind feet [0.1, 0.2) s, flight [0.2, 0.5) s,
touchdown at 0.5 s on the flat ground with R = Rz(pi) (upright, facing away from the ramp),
CoM at nominal height, the landing feet on the ground within landing_offset_max_m (x, y) of
under the hips (where they go is optimized: a robot reaches for the ground ahead of its
spin), then four feet on the flat ground [0.5, 0.6) s, optimized too (braking the landing;
not a hold), so every row satisfies the dynamics. Constraints: friction pyramid and
0 <= f_n <= f_max in each foot's ground frame (ramp frame for ramp feet), swing forces zero,
stance feet fixed, hip-to-foot distance <= reach, stance feet not above their hip along body
z, CoM clearance above the ground in flight, R(0.5) = Rz(pi).

The back flip passes pitch 90 degrees: in flight the body somersaults about its y axis, kept
near horizontal, so its x axis sweeps through the vertical (over the top, nose up, about
70 ms before touchdown). Flight about the pitch axis: a torque-free body whose angular
momentum stays near its largest-inertia (pitch) axis keeps that axis near the fixed world
momentum, so the body y axis, which ends at -y world (R = Rz(pi)), must already point near
-y at take-off: most of the half twist is made on the ramp (on the hind feet, which end up
crossed under the body), the rest by the bounded wobble of the flight. The last stage
constrains the pitch share of the body momentum, |L_y| >= pitch_fraction |L| (0.85), at every
flight node. The normal force is bounded at 2.5 m g per foot, below the 4 m g a controller may
use, to leave it authority to correct. The cost charges the off-pitch momentum in flight, the
force effort and its rate, and the residual motion at 0.6 s. See solve_flip for the
continuation that gets there.

Usage: python -m srbmpc_ros.tools.flip_trajopt [--alpha-deg 45] [--out config/flip/...csv]
"""
import argparse
import copy
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from ..core import so3
from ..core.flip_reference import initial_state, ramp_normal, ramp_tangent
from ..core.legs import NUM_LEGS
from ..core.robot import DEFAULT_ROBOT, load_robot
from ..errors import ConfigError, SolverError
from .flip_trajopt_output import metadata, reference_table, write_outputs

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
    pitch_fraction: float = 0.85      # flight: |L_y| >= this |L| (body momentum), last stage
    body_y_tilt_schedule_deg: tuple = (40.0, 25.0)  # flight: body y within this of level
    pitch_passage_deg: float = 84.0   # |ZYX pitch| >= this at the flight node nearest 90
    landing_offset_max_m: float = 0.15  # landing feet within this (x, y) of under the hips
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


@dataclass(frozen=True)
class Stage:
    """The flight constraints one solve of the continuation adds (None: not imposed).

    body_y_tilt_max_deg: the body y axis (the somersault axis) within this of horizontal at
    every flight node, so the body x axis sweeps a near-vertical plane; vertical_node (k,
    sign): world z of the body x axis, sign R[2, 0] >= sin(pitch_passage_deg) at node k
    (nose up for +1, down for -1); pitch_fraction: |L_y| >= this |L| of the body momentum
    at every flight node.
    """

    body_y_tilt_max_deg: float = None
    vertical_node: tuple = None
    pitch_fraction: float = None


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


def solve(problem: FlipProblem, robot, stage: Stage = Stage(), warm_start: dict = None,
          verbose: bool = False) -> dict:
    """Build and solve the NLP with the stage's flight constraints, from the smooth guess or
    warm_start (a previous result); returns nodes X (N+1, 18), forces U (N, 12), landing
    offsets (4, 2), feet, stats. Raises SolverError if IPOPT fails."""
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
    land_offset = opti.variable(2, NUM_LEGS)
    opti.subject_to(opti.bounded(-problem.landing_offset_max_m, ca.vec(land_offset),
                                 problem.landing_offset_max_m))
    feet_land = [ca.vertcat(*row) + ca.vertcat(land_offset[:, i], 0)
                 for i, row in enumerate(landing_feet(X[0:3, k_td], robot))]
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
    flight_nodes = range(ph['flight'][0], ph['flight'][1] + 1)
    # Flight about the pitch axis: the pitch share of the body angular momentum stays above
    # pitch_fraction at every flight node (torque-free polhode kept near the stable y axis).
    if stage.pitch_fraction is not None:
        for k in flight_nodes:
            L = ca.DM(robot.inertia_body) @ X[15:18, k]
            opti.subject_to(L[1] ** 2 >= stage.pitch_fraction ** 2 * ca.sumsqr(L))
    # Somersault plane near vertical: the world z of the body y axis, R[2, 1], is small.
    if stage.body_y_tilt_max_deg is not None:
        tilt = float(np.sin(np.radians(stage.body_y_tilt_max_deg)))
        for k in flight_nodes:
            opti.subject_to(opti.bounded(-tilt, X[6 + 5, k], tilt))  # vec(R) is column-major
    # Pitch 90 degrees: the body x axis near vertical, R[2, 0] = -sin(ZYX pitch), at one node.
    if stage.vertical_node is not None:
        k_v, sign = stage.vertical_node
        opti.subject_to(sign * X[6 + 2, k_v] >= np.sin(np.radians(problem.pitch_passage_deg)))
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
        X_guess, U_guess = warm_start['X'], warm_start['U']
        opti.set_initial(land_offset, warm_start['landing_offsets_m'].T)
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
        raise SolverError(f'IPOPT failed ({stage}): {stats.get("return_status")} after '
                          f'{stats.get("iter_count")} iterations') from err
    wall = time.perf_counter() - start
    stats = sol.stats()
    X_sol, U_sol = np.array(sol.value(X)).T, np.array(sol.value(U)).T
    offsets = np.array(sol.value(land_offset)).reshape(2, NUM_LEGS).T
    return {'X': X_sol, 'U': U_sol, 'feet_ramp': feet_ramp, 'landing_offsets_m': offsets,
            'feet_land': np.array(landing_feet(X_sol[k_td, 0:3], robot))
            + np.column_stack([offsets, np.zeros(NUM_LEGS)]),
            'contact': contact, 'cost': float(sol.value(cost)),
            'stats': {'return_status': str(stats['return_status']),
                      'iterations': int(stats['iter_count']), 'wall_time_s': round(wall, 3),
                      'objective': float(sol.value(cost)),
                      'variables': int(opti.nx), 'constraints': int(opti.ng),
                      'stage': {k: (list(v) if isinstance(v, tuple) else v)
                                for k, v in asdict(stage).items()}}}


def nearest_vertical_node(problem: FlipProblem, X: np.ndarray) -> tuple:
    """(k, sign) of the flight node whose body x axis is nearest vertical (sign +1: nose up)."""
    k0, k1 = problem.intervals()['flight']
    nose_z = X[k0:k1 + 1, 6 + 2]  # R[2, 0]: world z of the body x axis
    k = int(np.argmax(np.abs(nose_z)))
    return k0 + k, float(np.sign(nose_z[k]))


def solve_flip(problem: FlipProblem, robot, verbose: bool = False) -> dict:
    """The deterministic continuation (each solve warm-starts the next; a cold start with the
    later constraints stalls as locally infeasible):
    (1) from the smooth guess, the pitch axis only charged in the cost; (2) the somersault
    plane levelled, body y within each angle of body_y_tilt_schedule_deg of horizontal in
    flight; (3) |ZYX pitch| >= pitch_passage_deg at the flight node nearest vertical in (2);
    (4) and the flight pitch-momentum share >= pitch_fraction.
    """
    tilt = problem.body_y_tilt_schedule_deg
    result = solve(problem, robot, Stage(), verbose=verbose)
    stages = [result['stats']]
    plan = [Stage(body_y_tilt_max_deg=t) for t in tilt]
    for stage in plan:
        result = solve(problem, robot, stage, warm_start=result, verbose=verbose)
        stages.append(result['stats'])
    vertical = Stage(body_y_tilt_max_deg=tilt[-1] if tilt else None,
                     vertical_node=nearest_vertical_node(problem, result['X']))
    for stage in (vertical, replace(vertical, pitch_fraction=problem.pitch_fraction)):
        result = solve(problem, robot, stage, warm_start=result, verbose=verbose)
        stages.append(result['stats'])
    result['stats'] = {**copy.deepcopy(stages[-1]),
                       'iterations': sum(s['iterations'] for s in stages),
                       'wall_time_s': round(sum(s['wall_time_s'] for s in stages), 3),
                       'stages': stages}
    return result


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

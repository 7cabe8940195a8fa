"""The paper's closed-loop simulation set-up (Sec. III-A) for the single rigid body.

Each MPC sample the controller's first GRF is held (zero-order hold) while the continuous
model (3) is integrated by an adaptive Runge-Kutta method (scipy's RK45, MATLAB's ode45).
Stance feet stay where they touched down; swing feet carry no force. R is re-projected onto
SO(3) at every sample (the integrator treats its 9 entries as free).
"""
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..core import so3
from ..core.contact_plan import NS_PER_S
from ..core.robot import RobotModel, load_robot
from ..core.srb_dynamics import R_VEC, RigidBodyState, continuous_dynamics
from .scenario import Scenario
from .srb_controllers import make_controller

ROW_DT_S = 1e-3
FALL_HEIGHT_FRACTION = 0.5
FALL_TILT_RAD = np.radians(60.0)


@dataclass
class SimResult:
    """Rows at 1 kHz. Shapes: t (T,), x (T, 18), u (T, 12), contact (T, 4), ref_p/v/w (T, 3),
    ref_R (T, 3, 3), qp_status (T,), solve_ms (T,); ticks: per-MPC-tick records."""

    scenario: Scenario
    robot: RobotModel
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    contact: np.ndarray
    ref_p: np.ndarray
    ref_v: np.ndarray
    ref_R: np.ndarray
    ref_w: np.ndarray
    qp_status: np.ndarray
    solve_ms: np.ndarray
    tick_times: np.ndarray
    tick_status: np.ndarray
    tick_solve_ms: np.ndarray
    fell: bool
    wall_s: float


def _external(t, disturbances):
    force, torque = np.zeros(3), np.zeros(3)
    for d in disturbances:
        if d.t_s <= t < d.t_s + d.duration_s:
            force += d.force_world_n
            torque += d.torque_world_nm
    return force, torque


def run(scenario: Scenario) -> SimResult:
    """Run a scenario to its end (or until the robot falls). The MPC step may change during
    the run (a gait switch): each tick lasts the controller's dt_s at its start."""
    start_wall = time.perf_counter()
    robot = load_robot(scenario.robot)
    controller = make_controller(scenario, robot)
    state = controller.initial_state() if hasattr(controller, 'initial_state') else \
        scenario.initial_state(robot)
    controller.reset(0.0, state)
    x = state.to_vector()
    feet = controller.initial_feet(state) if hasattr(controller, 'initial_feet') else \
        scenario.initial_feet(robot, state, controller.ground)
    in_stance = np.ones(4, dtype=bool)
    end_ns = int(round(scenario.duration_s * NS_PER_S))
    rows = {key: [] for key in ('t', 'x', 'u', 'c', 'rp', 'rv', 'rR', 'rw', 'status', 'ms')}
    tick_records = []
    cuts = sorted({d.t_s for d in scenario.disturbances}
                  | {d.t_s + d.duration_s for d in scenario.disturbances})
    fell = False
    t_ns = 0
    while t_ns < end_ns:
        t0 = t_ns / NS_PER_S
        state = RigidBodyState.from_vector(x)
        if hasattr(controller, 'prepare'):
            controller.prepare(t0, state)
        next_ns = min(t_ns + int(round(controller.dt_s * NS_PER_S)), end_ns)
        t1, last = next_ns / NS_PER_S, next_ns == end_ns
        contact = controller.contact(t0)
        for leg in np.nonzero(contact & ~in_stance)[0]:
            feet[leg] = controller.touchdown_point(t0, state, leg)
        in_stance = contact.copy()
        tick = controller.tick(t0, state, feet)
        forces = np.where(contact[:, None], tick.forces_world, 0.0).ravel()
        tick_records.append((t0, tick.status, tick.solve_ms))
        t_ns = next_ns

        def rhs(t, y):
            xdot = continuous_dynamics(y, forces, feet, robot)
            f_ext, tau_ext = _external(t, scenario.disturbances)
            if f_ext.any() or tau_ext.any():
                R = so3.unvec(y[R_VEC])
                xdot[3:6] += f_ext / robot.mass_kg
                xdot[15:18] += robot.inertia_inv @ (R.T @ tau_ext)
            return xdot

        edges = [t0] + [c for c in cuts if t0 < c < t1] + [t1]
        row_times = np.arange(int(np.ceil(t0 / ROW_DT_S - 1e-9)),
                              int(np.ceil(t1 / ROW_DT_S - 1e-9))) * ROW_DT_S
        if last:
            row_times = np.append(row_times, t1)
        samples = np.empty((len(row_times), 18))
        for a, b in zip(edges[:-1], edges[1:]):
            solution = solve_ivp(rhs, (a, b), x, method='RK45', rtol=1e-8, atol=1e-10,
                                 dense_output=True)
            inside = (row_times >= a - 1e-12) & ((row_times < b - 1e-12) | (b == t1))
            if inside.any():
                samples[inside] = solution.sol(row_times[inside]).T
            x = solution.y[:, -1].copy()
        x[R_VEC] = so3.vec(so3.project(so3.unvec(x[R_VEC])))
        p_ref, v_ref, R_ref, w_ref = controller.reference_at(t0, row_times - t0)
        for key, value in (('t', row_times), ('x', samples),
                           ('u', np.tile(forces, (len(row_times), 1))),
                           ('c', np.tile(contact, (len(row_times), 1))), ('rp', p_ref),
                           ('rv', v_ref), ('rR', R_ref), ('rw', w_ref),
                           ('status', np.full(len(row_times), tick.status)),
                           ('ms', np.full(len(row_times), tick.solve_ms))):
            rows[key].append(value)
        if _fallen(x, robot, controller, scenario):
            fell = True
            break
    stack = {key: np.concatenate(value) for key, value in rows.items()}
    records = np.array(tick_records)
    return SimResult(scenario, robot, stack['t'], stack['x'], stack['u'], stack['c'],
                     stack['rp'], stack['rv'], stack['rR'], stack['rw'], stack['status'],
                     stack['ms'], records[:, 0], records[:, 1].astype(int), records[:, 2],
                     fell, time.perf_counter() - start_wall)


def _fallen(x, robot, controller, scenario) -> bool:
    if not np.all(np.isfinite(x)):
        return True
    height = x[2] - controller.ground.height(x[0])
    if height < FALL_HEIGHT_FRACTION * robot.nominal_height_m and scenario.reference != 'flip':
        return True
    if scenario.reference == 'flip':
        return height < 0.25 * robot.nominal_height_m
    tilt = np.arccos(np.clip(so3.unvec(x[R_VEC])[2, 2], -1.0, 1.0))
    return tilt > FALL_TILT_RAD

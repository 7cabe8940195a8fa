"""Outputs of srbmpc_ros.tools.flip_trajopt: the reference CSV rows, the metadata YAML and its
summary (peak forces and rates, take-off and touchdown states, flight checks)."""
import subprocess
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from ..core import so3
from ..core.flip_reference import csv_columns, nominal_feet_world
from ..core.legs import LEGS, NUM_LEGS
from ..core.srb_dynamics import continuous_dynamics

if TYPE_CHECKING:
    from .flip_trajopt import FlipProblem

def reference_table(problem: 'FlipProblem', robot, result: dict) -> np.ndarray:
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


def flight_sensitivity(problem: 'FlipProblem', robot, table: np.ndarray,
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


def summary(problem: 'FlipProblem', robot, table: np.ndarray) -> dict:
    """Peak forces, rates, take-off and landing states, flight momentum axis, pitch passage."""
    ph = problem.intervals()
    u = table[:-1, 19:31].reshape(-1, NUM_LEGS, 3)
    w = table[:, 16:19]
    k_to, k_td = ph['flight']
    L = table[k_to + 1:k_td, 16:19] @ robot.inertia_body
    R = table[:, 7:16].reshape(-1, 3, 3)
    pitch = np.degrees(np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0)))  # ZYX pitch
    k_max = int(np.argmax(np.abs(pitch)))
    tilt_y = np.degrees(np.arcsin(np.abs(R[k_to:k_td + 1, 2, 1]).max()))
    return {
        'max_abs_zyx_pitch_deg': round(float(abs(pitch[k_max])), 3),
        'max_abs_zyx_pitch_t_s': round(float(table[k_max, 0]), 4),
        'flight_max_body_y_tilt_deg': round(float(tilt_y), 3),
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


def metadata(problem: 'FlipProblem', robot, result: dict, table: np.ndarray, argv) -> dict:
    """The YAML written next to the CSV."""
    import casadi as ca
    ph = problem.intervals()
    params = {k: (float(v) if isinstance(v, (float, np.floating)) else
                  [float(x) for x in v] if isinstance(v, tuple) else v)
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
            'touchdown_pose': 'R(t_touchdown) = Rz(pi); CoM at h_nom; feet on z = 0 within '
                              'landing_offset_max_m (x, y) of under the hips',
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



"""What `srbmpc_srb_sim` writes: trajectory.csv, summary.json (metrics) and plots."""
import json
from pathlib import Path

import numpy as np

from ..core import so3
from ..core.footholds import Ground
from ..core.legs import LEGS
from .srb_sim import SimResult

CSV_COLUMNS = (['t', 'px', 'py', 'pz', 'vx', 'vy', 'vz']
               + [f'R{i}{j}' for i in range(1, 4) for j in range(1, 4)]
               + ['wx', 'wy', 'wz']
               + [f'u_{leg}_{a}' for leg in LEGS for a in 'xyz']
               + [f'c_{leg}' for leg in LEGS]
               + ['pd_x', 'pd_y', 'pd_z', 'vd_x', 'vd_y', 'vd_z']
               + [f'Rd{i}{j}' for i in range(1, 4) for j in range(1, 4)]
               + ['wd_x', 'wd_y', 'wd_z', 'qp_status', 'solve_ms'])


def rotations(result: SimResult) -> np.ndarray:
    """(T, 3, 3) body orientations."""
    # vec(R) stacks columns: reshaping row-major gives R^T
    return np.transpose(result.x[:, 6:15].reshape(-1, 3, 3), (0, 2, 1))


def orientation_errors(result: SimResult) -> np.ndarray:
    """(T, 3) e_R = log(R_d^T R) (rad), the paper's orientation deviation."""
    R = rotations(result)
    return np.array([so3.log(Rd.T @ Ri) for Rd, Ri in zip(result.ref_R, R)])


def commanded_attitude_errors(result: SimResult) -> np.ndarray:
    """(T,) angle (rad) of R_d^T R with R_d = Rz(commanded heading), level: the heading
    integrated from the start yaw under the scenario's yaw-rate command."""
    R = rotations(result)
    rates = np.array([result.scenario.command(t).yaw_rate for t in result.t])
    steps = np.diff(result.t) * 0.5 * (rates[1:] + rates[:-1])
    yaw = so3.yaw_of(R[0]) + np.concatenate([[0.0], np.cumsum(steps)])
    return np.array([so3.angle_between(so3.rot_z(a), Ri) for a, Ri in zip(yaw, R)])


def height_errors(result: SimResult) -> np.ndarray:
    """(T,) body height above the simulated ground under the CoM minus the commanded height
    (m)."""
    ground = Ground(result.scenario.slope_rad, result.scenario.mu)
    floor = np.array([ground.height(x) for x in result.x[:, 0]])
    command = np.array([result.scenario.command(t).height_m for t in result.t])
    return result.x[:, 2] - floor - command


def roll_angles(result: SimResult) -> np.ndarray:
    """Roll (rad) of Rz(yaw) Ry(pitch) Rx(roll): atan2(R32, R33)."""
    R = rotations(result)
    return np.arctan2(R[:, 2, 1], R[:, 2, 2])


def pitch_angles(result: SimResult) -> np.ndarray:
    """Pitch (rad, positive nose down) of Rz(yaw) Ry(pitch) Rx(roll): asin(-R31)."""
    return np.arcsin(np.clip(-rotations(result)[:, 2, 0], -1.0, 1.0))


def write_csv(result: SimResult, path: Path) -> None:
    R = rotations(result).reshape(-1, 9)            # row-major R11 R12 ... R33
    columns = [result.t[:, None], result.x[:, 0:6], R, result.x[:, 15:18], result.u,
               result.contact.astype(float), result.ref_p, result.ref_v,
               result.ref_R.reshape(-1, 9), result.ref_w, result.qp_status[:, None],
               result.solve_ms[:, None]]
    table = np.hstack(columns)
    formats = ['%.4f'] + ['%.9g'] * (table.shape[1] - 3) + ['%d', '%.4f']
    np.savetxt(path, table, delimiter=',', header=','.join(CSV_COLUMNS), comments='',
               fmt=formats)


def summarize(result: SimResult) -> dict:
    """The summary.json metrics (errors after metrics_after_s)."""
    scenario = result.scenario
    after = result.t >= scenario.metrics_after_s - 1e-9
    if not after.any():
        after = np.ones_like(result.t, dtype=bool)
    position_error = result.x[:, 0:3] - result.ref_p
    angle_error = np.degrees(np.linalg.norm(orientation_errors(result), axis=1))
    last = result.t >= result.t[-1] - 2.0
    solved = result.tick_solve_ms[result.tick_solve_ms > 0]
    summary = {
        'scenario': scenario.name,
        'controller': scenario.controller,
        'formulation': scenario.formulation,
        'duration_s': float(result.t[-1]),
        'max_abs_position_error_m': np.abs(position_error[after]).max(axis=0).tolist(),
        'rms_position_error_m': np.sqrt((position_error[after] ** 2).mean(axis=0)).tolist(),
        'max_orientation_error_deg': float(angle_error[after].max()),
        'rms_orientation_error_deg': float(np.sqrt((angle_error[after] ** 2).mean())),
        'max_attitude_error_deg': float(np.degrees(commanded_attitude_errors(result)[after]
                                                   .max())),
        'max_height_error_m': float(np.abs(height_errors(result)[after]).max()),
        'max_abs_roll_deg': float(np.degrees(np.abs(roll_angles(result)[after]).max())),
        'mean_velocity_last_2s_mps': result.x[last, 3:6].mean(axis=0).tolist(),
        'solve_ms_median': float(np.median(solved)) if solved.size else 0.0,
        'solve_ms_p99': float(np.percentile(solved, 99)) if solved.size else 0.0,
        'qp_failures': int(np.count_nonzero(result.tick_status > 0)),
        'qp_solved': int(np.count_nonzero(result.tick_status == 0)),
        'no_qp_ticks': int(np.count_nonzero(result.tick_status < 0)),
        'mpc_ticks': int(len(result.tick_status)),
        'fell': bool(result.fell),
        'nan_in_output': bool(not np.all(np.isfinite(result.u))),
        'wall_time_s': float(result.wall_s),
    }
    if scenario.gait == 'bound' and scenario.reference == 'gait':
        summary.update(bound_orbit_metrics(result))
    if scenario.reference == 'flip':
        summary.update(flip_metrics(result))
    return summary


def bound_orbit_metrics(result: SimResult) -> dict:
    """Pitch at successive front touchdowns over the last 2 s (periodic orbit check)."""
    front = result.contact[:, 0]
    touchdowns = np.nonzero(front[1:] & ~front[:-1])[0] + 1
    touchdowns = touchdowns[result.t[touchdowns] >= result.t[-1] - 2.0]
    pitch = pitch_angles(result)[touchdowns]
    return {
        'front_touchdown_pitch_rad': pitch.tolist(),
        'touchdown_pitch_max_step_rad': float(np.abs(np.diff(pitch)).max())
        if len(pitch) > 1 else float('nan'),
        'pitch_amplitude_rad': float(np.ptp(pitch_angles(result)[result.t >= result.t[-1] - 2.0])),
    }


def flip_metrics(result: SimResult) -> dict:
    """Landing (t = 0.5 s) orientation error and take-off (t = 0.2 s) errors."""
    errors = orientation_errors(result)

    def at(t):
        return int(np.argmin(np.abs(result.t - t)))
    landing, takeoff = at(0.5), at(0.2)
    w_error = result.x[:, 15:18] - result.ref_w
    tilt = np.degrees(np.arccos(np.clip(rotations(result)[:, 2, 2], -1.0, 1.0)))
    return {
        'landing_orientation_error_deg': float(np.degrees(np.linalg.norm(errors[landing]))),
        'landing_orientation_error_vector_deg': np.degrees(errors[landing]).tolist(),
        'takeoff_orientation_error_deg': float(np.degrees(np.linalg.norm(errors[takeoff]))),
        'takeoff_body_rate_error_radps': float(np.linalg.norm(w_error[takeoff])),
        'landing_position_error_m': (result.x[landing, 0:3] - result.ref_p[landing]).tolist(),
        'max_tilt_deg': float(tilt.max()),          # angle of body z from world z
    }


def write_outputs(result: SimResult, out_dir: Path, plots: bool = True) -> dict:
    """Write trajectory.csv, summary.json and the plots; return the summary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(result, out_dir / 'trajectory.csv')
    summary = summarize(result)
    with open(out_dir / 'summary.json', 'w', encoding='utf-8') as stream:
        json.dump(summary, stream, indent=2)
    if plots:
        from .srb_plots import write_plots
        write_plots(result, out_dir)
    return summary

"""Figures of merit of one node-stack run, from its bag (tools/bag_data.load_bag -> RunData)
and the nodes' counters: what srbmpc_tune tabulates and the demo summarizes.

Definitions (all on the header stamps, i.e. simulated time):
- commanded path: the cmd_vel keyframes (body-frame vx, vy m/s, yaw rate rad/s, held until
  the next keyframe) integrated from the first ground-truth pose (commanded_path);
- distance_m: horizontal displacement of the body from the first to the last sample;
- speed_mps / cmd_speed_mps: horizontal displacement of the body / of the commanded path
  from the first to the last ground-truth sample, over that time;
- lateral error: the component of p_xy(t) - p_cmd_xy(t) along the commanded heading's left
  axis (m); height error: p_z(t) - commanded height (mpc_node height_m, 0: nominal);
- fell: run_data.fallen (the body below half its nominal height above the ground under it,
  or tilted more than 45 deg from the ground's normal, RunData.ground_normal), on
  /ground_truth/odom; fell_at_s: the first such sample;
- estimator errors: /state_estimate minus /ground_truth/odom at the same stamps, RMS of the
  position error norm (m) and of the world-velocity error norm (m/s);
- solve times: /mpc/status solve_ms of the ticks whose QP ran (qp_status 0, 1, 2);
- qp_failures, no_qp_ticks, safe_stances: mpc_node counters; timeouts: the sum of every
  node's lock-step `timeouts` counter.
A figure that cannot be computed (its topic missing or empty) is None, never NaN.
"""
from typing import Dict, Optional, Sequence, Tuple

import numpy as np
from scipy.spatial.transform import Rotation

from .run_data import RunData, fallen, ground_relative, nearest

SOLVED_STATUSES = (0.0, 1.0, 2.0)

#: (column, unit / meaning) in table order
COLUMNS: Tuple[Tuple[str, str], ...] = (
    ('sim_s', 'simulated seconds covered by /ground_truth/odom'),
    ('distance_m', 'horizontal displacement of the body, first to last sample'),
    ('speed_mps', 'mean horizontal speed (displacement / time)'),
    ('cmd_speed_mps', 'the same of the commanded path'),
    ('max_roll_deg', 'max |roll|'),
    ('max_pitch_deg', 'max |pitch|'),
    ('min_height_m', 'min body height'),
    ('fell', 'height above the ground < 0.5 nominal or tilt from its normal > 45 deg'),
    ('fell_at_s', 'first such sample'),
    ('lateral_rms_m', 'RMS lateral error against the commanded path'),
    ('lateral_max_m', 'max |lateral error|'),
    ('height_rms_m', 'RMS height error against the commanded height'),
    ('est_pos_rms_m', 'RMS estimator position error'),
    ('est_vel_rms_mps', 'RMS estimator velocity error'),
    ('solve_median_ms', 'MPC solve time, median'),
    ('solve_p99_ms', 'MPC solve time, 99th percentile'),
    ('qp_failures', 'mpc_node qp_failures'),
    ('no_qp_ticks', 'mpc_node no_qp_ticks'),
    ('safe_stances', 'mpc_node safe_stance'),
    ('timeouts', 'lock-step timeouts, every node'),
)


def commanded_path(t_s: np.ndarray, commands: Sequence[Sequence[float]], p0_xy,
                   yaw0_rad: float, step_s: float = 0.001) -> Tuple[np.ndarray, np.ndarray]:
    """(K, 2) world xy (m) and (K,) yaw (rad) of the commanded path at the times t_s (s,
    sorted, >= t_s[0]): keyframes (t_s, vx, vy, yaw_rate) in the body frame, each held
    until the next (before the first: zero), integrated from (p0_xy, yaw0_rad) at t_s[0]
    with midpoint steps of step_s."""
    t_s = np.asarray(t_s, float)
    keys = sorted(tuple(float(x) for x in c) for c in commands)
    grid = np.arange(t_s[0], t_s[-1] + step_s, step_s)
    times = np.array([k[0] for k in keys])
    index = np.searchsorted(times, grid[:-1] + 1e-12, side='right') - 1
    table = np.vstack([np.zeros((1, 3)), np.array([k[1:] for k in keys])])
    cmd = table[index + 1]                                  # (N-1, 3): vx, vy, wz
    yaw = yaw0_rad + np.concatenate([[0.0], np.cumsum(cmd[:, 2] * step_s)])
    mid = 0.5 * (yaw[:-1] + yaw[1:])
    c, s = np.cos(mid), np.sin(mid)
    v = np.stack([c * cmd[:, 0] - s * cmd[:, 1], s * cmd[:, 0] + c * cmd[:, 1]], axis=1)
    xy = np.asarray(p0_xy, float) + np.vstack([np.zeros((1, 2)), np.cumsum(v * step_s, 0)])
    return (np.stack([np.interp(t_s, grid, xy[:, i]) for i in range(2)], axis=1),
            np.interp(t_s, grid, yaw))


def _rms(x: np.ndarray) -> Optional[float]:
    return float(np.sqrt(np.mean(x ** 2))) if len(x) else None


def run_metrics(data: RunData, commands: Sequence[Sequence[float]], nominal_height_m: float,
                counters: Dict[str, dict], height_cmd_m: float = 0.0) -> Dict[str, object]:
    """The figures of COLUMNS (module docstring) of a run: `data` from its bag, `commands`
    the cmd_vel keyframes it ran, `counters` {node name: counters} at its end,
    height_cmd_m the mpc_node height_m (0: the nominal height)."""
    out: Dict[str, object] = {name: None for name, _ in COLUMNS}
    mpc = counters.get('mpc_node', {})
    out.update(qp_failures=mpc.get('qp_failures'), no_qp_ticks=mpc.get('no_qp_ticks'),
               safe_stances=mpc.get('safe_stance'),
               timeouts=sum(c.get('timeouts', 0) for c in counters.values()))
    truth = data.truth
    if truth is not None and len(truth.t_s) > 1:
        out.update(_truth_metrics(truth, commands, nominal_height_m,
                                  height_cmd_m or nominal_height_m, data.ground_normal))
        if data.estimate is not None:
            match = nearest(data.estimate.t_s, truth.t_s, 5e-4)
            ok = match >= 0
            if ok.any():
                est = data.estimate
                out['est_pos_rms_m'] = _rms(np.linalg.norm(
                    est.p_world[match[ok]] - truth.p_world[ok], axis=1))
                out['est_vel_rms_mps'] = _rms(np.linalg.norm(
                    est.v_world[match[ok]] - truth.v_world[ok], axis=1))
    if data.solve is not None:
        ran = np.isin(data.solve.qp_status, SOLVED_STATUSES) & np.isfinite(data.solve.solve_ms)
        if ran.any():
            solve = data.solve.solve_ms[ran]
            out['solve_median_ms'] = float(np.median(solve))
            out['solve_p99_ms'] = float(np.percentile(solve, 99))
    return out


def _truth_metrics(truth, commands, nominal_height_m: float, height_cmd_m: float,
                   normal: np.ndarray) -> dict:
    t, p, R = truth.t_s, truth.p_world, truth.R_world_body
    yaw, pitch, roll = Rotation.from_matrix(R).as_euler('ZYX').T
    span = float(t[-1] - t[0])
    cmd_xy, cmd_yaw = commanded_path(t, commands, p[0, :2], float(yaw[0]))
    left = np.stack([-np.sin(cmd_yaw), np.cos(cmd_yaw)], axis=1)
    lateral = np.sum((p[:, :2] - cmd_xy) * left, axis=1)
    slope = float(np.arctan2(-normal[0], normal[2]))
    down = fallen(*ground_relative(p, R[:, :, 2], slope), nominal_height_m)
    return {
        'sim_s': float(t[-1]),
        'distance_m': float(np.linalg.norm(p[-1, :2] - p[0, :2])),
        'speed_mps': float(np.linalg.norm(p[-1, :2] - p[0, :2]) / span),
        'cmd_speed_mps': float(np.linalg.norm(cmd_xy[-1] - cmd_xy[0]) / span),
        'max_roll_deg': float(np.degrees(np.abs(roll).max())),
        'max_pitch_deg': float(np.degrees(np.abs(pitch).max())),
        'min_height_m': float(p[:, 2].min()),
        'fell': bool(down.any()),
        'fell_at_s': float(t[np.argmax(down)]) if down.any() else None,
        'lateral_rms_m': _rms(lateral),
        'lateral_max_m': float(np.abs(lateral).max()),
        'height_rms_m': _rms(p[:, 2] - height_cmd_m),
    }

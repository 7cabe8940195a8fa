"""One time-series structure for a run, whatever recorded it: a bag of the node stack
(tools/bag_data.load_bag) or a single-rigid-body `trajectory.csv` (load_srb_csv, columns
sim/srb_output.CSV_COLUMNS). tools/run_plots draws both through the same code.

Times are seconds of simulated time (header stamps for a bag). Every track may be None;
`missing` says why (input name -> reason naming the topic or the column), so the plots can
say what they could not draw.
"""
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

from ..core.legs import LEGS
from ..errors import ConfigError

DEFAULT_MU = 0.6


@dataclass(frozen=True)
class BodyTrack:
    """Body states: t_s (K,), p_world (K, 3) m, R_world_body (K, 3, 3), v_world (K, 3) m/s,
    w_body (K, 3) rad/s."""

    t_s: np.ndarray
    p_world: np.ndarray
    R_world_body: np.ndarray
    v_world: np.ndarray
    w_body: np.ndarray


@dataclass(frozen=True)
class ForceTrack:
    """Ground forces on the feet: t_s (K,), forces_world (K, 4, 3) N (world axes, LEGS)."""

    t_s: np.ndarray
    forces_world: np.ndarray


@dataclass(frozen=True)
class ContactTrack:
    """Stance flags: t_s (K,), stance (K, 4) bool (LEGS order)."""

    t_s: np.ndarray
    stance: np.ndarray


@dataclass(frozen=True)
class TorqueTrack:
    """Joint torques: t_s (K,), tau_nm (K, J) N m, names (J,)."""

    t_s: np.ndarray
    tau_nm: np.ndarray
    names: Tuple[str, ...]


@dataclass(frozen=True)
class SolveTrack:
    """Per MPC tick: t_s (T,), solve_ms (T,) (nan: not reported), qp_status (T,) float
    (0 solved, 1/2 fallback, -1 no QP, nan: not reported), safe_stance (T,) bool."""

    t_s: np.ndarray
    solve_ms: np.ndarray
    qp_status: np.ndarray
    safe_stance: np.ndarray


@dataclass
class RunData:
    """A run as time series; see the module docstring."""

    label: str
    source: str                                   # 'bag' | 'srb_csv'
    truth: Optional[BodyTrack] = None
    reference: Optional[BodyTrack] = None
    estimate: Optional[BodyTrack] = None
    grf: Optional[ForceTrack] = None              # the forces the MPC applies (point 0)
    measured_forces: Optional[ForceTrack] = None  # simulator truth of the foot forces
    plan_contact: Optional[ContactTrack] = None
    measured_contact: Optional[ContactTrack] = None
    torques: Optional[TorqueTrack] = None         # applied (measured) joint torques
    commanded_torques: Optional[TorqueTrack] = None
    torque_limits_nm: Optional[np.ndarray] = None  # (J,) in the order of torques.names
    solve: Optional[SolveTrack] = None
    tick_period_s: Optional[float] = None
    mu: float = DEFAULT_MU
    mu_source: str = f'default {DEFAULT_MU}'
    ground_normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    missing: Dict[str, str] = field(default_factory=dict)
    notes: list = field(default_factory=list)


def ground_normal(slope_rad: float) -> np.ndarray:
    """Normal of the ground plane tilted by slope_rad about world y (uphill towards +x, as
    sim/pybullet_world builds it)."""
    return np.array([-np.sin(slope_rad), 0.0, np.cos(slope_rad)])


#: A fall, on a run's ground truth (the one definition of every PyBullet test, demo and
#: benchmark): the body below FALL_HEIGHT_FRACTION x the nominal height above the ground
#: under it, or its z axis more than FALL_TILT_DEG from the ground's normal (on a slope,
#: world z and world tilt would flag walking downhill or standing across the slope).
FALL_HEIGHT_FRACTION = 0.5
FALL_TILT_DEG = 45.0


def ground_relative(p_world: np.ndarray, body_z_world: np.ndarray, slope_rad: float = 0.0):
    """Height (K,) m of the body above the ground vertically below it and tilt (K,) deg of
    its z axis from the ground's normal, on the plane z = tan(slope_rad) x (uphill towards
    +x), from positions p_world (K, 3) m and body z axes body_z_world (K, 3) (the third
    column of R_world_body)."""
    p, z = np.asarray(p_world, float), np.asarray(body_z_world, float)
    height = p[:, 2] - np.tan(slope_rad) * p[:, 0]
    return height, np.degrees(np.arccos(np.clip(z @ ground_normal(slope_rad), -1.0, 1.0)))


def fallen(height_m: np.ndarray, tilt_deg: np.ndarray, nominal_height_m: float) -> np.ndarray:
    """(K,) bool: the samples that count as fallen (FALL_HEIGHT_FRACTION, FALL_TILT_DEG),
    from ground_relative's height and tilt."""
    return (np.asarray(height_m) < FALL_HEIGHT_FRACTION * nominal_height_m) | \
        (np.asarray(tilt_deg) > FALL_TILT_DEG)


def friction_margin(forces_world: np.ndarray, mu: float, normal: np.ndarray) -> np.ndarray:
    """(..., 4) mu f_n - |f_t| (N) of forces (..., 4, 3); >= 0 inside the friction cone."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    f_n = forces_world @ normal
    f_t = forces_world - f_n[..., None] * normal
    return mu * f_n - np.linalg.norm(f_t, axis=-1)


def pyramid_margin(forces_world: np.ndarray, mu: float, normal: np.ndarray) -> np.ndarray:
    """(..., 4) min over the MPC's friction-pyramid rows (core.qp_problem.contact_rows) of
    mu f_n - |f . t_i| (N): >= 0 where the QP's constraint holds."""
    from ..core.qp_problem import contact_rows
    rows = contact_rows(np.tile(np.asarray(normal, float), (4, 1)), mu)[:, :4]   # (4, 4, 3)
    return -np.max(np.einsum('lrc,...lc->...lr', rows, forces_world), axis=-1)


def nearest(t_from: np.ndarray, t_to: np.ndarray, tolerance_s: float) -> np.ndarray:
    """For each time of t_to, the index of the nearest time in the sorted t_from (-1 where
    none is within tolerance_s)."""
    if len(t_from) == 0:
        return np.full(len(t_to), -1)
    right = np.clip(np.searchsorted(t_from, t_to), 0, len(t_from) - 1)
    left = np.clip(right - 1, 0, len(t_from) - 1)
    pick = np.where(np.abs(t_from[left] - t_to) <= np.abs(t_from[right] - t_to), left, right)
    return np.where(np.abs(t_from[pick] - t_to) <= tolerance_s, pick, -1)


# ---- single-rigid-body trajectory.csv ----------------------------------------------------
def load_srb_csv(path) -> RunData:
    """A `srbmpc_srb_sim` output (trajectory.csv; summary.json beside it, when present,
    gives the MPC tick count and the scenario, hence mu). Raises ConfigError."""
    from ..sim.srb_output import CSV_COLUMNS
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f'{path} does not exist')
    with open(path, encoding='utf-8') as stream:
        header = stream.readline().strip().split(',')
    missing_columns = [c for c in CSV_COLUMNS if c not in header]
    if missing_columns:
        raise ConfigError(f'{path}: not a single-rigid-body trajectory (missing columns '
                          f'{missing_columns[:5]}...)')
    table = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2)
    col = {name: table[:, header.index(name)] for name in CSV_COLUMNS}

    def stack(names):
        return np.stack([col[n] for n in names], axis=1)

    t = col['t']
    R = stack([f'R{i}{j}' for i in range(1, 4) for j in range(1, 4)]).reshape(-1, 3, 3)
    Rd = stack([f'Rd{i}{j}' for i in range(1, 4) for j in range(1, 4)]).reshape(-1, 3, 3)
    truth = BodyTrack(t, stack(['px', 'py', 'pz']), R, stack(['vx', 'vy', 'vz']),
                      stack(['wx', 'wy', 'wz']))
    reference = BodyTrack(t, stack(['pd_x', 'pd_y', 'pd_z']), Rd,
                          stack(['vd_x', 'vd_y', 'vd_z']), stack(['wd_x', 'wd_y', 'wd_z']))
    forces = stack([f'u_{leg}_{a}' for leg in LEGS for a in 'xyz']).reshape(-1, 4, 3)
    stance = stack([f'c_{leg}' for leg in LEGS]) > 0.5
    summary_path = path.parent / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    data = RunData(label=f"{summary.get('scenario', path.parent.name)} (single-rigid-body "
                   f'simulator)', source='srb_csv', truth=truth, reference=reference,
                   grf=ForceTrack(t, forces), plan_contact=ContactTrack(t, stance))
    data.missing['estimate'] = 'the single-rigid-body simulator has no state estimator'
    data.missing['torques'] = 'the single-rigid-body simulator has no joints'
    data.missing['measured_contact'] = ('the single-rigid-body simulator applies the '
                                        'scheduled contacts (no separate measurement)')
    data.missing['measured_forces'] = 'the single-rigid-body simulator applies the MPC forces'
    _srb_ticks(data, col, summary)
    _srb_scenario(data, summary)
    return data


def _srb_ticks(data: RunData, col: dict, summary: dict) -> None:
    """Rows repeat each tick's solve_ms / qp_status: keep the rows at the tick times."""
    t = col['t']
    ticks, duration = summary.get('mpc_ticks'), summary.get('duration_s')
    if ticks and duration:
        period = round(float(duration) / int(ticks), 4)
    else:       # no summary.json: ticks where the reported figures change
        changes = np.nonzero(np.diff(col['solve_ms']) != 0)[0] + 1
        period = float(np.median(np.diff(t[changes]))) if len(changes) > 2 else None
        data.notes.append('MPC tick period inferred from the CSV (no summary.json)')
    if not period or period <= 0:
        data.missing['solve'] = 'no MPC tick period (summary.json missing, CSV too short)'
        return
    data.tick_period_s = period
    phase = np.abs(t / period - np.round(t / period))
    rows = np.nonzero(phase < 1e-6 / period + 1e-9)[0]
    rows = rows[:-1] if len(rows) > 1 and t[rows[-1]] >= t[-1] else rows   # the final row
    status = col['qp_status'][rows]
    data.solve = SolveTrack(t[rows], col['solve_ms'][rows], status.astype(float),
                            np.zeros(len(rows), dtype=bool))


def _srb_scenario(data: RunData, summary: dict) -> None:
    name = summary.get('scenario')
    if not name:
        data.mu_source = f'default {DEFAULT_MU} (no summary.json naming the scenario)'
        return
    try:
        from ..sim.scenario import load_scenario
        scenario = load_scenario(name)
    except ConfigError as err:
        data.mu_source = f'default {DEFAULT_MU} (scenario {name!r}: {err})'
        return
    data.mu, data.mu_source = float(scenario.mu), f'scenario {name}'
    if abs(scenario.slope_rad) > 0:
        data.notes.append(f'scenario {name} has a ramp (slope {np.degrees(scenario.slope_rad):.1f}'
                          f' deg for x >= 0): friction margins use the world z normal')

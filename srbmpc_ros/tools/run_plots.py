"""The figures of a run (tools/run_data.RunData, from a bag or a trajectory.csv): matplotlib
with the Agg backend, one PNG per question a person asks of a run.

body_pose.png      body position and orientation against the reference; e_R = log(R_d^T R)
grf.png            MPC forces per foot and their friction-cone margin mu f_n - |f_t|
contacts.png       planned stance (contact plan point 0) against the measured contact
joint_torques.png  joint torques against their limits
mpc_solve_time.png solve-time histogram with the tick period marked; QP outcomes
estimator.png      state estimate minus ground truth: position, velocity, orientation

A figure whose inputs are missing is skipped with a one-line note; a figure drawn without
one of its optional inputs says so on the figure and in a note.
"""
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core import so3  # noqa: E402
from ..core.legs import LEGS  # noqa: E402
from .run_data import RunData, friction_margin, nearest, pyramid_margin  # noqa: E402

AXES = ('x', 'y', 'z')
COLORS = ('tab:blue', 'tab:orange', 'tab:green')
DPI = 90


class Skip(Exception):
    """A figure cannot be drawn: the reason names the missing inputs."""


@dataclass
class PlotReport:
    written: List[Path] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)


def _why(data: RunData, key: str) -> str:
    return data.missing.get(key, f'no {key.replace("_", " ")} recorded')


def _need(data: RunData, *keys: str) -> None:
    absent = [k for k in keys if getattr(data, k) is None]
    if absent:
        raise Skip('; '.join(_why(data, k) for k in absent))


def _stamp(fig, text: str) -> None:
    """A visible note on the figure (what it could not show)."""
    fig.supxlabel(text, fontsize=8, color='tab:red')


def _rpy_deg(R: np.ndarray) -> np.ndarray:
    """(K, 3) roll, pitch, yaw (deg) of (K, 3, 3) world <- body (Z-Y-X), yaw unwrapped."""
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = -np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0))
    yaw = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    return np.degrees(np.stack([roll, pitch, yaw], axis=1))


def _log_errors_deg(R_ref: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(K, 3) log(R_ref^T R) in deg: the body-frame rotation from the reference to R."""
    return np.degrees(np.array([so3.log(a.T @ b) for a, b in zip(R_ref, R)]))


# ---- figures ------------------------------------------------------------------------------
def body_pose(data: RunData, notes: List[str]):
    body = data.truth if data.truth is not None else data.estimate
    if body is None:
        raise Skip(f"{_why(data, 'truth')}; {_why(data, 'estimate')}")
    which = 'ground truth' if data.truth is not None else 'state estimate'
    ref = data.reference
    rows = 3 if ref is not None else 2          # no e_R panel without a reference
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.8 * rows + 0.5), sharex=True,
                             constrained_layout=True)
    rpy = _rpy_deg(body.R_world_body)
    for i, axis in enumerate(AXES):
        axes[0].plot(body.t_s, body.p_world[:, i], color=COLORS[i], label=f'{axis} ({which})')
        axes[1].plot(body.t_s, rpy[:, i], color=COLORS[i],
                     label=('roll', 'pitch', 'yaw')[i] + f' ({which})')
    if ref is not None:
        ref_rpy = _rpy_deg(ref.R_world_body)
        for i, axis in enumerate(AXES):
            axes[0].plot(ref.t_s, ref.p_world[:, i], '--', color=COLORS[i],
                         label=f'{axis} reference')
            axes[1].plot(ref.t_s, ref_rpy[:, i], '--', color=COLORS[i],
                         label=('roll', 'pitch', 'yaw')[i] + ' reference')
        index = nearest(body.t_s, ref.t_s, 0.0015)
        ok = index >= 0
        if ok.any():
            error = _log_errors_deg(ref.R_world_body[ok], body.R_world_body[index[ok]])
            for i, axis in enumerate(AXES):
                axes[2].plot(ref.t_s[ok], error[:, i], color=COLORS[i],
                             label=f'e_R {axis} (body axis)')
            axes[2].plot(ref.t_s[ok], np.linalg.norm(error, axis=1), 'k', lw=0.8,
                         label='|e_R|')
            axes[2].legend(fontsize=8, ncol=4, loc='upper right')
    else:
        why = _why(data, 'reference')
        _stamp(fig, f'reference and orientation error e_R not shown: {why}')
        notes.append(f'body_pose.png drawn without the reference: {why}')
    axes[0].set_ylabel('position in odom (m)')
    axes[1].set_ylabel('roll, pitch, yaw (deg)')
    if ref is not None:
        axes[2].set_ylabel('e_R = log(R_d^T R) (deg)')
    axes[-1].set_xlabel('time (s)')
    for ax in axes[:2]:
        ax.legend(fontsize=7, ncol=3, loc='upper left')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f'{data.label}: body pose against the reference' if ref is not None else
                 f'{data.label}: body pose (no reference recorded)')
    return fig


def grf(data: RunData, notes: List[str]):
    _need(data, 'grf')
    forces = data.grf.forces_world
    t = data.grf.t_s
    margin = friction_margin(forces, data.mu, data.ground_normal)
    pyramid = pyramid_margin(forces, data.mu, data.ground_normal)
    loaded = np.linalg.norm(forces, axis=2) > 1e-9
    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True, constrained_layout=True,
                             gridspec_kw={'width_ratios': [2, 1]})
    for leg_index, leg in enumerate(LEGS):
        ax = axes[leg_index, 0]
        for i, axis in enumerate(AXES):
            ax.step(t, forces[:, leg_index, i], where='post', color=COLORS[i],
                    label=f'f_{axis} MPC')
        if data.measured_forces is not None:
            m = data.measured_forces
            ax.plot(m.t_s, m.forces_world[:, leg_index, 2], ':', color='k', lw=0.8,
                    label='f_z measured (sim)')
        ax.set_ylabel(f'{leg} force (N)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc='upper right')
        ax = axes[leg_index, 1]
        shown = np.where(loaded[:, leg_index], margin[:, leg_index], np.nan)
        ax.step(t, shown, where='post', color='tab:purple', label='mu f_n - |f_t|')
        ax.step(t, np.where(loaded[:, leg_index], pyramid[:, leg_index], np.nan), where='post',
                color='0.5', lw=0.7, label='pyramid (QP)')
        ax.axhline(0.0, color='tab:red', lw=0.8, ls='--', label='cone boundary')
        if np.isfinite(shown).any():
            ax.set_title(f'min margin {np.nanmin(shown):.1f} N', fontsize=8)
        ax.set_ylabel('cone margin (N)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='upper right')
    axes[-1, 0].set_xlabel('time (s)')
    axes[-1, 1].set_xlabel('time (s)')
    fig.suptitle(f'{data.label}: ground reaction forces (world axes) and friction-cone '
                 f'margin, mu = {data.mu:g} ({data.mu_source})\nmargin of the circular cone '
                 f'(purple) and of the pyramid |f_t1|, |f_t2| <= mu f_n the MPC enforces '
                 f'(grey), which allows |f_t| up to 1.41 mu f_n', fontsize=10)
    if data.measured_forces is None:
        notes.append(f"grf.png without measured foot forces: {_why(data, 'measured_forces')}")
    return fig


def contacts(data: RunData, notes: List[str]):
    _need(data, 'plan_contact')
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    measured = data.measured_contact

    def bars(track, leg_index, y, color, label):
        t, on = track.t_s, track.stance[:, leg_index]
        if len(t) < 2:
            return
        step = np.append(np.diff(t), np.median(np.diff(t)))
        spans = [(a, b) for a, b, s in zip(t, step, on) if s]
        ax.broken_barh(spans, (y, 0.35), facecolors=color, label=label if leg_index == 0
                       else None)

    for leg_index in range(len(LEGS)):
        y = len(LEGS) - 1 - leg_index
        bars(data.plan_contact, leg_index, y + 0.05, 'tab:blue', 'planned stance')
        if measured is not None:
            bars(measured, leg_index, y - 0.4, 'tab:green', 'measured contact (f_n > 0)')
    ax.set_yticks([len(LEGS) - 1 - i for i in range(len(LEGS))], LEGS)
    ax.set_xlabel('time (s)')
    ax.set_ylabel('leg')
    ax.set_ylim(-0.6, len(LEGS))
    ax.grid(alpha=0.3, axis='x')
    ax.legend(fontsize=8, loc='upper right', ncol=2)
    if measured is None:
        why = _why(data, 'measured_contact')
        _stamp(fig, f'measured contact not available: {why}')
        notes.append(f'contacts.png without the measured contact: {why}')
    fig.suptitle(f'{data.label}: contact timeline, plan (point 0) against measured')
    return fig


def joint_torques(data: RunData, notes: List[str]):
    _need(data, 'torques')
    torques, limits = data.torques, data.torque_limits_nm
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True, constrained_layout=True)
    per_leg = max(1, len(torques.names) // len(LEGS))
    worst = []
    for leg_index, leg in enumerate(LEGS):
        ax = axes[leg_index]
        for k in range(per_leg):
            j = leg_index * per_leg + k
            if j >= len(torques.names):
                break
            color = COLORS[k % 3]
            name = torques.names[j]
            ax.plot(torques.t_s, torques.tau_nm[:, j], color=color, lw=0.9,
                    label=f'{name} applied')
            if data.commanded_torques is not None and name in data.commanded_torques.names:
                c = data.commanded_torques
                ax.plot(c.t_s, c.tau_nm[:, c.names.index(name)], ':', color=color, lw=0.8,
                        label=f'{name} commanded')
            if limits is not None:
                ax.axhline(limits[j], color=color, ls='--', lw=0.8)
                ax.axhline(-limits[j], color=color, ls='--', lw=0.8)
                worst.append(np.nanmax(np.abs(torques.tau_nm[:, j])) / limits[j])
        ax.set_ylabel(f'{leg} torque (N m)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc='upper right')
    axes[-1].set_xlabel('time (s)')
    title = f'{data.label}: joint torques'
    if limits is not None:
        title += f' against their limits (dashed); peak |tau| / limit = {max(worst):.0%}'
    else:
        why = _why(data, 'torque_limits')
        _stamp(fig, f'torque limits not shown: {why}')
        notes.append(f'joint_torques.png without limits: {why}')
    fig.suptitle(title, fontsize=10)
    return fig


def mpc_solve_time(data: RunData, notes: List[str]):
    _need(data, 'solve')
    s = data.solve
    status = s.qp_status
    qp = np.isfinite(s.solve_ms) & (status >= 0) & ~s.safe_stance
    counts = {'ticks': len(status), 'solved': int(np.sum(status == 0)),
              'fallback (1/2)': int(np.sum(status > 0)), 'no QP (-1)': int(np.sum(status < 0)),
              'safe stance': int(np.sum(s.safe_stance))}
    if not qp.any():
        raise Skip('no tick of mpc/status reports a QP solve time')
    solve = s.solve_ms[qp]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True,
                             gridspec_kw={'width_ratios': [3, 2]})
    ax = axes[0]
    period_ms = 1e3 * data.tick_period_s if data.tick_period_s else None
    off_scale = period_ms is not None and period_ms > 1.5 * solve.max()
    top = 1.1 * solve.max() if (off_scale or period_ms is None) else 1.1 * period_ms
    ax.hist(solve, bins=np.linspace(0.0, max(top, 1e-3), 50), color='tab:blue', alpha=0.8,
            label=f'QP solve time ({len(solve)} ticks)')
    text = [f'{k}: {v}' for k, v in counts.items()]
    text.append(f'median {np.median(solve):.2f} ms, p99 {np.percentile(solve, 99):.2f} ms, '
                f'max {solve.max():.2f} ms')
    if period_ms is not None:
        if off_scale:
            ratio = period_ms / solve.max()
            ax.annotate(f'tick period {period_ms:g} ms\n(off scale, {ratio:.0f}x the slowest '
                        f'solve) →', xy=(1.0, 0.9), xycoords='axes fraction',
                        ha='right', va='top', color='tab:red', fontsize=8)
        else:
            ax.axvline(period_ms, color='tab:red', ls='--',
                       label=f'tick period {period_ms:g} ms')
        text.append(f'over the period: {int(np.sum(solve > period_ms))}')
    else:
        notes.append('mpc_solve_time.png without the tick period: not in mpc/status, no dt_s')
    ax.set_xlabel('solve time (ms)')
    ax.set_ylabel('ticks')
    ax.legend(fontsize=8)
    ax.text(0.98, 0.55, '\n'.join(text), transform=ax.transAxes, ha='right', va='center',
            fontsize=8, bbox={'facecolor': 'white', 'alpha': 0.8})
    ax = axes[1]
    ax.plot(s.t_s[qp], solve, '.', ms=3, label='solve time')
    if data.tick_period_s:
        ax.axhline(1e3 * data.tick_period_s, color='tab:red', ls='--', label='tick period')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('solve time (ms)')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f'{data.label}: MPC solve time (wall clock of the solver)')
    return fig


def estimator(data: RunData, notes: List[str]):
    _need(data, 'estimate', 'truth')
    est, truth = data.estimate, data.truth
    index = nearest(est.t_s, truth.t_s, 0.0005)
    ok = index >= 0
    if not ok.any():
        raise Skip('no state_estimate stamp matches a ground_truth/odom stamp')
    t = truth.t_s[ok]
    e = index[ok]
    dp = est.p_world[e] - truth.p_world[ok]
    dv = est.v_world[e] - truth.v_world[ok]
    dR = _log_errors_deg(truth.R_world_body[ok], est.R_world_body[e])
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    for i, axis in enumerate(AXES):
        axes[0].plot(t, 100 * dp[:, i], color=COLORS[i], label=f'{axis}')
        axes[1].plot(t, dv[:, i], color=COLORS[i], label=f'v_{axis} (world)')
        axes[2].plot(t, dR[:, i], color=COLORS[i], label=f'{axis} (body axis)')
    axes[0].set_ylabel('position error (cm)')
    axes[1].set_ylabel('velocity error (m/s)')
    axes[2].set_ylabel('log(R_true^T R_est) (deg)')
    axes[2].set_xlabel('time (s)')
    rms = np.sqrt(np.mean(np.sum(dv ** 2, axis=1)))
    axes[0].set_title(f'final horizontal error {100 * np.linalg.norm(dp[-1, :2]):.2f} cm; '
                      f'velocity RMS error {rms:.4f} m/s', fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3, loc='upper left')
    fig.suptitle(f'{data.label}: state estimate minus ground truth')
    return fig


FIGURES: List[tuple] = [
    ('body_pose.png', body_pose), ('grf.png', grf), ('contacts.png', contacts),
    ('joint_torques.png', joint_torques), ('mpc_solve_time.png', mpc_solve_time),
    ('estimator.png', estimator),
]


def write_figures(data: RunData, out_dir, figures=None) -> PlotReport:
    """Draw every figure that has its inputs into out_dir; the report lists the files and
    the notes (skipped figures, missing optional inputs, data notes)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = PlotReport(notes=list(data.notes))
    for name, draw in figures or FIGURES:
        draw: Callable
        try:
            fig = draw(data, report.notes)
        except Skip as why:
            plt.close('all')
            report.notes.append(f'{name} skipped: {why}')
            continue
        fig.savefig(out_dir / name, dpi=DPI)
        plt.close(fig)
        report.written.append(out_dir / name)
    return report

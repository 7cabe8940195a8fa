"""Plots in the manner of the paper's Fig. 3-5 (matplotlib, Agg backend)."""
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.legs import LEGS  # noqa: E402
from .srb_output import orientation_errors, pitch_angles  # noqa: E402


def write_plots(result, out_dir: Path) -> None:
    t = result.t
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    error = result.x[:, 0:3] - result.ref_p
    for i, name in enumerate('xyz'):
        axes[0].plot(t, 100 * error[:, i], label=f'{name}')
    axes[0].set_ylabel('CoM deviation (cm)')
    axes[0].legend()
    eR = np.degrees(orientation_errors(result))
    for i, name in enumerate(('roll', 'pitch', 'yaw')):
        axes[1].plot(t, eR[:, i], label=f'e_R {name}')
    axes[1].set_ylabel('orientation deviation (deg)')
    axes[1].set_xlabel('t (s)')
    axes[1].legend()
    fig.suptitle(f'{result.scenario.name}: deviation from the reference (Fig. 3 style)')
    fig.savefig(Path(out_dir) / 'deviation.png', dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    axes[0].plot(t, result.x[:, 0], label='x')
    axes[0].plot(t, result.ref_p[:, 0], '--', label='x reference')
    axes[0].plot(t, result.x[:, 3], label='vx')
    axes[0].set_ylabel('m, m/s')
    axes[0].legend()
    for i, leg in enumerate(LEGS):
        axes[1].plot(t, result.u[:, 3 * i + 2], label=f'f_z {leg}')
    axes[1].set_ylabel('GRF z (N)')
    axes[1].set_xlabel('t (s)')
    axes[1].legend()
    fig.savefig(Path(out_dir) / 'tracking_forces.png', dpi=90)
    plt.close(fig)

    if result.scenario.gait == 'bound' or result.scenario.reference == 'flip':
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        pitch = pitch_angles(result)
        axes[0].plot(pitch, result.x[:, 16])
        axes[0].set_xlabel('pitch (rad)')
        axes[0].set_ylabel('pitch rate (rad/s)')
        axes[0].set_title('pitch orbit (Fig. 4a style)')
        axes[1].plot(t, np.degrees(pitch), label='pitch')
        axes[1].plot(t, np.degrees(np.arcsin(np.clip(-result.ref_R[:, 2, 0], -1, 1))), '--',
                     label='reference')
        axes[1].set_xlabel('t (s)')
        axes[1].set_ylabel('deg')
        axes[1].legend()
        fig.savefig(Path(out_dir) / 'pitch.png', dpi=90)
        plt.close(fig)

"""The paper's back flip with twist off the 45 degree ramp (Sec. III-A-3), closed loop in the
single-rigid-body simulator: MPC against the open-loop baseline on the perturbed ramp."""
import functools

import numpy as np
import pytest

from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import summarize
from srbmpc_ros.sim.srb_sim import run


@functools.lru_cache(maxsize=None)
def outcome(name, **overrides):
    result = run(load_scenario(name, **overrides))
    return result, summarize(result)


FLIP_LANDING_TOL_DEG = 15.0


def test_flip_reference_is_reproduced_open_loop_on_its_own_ramp():
    """Sanity of the simulator and the reference: the optimized forces land the flip."""
    _, summary = outcome('flip_twist_open_loop')
    assert summary['landing_orientation_error_deg'] < 0.5


def test_flip_on_the_perturbed_ramp_lands_within_fifteen_degrees_and_beats_open_loop():
    _, mpc = outcome('flip_twist_perturbed')
    _, open_loop = outcome('flip_twist_perturbed_open_loop')
    assert mpc['landing_orientation_error_deg'] <= FLIP_LANDING_TOL_DEG, mpc
    assert mpc['landing_orientation_error_deg'] < open_loop['landing_orientation_error_deg']


@pytest.mark.parametrize('name', ['flip_twist', 'flip_twist_perturbed'])
def test_flip_goes_through_pitch_ninety_with_every_qp_solved(name):
    result, summary = outcome(name)
    assert summary['max_tilt_deg'] > 120.0          # through 90 degrees and beyond
    assert summary['qp_failures'] == 0
    # every tick with a stance foot now solved a QP; the flight ticks had none to solve
    rows = np.searchsorted(result.t, result.tick_times - 1e-9)
    stance_now = result.contact[rows].any(axis=1)
    assert np.all(result.tick_status[stance_now] == 0)
    assert np.all(np.isin(result.tick_status[~stance_now], (0, -1)))
    assert summary['no_qp_ticks'] > 0 and summary['qp_solved'] + summary['no_qp_ticks'] == 120
    assert np.all(np.isfinite(result.u)) and np.all(np.isfinite(result.x))
    assert summary['mpc_ticks'] == 120              # 0.6 s at 5 ms: flight included
    assert not summary['fell']

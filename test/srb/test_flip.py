"""The paper's back flip with twist off the 45 degree ramp (Sec. III-A-3), closed loop in the
single-rigid-body simulator: MPC against the open-loop baseline on the perturbed ramp."""
import functools

import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.sim.flip_controller import FlipController
from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import summarize
from srbmpc_ros.sim.srb_sim import run


@functools.lru_cache(maxsize=None)
def outcome(name, **overrides):
    result = run(load_scenario(name, **overrides))
    return result, summarize(result)


FLIP_LANDING_TOL_DEG = 15.0
PITCH_PASSAGE_MIN_DEG = 80.0


def zyx_pitch_deg(result):
    """ZYX pitch of every 1 kHz row of the run (deg)."""
    R = np.array([so3.unvec(x[6:15]) for x in result.x])
    return np.degrees(np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0)))


def stance_in_horizon(result):
    """Per MPC tick: whether a stance foot is in its horizon (the reference's contacts at the
    interval midpoints t + (k + 1/2) dt, k < horizon, as the MPC sees them)."""
    controller = FlipController(result.scenario, result.robot)
    dt = controller.dt_s
    return np.array([any(controller.reference.at(t + (k + 0.5) * dt).contact.any()
                         for k in range(controller.core.settings.horizon))
                     for t in result.tick_times])


def test_flip_reference_is_reproduced_open_loop_on_its_own_ramp():
    """Sanity of the simulator and the reference: the optimized forces land the flip."""
    _, summary = outcome('flip_twist_open_loop')
    assert summary['landing_orientation_error_deg'] < 0.5


@pytest.mark.parametrize('formulation', ['vecR', 'eta'])
def test_flip_on_the_perturbed_ramp_lands_within_fifteen_degrees_and_beats_open_loop(
        formulation):
    _, mpc = outcome('flip_twist_perturbed', formulation=formulation)
    _, open_loop = outcome('flip_twist_perturbed_open_loop')
    assert mpc['landing_orientation_error_deg'] <= FLIP_LANDING_TOL_DEG, mpc
    assert mpc['landing_orientation_error_deg'] < open_loop['landing_orientation_error_deg']


@pytest.mark.parametrize('formulation', ['vecR', 'eta'])
@pytest.mark.parametrize('name', ['flip_twist', 'flip_twist_perturbed'])
def test_flip_goes_through_pitch_ninety_with_every_qp_solved(name, formulation):
    result, summary = outcome(name, formulation=formulation)
    # the body x axis passes (near) vertical: the Euler singularity, and beyond: upside down
    max_pitch_deg = float(np.abs(zyx_pitch_deg(result)).max())
    assert max_pitch_deg >= PITCH_PASSAGE_MIN_DEG
    assert summary['max_tilt_deg'] > 120.0
    # every tick with a stance foot in its horizon solved a QP (status 0, never a fallback);
    # the flight ticks with none called no QP (status -1) and are counted apart
    stance = stance_in_horizon(result)
    assert stance.any() and (~stance).any()
    assert np.all(result.tick_status[stance] == 0)
    assert np.all(result.tick_status[~stance] == -1)
    assert summary['qp_failures'] == 0
    assert summary['qp_solved'] == np.count_nonzero(stance)
    assert summary['no_qp_ticks'] == np.count_nonzero(~stance)
    assert np.all(np.isfinite(result.u)) and np.all(np.isfinite(result.x))
    assert not summary['fell']

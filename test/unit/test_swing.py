"""Swing-foot trajectory: end points, zero end velocities, apex, derivatives."""
import numpy as np
import pytest

from srbmpc_ros.core.swing import SwingTrajectory
from srbmpc_ros.errors import ConfigError

POSITION_TOL_M = 1e-12
DERIVATIVE_REL_TOL = 1e-5


@pytest.fixture
def swing():
    return SwingTrajectory(np.array([0.10, 0.05, 0.015]), np.array([0.22, 0.02, 0.035]),
                           apex_height_m=0.05, duration_s=0.25)


def test_end_points_and_rest_at_both_ends(swing):
    start, end = swing.sample(0.0), swing.sample(1.0)
    np.testing.assert_allclose(start.p_world, swing.lift_off_world, atol=POSITION_TOL_M)
    np.testing.assert_allclose(end.p_world, swing.foothold_world, atol=POSITION_TOL_M)
    for sample in (start, end):
        np.testing.assert_allclose(sample.v_world_mps, 0.0, atol=1e-12)
        np.testing.assert_allclose(sample.a_world_mps2, 0.0, atol=1e-9)


def test_apex_at_mid_swing_is_the_highest_point(swing):
    mid = swing.sample(0.5)
    assert mid.p_world[2] == pytest.approx(0.035 + 0.05, abs=POSITION_TOL_M)
    assert mid.v_world_mps[2] == pytest.approx(0.0, abs=1e-12)
    heights = [swing.sample(phase).p_world[2] for phase in np.linspace(0.0, 1.0, 201)]
    assert max(heights) == pytest.approx(swing.apex_z, abs=POSITION_TOL_M)
    assert min(heights) >= 0.015 - POSITION_TOL_M


def test_velocity_and_acceleration_match_finite_differences(swing):
    h_s = 1e-6
    phases = np.linspace(0.0, 1.0, 101)
    scale_v = max(np.abs(swing.sample(u).v_world_mps).max() for u in phases)
    scale_a = max(np.abs(swing.sample(u).a_world_mps2).max() for u in phases)
    for phase in np.linspace(0.03, 0.97, 16):  # not 0.5: the jerk jumps at the apex
        t = phase * swing.duration_s
        before = swing.sample((t - h_s) / swing.duration_s)
        after = swing.sample((t + h_s) / swing.duration_s)
        here = swing.sample(phase)
        v_fd = (after.p_world - before.p_world) / (2 * h_s)
        a_fd = (after.v_world_mps - before.v_world_mps) / (2 * h_s)
        np.testing.assert_allclose(here.v_world_mps, v_fd, atol=DERIVATIVE_REL_TOL * scale_v)
        np.testing.assert_allclose(here.a_world_mps2, a_fd, atol=DERIVATIVE_REL_TOL * scale_a)


def test_acceleration_is_continuous_at_the_apex(swing):
    below, above = swing.sample(0.5 - 1e-9), swing.sample(0.5 + 1e-9)
    np.testing.assert_allclose(below.a_world_mps2, above.a_world_mps2, atol=1e-4)


def test_phase_outside_unit_interval_rests_at_the_end_points(swing):
    np.testing.assert_allclose(swing.sample(-0.2).p_world, swing.lift_off_world)
    np.testing.assert_allclose(swing.sample(1.3).p_world, swing.foothold_world)
    np.testing.assert_allclose(swing.sample(1.3).v_world_mps, 0.0)


@pytest.mark.parametrize('kwargs', [dict(duration_s=0.0), dict(apex_height_m=-0.01),
                                    dict(foothold_world=np.array([0.0, np.nan, 0.0]))])
def test_invalid_arguments_raise_config_error(kwargs):
    args = dict(lift_off_world=np.zeros(3), foothold_world=np.ones(3), apex_height_m=0.05,
                duration_s=0.2)
    args.update(kwargs)
    with pytest.raises(ConfigError):
        SwingTrajectory(**args)

"""core.gait_scheduler footholds, core.ground_plane: where the feet go and the ground they
stand on."""
import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.core.footholds import shoulders_body
from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.core.gait_scheduler import GaitScheduler, SchedulerInputs
from srbmpc_ros.core.ground_plane import GroundPlane, GroundPlaneEstimator, fit_plane
from srbmpc_ros.core.reference import Command
from srbmpc_ros.core.robot import load_robot

PANTHER = load_robot('panther')
CHEETAH = load_robot('mini_cheetah')


def _footholds(robot, command, v=None, R=np.eye(3), ground=GroundPlane(), t=0.45,
               gait='trot'):
    scheduler = GaitScheduler(robot, load_gait(gait))
    p = np.array([0.0, 0.0, robot.nominal_height_m])
    v = np.array([command.vx, command.vy, 0.0]) if v is None else v
    out = scheduler.update(t, SchedulerInputs(p, v, R, command, ground))
    return out, scheduler


def test_footholds_lead_the_shoulders_by_half_a_stance_along_the_command():
    out, scheduler = _footholds(PANTHER, Command(vx=0.3))
    trot = load_gait('trot')
    touchdown = (scheduler.schedule.next_touchdown_ns() - out.plan.t_ns) / 1e9
    shoulders = shoulders_body(PANTHER)
    # at the commanded speed: shoulder at touchdown + k T_stance v (no capture-point term)
    expected = shoulders[:, 0] + 0.3 * touchdown + trot.foothold_gain * trot.stance_s * 0.3
    np.testing.assert_allclose(out.footholds_world[:, 0], expected, atol=1e-12)
    np.testing.assert_allclose(out.footholds_world[:, 1], shoulders[:, 1], atol=1e-12)
    np.testing.assert_allclose(out.footholds_world[:, 2], 0.0)


def test_mini_cheetah_footholds_are_about_its_shoulders_centred_under_the_com():
    out, _ = _footholds(CHEETAH, Command(), gait='stand')
    feet = out.footholds_world
    width = CHEETAH.nominal_feet_body[0, 1] - CHEETAH.nominal_feet_body[1, 1]
    np.testing.assert_allclose(feet[0, 1] - feet[1, 1], width)       # the shoulders' width
    np.testing.assert_allclose(feet[:, :2].mean(axis=0), 0.0, atol=1e-12)   # under the CoM
    # not about the hips, which are 12 cm narrower
    hips = CHEETAH.hip_positions_body
    assert width - (hips[0, 1] - hips[1, 1]) > 0.1


def test_footholds_stay_within_the_robot_limit_and_land_on_the_ground_plane():
    plane = GroundPlane(0.0, 0.0, 0.05, np.tan(np.radians(10.0)), -0.05)
    yaw = so3.rot_z(0.4)
    out, scheduler = _footholds(PANTHER, Command(vx=3.0, vy=-1.0),
                                v=np.array([0.5, 2.0, 0.0]), R=yaw, ground=plane)
    feet = out.footholds_world
    np.testing.assert_allclose(feet[:, 2], plane.heights_at(feet[:, :2]), atol=1e-12)
    # the offset from where each shoulder will be at touchdown is clipped, per axis
    lead = (scheduler.schedule.next_touchdown_ns() - out.plan.t_ns) / 1e9
    v_des = yaw @ np.array([3.0, -1.0, 0.0])
    shoulders = (shoulders_body(PANTHER) @ yaw.T)[:, :2]
    offset = feet[:, :2] - (lead[:, None] * v_des[:2] + shoulders)
    assert np.all(np.abs(offset) <= PANTHER.foothold_limit_m + 1e-12)
    assert np.any(np.isclose(np.abs(offset), PANTHER.foothold_limit_m))


def test_a_plane_through_four_feet_is_found_exactly():
    rng = np.random.default_rng(3)
    truth = GroundPlane(0.3, -0.2, 0.1, 0.17, -0.3)
    xy = rng.uniform(-0.5, 0.5, size=(4, 2))
    feet = np.column_stack([xy, truth.heights_at(xy)])
    plane = fit_plane(feet)
    probe = rng.uniform(-1.0, 1.0, size=(10, 2))
    np.testing.assert_allclose(plane.heights_at(probe), truth.heights_at(probe), atol=1e-12)
    n = plane.normal_world
    assert n[2] > 0 and abs(np.linalg.norm(n) - 1.0) < 1e-12
    np.testing.assert_allclose(n @ np.array([1.0, 0.0, truth.slope_x]), 0.0, atol=1e-12)


def test_feet_on_a_line_give_no_slope_across_it_and_only_stance_feet_move_the_plane():
    line = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.01], [0.2, 0.0, 0.02], [0.3, 0.0, 0.03]])
    plane = fit_plane(line)
    assert plane.slope_x == pytest.approx(0.1) and plane.slope_y == pytest.approx(0.0)
    estimator = GroundPlaneEstimator(np.array([[0.15, 0.1, 0.0], [0.15, -0.1, 0.0],
                                               [-0.15, 0.1, 0.0], [-0.15, -0.1, 0.0]]))
    raised = estimator._points.copy()
    raised[:, 2] += 0.05
    assert estimator.update(0.0, raised, np.zeros(4, bool)).height_m == 0.0   # all swinging
    assert estimator.update(0.02, raised, np.zeros(4, bool)).height_m == 0.0
    # all down, raised: the plane follows (low-passed, and the feet's earlier stance points
    # weighed until their new stance has CONTACT_AVERAGE_SAMPLES samples)
    for t in np.arange(1, 76) * 0.02:
        plane = estimator.update(0.02 + t, raised, np.ones(4, bool))
    assert plane.height_at(0.0, 0.0) == pytest.approx(0.05, abs=1e-4)


def test_plan_lookup_at_one_time_is_the_vectorized_sample():
    """ContactPlan.at (plain floats, the nodes' per-sample path) equals sample()."""
    from srbmpc_ros.core.gait import load_gait
    from srbmpc_ros.core.gait_schedule import sample_gait
    for name in ('trot', 'bound', 'gallop', 'stand'):
        plan = sample_gait(load_gait(name), 1_230_000_000, 20_000_000, 15)
        for t_ns in range(plan.t_ns, plan.t_ns + plan.horizon_ns, 1_700_000):
            state, samples = plan.at(t_ns), plan.sample([t_ns])
            # asked again for the same time (estimator and leg layer): the same, read-only
            assert plan.at(t_ns) is state and not state.contact.flags.writeable
            np.testing.assert_array_equal(state.contact, samples.stance[0])
            stance = samples.stance[0]
            np.testing.assert_allclose(state.swing_progress,
                                       np.where(stance, 0.0, samples.progress[0]), atol=1e-12)
            np.testing.assert_allclose(state.swing_duration_s,
                                       np.where(stance, plan.next_swing_s(),
                                                samples.duration_s[0]), atol=1e-12)

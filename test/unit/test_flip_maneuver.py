"""The flip maneuver's plan, footholds and leg targets (core.flip_maneuver) and its PyBullet
world (sim.flip_world): the plan is the reference's contact schedule, the legs' targets put
the feet where the reference has them, the world starts the robot on the ramp at rest."""
import numpy as np
import pytest

from srbmpc_ros.core.contact_plan import NS_PER_S
from srbmpc_ros.core.flip_maneuver import (FLIP_GAIT, FlipClock, FlipManeuver,
                                           foot_centres_body, reference_joint_angles)
from srbmpc_ros.core.flip_reference import FlipReference
from srbmpc_ros.core.joint_command import JointCommand
from srbmpc_ros.core.leg_kinematics import LegKinematics
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.resources import config_path

REFERENCE = FlipReference.load(config_path('flip/flip_twist_45.csv'))
ROBOT = load_robot('panther_flip')
KIN = LegKinematics.from_robot(ROBOT)
RADIUS = ROBOT.description['foot_radius_m']


def maneuver():
    return FlipManeuver(REFERENCE, ROBOT, KIN, RADIUS)


def test_the_plan_is_the_reference_contact_schedule():
    m = maneuver()
    t0 = 3 * NS_PER_S
    step = 20_000_000
    plan = m.plan(t0, t0, step, 40)
    assert plan.gait == FLIP_GAIT
    for k in range(40):
        tau = k * step / NS_PER_S
        np.testing.assert_array_equal(plan.stance[k], REFERENCE.at(tau).contact)
    # read between points (the legs' and the MPC's contact at any time) it is still the same
    for tau in (0.095, 0.105, 0.199, 0.201, 0.499, 0.501):
        np.testing.assert_array_equal(plan.at(t0 + int(tau * NS_PER_S)).contact,
                                      REFERENCE.at(tau).contact)
    assert m.t_liftoff_s == pytest.approx(0.2) and m.t_touchdown_s == pytest.approx(0.5)


def test_flip_clock_starts_at_the_first_flip_plan_and_stops_after():
    m, clock = maneuver(), FlipClock()
    clock.observe(m.plan(5, 5, 20, 3))
    clock.observe(m.plan(5, 25, 20, 3))
    assert clock.tau(45) == pytest.approx(40e-9)
    clock.observe(None)
    assert clock.t0_ns is None


def test_joint_angles_put_the_feet_on_the_reference_feet():
    for k in (0, 30, 100):
        q = reference_joint_angles(REFERENCE, k, KIN, RADIUS)
        np.testing.assert_allclose(KIN.foot_positions(q), foot_centres_body(REFERENCE, k, RADIUS),
                                   atol=1e-9)


def test_footholds_stance_reference_feet_swing_landing_offsets():
    m = maneuver()
    s = REFERENCE.at(0.15)
    points = m.footholds(0.15, s.p, s.R)
    stance = s.contact
    np.testing.assert_allclose(points[stance], REFERENCE.feet[30][stance])
    # on the reference's pose at touchdown the landing offsets give its landing feet
    kt = m.k_touchdown
    landing = m.footholds(0.45, REFERENCE.p[kt], REFERENCE.R[kt])
    np.testing.assert_allclose(landing, REFERENCE.feet[kt], atol=2e-5)  # R rounded in the CSV
    assert np.all(landing[:, 2] == 0.0)      # behind the ramp: the flat ground


def test_flight_legs_tuck_then_extend_to_the_landing_angles_without_feed_forward():
    m = maneuver()
    np.testing.assert_allclose(m.flight_targets(0.3), m.q_tuck)
    np.testing.assert_allclose(m.flight_targets(0.495), m.q_landing)
    mid = m.flight_targets(0.5 - 0.035)
    assert np.all(np.minimum(m.q_tuck, m.q_landing) - 1e-12 <= mid)
    assert np.all(mid <= np.maximum(m.q_tuck, m.q_landing) + 1e-12)
    q = np.zeros(12)
    base = JointCommand(np.full(12, 3.0), q, np.zeros(12), np.zeros(12), np.full(12, 0.1))
    stance = np.array([False, False, True, True])
    s = REFERENCE.at(0.15)
    out = m.leg_command(0.15, stance, base, q, s.p, s.R)
    assert np.all(out.effort_nm[:6] == 0.0) and np.all(out.effort_nm[6:] == 3.0)
    np.testing.assert_allclose(out.q_des_rad[:6], m.q_tuck[:6])
    assert np.all(out.kp[:6] == m.legs.flight_kp)
    landed = m.leg_command(0.55, np.ones(4, bool), base, q, s.p, s.R)
    np.testing.assert_allclose(landed.q_des_rad, m.q_landing)
    assert np.all(landed.kp == m.legs.landing_kp) and np.all(landed.effort_nm == 3.0)


def test_the_flip_world_starts_on_the_ramp_at_the_reference_state():
    pytest.importorskip('pybullet')
    from srbmpc_ros.sim.flip_world import reset_for_flip, self_collisions
    from srbmpc_ros.sim.pybullet_world import ImuNoise, PyBulletWorld
    with PyBulletWorld('panther_flip', imu_noise=ImuNoise.perfect()) as world:
        reset_for_flip(world, REFERENCE, 0.8)
        np.testing.assert_allclose(world.foot_positions_world(),
                                   REFERENCE.feet[0] + RADIUS * REFERENCE.normals_at_row(0),
                                   atol=1e-6)
        np.testing.assert_allclose(world.ground_truth().p_world, REFERENCE.p[0], atol=1e-6)
        q0 = world.joint_state().q_rad
        for _ in range(20):
            world.step(JointCommand(np.zeros(12), q0, np.zeros(12)))
        assert world.foot_contacts().in_contact.all()      # standing on the ramp's box
        m = maneuver()
        for q in (m.q_tuck, m.q_landing):
            assert self_collisions(world, q) == []

"""PyBullet world: robot models, the command law, standing, pushes, sensors, determinism."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from srbmpc_ros.core.joint_command import JointCommand, command_torque
from srbmpc_ros.core.leg_kinematics import nominal_joint_angles, stance_torques
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.state_estimator import StateEstimator, stance_trust
from srbmpc_ros.core.swing import SwingTrajectory
from srbmpc_ros.errors import ConfigError
from srbmpc_ros.sim.pybullet_world import ImuNoise, PyBulletWorld

TABLE_I_MASS_KG = 5.5
TABLE_I_INERTIA_KGM2 = np.array([0.026, 0.112, 0.075])
# Table I's inertia is not realizable (I_yy > I_xx + I_zz); the URDF is within this of it.
TABLE_I_INERTIA_REL_TOL = 0.11
LEG_MASS_FRACTION_MAX = 0.10
STAND_HEIGHT_FRACTION_MIN = 0.9
STAND_TILT_MAX_RAD = np.deg2rad(3.0)
READ_BACK_TOL = 1e-6       # PyBullet's transforms round near float precision
IMU_SAMPLES = 1500
NOISE_STD_REL_TOL = 0.1     # the sample std of 1500 draws is within ~2 % (1 sigma)


def hold_command(world, q_target=None, feed_forward=True):
    """Joint PD to q_target (default nominal) plus, optionally, stance torques carrying the
    weight equally on four feet."""
    q = nominal_joint_angles(world.robot) if q_target is None else q_target
    effort = np.zeros(12)
    if feed_forward:
        J = world.kinematics.jacobians(q)
        f_world = np.tile([0.0, 0.0, world.robot.weight_n / 4.0], (4, 1))
        effort = stance_torques(J, np.eye(3), f_world).reshape(12)
    return JointCommand(effort, q, np.zeros(12))


def tilt_rad(R):
    return float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))


@pytest.fixture(scope='module')
def panther():
    with PyBulletWorld('panther', seed=0) as world:
        yield world


def test_panther_mass_and_inertia_are_close_to_table_i(panther):
    panther.reset()
    whole = panther.composite_inertia()
    assert whole.mass_kg == pytest.approx(TABLE_I_MASS_KG, abs=1e-9)
    np.testing.assert_allclose(whole.com_world, panther.ground_truth().p_world, atol=1e-4)
    np.testing.assert_allclose(np.diag(whole.inertia_body), TABLE_I_INERTIA_KGM2,
                               rtol=TABLE_I_INERTIA_REL_TOL)
    np.testing.assert_allclose(np.diag(whole.inertia_body),
                               panther.robot.description['urdf_inertia_kgm2'], rtol=1e-3)
    off_diagonal = whole.inertia_body - np.diag(np.diag(whole.inertia_body))
    assert np.abs(off_diagonal).max() < 1e-4


@pytest.mark.parametrize('name', ['panther', 'mini_cheetah'])
def test_reset_and_ground_truth_agree_on_the_body_frame(name):
    """The body frame is neither PyBullet's base inertial frame nor (for mini_cheetah) the
    base-link frame: a reset state must read back unchanged."""
    rng = np.random.default_rng(2)
    with PyBulletWorld(name) as world:
        p = np.array([0.1, -0.2, 1.5])
        quat = Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_quat()
        v, w = rng.normal(0.0, 0.5, 3), rng.normal(0.0, 1.0, 3)
        world.reset(nominal_joint_angles(world.robot), p, quat, v, w)
        truth = world.ground_truth()
        np.testing.assert_allclose(truth.p_world, p, atol=READ_BACK_TOL)
        np.testing.assert_allclose(truth.R_world_body, Rotation.from_quat(quat).as_matrix(),
                                   atol=READ_BACK_TOL)
        np.testing.assert_allclose(truth.v_world, v, atol=READ_BACK_TOL)
        np.testing.assert_allclose(truth.w_body, w, atol=READ_BACK_TOL)
        np.testing.assert_allclose(truth.com_world, p, atol=1e-4)  # CoM at the body origin


def test_panther_legs_weigh_under_ten_percent(panther):
    import pybullet
    links = range(pybullet.getNumJoints(panther._body, physicsClientId=panther._client))
    legs = sum(pybullet.getDynamicsInfo(panther._body, link, physicsClientId=panther._client)[0]
               for link in links)
    assert legs / TABLE_I_MASS_KG < LEG_MASS_FRACTION_MAX


def test_mini_cheetah_description_matches_what_pybullet_simulates():
    robot = load_robot('mini_cheetah')
    with PyBulletWorld(robot) as world:
        whole = world.composite_inertia()
        assert whole.mass_kg == pytest.approx(robot.mass_kg, abs=1e-9)
        np.testing.assert_allclose(whole.com_world, world.ground_truth().p_world, atol=1e-4)
        np.testing.assert_allclose(whole.inertia_body, robot.description['urdf_inertia_kgm2'],
                                   atol=2e-4)
        # the MPC's model: without the shanks and toes, about the same CoM
        moving = world.composite_inertia(without_feet_and_shanks=True)
        np.testing.assert_allclose(moving.inertia_body, robot.inertia_body, atol=2e-4)


@pytest.mark.parametrize('name', ['panther', 'mini_cheetah'])
def test_joint_pd_stand_holds_the_body_for_two_seconds(name):
    with PyBulletWorld(name, seed=1) as world:
        command = hold_command(world)
        heights = []
        for _ in range(2000):
            world.step(command)
            truth = world.ground_truth()
            heights.append(truth.p_world[2])
            assert tilt_rad(truth.R_world_body) < STAND_TILT_MAX_RAD
        assert min(heights) > STAND_HEIGHT_FRACTION_MIN * world.robot.nominal_height_m
        contacts = world.foot_contacts()
        assert contacts.in_contact.all()
        np.testing.assert_allclose(contacts.force_world_n.sum(axis=0),
                                   [0.0, 0.0, world.robot.weight_n],
                                   atol=0.02 * world.robot.weight_n)


def test_without_torque_the_robot_collapses(panther):
    panther.reset()
    for _ in range(1000):
        panther.step(JointCommand(np.zeros(12)))
    assert panther.ground_truth().p_world[2] < 0.6 * panther.robot.nominal_height_m


def test_stance_feed_forward_reduces_the_sag_of_the_pd_stand(panther):
    sags = []
    for feed_forward in (False, True):
        panther.reset()
        for _ in range(1000):
            panther.step(hold_command(panther, feed_forward=feed_forward))
        sags.append(panther.robot.nominal_height_m - panther.ground_truth().p_world[2])
    assert sags[1] < 0.3 * sags[0]


def test_the_command_law_is_applied_and_clamped(panther):
    panther.reset()
    joints = panther.joints
    command = JointCommand(np.linspace(-20.0, 20.0, 12),
                           nominal_joint_angles(panther.robot) + 0.1, np.full(12, 0.5))
    state = panther.joint_state()
    expected = command_torque(command, state.q_rad, state.qd_radps, joints.command_kp,
                              joints.command_kd, joints.torque_limit_nm)
    applied = panther.step(command)
    np.testing.assert_allclose(applied, expected)
    np.testing.assert_allclose(panther.joint_state().tau_nm, expected)
    assert np.abs(applied).max() == pytest.approx(joints.torque_limit_nm.max())


def test_crouch_start_and_rise(panther):
    panther.reset_crouched()
    half = 0.5 * panther.robot.nominal_height_m
    assert panther.ground_truth().p_world[2] == pytest.approx(half)
    q_crouch = panther.stance_joint_angles(half)
    q_stand = nominal_joint_angles(panther.robot)
    for _ in range(1):
        panther.step(hold_command(panther, q_crouch))
    assert panther.foot_contacts().in_contact.all()
    for k in range(1500):
        s = min(1.0, k / 1000.0)
        panther.step(hold_command(panther, (1 - s) * q_crouch + s * q_stand))
    assert panther.ground_truth().p_world[2] > STAND_HEIGHT_FRACTION_MIN * 2 * half


def test_a_lateral_push_moves_the_body(panther):
    largest_y = []
    for push in (False, True):
        panther.reset()
        ys = []
        for k in range(400):
            if push and k == 100:
                panther.apply_push([0.0, 20.0, 0.0], 0.1)
            panther.step(hold_command(panther))
            ys.append(panther.ground_truth().p_world[1])
            if push and k == 200:
                assert panther.ground_truth().v_world[1] > 0.05
        largest_y.append(max(ys))
    assert largest_y[0] < 1e-4 and largest_y[1] > 0.005


def test_imu_noise_and_bias_statistics():
    noise = ImuNoise(gyro_bias_radps=(0.01, -0.02, 0.005), accel_bias_mps2=(0.1, 0.0, -0.1))
    noisy = PyBulletWorld('panther', seed=3, imu_noise=noise)
    clean = PyBulletWorld('panther', seed=3, imu_noise=ImuNoise.perfect())
    try:
        orientation, gyro, accel = [], [], []
        for world in (noisy, clean):
            world.reset()
        for _ in range(IMU_SAMPLES):
            readings = []
            for world in (noisy, clean):
                world.step(hold_command(world))
                readings.append(world.imu())
            a, b = readings
            orientation.append(Rotation.from_quat(b.quat_xyzw).inv()
                               * Rotation.from_quat(a.quat_xyzw))
            gyro.append(a.w_body_radps - b.w_body_radps)
            accel.append(a.specific_force_body_mps2 - b.specific_force_body_mps2)
        rotation_errors = np.array([r.as_rotvec() for r in orientation])
        for samples, std, bias in ((rotation_errors, noise.orientation_noise_rad, (0, 0, 0)),
                                   (np.array(gyro), noise.gyro_noise_radps, noise.gyro_bias_radps),
                                   (np.array(accel), noise.accel_noise_mps2,
                                    noise.accel_bias_mps2)):
            np.testing.assert_allclose(samples.std(axis=0), std, rtol=NOISE_STD_REL_TOL)
            np.testing.assert_allclose(samples.mean(axis=0), bias,
                                       atol=4 * std / np.sqrt(IMU_SAMPLES))
        # A resting accelerometer reads +g along body z (specific force), the gyro ~0.
        resting = clean.imu()
        np.testing.assert_allclose(resting.specific_force_body_mps2, [0.0, 0.0, 9.81], atol=0.05)
        np.testing.assert_allclose(resting.w_body_radps, 0.0, atol=1e-3)
    finally:
        noisy.close()
        clean.close()


def test_same_seed_same_run_other_seed_other_noise():
    def run(seed):
        with PyBulletWorld('panther', seed=seed) as world:
            log = []
            for k in range(400):
                if k == 50:
                    world.apply_push([5.0, 15.0, 0.0], 0.1)
                world.step(hold_command(world))
                log.append(np.concatenate([world.ground_truth().p_world,
                                           world.imu().specific_force_body_mps2]))
            return np.array(log)
    first, again, other = run(7), run(7), run(8)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first[:, :3], other[:, :3])  # physics has no noise
    assert not np.array_equal(first[:, 3:], other[:, 3:])


def test_estimator_tracks_a_pushed_stand_in_the_sim(panther):
    panther.reset()
    estimator = StateEstimator.from_robot(panther.robot)
    estimator.reset(0.0)
    errors = []
    for k in range(1000):
        if k == 200:
            panther.apply_push([15.0, 15.0, 0.0], 0.2)
        panther.step(hold_command(panther))
        joints = panther.joint_state()
        estimate = estimator.update(panther.t_s, panther.imu(), joints.q_rad, joints.qd_radps,
                                    np.ones(4))
        errors.append(estimate.v_world - panther.ground_truth().v_world)
    rms = np.sqrt(np.mean(np.sum(np.array(errors) ** 2, axis=1)))
    assert rms < 0.05
    truth = panther.ground_truth()
    assert abs(estimate.p_world[2] - truth.p_world[2]) < 0.01


def test_estimator_tracks_a_pd_trot_in_the_sim(panther):
    """A crude trot (joint PD on IK targets of the swing curves plus stance feed-forward, no
    balance control) at 0.3 m/s: the estimator, fed the planned contacts, against the truth."""
    speed_mps, period_s, seconds = 0.3, 0.3, 2.5
    half = period_s / 2
    panther.reset()
    estimator = StateEstimator.from_robot(panther.robot)
    estimator.reset(0.0, p_world=panther.ground_truth().p_world)
    start = panther.ground_truth().p_world
    feet = panther.robot.nominal_feet_body + np.array([0.0, 0.0, panther.foot_radius_m])
    errors = []
    for _ in range(int(seconds / panther.dt_s)):
        t = panther.t_s
        v = speed_mps * min(1.0, t)
        phase = (t % half) / half
        pair = int(t // half) % 2
        targets, trust, forces = np.zeros((4, 3)), np.zeros(4), np.zeros((4, 3))
        for i in range(4):
            if t < 0.5 or (i in (0, 3)) == (pair == 0):
                targets[i] = feet[i] + [v * half * (0.5 - phase), 0.0, 0.0]
                trust[i] = 1.0 if t < 0.5 else stance_trust(phase)
                forces[i, 2] = 1.0
            else:
                swing = SwingTrajectory(feet[i] - [v * half / 2, 0.0, 0.0],
                                        feet[i] + [v * half / 2, 0.0, 0.0], 0.04, half)
                targets[i] = swing.sample(phase).p_world
        forces *= panther.robot.weight_n / forces[:, 2].sum()
        q = panther.kinematics.inverse_all(targets)
        effort = stance_torques(panther.kinematics.jacobians(q),
                                panther.ground_truth().R_world_body, forces).reshape(12)
        panther.step(JointCommand(effort, q, np.zeros(12)))
        joints = panther.joint_state()
        estimate = estimator.update(panther.t_s, panther.imu(), joints.q_rad, joints.qd_radps,
                                    trust)
        truth = panther.ground_truth()
        errors.append(estimate.v_world - truth.v_world)
    travelled = np.linalg.norm(truth.p_world[:2] - start[:2])
    assert travelled > 0.3 and truth.p_world[2] > 0.8 * panther.robot.nominal_height_m
    rms = np.sqrt(np.mean(np.sum(np.array(errors[500:]) ** 2, axis=1)))
    assert rms < 0.05, f'velocity RMS error {rms:.4f} m/s'
    drift = np.linalg.norm(estimate.p_world[:2] - truth.p_world[:2])
    assert drift < 0.05 * travelled, f'position error {drift:.4f} m over {travelled:.3f} m'


def test_sloped_ground_rises_towards_positive_x():
    slope_rad = 0.1
    with PyBulletWorld('panther', slope_rad=slope_rad) as world:
        world.reset(p_world=np.array([0.0, 0.0, world.robot.nominal_height_m + 0.03]))
        for _ in range(1000):
            world.step(hold_command(world))
        assert world.foot_contacts().in_contact.all()
        feet = world.foot_positions_world()  # on the plane: uphill towards +x
        front, hind = feet[:2].mean(axis=0), feet[2:].mean(axis=0)
        assert (front[2] - hind[2]) / (front[0] - hind[0]) == pytest.approx(np.tan(slope_rad),
                                                                            abs=0.005)
        R = world.ground_truth().R_world_body
        assert np.arcsin(-R[2, 0]) < -0.5 * slope_rad  # the body pitches nose up


@pytest.mark.parametrize('slope_deg', [0.0, 10.0, -10.0])
def test_the_start_poses_stand_on_the_ground(slope_deg):
    """stand, crouch and rolled put every foot sphere on the (sloped) plane at rest, the
    body along the ground; rolled turns it 25 deg about its x axis with each foot vertically
    below its shoulder, and a rolled stand holds its feet where they are."""
    from srbmpc_ros.core import so3
    from srbmpc_ros.core.footholds import shoulders_body
    with PyBulletWorld('panther', slope_rad=np.deg2rad(slope_deg)) as world:
        n = world.R_world_ground[:, 2]
        radius = world.foot_radius_m
        for start, height in (('stand', 1.0), ('crouch', 0.6), ('rolled', 1.0)):
            world.reset_start(start, crouch_height_fraction=0.6, roll_rad=np.deg2rad(25.0))
            truth = world.ground_truth()
            # (the nominal angles of the description are rounded to 1e-4 rad)
            np.testing.assert_allclose(world.foot_positions_world() @ n, radius, atol=1e-4)
            assert truth.p_world @ n == pytest.approx(height * world.robot.nominal_height_m)
            R_ground_body = world.R_world_ground.T @ truth.R_world_body
            roll = np.deg2rad(25.0) if start == 'rolled' else 0.0
            assert so3.angle_between(R_ground_body, so3.rot_x(roll)) < 1e-6
            if start == 'rolled':
                shoulders = truth.p_world + shoulders_body(world.robot) @ truth.R_world_body.T
                contact = world.foot_positions_world() - radius * n
                np.testing.assert_allclose(contact[:, :2], shoulders[:, :2], atol=1e-6)
        q = world.joint_state().q_rad
        feet = world.foot_positions_world()
        for _ in range(200):
            world.step(hold_command(world, q))
        assert world.foot_contacts().in_contact.all()
        assert np.abs(world.foot_positions_world() - feet).max() < 0.01
    with PyBulletWorld('panther') as world, pytest.raises(ConfigError):
        world.reset_start('upside_down')


def test_invalid_arguments_raise_config_error():
    with pytest.raises(ConfigError):
        PyBulletWorld('panther', dt_s=0.0)
    with pytest.raises(ConfigError):
        PyBulletWorld('no_such_robot')


def test_pybullet_enforces_the_robot_descriptions_joint_ranges():
    """The ranges come from config/robots/<robot>.yaml, not the URDF: panther's ab/ad stops
    at 0.7 rad, panther_flip's (the same URDF) at 1.8 rad, under a constant torque."""
    reached = {}
    for name, torque in (('panther', 8.0), ('panther_flip', 35.0)):
        with PyBulletWorld(name, imu_noise=ImuNoise.perfect()) as world:
            command = JointCommand(np.r_[torque, np.zeros(11)], np.zeros(12), np.zeros(12),
                                   np.zeros(12), np.zeros(12))
            for _ in range(1500):
                world.step(command)
            reached[name] = float(world.joint_state().q_rad[0])
    assert reached['panther'] == pytest.approx(0.7, abs=0.02)
    assert reached['panther_flip'] == pytest.approx(1.8, abs=0.02)


@pytest.mark.parametrize('torque_nm, bound', [(3.0, 'upper_rad'), (-3.0, 'lower_rad')])
def test_the_joint_ranges_are_in_urdf_angles_whatever_the_axis_sign(torque_nm, bound):
    """lower_rad/upper_rad are URDF joint angles, as q is: mini_cheetah's knee (axis_sign -1)
    driven by a constant torque in the air stops at the description's end of its range
    (its ranges were once mirrored in PyBullet: the standing knee sat on the stop)."""
    with PyBulletWorld('mini_cheetah', imu_noise=ImuNoise.perfect()) as world:
        q = nominal_joint_angles(world.robot)
        world.reset(q, [0.0, 0.0, 2.0])
        effort = np.zeros(12)
        effort[2] = torque_nm                                  # FL knee
        for _ in range(300):                                   # 0.3 s, still in the air
            world.step(JointCommand(effort))
        limit = getattr(world.joints, bound)[2]
        assert world.joint_state().q_rad[2] == pytest.approx(limit, abs=0.02)


FEET_CARRY_WEIGHT_REL_TOL = 0.01


@pytest.mark.parametrize('reach_m', [-0.08, 0.08])
def test_only_the_foot_spheres_touch_the_ground(reach_m):
    """mini_cheetah (panther's legs collide only through their feet) standing with the feet
    reach_m ahead of (or behind) the nominal footholds: the foot spheres carry the whole
    weight. The links that carry them touch no ground (mini_cheetah's shank mesh reaches
    2 mm above its sphere's bottom and 2 cm to its sides)."""
    import pybullet
    with PyBulletWorld('mini_cheetah', imu_noise=ImuNoise.perfect()) as world:
        feet = world.robot.nominal_feet_body.copy()
        feet[:, 0] += reach_m
        feet[:, 2] = -world.robot.nominal_height_m + world.foot_radius_m
        q = world.kinematics.inverse_all(feet)
        world.reset(q)
        command = JointCommand(np.zeros(12), q, np.zeros(12), np.full(12, 100.0),
                               np.full(12, 2.0))
        for _ in range(1000):
            world.step(command)
        points = pybullet.getContactPoints(bodyA=world._body, bodyB=world._plane,
                                           physicsClientId=world._client)
        assert {point[3] for point in points} <= set(world._foot_ids)
        assert world.foot_contacts().force_world_n[:, 2].sum() == pytest.approx(
            world.robot.weight_n, rel=FEET_CARRY_WEIGHT_REL_TOL)

"""core.reference: references follow the ground; gait profiles are what they integrate;
core.locomotion: a gait switch loads the preset and keeps the reference continuous."""
import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.core.contact_plan import NS_PER_S
from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.core.gait_schedule import sample_gait
from srbmpc_ros.core.ground_plane import GroundPlane
from srbmpc_ros.core.locomotion import GaitMpc, GaitMpcConfig, LocomotionInputs, profile_for
from srbmpc_ros.core.reference import Command, VelocityReference
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.srb_dynamics import RigidBodyState
from srbmpc_ros.core.weights import load_weights
from srbmpc_ros.errors import ConfigError

ROBOT = load_robot('panther')


def test_the_command_height_defaults_to_the_robot_nominal_height():
    assert Command().for_robot(load_robot('mini_cheetah')).height_m == 0.26
    assert Command(height_m=0.15).for_robot(ROBOT).height_m == 0.15


def test_the_reference_follows_the_ground_plane():
    trot = load_gait('trot')
    reference = VelocityReference(ROBOT, profile_for(trot, ROBOT))
    reference.reset(0.0, np.array([0.2, -0.1, 0.0]), 0.3)
    plan = sample_gait(trot, 0, 10_000_000, 60)
    command = Command(vx=0.4, vy=0.1)
    taus = np.linspace(0.0, 0.3, 7)
    p, v, R, w = reference.sample(0.0, command, taus, plan, GroundPlane())
    np.testing.assert_allclose(p[:, 2], ROBOT.nominal_height_m)
    for Ri in R:
        np.testing.assert_allclose(Ri, so3.rot_z(0.3), atol=1e-12)       # flat: Rz(yaw)
    plane = GroundPlane(0.0, 0.0, 0.1, np.tan(np.radians(10.0)), np.tan(np.radians(-4.0)))
    p, v, R, w = reference.sample(0.0, command, taus, plan, plane)
    np.testing.assert_allclose(p[:, 2] - plane.heights_at(p[:, :2]), ROBOT.nominal_height_m)
    np.testing.assert_allclose(v[:, 2], v[:, :2] @ [plane.slope_x, plane.slope_y])
    for Ri in R:
        np.testing.assert_allclose(Ri[:, 2], plane.normal_world, atol=1e-12)  # z: the normal
        assert abs(Ri[:, 0] @ plane.normal_world) < 1e-12                     # x on the plane
        heading = np.arctan2(Ri[1, 0], Ri[0, 0])
        assert heading == pytest.approx(0.3, abs=0.05)
        np.testing.assert_allclose(Ri.T @ Ri, np.eye(3), atol=1e-12)


@pytest.mark.parametrize('name', ['bound', 'pronk', 'gallop'])
def test_impulse_profiles_are_the_integrals_of_their_forces_and_torques(name):
    """z'' = sum(f_z) / m - g and pitch'' = tau / I_yy along the steady plan: the height and
    pitch profiles are what the reference forces (and the alpha_theta torque) integrate to."""
    gait = load_gait(name)
    profile = profile_for(gait, ROBOT)
    dt = 5e-4
    times = np.arange(0, int(2 * gait.period_s * NS_PER_S), int(dt * NS_PER_S))
    plan = sample_gait(gait, 0, 1_000_000, int(2 * gait.period_s * 1000) + 2)
    samples = plan.sample(times)
    def agree(integral, value, share=0.01):
        # integral(t) - integral(0) = int_0^t value over two cycles, within `share` of
        # max|value| x the time (integrated, not differentiated: the tables are looked up
        # at 0.5 ms steps)
        running = np.concatenate([[0.0], np.cumsum(0.5 * dt * (value[1:] + value[:-1]))])
        bound = share * np.abs(value).max() * len(value) * dt
        return np.abs(integral - integral[0] - running).max() <= bound

    z, zdot = profile.height_offset(samples)
    accel = profile.vertical_forces(samples).sum(axis=1) / ROBOT.mass_kg - ROBOT.gravity_mps2
    assert agree(zdot, accel) and agree(z, zdot)
    assert np.ptp(z) > 0.005                    # there is a profile
    pitch, rate = profile.pitch(samples)
    if gait.options.get('alpha_theta', 0.0) > 0.0:
        assert np.ptp(rate) > 1.0 and agree(pitch, rate)
    else:
        assert not pitch.any()


def _inputs(plan, state, command=Command(vx=0.3)):
    feet = state.p_world + ROBOT.nominal_feet_body
    feet[:, 2] = 0.0
    return LocomotionInputs(state, feet, command, plan, feet, GroundPlane())


def test_a_gait_switch_loads_the_preset_rebuilds_the_qp_and_keeps_the_reference():
    state = RigidBodyState(np.array([0.0, 0.0, 0.2]), np.array([0.3, 0.0, 0.0]), np.eye(3),
                           np.zeros(3))
    core = GaitMpc(ROBOT, load_gait('trot'))
    core.reset(0.0, state)
    for k in range(5):
        t = 0.02 * k
        out = core.update(t, _inputs(sample_gait(load_gait('trot'), int(t * 1e9), 10_000_000,
                                                 60), state))
    assert core.dt_s == 0.02 and out.contact_plan.shape == (7, 4)
    before = core.reference.sample(0.08, Command(vx=0.3), [0.0], *core._last[1:])[0]
    bound = load_gait('bound')
    out = core.update(0.1, _inputs(sample_gait(bound, 100_000_000, 10_000_000, 60), state))
    assert core.gait.name == 'bound' and core.gait_switches == 1
    assert (core.dt_s, core.settings.horizon) == (bound.mpc_dt_s, bound.horizon)
    assert out.contact_plan.shape == (bound.horizon, 4) and out.mpc.solved
    np.testing.assert_array_equal(core.mpc.weights.stage['p'], load_weights('bound').stage['p'])
    after = core.reference.sample(0.1, Command(vx=0.3), [0.0], *core._last[1:])[0]
    np.testing.assert_allclose(after[0, :2], before[0, :2] + [0.3 * 0.02, 0.0], atol=1e-12)
    with pytest.raises(ConfigError, match="unknown gait 'moonwalk'"):
        plan = sample_gait(bound, 110_000_000, 10_000_000, 60)
        core.update(0.11, _inputs(type(plan)(plan.t_ns, 'moonwalk', plan.step_ns, plan.stance,
                                             plan.progress, plan.duration_s), state))


def test_fixed_weights_and_overrides_persist_through_switches():
    fixed = load_weights('stand')
    core = GaitMpc(ROBOT, load_gait('trot'), GaitMpcConfig(
        weights=fixed, weight_overrides={'stage.R': [7.0, 8.0, 9.0]}, horizon=5))
    core.set_gait(load_gait('bound'))
    assert core.settings.horizon == 5 and core.dt_s == 0.01
    np.testing.assert_array_equal(core.mpc.weights.stage['p'], fixed.stage['p'])
    np.testing.assert_array_equal(core.mpc.weights.stage['R'], [7.0, 8.0, 9.0])
    with pytest.raises(ConfigError, match="unknown weight 'stage.q'"):
        core.configure(GaitMpcConfig(weight_overrides={'stage.q': [1.0, 1.0, 1.0]}))

"""The committed back-flip reference (config/flip/flip_twist_45.csv) and its reader.

Fast, numpy only: replays the SRB model (srb_dynamics, RK4 per 5 ms interval, forces held)
from every CSV state and checks the constraints the trajectory optimization imposed.
"""
import subprocess
import sys

import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.core import srb_dynamics as sd
from srbmpc_ros.core.flip_reference import (FlipReference, ground_frame, ground_height,
                                            ground_normal, initial_state, ramp_normal)
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.errors import ConfigError
from srbmpc_ros.resources import config_path

TOL = 1e-6


@pytest.fixture(scope='module')
def robot():
    return load_robot('panther')


@pytest.fixture(scope='module')
def ref():
    return FlipReference.load(config_path('flip', 'flip_twist_45.csv'))


def _state(ref, k):
    return np.concatenate([ref.p[k], ref.v[k], so3.vec(ref.R[k]), ref.w_body[k]])


def _rk4(x, u, feet, robot, dt):
    def f(y):
        return sd.continuous_dynamics(y, u, feet, robot)
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def _hips(ref, robot, k):
    return ref.p[k] + robot.hip_positions_body @ ref.R[k].T


def test_grid_schedule_and_metadata(ref):
    assert ref.dt == pytest.approx(0.005, abs=1e-12)
    assert len(ref.t) == 121 and ref.duration == pytest.approx(0.6, abs=1e-12)
    assert ref.metadata['alpha_deg'] == pytest.approx(45.0)
    assert ref.mu == pytest.approx(0.8)
    expected = np.zeros((121, 4), dtype=bool)
    expected[ref.t < 0.1 - 1e-9] = True
    expected[(ref.t > 0.1 - 1e-9) & (ref.t < 0.2 - 1e-9), 2:] = True
    expected[ref.t > 0.5 - 1e-9] = True
    np.testing.assert_array_equal(ref.contact, expected)


def test_states_follow_the_srb_dynamics(ref, robot):
    worst = 0.0
    for k in range(len(ref.t) - 1):
        predicted = _rk4(_state(ref, k), ref.u[k].reshape(-1), ref.feet[k], robot, ref.dt)
        worst = max(worst, float(np.abs(predicted - _state(ref, k + 1)).max()))
    assert worst < TOL


def test_forces_friction_pyramid_and_normal_bound(ref, robot):
    fn_max = float(ref.metadata['fn_max_n'])
    assert fn_max == pytest.approx(ref.metadata['parameters']['fn_max_factor'] * robot.weight_n)
    assert fn_max <= 4.0 * robot.weight_n + TOL
    for k in range(len(ref.t) - 1):
        for i in range(4):
            if not ref.contact[k, i]:
                assert np.all(ref.u[k, i] == 0.0)
                continue
            local = ground_frame(ref.feet[k, i, 0], ref.alpha_rad).T @ ref.u[k, i]
            assert -TOL <= local[2] <= fn_max + TOL
            assert np.all(np.abs(local[:2]) <= ref.mu * local[2] + TOL)


def test_stance_feet_on_the_ground_and_fixed(ref):
    a = ref.alpha_rad
    for i in range(4):
        stance = ref.contact[:, i]
        runs = np.flatnonzero(np.diff(np.concatenate([[0], stance.astype(int), [0]])))
        for start, stop in zip(runs[::2], runs[1::2]):
            feet = ref.feet[start:stop, i]
            assert np.all(feet == feet[0])
            assert feet[0, 2] == pytest.approx(ground_height(feet[0, 0], a), abs=1e-9)
            on_ramp = ref.t[start] < 0.2
            assert (feet[0, 0] >= 0.0) == on_ramp
            np.testing.assert_allclose(ground_normal(feet[0, 0], a),
                                       ramp_normal(a) if on_ramp else [0, 0, 1])


def test_reach_of_stance_legs(ref, robot):
    reach = float(ref.metadata['reach_m'])
    assert reach == pytest.approx(0.27)
    for k in range(len(ref.t) - 1):
        for node in (k, k + 1):  # the interval's both ends, lift-off node included
            d = np.linalg.norm(ref.feet[k] - _hips(ref, robot, node), axis=1)
            assert np.all(d[ref.contact[k]] <= reach + TOL)


def test_orientation_start_touchdown_and_orthonormality(ref):
    for R in ref.R:
        assert np.abs(R.T @ R - np.eye(3)).max() < 1e-4
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(ref.R[0], so3.rot_y(-np.radians(45.0)), atol=1e-12)
    k_td = int(round(0.5 / ref.dt))
    assert so3.angle_between(so3.project(ref.R[k_td]), so3.rot_z(np.pi)) < 1e-3
    np.testing.assert_allclose(ref.v[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(ref.w_body[0], 0.0, atol=1e-12)


def _zyx_pitch_deg(R):
    return np.degrees(np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0)))


def test_body_flips_over_and_spins_about_pitch_in_flight(ref, robot):
    # A back flip: the backward rotation about world y exceeds 270 degrees before touchdown
    # and the body is upside down at some time.
    k_to, k_td = int(round(0.2 / ref.dt)), int(round(0.5 / ref.dt))
    assert ref.R[:, 2, 2].min() < -0.9
    w_world = np.einsum('kij,kj->ki', ref.R, ref.w_body)
    backward_deg = -np.degrees(np.sum(w_world[:k_td, 1]) * ref.dt)
    assert backward_deg > 270.0
    # Flight: torque-free, momentum mostly on the largest-inertia (pitch) body axis.
    L = ref.w_body[k_to:k_td + 1] @ robot.inertia_body
    fraction = float(ref.metadata['parameters']['pitch_fraction'])
    assert fraction >= 0.85
    assert np.min(np.abs(L[:, 1]) / np.linalg.norm(L, axis=1)) > fraction - 1e-6
    assert np.all(ref.u[k_to:k_td] == 0.0)


def test_body_passes_pitch_ninety_in_flight(ref):
    # The Euler singularity: the body x axis goes (near) vertical, ZYX pitch >= 80 degrees at
    # a sample, and goes over the top there: while it points up within 25 degrees of the
    # vertical its horizontal part reverses (so the ZYX yaw jumps by about pi across it).
    k_to, k_td = int(round(0.2 / ref.dt)), int(round(0.5 / ref.dt))
    pitch = _zyx_pitch_deg(ref.R[k_to:k_td + 1])
    assert np.abs(pitch).max() >= 80.0
    nose = ref.R[k_to:k_td + 1, :, 0]
    up = nose[:, 2] > np.cos(np.radians(25.0))
    first = last = int(np.argmax(np.abs(nose[:, 2])))
    while first > 0 and up[first - 1]:
        first -= 1
    while last < len(up) - 1 and up[last + 1]:
        last += 1
    assert up[first] and nose[first, :2] @ nose[last, :2] < 0.0
    # Somersault plane near vertical: body y within the optimized tilt of horizontal.
    tilt = float(ref.metadata['parameters']['body_y_tilt_schedule_deg'][-1])
    assert np.degrees(np.arcsin(np.abs(ref.R[k_to:k_td + 1, 2, 1]).max())) <= tilt + 1e-3


def test_stance_feet_below_their_hips(ref, robot):
    # Along body z, every stance foot is below its hip at both ends of its interval.
    for k in range(len(ref.t) - 1):
        for node in (k, k + 1):
            legs = (ref.feet[k] - _hips(ref, robot, node)) @ ref.R[node]
            assert np.all(legs[ref.contact[k], 2] <= TOL)


def test_landing_feet_near_the_hips_on_the_flat(ref, robot):
    k_td = int(round(0.5 / ref.dt))
    offset = float(ref.metadata['parameters']['landing_offset_max_m'])
    under_hips = _hips(ref, robot, k_td)
    feet = ref.feet[k_td]
    np.testing.assert_allclose(feet[:, 2], 0.0, atol=1e-12)
    assert np.all(feet[:, 0] <= ref.metadata['parameters']['landing_x_max_m'] + TOL)
    assert np.all(np.abs(feet[:, :2] - under_hips[:, :2]) <= offset + 1e-5)  # R ~ Rz(pi)
    assert ref.p[k_td, 2] == pytest.approx(robot.nominal_height_m, abs=1e-6)


def test_touchdown_is_insensitive_to_takeoff_rate_errors(ref, robot):
    # Stable flight (pitch-dominant momentum): 0.1 rad/s of take-off rate error on any body
    # axis moves the touchdown orientation by little more than 0.1 rad/s x 0.3 s = 1.7 deg.
    k_to, k_td = int(round(0.2 / ref.dt)), int(round(0.5 / ref.dt))
    for axis in range(3):
        for sign in (1.0, -1.0):
            x = _state(ref, k_to)
            x[15 + axis] += 0.1 * sign
            for _ in range(k_td - k_to):
                x = _rk4(x, np.zeros(12), np.zeros((4, 3)), robot, ref.dt)
            error = so3.angle_between(so3.project(so3.unvec(x[6:15])), ref.R[k_td])
            assert np.degrees(error) < 2.5


def test_at_interpolates_and_holds(ref):
    s = ref.at(0.05)
    assert s.contact.all()
    np.testing.assert_allclose(s.normals, np.tile(ramp_normal(ref.alpha_rad), (4, 1)))
    np.testing.assert_array_equal(ref.at(0.1).contact, [False, False, True, True])
    assert not ref.at(0.3).contact.any() and np.all(ref.at(0.3).u == 0.0)
    landing = ref.at(0.55)
    assert landing.contact.all()
    np.testing.assert_allclose(landing.normals, np.tile([0.0, 0.0, 1.0], (4, 1)))
    k = 37
    node = ref.at(ref.t[k])
    np.testing.assert_allclose(node.p, ref.p[k], atol=1e-12)
    np.testing.assert_allclose(node.R, ref.R[k], atol=1e-9)
    np.testing.assert_allclose(node.u, ref.u[k], atol=0.0)
    mid = ref.at(ref.t[k] + 0.5 * ref.dt)
    np.testing.assert_allclose(mid.p, 0.5 * (ref.p[k] + ref.p[k + 1]), atol=1e-12)
    assert abs(so3.angle_between(ref.R[k], mid.R) - so3.angle_between(mid.R, ref.R[k + 1])) \
        < 1e-6
    np.testing.assert_allclose(ref.at(10.0).p, ref.p[-1])


def test_initial_state_on_the_steeper_ramp(robot):
    alpha = np.radians(53.6)
    state, feet = initial_state(alpha, robot, 0.15)
    assert np.all(feet[:, 0] >= 0.0)
    np.testing.assert_allclose(feet[:, 2], feet[:, 0] * np.tan(alpha), atol=1e-12)
    np.testing.assert_allclose(state.R_world_body, so3.rot_y(-alpha), atol=1e-12)
    np.testing.assert_allclose(state.R_world_body[:, 2], ramp_normal(alpha), atol=1e-12)
    assert ramp_normal(alpha) @ state.p_world == pytest.approx(robot.nominal_height_m)
    hips = state.p_world + robot.hip_positions_body @ state.R_world_body.T
    reach = np.linalg.norm(feet - hips, axis=1)
    np.testing.assert_allclose(reach, robot.nominal_height_m, atol=1e-12)
    assert np.all(reach <= 0.27)
    np.testing.assert_allclose(state.v_world, 0.0)
    np.testing.assert_allclose(state.w_body, 0.0)
    with pytest.raises(ConfigError):
        initial_state(alpha, robot, 0.05)  # hind feet would be off the ramp
    with pytest.raises(ConfigError):
        initial_state(np.radians(95.0), robot, 0.15)


def test_reference_module_does_not_import_casadi():
    code = ('import sys, srbmpc_ros.core.flip_reference; '
            'sys.exit(1 if "casadi" in sys.modules else 0)')
    assert subprocess.run([sys.executable, '-c', code], check=False, timeout=60).returncode == 0

"""core.ground_plane.GroundPlaneEstimator under a trot: the attitude reference it gives
(core.reference.ground_heading_frames of its normal) on flat ground with noisy feet, and on
a slope."""
import numpy as np
import pytest

from srbmpc_ros.core.footholds import shoulders_body
from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.core.ground_plane import GroundPlane, GroundPlaneEstimator
from srbmpc_ros.core.reference import ground_heading_frames
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.errors import ConfigError

PANTHER = load_robot('panther')
TROT = load_gait('trot')
TICK_S = 0.02            # the MPC's tick (the scheduler's is 0.01 s: more samples)
SPEED_MPS = 0.3
# per tick, x y z: the estimated stance feet (body pose estimate + kinematics) in the PyBullet
# stack trot (`make demo`) scattered by 2.8-3.2, 2.1 and 1.5-1.6 mm about their stance means
FOOT_NOISE_M = np.array([0.003, 0.002, 0.0016])
FLAT_ROLL_PITCH_DEG = 0.3
SLOPE_DEG = 10.0
SLOPE_TOL_DEG = 0.5      # after two strides
STRIDES = 2


def _roll_pitch_deg(plane: GroundPlane, yaw: float = 0.0) -> np.ndarray:
    R = ground_heading_frames(yaw, plane.normal_world)[0]
    return np.degrees([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1, 1))])


def _trot_feet(t_s: float, ground: GroundPlane, rng) -> tuple:
    """(feet (4, 3), contact (4,)) at t_s of a trot at SPEED_MPS along x: a stance foot stands
    where the body's shoulder is at the middle of that stance (plus noise); a swinging foot
    is in the air (10 cm up, it must not count). Before t = 0 a stand."""
    contact = TROT.contact(t_s) | (t_s < 0.0)
    cycle = np.floor(t_s / TROT.period_s - TROT.offsets)
    mid_s = np.maximum((cycle + TROT.offsets + 0.5 * TROT.duty) * TROT.period_s, 0.0)
    xy = shoulders_body(PANTHER)[:, :2] + np.column_stack([SPEED_MPS * mid_s, np.zeros(4)])
    feet = np.column_stack([xy, ground.heights_at(xy)])
    feet += rng.normal(0.0, 1.0, size=feet.shape) * FOOT_NOISE_M
    feet[~contact, 2] += 0.1
    return feet, contact


def _run(ground: GroundPlane, duration_s: float, seed: int = 1, stand_s: float = 0.5,
         before: GroundPlane = GroundPlane(), change_s: float = 0.0):
    """Roll/pitch (K, 2) deg of the reference each tick from -stand_s: a stand until 0, then
    the trot, on `before` until change_s, on `ground` from then (the estimator starts on
    `before`)."""
    rng = np.random.default_rng(seed)
    xy = shoulders_body(PANTHER)[:, :2]
    estimator = GroundPlaneEstimator(np.column_stack([xy, before.heights_at(xy)]))
    times = np.arange(1, int(round((duration_s + stand_s) / TICK_S)) + 1) * TICK_S - stand_s
    out = []
    for t in times:
        plane = estimator.update(t, *_trot_feet(t, before if t < change_s else ground, rng))
        out.append(_roll_pitch_deg(plane))
    return times, np.array(out), estimator


def test_flat_ground_trot_attitude_reference_holds_still_with_noisy_feet():
    """The stance feet a trot has down are a diagonal (a plane ill-posed across it); with
    the stack's noise on the feet (FOOT_NOISE_M) the reference roll and pitch stay within 0.3
    deg, from the stand (0.5 s) the trot starts from on."""
    for seed in range(5):
        times, rp, _ = _run(GroundPlane(), 6.0, seed)
        worst = np.abs(rp).max()
        print(f'seed {seed}: max |roll|, |pitch| {np.abs(rp).max(axis=0)} deg')
        assert worst <= FLAT_ROLL_PITCH_DEG, worst


def test_a_ten_degree_slope_is_found_within_two_strides():
    """Trotting on flat ground for 2 s, then on a 10 deg slope (up, and across; a step of the
    ground under every foot, the worst case of stepping onto a ramp): two strides after the
    change the reference pitch (roll) is the slope's within 0.5 deg, and stays so."""
    slope = np.tan(np.radians(SLOPE_DEG))
    change_s = 2.0
    for ground, axis, sign in ((GroundPlane(0.0, 0.0, 0.0, slope, 0.0), 1, -1.0),
                               (GroundPlane(0.0, 0.0, 0.0, 0.0, slope), 0, 1.0)):
        times, rp, estimator = _run(ground, 5.0, change_s=change_s)
        after = times >= change_s + STRIDES * TROT.period_s
        error = np.abs(rp[after, axis] - sign * SLOPE_DEG)
        print(f'axis {axis}: max error from {STRIDES} strides after the change '
              f'{error.max():.3f} deg')
        assert error.max() <= SLOPE_TOL_DEG, error.max()
        assert np.abs(rp[after, 1 - axis]).max() <= SLOPE_TOL_DEG
        body_xy = np.array([SPEED_MPS * times[-1], 0.0])
        assert estimator.plane.height_at(*body_xy) == pytest.approx(
            ground.height_at(*body_xy), abs=0.01)


def test_the_estimate_is_a_low_pass_of_the_fit():
    """A step of the four feet moves the plane's height by 1 - exp(-dt / tau) in one
    update; a swinging foot's sample changes nothing; time_constant_s 0 follows at once."""
    xy = shoulders_body(PANTHER)[:, :2]
    feet = np.column_stack([xy, np.zeros(4)])
    estimator = GroundPlaneEstimator(feet, time_constant_s=0.1)
    raised = feet + [0.0, 0.0, 0.05]
    assert estimator.update(0.05, raised, np.zeros(4, bool)).height_m == 0.0
    # the feet lifted off and touch down raised: their points are the new samples, weighed
    # 1 against their previous stance's (the reset's, weight 1)
    plane = estimator.update(0.1, raised, np.ones(4, bool))
    assert plane.height_m == pytest.approx(0.025 * -np.expm1(-0.05 / 0.1))
    # the reset's stance goes on and all four standing feet rose together: the frame moved
    # (a common shift of every stored point), followed at once without the low pass
    immediate = GroundPlaneEstimator(feet, time_constant_s=0.0)
    assert immediate.update(0.1, raised, np.ones(4, bool)).height_m == pytest.approx(0.05)
    with pytest.raises(ConfigError, match='time_constant_s'):
        GroundPlaneEstimator(feet, time_constant_s=-1.0)

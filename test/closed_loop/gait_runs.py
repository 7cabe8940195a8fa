"""Shared by the PyBullet gait tests, lock-step (test_stack_gaits) and realtime
(test_stack_realtime): the command ramp, the transition sequence, and the judge on ground
truth (no fall: height above half the nominal, tilt under 45 deg; clean: no lock-step
timeout, QP failure or recovery stand, estimator velocity RMS under 0.05 m/s)."""
import numpy as np

from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.tools.stack_demo import Scenario, summary

NOMINAL_HEIGHT_M = load_robot('panther').nominal_height_m
SPEED_TOLERANCE = 0.10
RAMP_MPS2 = 1.0
RAMP_STEP_S = 0.1
TICK_TOLERANCE = 0.02
STANDING_SPEED_MPS = 0.02       # "standing": mean speed of the last 0.5 s below this
ESTIMATOR_VELOCITY_RMS_MPS = 0.05
ESTIMATOR_DRIFT_FRACTION = 0.05  # the estimate's final xy error, of the distance walked


def ramp(vx: float, start_s: float = 0.0):
    """cmd_vel steps from rest to vx at RAMP_MPS2, starting at start_s."""
    steps = int(round(vx / (RAMP_MPS2 * RAMP_STEP_S)))
    return [(0.0, 0.0, 0.0, 0.0)] + [
        (round(start_s + k * RAMP_STEP_S, 6), min(vx, k * RAMP_MPS2 * RAMP_STEP_S), 0.0, 0.0)
        for k in range(1, steps + 1)]


def judge(record) -> dict:
    """No-fall figures over every ground-truth sample (stack_demo.summary's, on the ground
    under the body), the mean speed of the last 2 s and the counters the tests check."""
    t, p = record.t_s, record.p
    s = summary(record, NOMINAL_HEIGHT_M)
    last = t >= t[-1] - 2.0
    c = record.counters
    return {
        'sim_s': float(t[-1]), 'wall_s': round(record.wall_s, 1),
        'min_height_m': s['height_above_ground_min_m'],
        'max_tilt_deg': s['max_tilt_to_ground_deg'], 'fell': s['fell'],
        'mean_vx_last_2s_mps': float((p[last][-1, 0] - p[last][0, 0])
                                     / (t[last][-1] - t[last][0])),
        'timeouts': s['timeouts'],
        'qp_failures': c['mpc_node'].get('qp_failures', 0),
        'recovery_stands': c['gait_scheduler_node'].get('recovery_stands', 0),
        'mpc_ticks': c['mpc_node'].get('ticks', 0),
        'estimator_velocity_rms_mps': s['estimator_velocity_rms_mps'],
    }


def assert_no_fall(s: dict) -> None:
    assert not s['fell'], s


#: a trot walks upright: tilt from the ground's normal and height above the ground under
#: the body within these at every sample (stricter than a fall, run_data.fallen)
UPRIGHT_TILT_DEG = 20.0
UPRIGHT_HEIGHT_FRACTION = 0.6


def assert_upright(s: dict) -> None:
    """On stack_demo.summary's figures: no fall, and upright (UPRIGHT_*) throughout."""
    assert not s['fell'], s
    assert s['max_tilt_to_ground_deg'] < UPRIGHT_TILT_DEG, s
    assert s['height_above_ground_min_m'] > UPRIGHT_HEIGHT_FRACTION * s['nominal_height_m'], s


def assert_trot_tracked(s: dict, vx: float = 0.3, drift: bool = True) -> None:
    """The lock-step trot thresholds: mean speed within SPEED_TOLERANCE of vx, estimator
    velocity RMS under ESTIMATOR_VELOCITY_RMS_MPS and (drift) its final xy error under
    ESTIMATOR_DRIFT_FRACTION of the distance."""
    assert abs(s['mean_vx_mps'] - vx) < SPEED_TOLERANCE * vx, s
    assert s['estimator_velocity_rms_mps'] < ESTIMATOR_VELOCITY_RMS_MPS, s
    if drift:
        assert s['estimator_final_xy_error_m'] < ESTIMATOR_DRIFT_FRACTION * s['distance_m'], s


def assert_clean(s: dict) -> None:
    assert s['timeouts'] == 0 and s['qp_failures'] == 0, s
    assert s['recovery_stands'] == 0, s
    assert s['estimator_velocity_rms_mps'] < ESTIMATOR_VELOCITY_RMS_MPS, s

#: stand, trot from 1 s (walking from 1.5 s, 0.5 m/s at 2.5 s), bound from 3 s (1.0 m/s at
#: 4.5 s), trot from 6 s (slowing to 0.3 m/s at 7.5 s, 0 at 8 s), stand from 8.5 s
TRANSITION_SPEEDS = [(0.0, 0.0), (1.5, 0.0), (2.5, 0.5), (3.5, 0.5), (4.5, 1.0), (5.5, 1.0),
                     (6.5, 0.5), (7.5, 0.3), (8.0, 0.0)]
TRANSITION_GAITS = [(0.0, 'stand'), (1.0, 'trot'), (3.0, 'bound'), (6.0, 'trot'),
                    (8.5, 'stand')]


def transitions_scenario(**kwargs) -> Scenario:
    """The stand -> trot -> bound -> trot -> stand run (10 s), cmd_vel in RAMP_STEP_S steps."""
    commands, last = [], None
    for t in np.arange(0.0, 8.0 + 1e-9, RAMP_STEP_S):
        vx = round(float(np.interp(t, *zip(*TRANSITION_SPEEDS))), 6)
        if vx != last:
            commands.append((round(float(t), 6), vx, 0.0, 0.0))
            last = vx
    return Scenario(duration_s=10.0, commands=commands, gaits=TRANSITION_GAITS, **kwargs)


def assert_transitions_followed(record, s: dict) -> None:
    """Each switch reached the scheduler and, through the plan, the MPC; the MPC step
    followed the presets (0.01 s while bounding, about 3 s; 0.02 s else, within 5 %); the
    robot stands at the end (speed of the last 0.5 s, height within 1 cm of the nominal)."""
    counters = record.counters
    assert counters['gait_scheduler_node']['gait_switches'] == 4, counters
    assert counters['mpc_node']['gait_switches'] >= 4, counters   # the plan carried each
    expected = 3.0 / load_gait('bound').mpc_dt_s + 7.0 / load_gait('trot').mpc_dt_s
    assert abs(s['mpc_ticks'] - expected) < 0.05 * expected, s
    end = record.t_s >= record.t_s[-1] - 0.5
    speed = np.linalg.norm(record.p[end][-1, :2] - record.p[end][0, :2]) / 0.5
    assert speed < STANDING_SPEED_MPS, speed
    assert abs(record.p[-1, 2] - NOMINAL_HEIGHT_M) < 0.01, s

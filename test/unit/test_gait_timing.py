"""core.gait.timed_gait and GaitScheduler retiming: a gait's stance / swing durations changed
at run time take effect within a stride, never cut a stance, and a request of the running
gait's own timing changes nothing."""
import numpy as np
import pytest

from srbmpc_ros.core.gait import STANCE_RANGE_S, load_gait, timed_gait, timing_error
from srbmpc_ros.core.gait_scheduler import GaitScheduler, SchedulerInputs
from srbmpc_ros.core.reference import Command
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.errors import ConfigError

ROBOT = load_robot('panther')
STEP_S = 0.01


def _inputs():
    return SchedulerInputs(np.array([0.0, 0.0, ROBOT.nominal_height_m]), np.zeros(3),
                           np.eye(3), Command())


def _stances(contact: np.ndarray, times: np.ndarray) -> list:
    """(leg, start s, length s) of every stance that both began and ended within times."""
    out = []
    for leg in range(4):
        edges = np.flatnonzero(np.diff(contact[:, leg].astype(int)))
        for a, b in zip(edges[:-1], edges[1:]):
            if contact[a + 1, leg]:
                out.append((leg, times[a + 1], times[b + 1] - times[a + 1]))
    return out


def test_timed_gait_overrides_the_preset_where_nonzero_and_refuses_out_of_range():
    trot = load_gait('trot')
    assert timed_gait('trot').same_as(trot)
    fast = timed_gait('trot', stance_s=0.3)
    assert (fast.stance_s, fast.swing_s) == (0.3, trot.swing_s) and not fast.same_as(trot)
    assert timed_gait('trot', 0.3, 0.15).swing_s == 0.15
    assert timed_gait('stand', 0.3, 0.2).same_as(load_gait('stand'))   # no swing added
    assert timing_error(0.0, 0.0) is None
    for stance, swing, name in ((0.01, 0.0, 'stance_s'), (STANCE_RANGE_S[1] + 0.1, 0.0,
                                                          'stance_s'), (0.3, -0.1, 'swing_s')):
        assert name in timing_error(stance, swing)
        with pytest.raises(ConfigError, match=name):
            timed_gait('trot', stance, swing)


def test_a_retimed_trot_takes_over_within_a_stride_and_cuts_no_stance():
    trot = load_gait('trot')
    scheduler = GaitScheduler(ROBOT, trot, plan_step_s=STEP_S)
    switch_s, new_stance_s = 1.03, 0.3
    times = np.arange(0, 401) * STEP_S
    contact, stance_durations = [], []
    for t in times:
        if abs(t - 0.5) < 1e-9:      # the running timing again: dropped, nothing changes
            scheduler.request_gait(timed_gait('trot'))
        if abs(t - switch_s) < 1e-9:
            scheduler.request_gait(timed_gait('trot', stance_s=new_stance_s))
        plan = scheduler.update(t, _inputs()).plan
        assert plan.gait == 'trot'
        contact.append(plan.stance[0])
        stance_durations.append(plan.duration_s[0][plan.stance[0]])
        if abs(t - 0.5) < 1e-9:
            assert scheduler._requested is None and scheduler.gait is trot
    contact = np.array(contact)
    stances = _stances(contact, times)
    before = [length for _, start, length in stances if start < switch_s - trot.stance_s]
    after = [length for _, start, length in stances if start > switch_s + trot.period_s]
    print('stances before', sorted(set(np.round(before, 3))), 'after',
          sorted(set(np.round(after, 3))), 'all', sorted(set(np.round(
              [x[2] for x in stances], 3))))
    np.testing.assert_allclose(before, trot.stance_s, atol=STEP_S + 1e-9)
    assert after and np.allclose(after, new_stance_s, atol=STEP_S + 1e-9)
    # no stance was cut below the shorter of the two
    assert min(x[2] for x in stances) >= new_stance_s - STEP_S - 1e-9
    # the plans announce the new stance duration from one stride after the request on
    late = times > switch_s + trot.period_s
    assert np.allclose(np.concatenate([d for d, k in zip(stance_durations, late) if k]),
                       new_stance_s)
    assert scheduler.gait.stance_s == new_stance_s

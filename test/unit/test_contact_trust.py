"""core.contact_trust and ContactState.stance_left_s: a planned stance is trusted from 0 at
its touch-down to 1 after ramp_s, and back to 0 over the last ramp_s before its lift-off; a
stance with no end in the plan (a stand) is trusted fully; a swing leg not at all."""
import math

import numpy as np
import pytest

from srbmpc_ros.core.contact_plan import NS_PER_S
from srbmpc_ros.core.contact_trust import ContactTrust
from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.core.gait_schedule import sample_gait
from srbmpc_ros.core.state_estimator import EstimatorSettings
from srbmpc_ros.errors import ConfigError

MS = 1_000_000
RAMP_S = 0.02


def _run(gait_name: str, ramp_s: float = RAMP_S, duration_s: float = 1.0):
    """Trust at every ms of a steady plan of the gait (one plan covering the run)."""
    gait = load_gait(gait_name)
    plan = sample_gait(gait, 0, 10 * MS, int(duration_s * 100) + 1)
    trust = ContactTrust(ramp_s)
    times = np.arange(0, int(duration_s * NS_PER_S), MS)
    states = [plan.at(int(t)) for t in times]
    values = np.array([trust.update(t / NS_PER_S, s) for t, s in zip(times, states)])
    return gait, times / NS_PER_S, states, values


def test_the_trust_ramps_up_after_touch_down_and_down_before_lift_off():
    gait, t_s, states, trust = _run('bound')
    contact = np.array([s.contact for s in states])
    assert np.mean(contact != gait.contact(t_s)) < 0.01    # the gait table (but boundaries)
    assert np.all((trust >= 0.0) & (trust <= 1.0))
    assert np.all(trust[~contact] == 0.0)                  # swing: not trusted
    for leg in range(4):
        downs = np.nonzero(contact[1:, leg] & ~contact[:-1, leg])[0] + 1
        ups = np.nonzero(~contact[1:, leg] & contact[:-1, leg])[0] + 1
        assert len(downs) >= 2 and len(ups) >= 2
        for k in downs:                                     # 1 ms steps
            assert trust[k, leg] == pytest.approx(0.0, abs=0.06)
            assert trust[k + 10, leg] == pytest.approx(0.5, abs=0.06)
            assert trust[k + 25, leg] == 1.0               # mid-stance (stance 0.1 s)
        for k in ups:
            if k >= 26:
                assert trust[k - 1, leg] == pytest.approx(0.0, abs=0.06)
                assert trust[k - 11, leg] == pytest.approx(0.5, abs=0.06)
                assert trust[k - 26, leg] == 1.0
    # the plan's time to the lift-off: 0 in swing, the rest of the stance in stance
    left = np.array([s.stance_left_s for s in states])
    assert np.all(left[~contact] == 0.0)
    inside = contact & (gait.contact(t_s)) & (t_s < 0.8)[:, None]   # lift-off in the plan
    expected = (1.0 - gait.stance_progress(t_s)) * gait.stance_s
    np.testing.assert_allclose(left[inside], expected[inside], atol=1e-6)


def test_a_stance_held_since_reset_and_a_stance_with_no_end_are_trusted_fully():
    _, _, states, trust = _run('stand')
    assert all(np.all(np.isinf(s.stance_left_s)) for s in states)
    np.testing.assert_array_equal(trust, 1.0)
    _, _, _, trust = _run('trot', duration_s=0.1)           # FL, HR start mid-stance
    assert trust[0, 0] == 1.0 and trust[0, 3] == 1.0


def test_reset_forgets_the_touch_downs():
    gait, t_s, states, _ = _run('bound')
    trust = ContactTrust(RAMP_S)
    contact = np.array([s.contact for s in states])
    k = int(np.nonzero(contact[1:, 0] & ~contact[:-1, 0])[0][0]) + 1 + 5
    for t, s in zip(t_s[:k + 1], states[:k + 1]):
        before = trust.update(t, s)
    assert before[0] < 0.5                                  # just touched down
    trust.reset()
    assert trust.update(t_s[k], states[k])[0] == 1.0        # as if held since long ago


@pytest.mark.parametrize('ramp_s', [0.0, -0.01, math.nan, math.inf])
def test_a_bad_ramp_is_refused_with_its_value(ramp_s):
    with pytest.raises(ConfigError, match='ramp_s'):
        ContactTrust(ramp_s)
    with pytest.raises(ConfigError, match='contact_trust_ramp_s'):
        EstimatorSettings(contact_trust_ramp_s=ramp_s)

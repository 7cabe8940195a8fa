"""core.gait_schedule and core.contact_plan: the steady plan is the gait table; switches
never cut a stance or a swing and end on the new gait; the plan reads the same every way."""
import functools

import numpy as np
import pytest

from srbmpc_ros.core.contact_plan import NS_PER_S
from srbmpc_ros.core.gait import load_gait, load_gaits
from srbmpc_ros.core.gait_schedule import ContactSchedule, sample_gait
from srbmpc_ros.core.gait_scheduler import GaitScheduler, SchedulerInputs
from srbmpc_ros.core.reference import Command
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.errors import ConfigError

ROBOT = load_robot('panther')
MS = 1_000_000
STEP = 10 * MS


@pytest.mark.parametrize('name', sorted(load_gaits()))
def test_the_steady_plan_is_the_gait_table(name):
    gait = load_gait(name)
    t0 = 1_234_000_000
    plan = sample_gait(gait, t0, 10 * MS, 60)
    times = t0 + np.random.default_rng(0).integers(0, plan.horizon_ns, 400)
    s = plan.sample(times)
    t_s = times / NS_PER_S
    np.testing.assert_array_equal(s.stance, gait.contact(t_s))
    if gait.has_swing:
        expected = np.where(s.stance, gait.stance_progress(t_s), gait.swing_progress(t_s))
        np.testing.assert_allclose(s.progress, expected, atol=1e-6)
        np.testing.assert_allclose(s.duration_s, np.where(s.stance, gait.stance_s,
                                                          gait.swing_s), atol=1e-9)


def test_reading_a_plan_agrees_every_way():
    plan = sample_gait(load_gait('bound'), 0, 10 * MS, 30)
    times = np.arange(0, plan.horizon_ns, 3 * MS)
    s = plan.sample(times)
    for k, t in enumerate(times):
        state = plan.at(int(t))
        np.testing.assert_array_equal(state.contact, s.stance[k])
        np.testing.assert_allclose(state.swing_progress, np.where(s.stance[k], 0.0,
                                                                  s.progress[k]))
    midpoints = plan.contact_sequence(0, 0.01, 40)           # beyond the plan: held
    assert midpoints.shape == (40, 4)
    np.testing.assert_array_equal(midpoints[:25], plan.sample(
        plan.step_times_ns(0, 0.01, 25)).stance)
    np.testing.assert_array_equal(midpoints[-1], s.stance[-1])


def _flips(plan, leg, start_ns, end_ns):
    """First time (ns) in [start, end) at which the plan's stance flag of `leg` changes."""
    times = np.arange(start_ns, end_ns, MS)
    flags = plan.sample(times).stance[:, leg]
    change = np.nonzero(flags != flags[0])[0]
    return (int(times[change[0]]) if change.size else None), bool(flags[0])


@functools.lru_cache(maxsize=2)
def _run(requests, end_s, command=Command(vx=0.5)):
    """Step a scheduler every 10 ms with gait requests ((t_s, name), ...); the plans."""
    scheduler = GaitScheduler(ROBOT, load_gait('stand'))
    inputs = SchedulerInputs(np.array([0.0, 0.0, 0.2]), np.array([command.vx, 0.0, 0.0]),
                             np.eye(3), command)
    plans = []
    for k in range(int(round(end_s * NS_PER_S / STEP))):
        t = k * STEP / NS_PER_S
        for when, name in requests:
            if abs(t - when) < 1e-9:
                scheduler.request_gait(name)
        plans.append(scheduler.update(t, inputs).plan)
    return plans


SEQUENCE = ((0.5, 'trot'), (2.0, 'bound'), (3.3, 'pace'), (4.4, 'trot'), (5.9, 'gallop'),
            (7.2, 'crawl'), (8.9, 'pronk'), (10.1, 'trot'), (11.5, 'stand'))


def test_a_switch_never_cuts_a_stance_nor_changes_a_swing():
    plans = _run(SEQUENCE, 14.0)
    for old, new in zip(plans, plans[1:]):
        end = old.t_ns + old.horizon_ns
        for leg in range(4):
            was, stance_was = _flips(old, leg, new.t_ns, end)
            now, stance_now = _flips(new, leg, new.t_ns, end)
            assert stance_now == stance_was, (new.t_ns, leg)
            if not stance_was:              # a swing ends where it was announced
                assert now == was, (new.t_ns, leg, was, now)
            elif was is not None:           # a stance may only be extended
                assert now is None or now >= was, (new.t_ns, leg, was, now)


def test_every_switch_ends_on_the_new_gait_and_stances_last_a_minimum():
    plans = _run(SEQUENCE, 14.0)
    names = [p.gait for p in plans]
    times = [when for when, _ in SEQUENCE] + [14.0]
    for (when, name), until in zip(SEQUENCE, times[1:]):
        k = int(round(when * NS_PER_S / STEP))
        gait = load_gait(name)
        old = load_gait(names[k - 1])
        switched = k + names[k:].index(name)
        # the switch happens within one cycle of the old gait (at once from a stand)
        assert (switched - k) * STEP <= (old.period_s if old.has_swing else 0.0) * NS_PER_S
        # two new cycles on, the plan is the new gait's table at some phase
        settle = switched + int(round(2.0 * gait.period_s * NS_PER_S / STEP))
        assert settle * STEP < until * NS_PER_S
        plan = plans[settle]
        s = plan.sample([plan.t_ns])
        if gait.has_swing:
            phase = np.where(s.stance[0], s.progress[0] * gait.duty,
                             gait.duty + s.progress[0] * (1.0 - gait.duty))
            clock = np.exp(2j * np.pi * (phase + gait.offsets))
            assert np.abs(clock - clock[0]).max() < 0.02, (name, phase)
            np.testing.assert_allclose(s.duration_s[0], np.where(
                s.stance[0], gait.stance_s, gait.swing_s), rtol=1e-6)
        else:
            assert s.stance[0].all()
    # no stance shorter than half the stance of either gait around it
    contact = np.array([p.stance[0] for p in plans])
    for leg in range(4):
        edges = np.flatnonzero(np.diff(contact[:, leg].astype(int)))
        for a, b in zip(edges, edges[1:]):
            if contact[a + 1, leg]:          # a stance from a + 1 to b
                gaits = {names[a + 1], names[b]}
                shortest = 0.5 * min(load_gait(g).stance_s for g in gaits)
                assert (b - a) * STEP / NS_PER_S >= shortest - 0.011, (leg, a, b, gaits)


def test_an_unknown_gait_is_refused_with_the_known_ones():
    scheduler = GaitScheduler(ROBOT, load_gait('trot'))
    with pytest.raises(ConfigError, match="unknown gait 'moonwalk'.*'bound'"):
        scheduler.request_gait('moonwalk')
    assert scheduler.gait.name == 'trot'


def test_the_cycle_shortens_so_the_stride_stays_within_reach():
    scheduler = GaitScheduler(ROBOT, load_gait('trot'))
    trot = load_gait('trot')
    assert scheduler.cycle_scale(trot, Command(vx=0.3)) == 1.0
    for speed in (1.0, 2.0):
        scale = scheduler.cycle_scale(trot, Command(vx=speed))
        assert trot.foothold_gain * trot.stance_s * scale * speed == \
            pytest.approx(ROBOT.foothold_limit_m)
    inputs = SchedulerInputs(np.array([0.0, 0.0, 0.2]), np.array([2.0, 0.0, 0.0]), np.eye(3),
                             Command(vx=2.0))
    for k in range(200):
        out = scheduler.update(k * 0.005, inputs)
    s = out.plan.sample([out.plan.t_ns])
    np.testing.assert_allclose(s.duration_s[0], np.where(s.stance[0], trot.stance_s,
                                                         trot.swing_s) * out.cycle_scale,
                               rtol=1e-6)
    assert out.cycle_scale < 0.5


def test_schedule_refuses_going_back_in_time():
    schedule = ContactSchedule(load_gait('trot'))
    schedule.advance(10 * MS)
    with pytest.raises(ConfigError, match='went back'):
        schedule.advance(5 * MS)

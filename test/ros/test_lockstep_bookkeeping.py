"""nodes.lockstep.PeriodicInput and nodes.contact_plan: what 'due by t' means (pure)."""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.errors import MessageError  # noqa: E402
from srbmpc_ros.core.gait_schedule import sample_gait  # noqa: E402
from srbmpc_ros.nodes.lockstep import PeriodicInput  # noqa: E402

MS = 1_000_000


def test_input_due_at_t_blocks_until_it_arrives():
    grf = PeriodicInput()
    grf.start(0)
    assert not grf.ready(0)
    grf.add(0, 20 * MS, 'a')
    assert grf.ready(0) and grf.ready(19 * MS)
    assert not grf.ready(20 * MS)
    grf.add(20 * MS, 20 * MS, 'b')
    assert grf.ready(25 * MS) and grf.at(25 * MS) == 'b'


def test_strict_input_needs_the_one_stamped_before_t():
    plan = PeriodicInput(strict=True)
    plan.start(0)
    assert plan.ready(0) and plan.at(0) is None
    assert not plan.ready(MS)
    plan.add(0, 10 * MS, 'p0')
    assert plan.ready(MS) and plan.at(10 * MS) == 'p0'
    assert not plan.ready(11 * MS)
    plan.skip(11 * MS)
    assert plan.ready(11 * MS)


def test_arrival_order_does_not_matter():
    a, b = PeriodicInput(), PeriodicInput()
    for x in (a, b):
        x.start(0)
    for stamp in (0, 10, 20):
        a.add(stamp * MS, 10 * MS, stamp)
    for stamp in (20, 0, 10):
        b.add(stamp * MS, 10 * MS, stamp)
    assert a.ready(25 * MS) and b.ready(25 * MS) and a.at(25 * MS) == b.at(25 * MS) == 20


def test_plan_lookup_outside_its_span_is_an_error():
    plan = sample_gait(load_gait('trot'), 0, 10 * MS, 5)
    np.testing.assert_array_equal(plan.at(0).contact, load_gait('trot').contact(0.0))
    with pytest.raises(MessageError):
        plan.at(50 * MS)
    assert plan.contact_sequence(0, 0.02, 7).shape == (7, 4)


def test_after_a_skip_the_producers_period_says_when_the_next_one_is_due():
    """A consumer that gave up on an absent producer (skip) and then gets the producer's
    message late (it came up late, or its first message was lost and resent): the message's
    period says the next comes after the next steps, so they do not wait (issue 8's
    start-up stall: they waited for good)."""
    grf = PeriodicInput()
    grf.start(0)
    assert not grf.ready(0)
    grf.skip(0)                                   # the MPC was not on the graph yet
    grf.start(2 * MS)
    assert not grf.ready(2 * MS)                  # still nothing: the watchdog decides
    grf.add(0, 20 * MS, 'g0')                     # the MPC came up; its first tick at 0
    assert grf.ready(2 * MS) and grf.ready(18 * MS) and grf.at(18 * MS) == 'g0'
    assert not grf.ready(20 * MS)                 # the next tick's is due again
    grf.add(20 * MS, 20 * MS, 'g1')
    assert grf.ready(20 * MS) and grf.lost == 0


def test_a_skipped_strict_input_starts_again_at_the_next_step():
    """The estimator's plan (stamped before t): after a skip the next step needs none, as
    the first step: a scheduler that joins then makes its first plan from that step's
    estimate."""
    plan = PeriodicInput(strict=True)
    plan.start(0)
    assert plan.ready(0) and not plan.ready(2 * MS)
    plan.skip(2 * MS)
    plan.start(4 * MS)
    assert plan.ready(4 * MS)
    assert not plan.ready(6 * MS)                 # the plan made from the estimate of 4 ms
    plan.add(4 * MS, 20 * MS, 'p4')
    assert plan.ready(6 * MS) and plan.ready(24 * MS) and not plan.ready(25 * MS)


def test_a_consumer_that_starts_after_the_producers_newest_message_uses_it():
    """A restarted consumer's first step falls between two messages: the newest one up to
    it is in force, and its period says the next one is not due yet."""
    grf = PeriodicInput()
    grf.start(1004 * MS)
    assert not grf.ready(1004 * MS)
    grf.add(1000 * MS, 20 * MS, 'g')
    assert grf.ready(1004 * MS) and grf.at(1004 * MS) == 'g'
    assert not grf.ready(1020 * MS)

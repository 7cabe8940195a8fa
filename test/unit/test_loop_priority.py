"""nodes/loop_priority.LoopPriority: the other nodes' callbacks wait while a joint_states
sample is out and unanswered, are released by its answer (or a later one's), and never
wait longer than the budget when no answer comes. No wall-clock thresholds: the order of
events is asserted, and a wait without an answer only has to end."""
import threading

import pytest

from srbmpc_ros.errors import ConfigError
from srbmpc_ros.nodes.loop_priority import LoopPriority

#: long enough that an answered wait never runs out of budget on a loaded machine
LONG_BUDGET_S = 30.0


def _waiter(priority: LoopPriority, log: list) -> threading.Thread:
    def run():
        priority.wait_turn()
        log.append('background ran')
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize('answer_stamp', [2_000_000, 4_000_000])
def test_a_callback_waits_until_the_sample_or_a_later_one_is_answered(answer_stamp):
    priority = LoopPriority(budget_s=LONG_BUDGET_S)
    log = []
    priority.sample_out(2_000_000)
    thread = _waiter(priority, log)
    thread.join(timeout=0.2)
    assert thread.is_alive() and log == []        # still waiting: no answer yet
    log.append('answered')
    priority.answered(answer_stamp)
    thread.join(timeout=LONG_BUDGET_S)
    assert log == ['answered', 'background ran']
    assert priority.waits == 1 and priority.expired == 0


def test_an_older_answer_does_not_release_the_newest_sample():
    priority = LoopPriority(budget_s=LONG_BUDGET_S)
    priority.sample_out(2_000_000)
    priority.sample_out(4_000_000)
    priority.answered(2_000_000)                  # the command for the sample before
    log = []
    thread = _waiter(priority, log)
    thread.join(timeout=0.2)
    assert thread.is_alive()
    priority.answered(4_000_000)
    thread.join(timeout=LONG_BUDGET_S)
    assert log == ['background ran']


def test_no_answer_delays_the_others_by_the_budget_only():
    priority = LoopPriority(budget_s=0.01)
    priority.sample_out(2_000_000)                # the leg controller never answers
    log = []
    _waiter(priority, log).join(timeout=LONG_BUDGET_S)
    assert log == ['background ran'] and priority.expired <= 1
    priority.wait_turn()                          # past the budget: no wait at all
    assert priority.waits <= 1


def test_nothing_waits_without_a_sample_out():
    priority = LoopPriority()
    priority.wait_turn()
    assert priority.waits == 0


def test_the_budget_must_be_positive():
    with pytest.raises(ConfigError, match='budget'):
        LoopPriority(budget_s=0.0)

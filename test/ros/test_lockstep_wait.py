"""The lock-step wait verdict and pause point shared by sim_node and hil_plant."""
from srbmpc_ros.nodes.lockstep import RESEND, TIMEOUT, paused_at, wait_verdict


def test_wait_verdict_times_out_after_the_right_limit_and_resends_in_between():
    params = {'lockstep_timeout_s': 2.0, 'startup_timeout_s': 60.0, 'resend_period_s': 0.25,
              'stop_after_s': 1.0}
    assert wait_verdict(params, 0.1, 0.1, True) is None
    assert wait_verdict(params, 1.0, 0.3, True) == RESEND
    assert wait_verdict(params, 2.5, 0.1, True) == TIMEOUT
    assert wait_verdict(params, 2.5, 0.1, False) is None        # start-up waits longer
    assert wait_verdict(params, 61.0, 0.1, False) == TIMEOUT
    assert not paused_at(params, 998_000_000, 1_000_000)
    assert paused_at(params, 999_600_000, 1_000_000)
    assert not paused_at({**params, 'stop_after_s': 0.0}, 10**12, 1_000_000)

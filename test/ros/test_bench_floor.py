"""tools/bench_floor: the bare rclpy sample -> answer loop measures what it says (every
answered sample has a latency, the figures are finite, a miss is a sample not answered
before the next). A measurement, not a speed test: nothing here depends on how fast."""
import math

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from srbmpc_ros.tools.bench_floor import measure_floor  # noqa: E402


def test_the_floor_loop_answers_samples_and_reports_finite_figures():
    result = measure_floor(seconds=1.0, rate_hz=50.0)
    print(result)
    assert result['samples'] >= 10                       # paced on the wall clock
    assert 0.0 <= result['deadline_miss_fraction'] < 1.0  # some samples were answered
    assert math.isfinite(result['latency_median_ms'])
    assert 0.0 < result['latency_median_ms'] <= result['latency_p99_ms']
    assert result['rate_hz'] == 50.0 and len(result['load_average']) == 3

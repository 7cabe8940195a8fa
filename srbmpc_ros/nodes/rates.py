"""Topic rates for the diagnostics, in the manner of diagnostic_updater's FrequencyStatus
(pure Python): each node counts what it receives and publishes per topic; at every
diagnostics period the counts since the last one are divided by the elapsed time of the
node's clock (sim time in simulation, so a sim slower than real time does not read as a
slow node), and compared with the expected rate where one is known (a rate below
`tolerance` x expected is a warning)."""
from dataclasses import dataclass
from typing import Dict, Optional, Tuple


@dataclass(frozen=True)
class RateReport:
    """Rates (Hz of the node's clock) per 'received.<topic>' / 'published.<topic>', and the
    keys below their expected rate."""

    rates_hz: Dict[str, float]
    low: Tuple[str, ...]


class RateMonitor:
    def __init__(self, tolerance: float = 0.8) -> None:
        self.tolerance = tolerance
        self.counts: Dict[str, int] = {}
        self.expected_hz: Dict[str, float] = {}
        self._last_counts: Dict[str, int] = {}
        self._last_t_s: Optional[float] = None

    def tick(self, key: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1

    def expect(self, key: str, rate_hz: float) -> None:
        """The rate `key` should have (0 or less: none)."""
        if rate_hz > 0.0:
            self.expected_hz[key] = float(rate_hz)
        else:
            self.expected_hz.pop(key, None)

    def report(self, t_s: float) -> Optional[RateReport]:
        """Rates since the last report (None for the first one, or when the clock has not
        moved: a paused or not yet started simulation)."""
        previous, self._last_t_s = self._last_t_s, t_s
        counts, last = dict(self.counts), self._last_counts
        self._last_counts = counts
        if previous is None or t_s <= previous:
            return None
        elapsed = t_s - previous
        rates = {key: (counts.get(key, 0) - last.get(key, 0)) / elapsed
                 for key in set(counts) | set(self.expected_hz)}
        low = tuple(sorted(key for key, expected in self.expected_hz.items()
                           if rates.get(key, 0.0) < self.tolerance * expected))
        return RateReport(rates, low)

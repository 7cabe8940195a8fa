"""The machine-speed figure printed beside timings: `calibration_s` = CPU seconds of
`s = 0; for i in range(10_000_000): s += i` in the calling process (this machine changes
speed several-fold between days, so wall times are read against it)."""
import time


def calibration_s() -> float:
    """CPU seconds (time.process_time) of the reference loop."""
    start = time.process_time()
    s = 0
    for i in range(10_000_000):
        s += i
    return time.process_time() - start

"""Lockstep latency statistics of the SITL process (frame end sent -> its command received), in
fixed memory however long the run."""
from __future__ import annotations

import collections
import math


#: Lockstep latencies kept one by one: those of the first and of the most recent frames.
LATENCY_WINDOW = 3000
#: The whole run's latencies go to a histogram of fixed size: bins 1 % wide (ratio 1.01) from
#: 1 us to 100 s, so that memory does not grow with the run and percentiles are within 1 %.
LATENCY_BIN_MIN_S = 1e-6
LATENCY_BIN_RATIO = 1.01
LATENCY_BINS = int(math.ceil(math.log(1e8) / math.log(LATENCY_BIN_RATIO))) + 1


class LatencyStats:
    """Lockstep latency (frame end sent -> its command received) in fixed memory: count and
    maximum, a log-spaced histogram for the whole run's percentiles, and the first and the most
    recent ``window`` values for the timing at the start and at the end of a run."""

    def __init__(self, window=LATENCY_WINDOW):
        self.count = 0
        self.max_s = 0.0
        self.bins = [0] * LATENCY_BINS
        self.first = []
        self.recent = collections.deque(maxlen=int(window))
        self._log_ratio = math.log(LATENCY_BIN_RATIO)

    def add(self, latency_s):
        latency_s = max(0.0, float(latency_s))
        self.count += 1
        self.max_s = max(self.max_s, latency_s)
        if latency_s <= LATENCY_BIN_MIN_S:
            k = 0
        else:
            k = min(LATENCY_BINS - 1,
                    1 + int(math.log(latency_s / LATENCY_BIN_MIN_S) / self._log_ratio))
        self.bins[k] += 1
        if len(self.first) < self.recent.maxlen:
            self.first.append(latency_s)
        self.recent.append(latency_s)

    def percentile(self, q):
        """The whole run's ``q`` quantile (0-1), s: the geometric centre of its bin."""
        rank = min(self.count - 1, int(q * self.count))
        seen = 0
        for k, n in enumerate(self.bins):
            seen += n
            if seen > rank:
                if k == 0:
                    return LATENCY_BIN_MIN_S
                return LATENCY_BIN_MIN_S * LATENCY_BIN_RATIO ** (k - 0.5)
        return self.max_s

    @staticmethod
    def _window(values):
        v = sorted(values)
        return {"frames": len(v), "latency_p50_ms": 1000 * v[len(v) // 2],
                "latency_p99_ms": 1000 * v[min(len(v) - 1, int(0.99 * len(v)))],
                "latency_max_ms": 1000 * v[-1]}

    def summary(self):
        """``latency_p50_ms``, ``latency_p99_ms`` (whole run, within 1 %), ``latency_max_ms``,
        and ``start`` / ``end``: the same over the first and the most recent frames. Empty
        before the first value."""
        if not self.count:
            return {}
        return {"latency_p50_ms": 1000 * self.percentile(0.5),
                "latency_p99_ms": 1000 * self.percentile(0.99),
                "latency_max_ms": 1000 * self.max_s,
                "start": self._window(self.first), "end": self._window(self.recent)}

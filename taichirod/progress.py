"""A one-line progress bar on stderr: simulated time, a label (eps_y, fed length), ETA."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: float, enabled: bool = True, stream=sys.stderr):
        self.total, self.stream = max(total, 1e-300), stream
        self.enabled = enabled and stream.isatty()   # no carriage-return floods in logs
        self.t0 = time.perf_counter()
        self._last = 0.0

    def update(self, done: float, label: str = "") -> None:
        now = time.perf_counter()
        if not self.enabled or now - self._last < 0.2:
            return
        self._last = now
        frac = min(done / self.total, 1.0)
        eta = (now - self.t0) * (1.0 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  t {done:.4g}  {label}  ETA {eta:6.1f} s ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()

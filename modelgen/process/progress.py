"""A one-line progress bar on stderr, shown only on a terminal."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``bar(done, total, value)``; ``describe(value)`` says what the value is (default: a frequency in Hz)."""

    def __init__(self, label: str, enabled: bool | None = None, stream=None, describe=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.label = label
        self.describe = describe or (lambda value: f"at {value:.1f} Hz")
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, value: float) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        elapsed = time.perf_counter() - self.start
        eta = elapsed / done * (total - done) if done else 0.0
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} "
                          f"{self.describe(value)}, {elapsed:.0f} s elapsed, ~{eta:.0f} s left ")
        if done == total:
            self.stream.write("\n")
        self.stream.flush()

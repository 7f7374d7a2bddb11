"""A progress bar on stderr: designs done, designs per second, time left."""

from __future__ import annotations

import sys
import time


class Progress:
    """Counts designs; `resumed` were done before this run and count for the bar, not the rate."""

    WIDTH = 24

    def __init__(self, label: str, total: int, resumed: int = 0, stream=None):
        self.label, self.total, self.done, self.resumed = label, total, resumed, resumed
        self.stream, self.start = stream or sys.stderr, time.perf_counter()
        self.note = ""
        self._show()

    def advance(self, designs: int, note: str = "") -> None:
        """Counts `designs` more as done; `note` (e.g. the chunks finished so far) follows the rate."""
        self.done += designs
        self.note = note
        self._show()

    def close(self) -> None:
        if self.stream.isatty():
            self.stream.write("\n")
        self.stream.flush()

    def _show(self) -> None:
        filled = self.WIDTH * self.done // max(self.total, 1)
        computed, elapsed = self.done - self.resumed, time.perf_counter() - self.start
        if computed:
            rate = computed / elapsed
            speed = f"{rate:.2f} designs/s, {_clock((self.total - self.done) / rate)} left"
        else:
            speed = "compiling" if self.done < self.total else "nothing to compute"
        line = f"{self.label} [{'#' * filled}{'-' * (self.WIDTH - filled)}] {self.done}/{self.total} designs, {speed}"
        line += f", {self.note}" if self.note else ""
        self.stream.write(("\r" + line) if self.stream.isatty() else line + "\n")
        self.stream.flush()


def _clock(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{secs:02d}"

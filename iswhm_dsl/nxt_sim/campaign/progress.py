"""The campaign's progress line on stderr: runs done/total, rate, ETA (rewritten in place on a TTY)."""
from __future__ import annotations

import sys
import time


def format_eta(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


class Progress:
    """Call :meth:`update` as runs finish; on a TTY the line is redrawn at most 5 times a second,
    elsewhere (with --progress) a line is printed at most every 5 s."""

    def __init__(self, total: int, enabled: bool | None = None, stream=None, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = self.tty if enabled is None else enabled
        self.total, self.clock = total, clock
        self.t0 = clock()
        self._last = -1e9
        self._shown = False

    def line(self, done: int, failed: int = 0) -> str:
        elapsed = max(self.clock() - self.t0, 1e-9)
        rate = done / elapsed
        eta = format_eta((self.total - done) / rate) if rate > 0 and done < self.total else "-"
        pct = 100.0 * done / self.total if self.total else 100.0
        extra = f", {failed} failed" if failed else ""
        return f"campaign: {done}/{self.total} runs ({pct:.0f} %), {rate:.1f} runs/s, ETA {eta}{extra}"

    def update(self, done: int, failed: int = 0, force: bool = False) -> None:
        if not self.enabled:
            return
        now = self.clock()
        if not force and now - self._last < (0.2 if self.tty else 5.0):
            return
        self._last = now
        if self.tty:
            self.stream.write("\r\x1b[K" + self.line(done, failed))
        else:
            self.stream.write(self.line(done, failed) + "\n")
        self.stream.flush()
        self._shown = True

    def abort(self) -> None:
        """End a redrawn line (the campaign was interrupted)."""
        if self.enabled and self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()

    def close(self, done: int, failed: int = 0) -> None:
        if not self.enabled:
            return
        self.update(done, failed, force=True)
        if self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()

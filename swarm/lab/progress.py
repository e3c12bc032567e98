"""A campaign's progress on stderr: one line redrawn on a terminal, a line every 10% in a log."""

from __future__ import annotations

import sys
import time
from typing import Any


class ProgressBar:
    """A bar, done/total, runs not encircled and runs failed, elapsed and ETA."""

    def __init__(self, total: int, done: int = 0, stream: Any = None, width: int = 28) -> None:
        self.total = total
        self.start_done = done  # runs kept from an interrupted campaign: not in the ETA
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.t0 = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_line_pct = -1

    def update(self, done: int, not_encircled: int, failed: int = 0) -> None:
        frac = done / self.total if self.total else 1.0
        elapsed = time.monotonic() - self.t0
        new = done - self.start_done
        eta = elapsed / new * (self.total - done) if new > 0 else float("nan")
        fill = int(round(frac * self.width))
        bar = "#" * fill + "." * (self.width - fill)
        eta_s = "--:--" if eta != eta else f"{int(eta) // 60:02d}:{int(eta) % 60:02d}"
        errors = f", {failed} failed" if failed else ""
        line = (
            f"[{bar}] {done}/{self.total} runs, {not_encircled} not encircled{errors}, "
            f"{int(elapsed) // 60:02d}:{int(elapsed) % 60:02d} elapsed, eta {eta_s}"
        )
        if self.tty:
            print("\r" + line, end="", file=self.stream, flush=True)
        else:  # a log file: a line every 10%
            pct = int(frac * 10)
            if pct != self._last_line_pct:
                self._last_line_pct = pct
                print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)

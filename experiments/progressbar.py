"""A dependency-free progress bar on stderr (a line per update when not a terminal)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``with ProgressBar(total, "reproduce") as bar: bar.update(done, "case label")``."""

    def __init__(self, total: float, title: str, stream=None, width: int = 30) -> None:
        self.total = max(total, 1e-12)
        self.title = title
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.monotonic()
        self._last_line = ""

    def update(self, done: float, note: str = "") -> None:
        frac = min(max(done / self.total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        elapsed = time.monotonic() - self.start
        line = (f"{self.title} [{'#' * filled}{'.' * (self.width - filled)}] "
                f"{frac * 100:5.1f}% {elapsed:5.1f}s {note}")
        if self.tty:
            self.stream.write("\r" + line.ljust(len(self._last_line)))
        elif line.split("] ")[0] != self._last_line.split("] ")[0] or note:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._last_line = line

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

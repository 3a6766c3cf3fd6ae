"""A minimal text progress bar on stderr (no dependency)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``label [#####.....] k/n  elapsed  note``, redrawn in place on stderr.

    Parameters
    ----------
    label : str
        What is progressing.
    total : int
        Number of units of work.
    enabled : bool
        False: draw nothing.
    width : int
        Characters of the bar.
    """

    def __init__(self, label: str, total: int, enabled: bool = True, width: int = 30) -> None:
        self.label, self.total, self.enabled, self.width = label, max(1, total), enabled, width
        self.t0 = time.monotonic()
        self._last = -1.0

    def update(self, done: int, note: str = "") -> None:
        """Show ``done`` of the total units (redrawn at most 10 times a second)."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and done < self.total:
            return
        self._last = now
        filled = int(self.width * min(done, self.total) / self.total)
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                         f"{done}/{self.total} {now - self.t0:6.1f} s {note}\033[K")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


__all__ = ["ProgressBar"]

"""The progress bar of the long commands: ``tqdm`` on stderr, redrawn every second.

One helper for every long command (``hyst_characterise``, ``hyst_identify``,
``hyst_sweep``, ``hyst_compare``, ``hyst_results_*``, ``hyst_reliability``,
...): units done of the total, the rate, the elapsed time and the estimated
time left, plus a note (the unit just done, the best loss so far). The bar
is drawn when it is made and redrawn every second by a thread of its own,
so the elapsed time runs from the first second even while the first unit
is still in progress (the rate and the time left appear once a unit is
done: tqdm does not guess them before). Lines the command prints while the
bar is shown go through :meth:`ProgressBar.write`, above the bar.
"""

from __future__ import annotations

import sys
import threading
from typing import TextIO

from tqdm import tqdm

#: Seconds between two redraws when nothing is reported.
REFRESH_S = 1.0
#: Bar layout: label, percentage, bar, done/total, elapsed<left, rate, note.
BAR_FORMAT = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
              "[{elapsed}<{remaining}, {rate_fmt}{postfix}]")


class ProgressBar:
    """``label: 40%|####      | 4/10 [00:12<00:18, 3.00 s/it, note]`` on stderr.

    Parameters
    ----------
    label : str
        What is progressing.
    total : int
        Number of units of work.
    enabled : bool, optional
        False: draw nothing (:meth:`write` still prints).
    unit : str, optional
        Name of one unit of work (``run``, ``case``, ``iteration``, ...).

    Notes
    -----
    A context manager; :meth:`close` is idempotent.
    """

    def __init__(self, label: str, total: int, enabled: bool = True, unit: str = "it") -> None:
        self._bar = tqdm(total=max(1, total), desc=label, unit=unit, file=sys.stderr,
                         disable=not enabled, mininterval=0.1, miniters=1, smoothing=0.1,
                         dynamic_ncols=True, bar_format=BAR_FORMAT)
        self._lock = threading.Lock()  # advance() from worker threads
        self._stop = threading.Event()
        self._ticker = None
        if enabled:
            self._bar.refresh()
            self._ticker = threading.Thread(target=self._tick, name="progress", daemon=True)
            self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(REFRESH_S):
            self._bar.refresh()

    def update(self, done: int, note: str = "") -> None:
        """Show ``done`` units of the total, with ``note`` after the rate."""
        with self._lock:
            if note:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(done - self._bar.n)

    def advance(self, note: str = "") -> None:
        """One more unit done (callable from several threads)."""
        with self._lock:
            if note:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(1)

    def write(self, text: str, file: TextIO | None = None) -> None:
        """Print a line above the bar (on stderr, or ``file``: e.g. ``sys.stdout``)."""
        self._bar.write(text, file=file or sys.stderr)

    def close(self) -> None:
        """Stop redrawing and end the bar's line."""
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
            self._ticker = None
        self._bar.close()

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["BAR_FORMAT", "REFRESH_S", "ProgressBar"]

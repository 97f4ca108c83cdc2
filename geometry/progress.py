"""Progress bars on standard error for long work (tqdm), behind one callback.

Long computations take a ``progress(done, total, **status)`` callback and know
nothing of how it is shown; :func:`progress_bar` turns ``progress=True`` into a
tqdm bar with a description that says what is being done.
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import time

__all__ = ["progress_bar", "ProgressBar", "Stages", "MIN_COLUMNS"]

#: Below this terminal width the bars are drawn 80 columns wide.
MIN_COLUMNS = 20


class ProgressBar:
    """A ``progress(done, total, **status)`` callback drawing one tqdm bar.

    The bar appears on the first call (so work that ends before reporting
    shows nothing), its total follows the latest call (work that stops early
    shrinks it), and it stays on screen with its final count when closed.

    Parameters
    ----------
    desc : str
        What the bar counts (``"rollouts push-left"``).
    unit : str
        The unit of ``done`` (``"rollout"``).

    Examples
    --------
    >>> bar = ProgressBar("rollouts", unit="rollout")   # draws on standard error
    >>> bar(0, 10)
    >>> bar(4, 8, edges=3)                         # the work turned out shorter
    >>> bar.bar.n, bar.bar.total
    (4, 8)
    >>> bar.close()
    """

    def __init__(self, desc: str, unit: str = "it"):
        self.desc, self.unit, self.bar = desc, unit, None

    def __call__(self, done, total, **status):
        if self.bar is None:
            from tqdm import tqdm
            # a terminal that reports no width (or hardly any) gets 80-column lines
            narrow = shutil.get_terminal_size(fallback=(80, 24)).columns < MIN_COLUMNS
            self.bar = tqdm(total=total, desc=self.desc, unit=self.unit, file=sys.stderr,
                            leave=True, dynamic_ncols=not narrow,
                            ncols=80 if narrow else None)
        if total != self.bar.total:
            self.bar.total = total
        if status:
            self.bar.set_postfix(status, refresh=False)
        self.bar.update(done - self.bar.n)

    def close(self):
        """Draw the final count (however fast the last steps came) and end the line."""
        if self.bar is not None:
            self.bar.refresh()
            self.bar.close()
            self.bar = None


class Stages:
    """Names the stages of one long job in order: ``stage 2/4: rollouts``,
    and from the second stage on how long the job has run so far (``stage
    3/4: chained rollouts, 14 s in``), so that with each stage's own bar and
    its time left a person can judge the whole.

    Examples
    --------
    >>> stages = Stages(["C-space", "rollouts from the start"])
    >>> stages("rollouts from the start"), stages("something else")
    ('stage 2/2: rollouts from the start', 'something else')
    """

    def __init__(self, labels):
        self.labels = list(labels)
        self.started = None

    def __call__(self, label: str) -> str:
        if label not in self.labels:
            return label
        now = time.monotonic()
        self.started = now if self.started is None else self.started
        text = f"stage {self.labels.index(label) + 1}/{len(self.labels)}: {label}"
        return text + (f", {_duration(now - self.started)} in"
                       if now - self.started >= 1.0 else "")


def _duration(seconds: float) -> str:
    """``14 s``, ``3 min 05 s``."""
    seconds = int(round(seconds))
    return f"{seconds} s" if seconds < 60 else f"{seconds // 60} min {seconds % 60:02d} s"


@contextlib.contextmanager
def progress_bar(show, desc: str, unit: str = "it"):
    """Yield a progress callback for ``desc``, or ``None`` when ``show`` is false.

    ``show`` may also be a callable already, which is passed through.

    Examples
    --------
    >>> with progress_bar(False, "rollouts") as progress:
    ...     progress is None
    True
    >>> calls = []
    >>> with progress_bar(lambda d, n, **s: calls.append((d, n)), "x") as progress:
    ...     progress(1, 2)
    >>> calls
    [(1, 2)]
    """
    if callable(show):
        yield show
        return
    if not show:
        yield None
        return
    bar = ProgressBar(desc, unit)
    try:
        yield bar
    finally:
        bar.close()

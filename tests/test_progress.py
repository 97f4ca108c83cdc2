"""Progress on standard error: stages numbered with the time so far, and
lines a person can read on a terminal that reports no width."""

import io

import pytest

from featuregraph.geometry import progress
from featuregraph.geometry.progress import ProgressBar, Stages


def test_stages_count_and_say_the_time_so_far(monkeypatch):
    clock = iter([100.0, 100.4, 114.2, 285.0])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    stages = Stages(["C-space", "rollouts from the start", "chained rollouts",
                     "calibration trials"])
    assert stages("C-space") == "stage 1/4: C-space"
    assert stages("rollouts from the start") == "stage 2/4: rollouts from the start"
    assert stages("chained rollouts") == "stage 3/4: chained rollouts, 14 s in"
    assert stages("calibration trials") == "stage 4/4: calibration trials, 3 min 05 s in"
    assert stages("not a stage") == "not a stage"


@pytest.mark.parametrize("columns", [0, 5])
def test_a_terminal_without_width_gets_whole_lines(monkeypatch, columns):
    """A terminal that says it is 0 columns wide (a CI log, some IDEs) gets
    80-column bars with their counts, not empty lines."""
    import os
    err = io.StringIO()
    monkeypatch.setattr(progress.sys, "stderr", err)
    monkeypatch.setattr(progress.shutil, "get_terminal_size",
                        lambda fallback=None: os.terminal_size((columns, 24)))
    bar = ProgressBar("stage 2/3: rollouts from the start", unit="rollout")
    for k in range(0, 11):
        bar(k, 10)
    bar.close()
    lines = [x for x in err.getvalue().replace("\r", "\n").split("\n") if x.strip()]
    assert lines and all(len(x) <= 80 for x in lines)
    assert "10/10" in lines[-1] and lines[-1].startswith("stage 2/3: rollouts")

"""The bundled worlds as test parameters: those whose whole pipeline takes
minutes (the 64-segment round peg: a 20 s C-space, rollouts at 10 ms a step
among its 396 triangles' pieces) in the slow tier."""

from __future__ import annotations

import pytest

from featuregraph.worlds import bundled_world_paths

__all__ = ["SLOW_WORLDS", "bundled_world_params"]

SLOW_WORLDS = frozenset({"round-peg"})


def bundled_world_params(slow=()):
    """Every bundled world's name, the slow ones (and ``slow``, for one test's
    own long cases) marked ``slow``."""
    return [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_WORLDS | set(slow) else n
            for n in sorted(bundled_world_paths())]

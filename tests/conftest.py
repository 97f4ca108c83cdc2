"""Make the tests' shared helper modules (``geometry_checks``) importable under
``--import-mode=importlib``."""

import sys
from pathlib import Path

__all__: list = []

sys.path.insert(0, str(Path(__file__).resolve().parent))


import pytest  # noqa: E402

from featuregraph.runtime import calibrated  # noqa: E402

# The compiler's calibration trials (2 simulated trials per action through the
# observer) would run in every test that compiles; the suite skips them unless
# a test asks (tests/test_calibration.py), to stay within its minutes.
calibrated.CALIBRATION_TRIALS = 0


@pytest.fixture(scope="session")
def corner_graph():
    """The guarded-corner world, its C-space and a compiled graph (20 rollouts per
    action, 10 chained per action pair), shared by the projection and observer tests."""
    from featuregraph.compiler.graph import build_graph_document
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.world import load_world
    from featuregraph.projection.forward import ForwardProjection
    from featuregraph.worlds import bundled_world_paths
    world = load_world(bundled_world_paths()["guarded-corner"])
    cs = compute_cspace(world)
    proj = ForwardProjection(world, cs, seed=1, rollouts=20, chain=10)
    doc = build_graph_document(world, cs, seed=1, rollouts=20, projection=proj)
    return world, cs, doc

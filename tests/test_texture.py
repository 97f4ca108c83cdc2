"""Surface texture (``obstacles[i].texture.vibration_sigmas``): sliding on a rough
obstacle shakes the simulated force harder, and the compiler's moving-contact
level for it rises by the eq. 4.40 law."""

import copy
import json
import math

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.models import CONTACT_VIBRATION, HFBuilder
from featuregraph.projection.sensing import simulate_trace

LOUD = 12.0


def _textured(tmp_path, g):
    doc = copy.deepcopy(fg.load_world("point-hole").document)
    if g is not None:
        doc["obstacles"][0]["texture"] = {"vibration_sigmas": g}
    path = tmp_path / f"ph_{g}.json"
    path.write_text(json.dumps(doc))
    return fg.load_world(path)


def _sliding_rms(world, seed=3):
    """RMS of the force difference while sliding on the block's top (after the
    landing's 40 ms ring; noise-only differences have RMS sqrt(2) sigma)."""
    tr = simulate_trace(world, fg.compute_cspace(world), [("down-right", 0.0)], seed=seed,
                        duration=1.5)
    sliding = [i for i, lab in enumerate(tr["label"]) if lab == "E0.0.6"][40:]
    assert len(sliding) > 100
    d = np.diff(tr["force"][sliding], axis=0)
    return float(np.sqrt(np.mean(d * d))) / float(world.sensor["force_sigma"])


def test_a_rough_obstacle_vibrates_harder(tmp_path):
    plain, loud = _sliding_rms(_textured(tmp_path, None)), _sliding_rms(_textured(tmp_path, LOUD))
    # the vibration's variance scales as g^2 - 1 at one speed: 143 / 15 in variance
    assert loud > 2.0 * plain


def test_compiled_level_follows_the_texture(tmp_path):
    world = _textured(tmp_path, LOUD)
    graph = fg.compile_graph(world, rollouts=0, seed=1)
    mc = [m for m in graph.document["models"]
          if m.get("kind") == "hf" and m.get("type") == "moving-contact" and
          m.get("vibration_sigmas") == LOUD]
    assert mc
    base = HFBuilder(world).defaults()["moving-contact"]["mean"] - math.log(CONTACT_VIBRATION)
    for m in mc:
        s = m.get("sliding_speed_ratio", 1.0)
        assert m["mean"] == pytest.approx(base + 0.5 * math.log(1 + (LOUD ** 2 - 1) * s * s),
                                          abs=1e-6)


def test_untextured_graph_is_unchanged(tmp_path):
    a = fg.compile_graph("point-hole", rollouts=0, seed=1).document["models"]
    b = fg.compile_graph(_textured(tmp_path, None), rollouts=0, seed=1).document["models"]
    assert a == b and not any("vibration_sigmas" in m for m in a)


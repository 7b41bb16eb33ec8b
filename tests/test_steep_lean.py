"""A steep light (55 deg) over dots of a known spread of diameters: the centres along the light do not lean with
the dots' size (braillecheck.dots.base_circle.shadow_side_circles, weighed by dots.lean.blend_correction)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from braillecheck import scenes as SC

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from steep_lean import lean_of  # noqa: E402


def test_a_steep_light_over_dots_of_many_sizes_places_them_along_the_light():
    """The nominal sheet under a 55 deg light, its true diameters spread with an sd of 0.04 mm (synth's own:
    0.015). Under a steep light a dome's wall facing the light is a weak step over the paper, so its circle (fitted
    without the shadow side) and the template peak read the highlight's fall-off there, which follows the dome's
    curvature: with the bumps' circles as before (SHADOW_SIDE_CIRCLES off) the error along the light has an sd of
    0.0080 mm, rms 0.0087, pitch p95 0.0178 mm; with their along-light coordinate from the edge less its lit wall
    0.0056, 0.0067 and 0.0126 (benchmarks/steep_lean.py)."""
    cond = SC.NOMINAL.replace(name="steep_55", light_elevation_deg=55.0, diameter_jitter_mm=0.08)
    scene = SC.render_condition(cond, seed=1)
    assert np.std([d["diameter_mm"] for d in scene.truth["dots"]]) > 0.03
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0 and ev["violations"] == 0
    lean = lean_of(scene, res)
    rms = float(np.sqrt(np.mean(np.asarray(ev["resid"], float) ** 2)))
    p95 = float(np.percentile(np.asarray(ev["pitch_err"], float), 95))
    assert lean["sd_along_mm"] < 0.0068, lean
    assert rms < 0.0078, rms
    assert p95 < 0.015, p95
    assert res.summary["detection"]["centre_blend"]["recto"]["along"]["applied"] > 0.3


def test_the_diameter_spread_option_leaves_a_scene_as_it_was():
    """scenes.Condition.diameter_jitter_mm at None draws the dots as before (the held-out seeds render alike)."""
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    a, _ = SC.sheet_truth_dots(SC.NOMINAL, rng_a)
    b, _ = SC.sheet_truth_dots(SC.NOMINAL.replace(diameter_jitter_mm=0.03), rng_b)
    assert [d["diameter_mm"] for d in a] == [d["diameter_mm"] for d in b]
    c, _ = SC.sheet_truth_dots(SC.NOMINAL.replace(diameter_jitter_mm=0.2), np.random.default_rng(5))
    assert np.std([d["diameter_mm"] for d in c]) > 3 * np.std([d["diameter_mm"] for d in a])

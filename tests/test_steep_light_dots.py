"""Missed dots and false dot_diameter violations under a steep light on a noisy image (benchmarks/README.md,
"Session 15, missed dots and false diameters")."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from braillecheck import scenes as SC
from braillecheck.check import unresolved_diameters, violations


def _scene(seed: int):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import capture_random as CR

    return SC.render_condition(CR.random_condition(seed), seed=seed)


def test_pits_under_a_steep_noisy_light_are_all_found_and_measured_without_false_violations():
    """capture_random tuning seed 5: a one-sided sheet from its back (pits), light 58.7 deg high, noise x2.3,
    JPEG 82, 8.8 px/mm. Under a steep light a pit's lit far wall gains little over the paper, and on a noisy
    image (a) 4 pits' far half was at the paper's level, so the candidate test, which asked for it, dropped
    them although their odd response was as strong as any (recall 98.9 %), and (b) the weak far-wall rays
    fell short, every ray counting alike in the base circle: pits read -0.040 mm (median) down to -0.179,
    U covering 75 % of the errors, one false violation (1.274 mm). Now every pit is found, the diameters'
    U covers >= 90 % of their errors, none is off by 0.15 mm, and none is outside the tolerance at all (neither
    a violation nor an unproven one, status uncertain with ok NA)."""
    scene = _scene(5)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0, (ev["recall"], ev["precision"])
    truth = pd.DataFrame(scene.truth["dots"])
    dots = res.dots[res.dots["line"] >= 0].reset_index(drop=True)
    pairs = SC._match(dots[["x_px", "y_px"]].to_numpy(), truth[["x_px", "y_px"]].to_numpy(),
                      SC.MATCH_MM * truth["scale_px_per_mm"].to_numpy())
    U = res.measurements[res.measurements["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    err = np.array([dots.loc[i, "diameter_mm"] - truth.loc[j, "diameter_mm"] for i, j in pairs])
    u = np.array([U[dots.loc[i, "dot_id"]] for i, _ in pairs])
    assert np.mean(np.abs(err) <= u) >= 0.9, np.mean(np.abs(err) <= u)
    assert np.abs(err).max() < 0.15, np.abs(err).max()
    assert res.summary["counts"]["withheld"] == 0 and res.summary["counts"]["uncertain_outside"] == 0
    assert len(res.violations) == 0, res.violations[["kind", "line", "cell", "dot_a", "value_mm"]]


def test_a_diameter_outside_by_less_than_its_uncertainty_is_uncertain_not_a_violation():
    """ISO 14253-1: non-conformance is proven beyond U. A diameter 0.02 mm over 1.6 mm with U 0.07 is uncertain
    (ok NA, not in violations); the same with U 0.01, and a 0.9 mm dot (0.4 mm under), are violations; a pitch
    outside by less than its U is left as it was (diameters only); a row inside the tolerance keeps its status."""
    m = pd.DataFrame(dict(kind=["dot_diameter", "dot_diameter", "dot_diameter", "cell", "dot_diameter"],
                          value_mm=[1.62, 1.62, 0.9, 6.25, 1.58], min_mm=[1.3, 1.3, 1.3, 5.8, 1.3],
                          max_mm=[1.6, 1.6, 1.6, 6.2, 1.6], uncertainty_mm=[0.07, 0.01, 0.07, 0.07, 0.07],
                          status=["violation", "violation", "violation", "violation", "uncertain"],
                          ok=[False, False, False, False, True]))
    out, n = unresolved_diameters(m)
    assert n == 1
    assert out["status"].tolist() == ["uncertain", "violation", "violation", "violation", "uncertain"]
    assert pd.isna(out.loc[0, "ok"]) and out.loc[1:, "ok"].tolist() == [False, False, False, True]
    assert violations(out)["value_mm"].tolist() == [1.62, 0.9, 6.25]


def test_two_lamps_on_opposite_sides_are_named_in_the_refusal():
    """A sweep: the nominal sheet under two equal lamps at 35 deg from opposite sides (their shading cancels as a
    steep light's does) was refused with "the light is too steep ... lower the light to 25-45 deg", though it was
    at 35 deg. The advice names lighting from one side only."""
    import pytest

    from braillecheck.errors import InspectionFailed

    a = SC.render_condition(SC.NOMINAL.replace(light_azimuth_deg=0, noise=0.7), seed=101)
    b = SC.render_condition(SC.NOMINAL.replace(light_azimuth_deg=180, noise=0.7), seed=101)
    a.image = np.clip(0.5 * a.image.astype(np.float32) + 0.5 * b.image.astype(np.float32), 0, 255).round().astype(
        np.uint8)
    with pytest.raises(InspectionFailed, match="from one side only"):
        SC.inspector_for(a).inspect(a.image, name="two-lamps")

"""Dot diameters under a low light (15-22 deg): pits' lit walls and clipped lit edges (benchmarks/README.md,
"Session 12, low light")."""

from __future__ import annotations

import numpy as np
import pandas as pd

from braillecheck import scenes as SC
from braillecheck.pipeline import user_warnings


def _diameter_errors(scene, res) -> pd.DataFrame:
    """Each placed dot matched to its true dot: dot_id, the diameter's error (mm) and its U."""
    truth = pd.DataFrame(scene.truth["dots"])
    dots = res.dots[res.dots["line"] >= 0].reset_index(drop=True)
    pairs = SC._match(dots[["x_px", "y_px"]].to_numpy(), truth[["x_px", "y_px"]].to_numpy(),
                      SC.MATCH_MM * truth["scale_px_per_mm"].to_numpy())
    m = res.measurements
    U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    return pd.DataFrame([dict(dot_id=int(dots.loc[i, "dot_id"]), true=truth.loc[j, "diameter_mm"],
                              err=dots.loc[i, "diameter_mm"] - truth.loc[j, "diameter_mm"],
                              U=U.get(dots.loc[i, "dot_id"], np.nan)) for i, j in pairs])


def test_pits_under_a_low_light_are_measured_to_their_rim_not_to_their_shadow():
    """A one-sided sheet seen from its back (pits) under a 20 deg light, 7.7 px/mm: a pit's bottom lies in
    its rim's shadow and its far wall is lit (clipped at white), and the |contrast| falls to zero between
    them, inside the rim. Measured there (main before session 12) the pits read 0.03 mm small in the median
    with a tail to -0.36 mm, 79 false dot_diameter violations; measured to the lit wall's outer edge, every
    pit is within 0.1 mm of its true diameter and none is reported."""
    cond = SC.condition_by_name("back_face").replace(name="pits_low_light", width_px=1200, height_px=900, share=0.9,
                                                     light_elevation_deg=20.0, light_azimuth_deg=20.0)
    scene = SC.render_condition(cond, seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    e = _diameter_errors(scene, res)
    assert len(e) >= 0.995 * len(scene.truth["dots"])
    assert abs(e["err"].median()) < 0.05, e["err"].median()
    assert e["err"].abs().max() < 0.1, e["err"].describe()
    assert len(res.violations) == 0, res.violations[["kind", "line", "cell", "dot_a", "value_mm"]]


def test_a_blurred_low_light_withholds_large_diameters_and_still_reports_a_small_dot():
    """Bumps under a 17 deg light with 0.13 mm motion blur at 5.8 px/mm (capture_random seed 21's kind):
    the lit facets clip at white, the blurred step to the paper is cut at its top and the edge reads in its
    foot, outwards (+0.06 mm median here, +0.10 on seed 21). Main reported a clean dot read over 1.6 mm as a
    violation; now a diameter over the tolerance by less than the clipping's outward reading is withheld and
    said so, its U covers its error, and the 0.9 mm dot put on the sheet is still the one violation."""
    cond = SC.NOMINAL.replace(name="bumps_low_light_blurred", width_px=1200, height_px=900, share=0.9, px_per_mm=5.8,
                              light_elevation_deg=17.0, light_azimuth_deg=30.0, motion_mm=0.13, noise=3.0, jpeg=85,
                              defects=("undersized_dot",), clean=False)
    scene = SC.render_condition(cond, seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    v = res.violations
    (defect,) = scene.truth["defects"]
    assert len(SC.defect_violations(v, defect)) == 1, defect
    assert len(v) == 1, v[["kind", "line", "cell", "dot_a", "value_mm"]]
    m = res.measurements
    held = m[m["status"] == "withheld"]
    # (since session 16 the blur's PSF is measured and taken off: the clean dots read +0.04 mm (median) and none
    # over 1.6 mm here, so none needs withholding; any that is must be a clean one over the maximum, within its U)
    assert (held["kind"] == "dot_diameter").all() and (held["value_mm"] > held["max_mm"]).all()
    assert res.summary["counts"]["withheld"] == len(held)
    assert held["ok"].isna().all()  # neither in nor out of tolerance (a script filtering on ok counts none)
    assert m.loc[m["status"] == "violation", "ok"].eq(False).all() and m.loc[m["status"] == "ok", "ok"].all()
    from braillecheck.sanity import report_html

    assert not len(held) or any(f"{len(held)} dot diameter(s) <b>withheld</b>" in p for p in report_html(res.summary))
    e = _diameter_errors(scene, res).set_index("dot_id")
    assert (e.loc[held["id_a"], "true"] <= 1.6).all()  # clean dots: no violation to withhold
    assert (e.loc[held["id_a"], "err"].abs() <= e.loc[held["id_a"], "U"]).all()
    assert (e["err"].abs() <= e["U"]).mean() >= 0.95
    assert e["err"].median() < 0.05, e["err"].median()  # main at session 15: +0.06 mm
    assert not len(held) or any("withheld" in w for w in user_warnings(res.summary))

"""measure and check on tiny tables with known pitches and violations."""

import numpy as np
import pandas as pd
import pytest

from braillecheck.check import apply_profile, violations
from braillecheck.measure import COLUMNS, measure
from braillecheck.standards import load_profile


def _dots(rows):
    """rows: (line, cell, dot, x_mm, y_mm, diameter_mm, deviation_mm)"""
    d = pd.DataFrame(rows, columns=["line", "cell", "dot", "plane_x_mm", "plane_y_mm", "diameter_mm", "deviation_mm"])
    d.insert(0, "dot_id", np.arange(len(d)))
    return d


def test_pitches_between_detected_dots():
    # cell 0 with dots 1, 2, 4 of line 0; dot 1 of cell 1 at 6.3 mm; dot 1 of line 1 at 10 mm; a stray
    dots = _dots([(0, 0, 1, 0.0, 0.0, 1.5, 0.01), (0, 0, 2, 0.0, 2.5, 1.5, 0.02), (0, 0, 4, 2.4, 0.0, np.nan, 0.0),
                  (0, 1, 1, 6.3, 0.0, 1.45, 0.0), (1, 0, 1, 0.0, 10.0, 1.5, 0.0), (-1, -1, -1, 3.0, 3.0, 1.0, 0.0)])
    m = measure(dots)
    got = {(r.kind, r.line, r.cell, r.dot_a, r.dot_b): r.value_mm for r in m.itertuples()}
    assert got[("dot_horizontal", 0, 0, 1, 4)] == pytest.approx(2.4)
    assert got[("dot_vertical", 0, 0, 1, 2)] == pytest.approx(2.5)
    assert got[("cell", 0, 0, 1, 1)] == pytest.approx(6.3)
    assert got[("line", 0, 0, 1, 1)] == pytest.approx(10.0)
    assert sum(k[0] == "dot_diameter" for k in got) == 4  # the NaN diameter is not measured
    assert sum(k[0] == "position" for k in got) == 5  # the stray is not measured
    assert list(m["kind"].unique()) == ["dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position"]


def test_profile_limits_and_violations():
    dots = _dots([(0, 0, 1, 0.0, 0.0, 1.5, 0.01), (0, 0, 4, 2.4, 0.0, 1.2, 0.25), (0, 1, 1, 6.3, 0.0, 1.45, 0.0)])
    m = apply_profile(measure(dots), load_profile("marburg-medium"))
    assert list(m.columns) == COLUMNS
    bad = violations(m)
    # dot pitch 2.4 is within 2.5 +- 0.1; the cell pitch 6.3 is over 6.2; diameter 1.2 under 1.3; position 0.25 > 0.2
    assert sorted(bad["kind"]) == ["cell", "dot_diameter", "position"]
    row = m[m["kind"] == "cell"].iloc[0]
    assert (row.nominal_mm, row.min_mm, row.max_mm) == pytest.approx((6.0, 5.8, 6.2))
    assert m[m["kind"] == "dot_horizontal"]["ok"].all()


def test_a_value_on_the_limit_passes():
    dots = _dots([(0, 0, 1, 0.0, 0.0, 1.6, 0.2), (0, 0, 4, 2.6, 0.0, 1.3, 0.0)])
    m = apply_profile(measure(dots), load_profile("marburg-medium"))
    assert len(violations(m)) == 0


def test_the_advice_for_unresolved_diameters_fits_the_capture_and_the_band():
    """A new user's 300 dpi scan of a sign (1.50-1.60 mm diameters) was told to "scan at 300 dpi or more": the
    advice names a resolution finer than the scan's own, and says when the standard's band is hardly wider than
    the diameters' uncertainty."""
    import pandas as pd

    from braillecheck.pipeline import _diameter_advice

    def rows(lo, hi, u):
        return pd.DataFrame({"kind": ["dot_diameter"] * 3 + ["cell"], "min_mm": [lo] * 3 + [6.0],
                             "max_mm": [hi] * 3 + [6.2], "uncertainty_mm": [u] * 3 + [0.01]})

    at_200 = _diameter_advice(rows(1.3, 1.6, 0.07), 200 / 25.4)
    assert "300 dpi or more" in at_200 and "band" not in at_200, at_200
    at_300 = _diameter_advice(rows(1.5, 1.6, 0.07), 300 / 25.4)
    assert "300 dpi or more" not in at_300 and "than its 300 dpi" in at_300, at_300
    assert "band is 0.10 mm wide" in at_300 and "U 0.070 mm" in at_300, at_300
    assert "e.g. 600 dpi" in at_300 and "e.g. 1200 dpi" in _diameter_advice(rows(1.5, 1.6, 0.07), 600 / 25.4)
    assert "for a photo" not in at_200  # a scale given as dpi is a scan's
    photo = _diameter_advice(rows(1.3, 1.6, 0.07), 5.0, photo_too=True)  # --px-per-mm: a scan's or a photo's
    assert "300 dpi or more" in photo and "for a photo, photograph it sharper" in photo, photo
    camera = _diameter_advice(rows(1.3, 1.6, 0.07), None)
    assert "photograph the sheet sharper" in camera and "band" not in camera, camera

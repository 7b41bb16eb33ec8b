"""Tall dots (an ADA sign's) against the renderer's truth, and the scale check judged against a profile's tolerance.

newuser22 H2: an ADA sign's 1.55 mm dots 0.9 mm high read +0.11 mm in diameter at 300 dpi, six dot_diameter violations
for dots of 1.546-1.579 mm. The cause: a tall dome's wall is near vertical at its base, and its cast shadow leaves the
base further round than the 55 deg the base circle left out (0.15 mm beyond it at 55 deg, 0.08 at 65, 0.04 at 75);
those rays read the shadow's edge. newuser22 M1: a 6.6 mm cell pitch, inside ada-2010's 6.121-7.620 mm, was warned as
a scale error (-3.9 % from the nominal 6.871).
"""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

import braillecheck as bc
from braillecheck import synth
from braillecheck.sanity import scale_check
from braillecheck.standards import load_profile


def _ada_sign(tmp_path, height_mm, dpi):
    spec = synth.SheetSpec(pages_text=",ROOM #AJB\n", dot_pitch_mm=2.4, cell_pitch_mm=6.6, dot_diameter_mm=1.55,
                           dot_height_mm=height_mm)
    truth = synth.render_scanner_sheet(tmp_path, f"h{height_mm}_{dpi}", spec, dpi=dpi, seed=3)
    res = bc.Inspector(dpi=dpi, standard="ada-2010", dot_options=bc.DotOptions(light="top")).inspect(
        tmp_path / truth["file"])
    t_xy = np.array([[d["x_px"], d["y_px"]] for d in truth["dots"]])
    t_d = np.array([d["diameter_mm"] for d in truth["dots"]])
    found = res.dots[np.isfinite(res.dots["diameter_mm"].to_numpy(dtype=float))]
    dist, idx = cKDTree(t_xy).query(found[["x_px", "y_px"]].to_numpy(dtype=float))
    assert (dist < 0.3 * dpi / 25.4).all() and len(found) == len(t_d)
    return res, found["diameter_mm"].to_numpy(dtype=float) - t_d[idx]


def test_an_ada_signs_tall_dots_read_their_diameter_within_its_uncertainty(tmp_path):
    """0.9 mm high (ADA: 0.635-0.940 mm) at 300 dpi: the median error within the diameters' U and no false violation
    (main: +0.105 mm, 6 violations); the sector the circles leave out is widened, and summary.json says so."""
    res, err = _ada_sign(tmp_path, 0.9, 300)
    m = res.measurements[res.measurements["kind"] == "dot_diameter"]
    u = float(m["uncertainty_mm"].median())
    assert abs(float(np.median(err))) < u, (np.median(err), u)
    assert float(np.median(err)) < 0.07  # main: +0.105
    assert not (m["status"] == "violation").any(), m["status"].value_counts()
    circles = res.summary["detection"]["base_circles"]
    assert circles["shadow_half_angle_deg"] > 55 and circles["shadow_reach_mm"] > 0.06


def test_a_low_dot_keeps_its_circles_as_before(tmp_path):
    """0.45 mm high (a nominal paper dot's height): the cast shadow barely reaches past the base at 55 deg, the
    circles are read as before (no base_circles entry)."""
    res, err = _ada_sign(tmp_path, 0.45, 300)
    assert "base_circles" not in res.summary["detection"]
    assert abs(float(np.median(err))) < 0.05


def _meas(values: dict, n: int = 20) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for kind, v in values.items():
        rows += [(kind, x) for x in v + rng.normal(0, 0.01, n)]
    return pd.DataFrame(rows, columns=["kind", "value_mm"])


def _sign(dot, cell, line=None):
    d = {"dot_horizontal": dot, "dot_vertical": dot, "cell": cell}
    if line is not None:
        d["line"] = line
    return _meas(d)


@pytest.mark.parametrize("profile,values,warn", [
    # ADA: the cell pitch 6.121-7.620 around 6.871 (+-11 %): 6.6 (-3.9 %) and 7.5 (+9 %) inside, not warned
    ("ada-2010", dict(dot=2.4, cell=6.6), False),
    ("ada-2010", dict(dot=2.4, cell=7.5), False),
    ("ada-2010", dict(dot=2.3, cell=6.2, line=10.1), False),
    # outside it and more than 3 % off: warned
    ("ada-2010", dict(dot=2.4, cell=7.9), True),
    ("ada-2010", dict(dot=2.7, cell=6.6), True),
    # marburg-medium: dot pitch 2.4-2.6 (+-4 %): 2.59 (+3.6 %) inside, not warned; 2.65 outside and +6 %: warned
    ("marburg-medium", dict(dot=2.59, cell=6.0, line=10.0), False),
    ("marburg-medium", dict(dot=2.65, cell=6.0, line=10.0), True),
    ("marburg-medium", dict(dot=2.5, cell=6.0, line=10.5), True),
    # california-sign: dot 2.5 +- 0.1 (2.59: +3.6 %, inside), cell 7.6 +- 0.2; nls-800: dot 2.34 +- 0.1 (2.43: +3.8 %)
    ("california-sign", dict(dot=2.59, cell=7.6, line=10.1), False),
    ("california-sign", dict(dot=2.5, cell=7.0, line=10.1), True),
    ("nls-800", dict(dot=2.43, cell=6.2, line=10.0), False),
    ("nls-800", dict(dot=2.5, cell=6.2, line=10.0), True),
])
def test_the_scale_check_judges_a_pitch_against_its_tolerance(profile, values, warn):
    """newuser22 M1: a median inside its tolerance is no scale error, however far the tolerance reaches from the
    nominal (main warned the first three rows and the Marburg/NLS rows at 3.6-3.8 %); one outside it by more than
    3 % is, and the warning names it with its tolerance."""
    sc = scale_check(_sign(**values), load_profile(profile), mode="scanner")
    assert (sc["warning"] is not None) is warn, sc
    if warn:
        off = [k for k, v in sc["outside_pct"].items() if v > 0 and abs(sc["deviation_pct"][k]) > 3]
        assert off and "outside" in sc["warning"] and "--dpi" in sc["warning"]


def test_a_uniform_offset_inside_the_tolerance_is_still_warned():
    """A scale error small enough to keep every pitch inside its tolerance still shows as every kind off alike
    (sanity.UNIFORM_PCT): an ADA sign of several lines scaled +2 % (dot 2.46, cell 7.01, line 10.30: the line pitch
    outside 10.033-10.160 by 1.4 %, but under 3 % from the nominal), and a Marburg sheet +1.5 %."""
    ada = scale_check(_sign(2.413 * 1.02, 6.871 * 1.02, 10.097 * 1.02), load_profile("ada-2010"), mode="scanner")
    assert ada["uniform_pct"] is not None and "every pitch is" in ada["warning"], ada
    mb = scale_check(_sign(2.5 * 1.015, 6.0 * 1.015, 10.0 * 1.015), load_profile("marburg-medium"), mode="scanner")
    assert mb["uniform_pct"] is not None and "every pitch is" in mb["warning"], mb

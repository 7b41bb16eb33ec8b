"""Dots under an object's rim; a band's false 'dots cut at its border' (new user 26, #1 and #6; session 26).

1. A grey coin on the bundled photo hid 44 sites (rightly), but three dots its rim covers in part (117-120 px from
   its centre, radius 115 px) were measured: small_dot violations, verdict fail. A dot whose disc the object cuts is
   not measured (status withheld), the sheet incomplete, not failed.
2. A lid's black band ending 6.4 mm above a DSBI page's first row (visible empty paper between) hid 114 sites
   "(dots cut at its border)": no dot is cut there. The truth: the whole photo's own dots (362 of 362 read, their
   image pixels), the band's and the coin's place, the standard's dot radius."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from braillecheck.dots import DotOptions
from braillecheck.pipeline import Inspector

REPO = Path(__file__).parents[1]
PHOTO = REPO / "sample_data" / "sheet-clean.jpg"


@pytest.fixture(scope="module")
def photo(bundled_camera):
    ins = Inspector(calibration=bundled_camera, dot_options=DotOptions(light="top"))
    whole = ins.inspect(PHOTO)
    assert len(whole.dots) == 362 and whole.summary["verdict"] == "pass"
    d = whole.dots
    a, b = d.iloc[0], d.iloc[-1]  # (the image's scale from two far dots: their pixels against their mm)
    px_per_mm = np.hypot(a.x_px - b.x_px, a.y_px - b.y_px) / np.hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm)
    return ins, d, px_per_mm


@pytest.mark.parametrize("centre,radius_px", [((900, 600), 115), ((1200, 700), 90)])
def test_dots_a_coin_covers_in_part_are_not_measured(photo, tmp_path, centre, radius_px):
    """No violation of a dot whose disc the coin covers in part; the sheet incomplete, not failed (on int26, coin
    at (900, 600): 3 small_dot violations, verdict fail)."""
    ins, d, ppm = photo
    img = cv2.imread(str(PHOTO))
    cv2.circle(img, centre, radius_px, (150, 150, 150), -1, lineType=cv2.LINE_AA)
    cv2.imwrite(str(tmp_path / "coin.png"), img)
    res = ins.inspect(tmp_path / "coin.png")
    r_px = ins.profile.dot_diameter_mm.nominal / 2 * ppm
    dist = np.hypot(d["x_px"] - centre[0], d["y_px"] - centre[1])
    cut = d[(dist < radius_px + r_px) & (dist > radius_px - r_px)]
    assert len(cut)  # (the scene has dots under its rim)
    s = res.summary
    assert s["verdict"] == "incomplete" and "hidden" in s["incomplete"]["causes"]
    assert s["counts"]["violations"] == 0, res.violations[["kind", "line", "cell", "dot_a", "value_mm"]]
    assert not len(res.findings)
    # every dot read whose disc the coin cuts: no measurement of it decided (withheld), and said
    read = res.dots
    near = np.hypot(read["x_px"] - centre[0], read["y_px"] - centre[1]) < radius_px + r_px
    ids = set(read.loc[near, "dot_id"].tolist())
    m = res.measurements
    theirs = m["id_a"].isin(ids) | m["id_b"].isin(ids)
    assert (m.loc[theirs, "status"] == "withheld").all()
    if ids:
        assert any("read at its rim, cut by it, not measured" in w for w in s["warnings"])


@pytest.mark.parametrize("gap_mm", [7.5, 11.0])
def test_a_band_above_the_photo_with_paper_between_hides_nothing(photo, tmp_path, gap_mm):
    """A black band ending `gap_mm` above the first row (empty paper between): nothing hidden, PASS (on int26 at
    7.5 mm: 252 sites hidden, 'dots cut at its border', though none is)."""
    ins, d, ppm = photo
    img = cv2.imread(str(PHOTO))
    y0 = int(round(d["y_px"].min() - gap_mm * ppm))
    img[:y0] = 0
    cv2.imwrite(str(tmp_path / "lid.png"), img)
    res = ins.inspect(tmp_path / "lid.png")
    assert not (res.summary.get("incomplete") or {}).get("hidden"), res.summary["incomplete"]
    assert res.summary["verdict"] == "pass"


@pytest.mark.parametrize("band_px", [50])
def test_a_lid_band_on_a_dsbi_page_with_paper_between_hides_nothing(tmp_path, shared_datasets, band_px):
    """DSBI OPD+1 with its top 50 px black (6.4 mm; its first dots at 108 px): no site hidden, no 'dots cut' (on
    int26: 114 sites hidden, 'dots cut at its border')."""
    opd = shared_datasets / "dsbi-train" / "Ordinary Printed Document" / "OPD+1.jpg"
    if not opd.exists():
        pytest.skip("DSBI not in ../shared")
    img = cv2.imread(str(opd))
    img[:band_px] = 0
    cv2.imwrite(str(tmp_path / "lid.png"), img)
    res = Inspector(dpi=200).inspect(tmp_path / "lid.png")
    assert not (res.summary.get("incomplete") or {}).get("hidden"), res.summary["incomplete"]["hidden"]["sides"]
    assert not [w for w in res.summary["warnings"] if "dots cut at its border" in w]

"""A black band above the text, in the page's margin (new user 26 item 6; session 27). A scanner lid's band (or a ruler)
ending 4-6 mm above the first row of dots hides no line of the text: the line before the first would have a row of
its cells on the paper, clear of the band, and none was read there, and no dot is cut at the band's border. On main
the page was said incomplete with 126-552 sites 'hidden' ("dots cut at its border": the paper's texture beside the
band over a level pulled down by the 6-mm median; "the paper beyond it"). A band over a line of the text is still
said. The truth is the rendered sheet's own dots (and DSBI's annotation)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S
from braillecheck.dots import DotOptions
from braillecheck.pipeline import Inspector

DPI = 200
PX = DPI / 25.4
MATCH_MM = 0.5
R_MM = 0.75  # (the rendered dots' radius)


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    d = tmp_path_factory.mktemp("margin27")
    t = S.render_scanner_sheet(d, "page", S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=0.0), dpi=DPI, seed=5,
                               margin_mm=12)
    return d, pd.DataFrame(t["dots"]), cv2.imread(str(d / "page.png"), cv2.IMREAD_UNCHANGED)


def _read(res, xy: np.ndarray, px_per_mm: float) -> np.ndarray:
    from scipy.spatial import cKDTree

    placed = res.dots.loc[res.dots["line"] >= 0, ["x_px", "y_px"]].to_numpy(float)
    if not len(placed):
        return np.zeros(len(xy), bool)
    return cKDTree(placed).query(xy)[0] < MATCH_MM * px_per_mm


def _band_above(img, top_y_px: float, gap_mm: float, width_mm: float | None, px_per_mm: float):
    """`img` with a black band ending `gap_mm` above the first row's discs (`top_y_px` its centres' y): from the
    image's top (`width_mm` None, a lid) or `width_mm` tall."""
    img = img.copy()
    y1 = int(round(top_y_px - (R_MM + gap_mm) * px_per_mm))
    y0 = 0 if width_mm is None else max(0, y1 - int(round(width_mm * px_per_mm)))
    img[y0:y1] = 0
    return img


@pytest.mark.parametrize("gap_mm,width_mm", [(3.3, None), (4.5, None), (6.0, None), (6.0, 4.0), (4.0, 2.0)])
def test_a_band_in_the_top_margin_hides_nothing(scan, gap_mm, width_mm):
    """Every dot read, nothing said hidden, PASS (on main: 'incomplete', 126 sites hidden at 3.3 mm)."""
    d, t, img = scan
    path = d / f"above_{gap_mm}_{width_mm}.png"
    cv2.imwrite(str(path), _band_above(img, t["y_px"].min(), gap_mm, width_mm, PX))
    res = Inspector(dpi=DPI).inspect(path)
    assert _read(res, t[["x_px", "y_px"]].to_numpy(float), PX).all()
    inc = res.summary.get("incomplete") or {}
    assert not inc.get("hidden"), inc.get("hidden", {}).get("sites")
    assert res.summary["verdict"] == "pass"


def test_a_band_over_the_first_line_is_still_said(scan):
    """A band 8 mm tall over the first line (its three rows under it, the margin's paper above): its sites hidden."""
    d, t, img = scan
    first = t[t["line"] == t["line"].min()]
    img = img.copy()
    y0, y1 = (int(round(first["y_px"].min() - 2.5 * PX)), int(round(first["y_px"].max() + 2.0 * PX)))
    img[y0:y1] = 0
    path = d / "over_first.png"
    cv2.imwrite(str(path), img)
    res = Inspector(dpi=DPI).inspect(path)
    s = res.summary
    assert s["verdict"] == "incomplete" and "hidden" in s["incomplete"]["causes"]
    assert s["incomplete"]["hidden"]["sites"] >= len(first)


@pytest.mark.parametrize("page", ["Ordinary Printed Document/OPD+1", "Massage/M+1"])
def test_a_dsbi_page_under_a_lid_band_in_its_margin(shared_datasets, tmp_path, page):
    """DSBI pages with a black band ending 6 mm above the first annotated row (new user 26's scan_lid50; a band 4 mm
    wide there): no site said hidden (on main: 180 and 84), the dots read as on the page without it."""
    root = shared_datasets / "dsbi-train"
    if not root.is_dir():
        pytest.skip("../shared/datasets/dsbi-train not present")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import dsbi

    f = root / f"{page}.jpg"
    img0 = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
    xy = dsbi.load_annotation(f.with_name(f.stem + "+recto.txt"), img0.shape[1::-1])["xy"]
    ins = Inspector(dpi=DPI, dot_options=DotOptions(light="top"))
    clean = _read(ins.inspect(f), xy, dsbi.PX_PER_MM)
    for width_mm in (None, 4.0):
        path = tmp_path / f"{f.stem}_{width_mm}.png"
        cv2.imwrite(str(path), _band_above(img0, xy[:, 1].min(), 6.0, width_mm, dsbi.PX_PER_MM))
        res = ins.inspect(path)
        assert not (res.summary.get("incomplete") or {}).get("hidden")
        assert _read(res, xy, dsbi.PX_PER_MM).sum() >= 0.98 * clean.sum()

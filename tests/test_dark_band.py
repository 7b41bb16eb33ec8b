"""A dark band at a scan's edge or a dark patch on the sheet (review 25 F1, F9; session 26). A 200 dpi scan whose top is
black (a scanner lid's band) down to 0.8-1.5 mm above the first row of dots lost that row (16-19 of 362 dots), PASS,
nothing said: the sheet finder's 1 px/mm grid and 2.5 mm margin kept it out of the search. A band 4 mm thick, 8 mm
above the text, thinner than the finder's smoothing window, was searched as paper: its edge taken for dots and print,
refused with "only 1 dot found". A 40 mm black blob in the middle of the nominal camera scene was searched as paper
(the hole fill took it in), taken for print: refused "only 1 dot found ... no raking light". The truth is the rendered
sheet's own dots."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.pipeline import Inspector

DPI = 200
PX = DPI / 25.4
MATCH_MM = 0.5


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    d = tmp_path_factory.mktemp("lid")
    t = S.render_scanner_sheet(d, "page", S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=0.0), dpi=DPI, seed=5,
                               margin_mm=12)
    return d, pd.DataFrame(t["dots"]), cv2.imread(str(d / "page.png"), cv2.IMREAD_UNCHANGED)


def _read(res, truth: pd.DataFrame) -> np.ndarray:
    """Which truth dots a placed dot matched (within MATCH_MM)."""
    from scipy.spatial import cKDTree

    placed = res.dots.loc[res.dots["line"] >= 0, ["x_px", "y_px"]].to_numpy(float)
    out = np.zeros(len(truth), bool)
    if len(placed):
        dist, _ = cKDTree(placed).query(truth[["x_px", "y_px"]].to_numpy(float))
        out = dist < MATCH_MM * PX
    return out


def _banded(scan, side: str, off_mm: float):
    """The scan with a black band from its `side` to `off_mm` from the text's outermost dot centres (below 0: before
    them), and which truth dots' discs lie wholly on the paper."""
    d, t, img = scan
    img = img.copy()
    r_px = 0.75 * PX
    if side == "top":
        y0 = int(round(t["y_px"].min() + off_mm * PX))
        img[:y0] = 0
        whole = t["y_px"] - r_px >= y0
    else:
        x0 = int(round(t["x_px"].max() - off_mm * PX))
        img[:, x0:] = 0
        whole = t["x_px"] + r_px < x0
    path = d / f"band_{side}_{off_mm:+.1f}.png"
    cv2.imwrite(str(path), img)
    return path, whole.to_numpy()


@pytest.mark.parametrize("side,off_mm", [("top", -1.5), ("top", -2.0), ("right", -1.5)])
def test_the_dots_next_to_a_lid_band_are_read(scan, side, off_mm):
    """Every dot whose disc is on the paper is read (on main: the first row's 16-19 dots left out, PASS)."""
    path, whole = _banded(scan, side, off_mm)
    res = Inspector(dpi=DPI).inspect(path)
    read = _read(res, scan[1])
    assert whole.all() and read[whole].all(), f"{int((whole & ~read).sum())} of {int(whole.sum())} dots not read"
    assert int((res.dots["line"] < 0).sum()) == 0


def test_dots_touching_a_lid_band_are_not_passed_silently(scan):
    """The band's border 0.8 mm above the first row (its discs touch it, too near for the detector's support): the
    row unread is said (incomplete, hidden at the band's border), not PASSed (on main: 19 unread, PASS, no word)."""
    path, _ = _banded(scan, "top", -0.8)
    res = Inspector(dpi=DPI).inspect(path)
    read = _read(res, scan[1])
    s = res.summary
    if not read.all():
        assert s["verdict"] == "incomplete"
        assert "hidden" in s["incomplete"]["causes"]
        assert s["incomplete"]["hidden"]["sites"] >= int((~read).sum())


def test_a_thin_lid_band_above_the_text_is_not_searched(scan):
    """A band 4 mm thick, 8 mm above the text (thinner than the finder's smoothing): the page read whole, no row of
    detections along its edge (on main: refused, 'only 1 dot found')."""
    path, whole = _banded(scan, "top", -8.0)
    res = Inspector(dpi=DPI).inspect(path)
    assert _read(res, scan[1]).all()
    assert res.summary["verdict"] == "pass"
    assert not (res.summary["detection"].get("not_braille") or {}).get("dots")


def test_a_black_blob_on_the_photo_leaves_the_dots_round_it_read():
    """scenes' 40 mm black blob in the middle of the nominal photo: the dots off it read, the sheet incomplete for
    the sites under it (on main: refused, 'only 1 dot found ... no raking light')."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="blob", occluder="blob", occluder_level=0.0,
                                                   occluder_at=0.5, occluder_width_mm=40), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="blob")
    t = pd.DataFrame(scene.truth["dots"])
    t = t[t["side"] == "recto"]
    under = scene.truth["occluder"]["dots"]
    placed = res.dots[res.dots["line"] >= 0]
    matched = SC._match(placed[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                        SC.MATCH_MM * t["scale_px_per_mm"].to_numpy())
    assert len(matched) >= 0.95 * (len(t) - under)
    assert res.summary["verdict"] == "incomplete"
    assert "hidden" in res.summary["incomplete"]["causes"]
    # one dark object, one warning (the covered patch, the dark area and the light's sites at black in it were said
    # three times for it: review of session 26), every site under it counted in it
    said = [w for w in res.summary["warnings"] if w.startswith("incomplete:")]
    assert len(said) == 1, said
    inc = res.summary["incomplete"]
    assert f"{inc['hidden']['sites']} lattice sites hidden" in said[0]
    assert f"{inc['unread_sites'] - inc['hidden']['sites']} more in it at the sensor's black" in said[0]

"""The review of session 27's merge (int27), fixes (a): unread.py's hidden / shadow-edge rules.

H1. A 200 dpi scan whose first line holds no dot 3 or 6 (a-j), blacked from the image's top to 1.0-1.25 mm below that
    line's row 2: its blank row 3 on the paper made the line before the first read 'the page's margin' (ruler27's
    rule): 27-29 dots under the band, PASS, nothing said (main: incomplete, 126 sites hidden). The geometry is that of
    a lid's band in a page's margin (tests/test_band_margin27.py: no site hidden there), so the band is said as one
    the braille may run into, with what to try; and so is a band whose border lies in the gap between the lines (the
    first line wholly under it: PASS and silent on main too).
M2. The bundled photo with its right part at 50 % of the light behind a hard edge: all 362 dots read, yet 156 sites
    'hidden by a dark area' past the lines' ends (cells 20-25, empty): a shadow the dots are read through, bordered by
    a step of the light, hides nothing.
L1. counts.unread_sites counted a shadow edge's sites that hold a dot read (withheld, counts.shadow_edge_withheld).
The truth: the rendered sheet's dots; the bundled photo's own 362 dots read without the shadow."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from braillecheck import synth as S
from braillecheck.dots import DotOptions
from braillecheck.pipeline import Inspector

DPI = 200
PX = DPI / 25.4
REPO = Path(__file__).parents[1]
PHOTO = REPO / "sample_data" / "sheet-clean.jpg"


@pytest.fixture(scope="module")
def first_line_aj(tmp_path_factory):
    """A scan whose first line is of letters a-j only (dots 1, 2, 4, 5: its row 3 blank)."""
    d = tmp_path_factory.mktemp("review27a")
    rest = "".join(S.DEFAULT_TEXT.splitlines(keepends=True)[1:5])
    info = S.render_scanner_sheet(d, "b", S.SheetSpec(pages_text="ABCDEF GHIJ ABCDEF\n" + rest, light="top"),
                                  dpi=DPI, seed=5)
    return d, info["dots"], cv2.imread(str(d / "b.png"), cv2.IMREAD_GRAYSCALE)


@pytest.mark.parametrize("below_row2_mm", [1.0, 1.25, 4.0])
def test_a_band_over_a_first_line_with_a_blank_row_3_is_not_passed_silently(first_line_aj, below_row2_mm):
    """int27: PASS, 0 unread, no word of the band, with 27-38 dots under it. Now: said hidden, or the band said as
    one the braille may run into, with what to try."""
    d, dots, img = first_line_aj
    first = min(t["y_px"] for t in dots)
    cut = int(round(first + (2.5 + below_row2_mm) * PX))
    under = sum(t["y_px"] < cut for t in dots)
    assert under >= 27
    im = img.copy()
    im[:cut] = 10
    path = d / f"b_{below_row2_mm}.png"
    cv2.imwrite(str(path), im)
    s = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path).summary
    hidden = (s.get("incomplete") or {}).get("hidden")
    said = [w for w in s["warnings"] if "the braille may run into it" in w]
    assert hidden or said, s["warnings"]
    if said:
        assert "scan" in said[0] and "again" in said[0] and "a line of dots 1, 2, 4, 5 only" in said[0]


@pytest.fixture(scope="module")
def shaded_photo(bundled_camera, tmp_path_factory):
    d = tmp_path_factory.mktemp("review27a_shadow")
    img = cv2.imread(str(PHOTO)).astype(np.float32)
    img[:, 800:] *= 0.5  # (a hard shadow's edge at x = 800 px, 50 % of the light beyond it)
    path = d / "sh_50.png"
    cv2.imwrite(str(path), np.clip(img, 0, 255).astype(np.uint8))
    ins = Inspector(calibration=bundled_camera)
    return ins.inspect(path)


def test_a_shadow_the_dots_are_read_through_hides_no_site_past_the_lines_ends(shaded_photo):
    """int27: 362 of 362 dots read, and 156 sites 'hidden by a dark area' in cells 20-25 (empty). Now the shadow's
    edge is the one cause."""
    s = shaded_photo.summary
    assert int((shaded_photo.dots["line"] >= 0).sum()) >= 361
    assert s["verdict"] == "incomplete"
    assert s["incomplete"]["causes"] == ["shadow_edge"], s["incomplete"]["causes"]
    assert not [w for w in s["warnings"] if "hidden by a dark area" in w]


def test_a_shadow_edges_read_dots_are_withheld_not_unread(shaded_photo):
    """int27: counts.unread_sites 31 = the edge's 16 sites with a dot read + its 15 empty ones. Now the empty ones
    are the unread sites, the read ones counts.shadow_edge_withheld; the warning says both."""
    s = shaded_photo.summary
    edge = s["incomplete"]["shadow_edge"]
    read = sum(x["read"] for x in edge["sides"].values())
    empty = sum(x["empty"] for x in edge["sides"].values())
    assert read and empty
    assert s["counts"]["unread_sites"] == empty
    assert s["counts"]["shadow_edge_withheld"] == read
    said = [w for w in s["warnings"] if "shadow's edge" in w][0]
    assert f"{read} dots read there not measured (withheld)" in said and f"{empty} empty sites not read" in said


def test_a_camera_sheet_with_a_margin_under_a_line_pitch_gets_no_band_note(monkeypatch):
    """Late review 27 H1: the note 'the braille may run into it' fired on a clean camera view whose paper ends 9.5 mm
    past the text (the dark table beyond the paper's own edge taken for a band over the sheet's next line): PASS
    with a warning to take away what lies over the page. The note is a scan's band's, before its first line."""
    from braillecheck import scenes as SC

    monkeypatch.setattr(SC, "PAPER_SIZE_MM", (150.0, 84.0))
    scene = SC.render_condition(SC.NOMINAL, seed=101)
    s = SC.inspector_for(scene).inspect(scene.image, name="paper84").summary
    assert s["verdict"] == "pass", s.get("incomplete")
    assert not [w for w in s["warnings"] if "may run into it" in w], s["warnings"]

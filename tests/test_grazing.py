"""A light lower than 15 deg: the renderer's shadows on the next dot, the light said too low, its diameters uncertain.

Each test fails on main before session 19's branch grazing19 (the renderer multiplied a dot's shadow on the paper
onto the next dot's lit side; nothing measured the shadows; a 5 deg interpoint scan had 123 false diameter
violations)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from braillecheck import synth as S
from braillecheck.options import DotOptions
from braillecheck.pipeline import Inspector


def _scan(tmp_path, name, el, back="", dpi=200.0, text=S.DEFAULT_TEXT, seed=3):
    spec = S.SheetSpec(pages_text=text, back_text=back, light_elevation_deg=el)
    t = S.render_scanner_sheet(tmp_path, name, spec, dpi=dpi, seed=seed)
    return t, cv2.imread(str(tmp_path / t["file"]), cv2.IMREAD_GRAYSCALE)


def test_shadow_length_formula():
    from braillecheck.dots.low_light import elevation_for, shadow_length_mm

    # the 1.45 x 0.45 mm cap: 1.79 mm at 15 deg (just past the next dot's base at 2.5 - 0.725 mm), 2.62 at 10
    assert shadow_length_mm(15, 1.45, 0.45) == pytest.approx(1.785, abs=0.005)
    assert shadow_length_mm(10, 1.45, 0.45) == pytest.approx(2.62, abs=0.01)
    assert elevation_for(shadow_length_mm(7.5, 1.45, 0.45), 1.45, 0.45) == pytest.approx(7.5, abs=0.01)


def test_next_dot_lit_side_not_in_the_shadow_on_the_paper(tmp_path):
    """Under a 10 deg light dot 1's shadow on the paper reaches 2.6 mm, past dot 2's base (1.775 mm away), but at
    dot 2's height it ends 0.1 mm up its wall: dot 2's top faces up and is as bright as the paper, the paper
    between the two is in shadow (ambient 0.3). Main multiplied the paper's shadow onto dot 2: its top at 0.3."""
    t, img = _scan(tmp_path, "b", 10.0, dpi=300.0, text="B\n")
    s = 300 / 25.4
    d1, d2 = (next(d for d in t["dots"] if d["dot"] == k) for k in (1, 2))
    paper = float(np.median(img))
    top = img[int(round(d2["y_px"])), int(round(d2["x_px"]))] / paper
    between = img[int(round(d1["y_px"] + 1.25 * s)), int(round(d1["x_px"]))] / paper
    assert 0.8 < top < 1.2, top  # main: 0.3
    assert between < 0.45, between


def test_too_low_light_said_with_its_elevation(tmp_path):
    t, img = _scan(tmp_path, "low", 10.0)
    res = Inspector(dpi=200, dot_options=DotOptions(light="top")).inspect(img, name="low")
    low = res.summary["detection"]["low_light"]
    assert low["too_low"]
    # the true 0.45 mm dots; the elevation is solved with the standard's nominal 0.5 mm height: ~1 deg high
    assert 9.0 <= low["elevation_deg"] <= 13.0
    assert low["shadow_mm"] == pytest.approx(2.62, abs=0.2)  # L(10 deg) of the 1.45 x 0.45 mm cap
    said = [w for w in res.summary["warnings"] if w.startswith("the light is too low")]
    assert said and "shadows reach the next dot; raise it to 20-45 deg" in said[0]
    m = res.measurements
    shaded = m[(m["kind"] == "dot_diameter") & (m["status"] == "uncertain")]
    assert len(shaded) >= low["shadowed"] > 0
    assert not (res.violations["kind"] == "dot_diameter").any()
    from braillecheck.sanity import report_notes  # the QA report says why they are uncertain

    notes = [t for k, t in report_notes(res.summary) if k == "uncertain"]
    assert notes and f"{low['uncertain']} dot diameter(s) in another dot's shadow" in notes[0]


def test_light_at_20_deg_not_said_too_low(tmp_path):
    t, img = _scan(tmp_path, "ok", 20.0)
    res = Inspector(dpi=200, dot_options=DotOptions(light="top")).inspect(img, name="ok")
    low = res.summary["detection"]["low_light"]
    assert not low["too_low"] and 18.0 <= low["elevation_deg"] <= 24.0
    assert not any(w.startswith("the light is too low") for w in res.summary["warnings"])


def test_interpoint_scan_at_5_deg_no_false_diameter_violations(tmp_path):
    """A clean interpoint sheet scanned under a 5 deg light (200 dpi): its shadows pass the dot after the next, every
    diameter is uncertain (main: 123 dot_diameter violations, bumps read up to 0.25 mm large), and it is said."""
    # the first four lines of each side (a scan 0.64 of the seven lines' height; main read false diameter violations
    # on every line: #17, the suite's time)
    four = ["".join(t.splitlines(keepends=True)[:4]) for t in (S.DEFAULT_TEXT, S.DEFAULT_BACK_TEXT)]
    t, img = _scan(tmp_path, "ip", 5.0, back=four[1], text=four[0], seed=1)
    res = Inspector(dpi=200, side="both", dot_options=DotOptions(light="top")).inspect(img, name="ip")
    low = res.summary["detection"]["low_light"]
    assert low["too_low"] and low["past_second"] and low["elevation_deg"] <= 8.0
    assert not (res.violations["kind"] == "dot_diameter").any()
    assert any(w.startswith("the light is too low (~") for w in res.summary["warnings"])


def test_a_clean_sheet_under_a_5_deg_light_is_not_said_to_carry_print():
    """Review 19: the print test counts dark pixels beyond 2 mm of a dot's radius; under a 5-7 deg light a clean
    sheet's own shadows reach 4.4-5.2 mm and were said as printed ink (their diameters withheld for it). The print
    is not said where the measured shadows reach past the test; the low light is."""
    from braillecheck import scenes as SC

    scene = SC.render_condition(SC.NOMINAL.replace(name="low5", light_elevation_deg=5.0), seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    det = res.summary["detection"]
    assert not any(w.startswith("printed ink") for w in res.summary["warnings"]), res.summary["warnings"]
    assert "print_edge" not in res.dots.columns
    assert det["low_light"]["too_low"] and any("too low" in w for w in res.summary["warnings"])
    if "print" in det:  # measured, and why it is not said
        assert "reach past the print test" in det["print"]["not_said"]


def test_a_diagonal_low_light_with_no_dot_in_a_shadow_is_not_said_too_low():
    """Review 19: 'too low' was decided from the next dot straight down the page whatever the light's direction:
    under a 10 deg light from 40 deg no dot lies in another's shadow, and "shadows reach the next dot" was said of
    0 dots."""
    from braillecheck import scenes as SC

    scene = SC.render_condition(SC.NOMINAL.replace(name="diag10", light_elevation_deg=10.0, light_azimuth_deg=40.0),
                                seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    low = res.summary["detection"]["low_light"]
    assert low["shadowed"] == 0 and not low["too_low"], low
    assert not any("too low" in w for w in res.summary["warnings"]), res.summary["warnings"]


def test_the_reports_uncertain_note_adds_up():
    from braillecheck.sanity import report_notes

    (note,) = [t for k, t in report_notes({"counts": {"uncertain": 150, "uncertain_outside": 3,
                                                      "uncertain_low_light": 123}}) if k == "uncertain"]
    assert "the other 27" in note and "24 inside it, 3 dot diameter(s) outside it" in note, note

"""Marks on the sheet that are not dots (session 20): the renderer's marks layer (braillecheck.synth_marks), the
detections along long thin dark strokes without a dot's lit side taken out (braillecheck.dots.marks), the dots on
marks withheld, and all of it said."""

import functools

import numpy as np
import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck.dots.detect import MARKS_SAID
from braillecheck.errors import BrailleCheckError


@functools.lru_cache(maxsize=None)
def _inspected(marks=(), seed=3, **kw):
    scene = SC.render_condition(SC.NOMINAL.replace(name="marks", marks=marks, **kw), seed=seed)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    return scene, res, SC.evaluate(scene, res)


def _said(res):
    return [w for w in res.summary.get("warnings", []) if w.startswith(MARKS_SAID)]


def test_the_marks_layer_darkens_the_paper_along_its_strokes_only_and_checks_its_specs():
    from braillecheck import synth_marks as SM

    dots = [{"x_mm": x, "y_mm": y, "side": "recto", "line": int(y // 10), "diameter_mm": 1.45}
            for x in np.arange(0, 100, 2.5) for y in (0, 2.5, 5, 10, 12.5, 15)]
    grid, _, res = SM.marks_layer(dots, np.random.default_rng(1), ("pen:width_mm=0.5,contrast=0.8",))
    dark = grid < 0.9
    assert 0.002 < dark.mean() < 0.05  # thin strokes, not the whole sheet
    assert grid.min() == pytest.approx(0.2, abs=0.03)  # 0.8 contrast at the stroke's core
    assert (grid[0] == 1).all() and (grid[:, -1] == 1).all()  # the border is paper
    for bad in ("felt", "pen:width=1", "pen:place=under", "ring:depth=x"):
        with pytest.raises(BrailleCheckError):
            SM.parse_mark(bad)
    plain = SC.render_condition(SC.NOMINAL.replace(name="n", noise=0.0), seed=2)
    marked = SC.render_condition(SC.NOMINAL.replace(name="n", noise=0.0, marks=("note",)), seed=2)
    diff = marked.image.astype(float) - plain.image.astype(float)
    assert diff.max() <= 1 and diff.min() < -40  # ink only darkens
    assert [d["x_px"] for d in plain.truth["dots"]] == [d["x_px"] for d in marked.truth["dots"]]
    assert not any(d["under_mark"] for d in marked.truth["dots"])  # a note in the margin: none over a dot


def test_pen_strokes_over_the_text_make_no_false_dots_or_violations_and_are_said():
    # main (the same pixels): 58 detections off the lattice, 14 false dots placed on it, 63 false violations,
    # said only as "detections off the lattice"
    scene, res, ev = _inspected(("pen:width_mm=0.5,contrast=0.8",))
    assert ev["stray"] <= 3 and ev["precision"] >= 0.99
    assert ev["violations"] == 0
    assert ev["recall"] >= 0.94  # the dots whose highlight the ink hides are missed ...
    marks = res.summary["detection"]["marks"]
    assert marks["strokes"] >= 3 and marks["not_dots"] >= 100
    said = _said(res)
    assert said and "may be missed" in said[0] and "--expect" in said[0]  # ... and said so


def test_pen_lines_in_the_margin_make_no_phantom_line():
    # main: 77 detections along three wavy pen lines 8-14 mm below the text (sweep 19's margin note: a phantom
    # line of false dots placed, 3 false violations)
    scene, res, ev = _inspected(("pen:width_mm=0.5,contrast=0.8,place=margin,amplitude_mm=1.5,period_mm=12.6",))
    assert ev["stray"] == 0 and ev["precision"] == 1.0 and ev["recall"] == 1.0 and ev["violations"] == 0
    assert res.summary["counts"]["lines"] == 7
    assert _said(res)


def test_a_tide_ring_in_a_camera_view_makes_no_false_dots():
    # sweep 19's stain_camera.py: a 50 mm stain 35 % darker with a darker rim over the nominal view's text: main
    # 11 stray detections, 10 false violations
    import copy

    scene = SC.render_condition(SC.NOMINAL, seed=101)
    t = np.array([[d["x_px"], d["y_px"]] for d in scene.truth["dots"]])
    (x0, y0), (x1, y1), ppm = t.min(0), t.max(0), scene.truth["px_per_mm"]
    H, W = scene.image.shape
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    r = np.hypot(xx - (x0 + x1) / 2, yy - (y0 + y1) / 2) / (25 * ppm)
    f = np.where(r < 1, 1 - 0.35 * (0.5 + 0.5 * np.exp(-((r - 0.97) / 0.04) ** 2)), 1.0)
    stained = copy.copy(scene)
    stained.image = np.clip(scene.image * f, 0, 255).astype(np.uint8)
    res = SC.inspector_for(stained).inspect(stained.image, name="sheet")
    ev = SC.evaluate(stained, res)
    assert ev["stray"] <= 1 and ev["violations"] == 0 and ev["recall"] >= 0.98


@pytest.mark.parametrize("kw", [{}, {"light_elevation_deg": 15.0}])
def test_a_clean_sheet_has_no_marks(kw):
    scene, res, ev = _inspected((), 3, **kw)
    assert "marks" not in res.summary["detection"]
    assert not _said(res)


def test_violations_of_dots_on_marks_are_withheld_and_the_report_says_why():
    from braillecheck.dots.marks import withhold_on_marks
    from braillecheck.sanity import report_notes

    m = pd.DataFrame({"kind": ["dot_diameter", "dot_vertical", "cell", "missing_dot", "dot_diameter"],
                      "id_a": [1, 2, 5, 1, 7], "id_b": [1, 1, 6, -1, 7], "status": ["violation"] * 5,
                      "ok": [False] * 5})
    dots = pd.DataFrame({"dot_id": [1, 2, 5, 6, 7], "on_mark": [True, False, False, False, False]})
    out, n = withhold_on_marks(m, dots)
    assert n == 2 and out["status"].tolist() == ["withheld", "withheld", "violation", "violation", "violation"]
    notes = report_notes({"counts": {"withheld": 2}, "detection": {"marks": {"withheld": 2}}})
    assert len(notes) == 1 and "a mark" in notes[0][1] and "clipped" not in notes[0][1]

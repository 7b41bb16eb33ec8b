"""Worn embosser pins: low dots on the lattice's empty sites are read and said, never dropped silently; a clean
sheet gets no dot added (braillecheck.worn)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck import synth as S


def _low_pin(dots, height_mm=0.12, dot=3):
    for d in dots:
        if d["side"] == "recto" and d["dot"] == dot:
            d["height_mm"] = height_mm
    return dots


def _matched(truth_xy: np.ndarray, found_xy: np.ndarray, reach_px: float) -> int:
    from scipy.spatial import cKDTree

    d, _ = cKDTree(found_xy).query(truth_xy)
    return int((d <= reach_px).sum())


def test_one_worn_pin_camera_view_every_dot_found_and_said(monkeypatch):
    """Dot 3 of every cell 0.12 mm high (0.45 nominal), the nominal camera view: main found 300 of 362 dots and
    passed with no word; now all 362 are placed, the 62 low ones are low_dot violations and the warning names
    dot 3."""
    orig = SC.sheet_truth_dots
    monkeypatch.setattr(SC, "sheet_truth_dots", lambda cond, rng: (lambda d, e: (_low_pin(d), e))(*orig(cond, rng)))
    scene = SC.render_condition(SC.NOMINAL, seed=101)
    low = [d for d in scene.truth["dots"] if d["height_mm"] < 0.2]
    assert len(low) == 62
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["n_true"] == 362 and ev["tp"] == 362 and ev["precision"] == 1.0
    v = res.violations[res.violations["kind"] == "low_dot"]
    assert len(v) == 62 and set(v["dot_a"]) == {3}
    assert (v["value_mm"] < 0.2).all()  # the relief the strength suggests: low
    assert not res.summary["pass"]
    said = [w for w in res.summary["warnings"] if "weak dots on the lattice's empty sites" in w]
    assert len(said) == 1 and "dot 3 of 62 cells" in said[0]
    ws = res.summary["detection"]["weak_sites"]
    assert ws["read_as_dots"] == 62 and ws["sides"]["recto"]["significant"] == 62
    f = res.findings[res.findings["cause"] == "low_dot"]  # one finding: the pin
    assert len(f) == 1 and f["violations"].iloc[0] == 62 and "dot 3 of 62 cells" in f["description"].iloc[0]


def test_one_worn_pin_scan_found(tmp_path, monkeypatch):
    """The same worn pin on a 200 dpi scan (main: 'PASS (300 dots, 0 violations)')."""
    from braillecheck.pipeline import Inspector

    orig = S.sheet_dots
    monkeypatch.setattr(S, "sheet_dots", lambda spec, rng: _low_pin(orig(spec, rng)))
    truth = S.render_scanner_sheet(tmp_path, "worn", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=200, seed=0)
    t = pd.DataFrame(truth["dots"])
    t = t[t["side"] == "recto"]
    res = Inspector(dpi=200).inspect(tmp_path / truth["file"])
    placed = res.dots[res.dots["line"] >= 0]
    assert len(placed) == len(t)
    assert _matched(t[["x_px", "y_px"]].to_numpy(), placed[["x_px", "y_px"]].to_numpy(), 0.4 * 200 / 25.4) == len(t)
    v = res.violations[res.violations["kind"] == "low_dot"]
    assert len(v) == int((t["dot"] == 3).sum()) and not res.summary["pass"]


def test_single_low_dot_scan_is_said_where_it_is(tmp_path, monkeypatch):
    """One domed dot 0.12 mm high (line 2, cell 2, dot 1) on a 200 dpi scan: fewer than worn.MIN_DOTS, so not
    read, but named with its site in summary.json (main: nothing said; a warning for fewer than 3 fired on clean
    DSBI pages, review 20). (synth's low_dot defect is a flattened cap,
    whose steep walls read as a full dot: it is for --lights.)"""
    from braillecheck.pipeline import Inspector

    def one_low(dots):
        for d in dots:
            if d["side"] == "recto" and (d["line"], d["cell"], d["dot"]) == (2, 2, 1):
                d["height_mm"] = 0.12
                d.pop("dome_height_mm", None)
        return dots

    orig = S.sheet_dots
    monkeypatch.setattr(S, "sheet_dots", lambda spec, rng: one_low(orig(spec, rng)))
    truth = S.render_scanner_sheet(tmp_path, "low", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=200, seed=2)
    t = pd.DataFrame(truth["dots"])
    r = t[t["height_mm"] < 0.2]
    assert len(r) == 1
    r = r.iloc[0]
    res = Inspector(dpi=200).inspect(tmp_path / truth["file"])
    assert not (res.violations["kind"] == "low_dot").any()
    assert len(res.dots[res.dots["line"] >= 0]) == len(t) - 1
    assert not [w for w in res.summary["warnings"] if "weak candidate" in w]
    ws = res.summary["detection"]["weak_sites"]
    said = ws["said"]
    assert "1 weak candidate on the lattice's empty sites" in said
    assert f"line {r['line'] + 1} cell {r['cell'] + 1} dot 1" in said
    assert ws["read_as_dots"] == 0 and ws["sides"]["recto"]["significant"] == 1


@pytest.mark.parametrize("condition", ["nominal", "fibres"])
def test_clean_sheet_no_dot_added(condition):
    """A clean sheet: no weak dot read on its empty sites, every detection a true dot."""
    scene = SC.render_condition(SC.condition_by_name(condition), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    ws = res.summary["detection"]["weak_sites"]
    assert ws["read_as_dots"] == 0 and ws["sides"]["recto"]["empty_sites"] > 400
    assert ev["precision"] == 1.0 and ev["n_det"] == ev["n_true"] == 362
    assert not (res.measurements["kind"] == "low_dot").any()
    assert not any("weak" in w and "empty sites" in w for w in res.summary["warnings"])


def test_empty_sites_and_at_sites():
    """The empty sites of a placed cell and of a line's empty cell, at their predicted pixels; at_sites' reach."""
    from braillecheck.standards import load_profile
    from braillecheck.worn import SITE_MATCH_MM, at_sites, empty_sites

    p = load_profile("marburg-medium")
    rows = []
    for line in range(3):
        for cell in range(6):
            for dot in range(1, 7):
                if cell == 2 or (line == 1 and cell == 4 and dot == 3):
                    continue  # cell 2 empty on every line; dot 3 of line 1 cell 4 missing
                u = cell * p.cell_pitch_mm.nominal + (dot - 1) // 3 * p.dot_pitch_mm.nominal
                v = line * p.line_pitch_mm.nominal + (dot - 1) % 3 * p.dot_pitch_mm.nominal
                rows.append((line, cell, dot, 10 * u + 50, 10 * v + 40))
    d = pd.DataFrame(rows, columns=["line", "cell", "dot", "x_rect_px", "y_rect_px"])
    e = empty_sites(d, p)
    assert len(e) == 3 * 6 + 1
    one = e[(e["line"] == 1) & (e["cell"] == 4)]
    assert len(one) == 1 and one["dot"].iloc[0] == 3
    u = 4 * p.cell_pitch_mm.nominal
    v = p.line_pitch_mm.nominal + 2 * p.dot_pitch_mm.nominal
    assert np.allclose(one[["x_rect_px", "y_rect_px"]].to_numpy()[0], [10 * u + 50, 10 * v + 40], atol=1e-6)
    near = at_sites(np.array([[0.0, 0.0], [5.0, 5.0]]), np.array([[0.0, 10 * SITE_MATCH_MM * 0.9]]), 10.0)
    assert near.tolist() == [True, False]

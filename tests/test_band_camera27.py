"""A black area across a camera view's edge (a lid, a hand's or a book's dark edge, the table's dark part reaching into
the paper) ending a millimetre or two short of the text (session 27, found by ruler27). The sheet finder kept its
2.5 mm margin off the dark part's border, a paper edge to it: on int27 a black area over the view's top ending 1-2 mm
above the first row's centres lost 13-23 of 362 dots and PASSed without a word, one left of the text 2 mm off its
first column 17. The truth is the rendered scene's own dots (scenes.render_condition, the capture matrix's nominal
camera view, seed 101)."""

from __future__ import annotations

import pandas as pd
import pytest

from braillecheck import scenes as SC


def _scene(side: str, gap_mm: float, level: float = 0.0, name: str = "nominal"):
    """The capture matrix's `name` view with a black area (`level` of the light under it) from the view's `side` whose
    border lies `gap_mm` beyond the text's outermost dot centres on that side."""
    base = {c.name: c for c in SC.capture_matrix()}[name]
    clean = SC.render_condition(base, seed=101)
    t = pd.DataFrame(clean.truth["dots"])
    t = t[t["side"] == "recto"]
    s = float(t["scale_px_per_mm"].median())
    k = "y_px" if side in ("top", "bottom") else "x_px"
    extent = float(t[k].max() - t[k].min())
    at = -gap_mm * s / extent if side in ("top", "left") else 1 + gap_mm * s / extent
    cond = base.replace(name=f"{name}_{side}{gap_mm}", occluder=side, occluder_level=level, occluder_at=float(at))
    return SC.render_condition(cond, seed=101)


def _inspect(scene):
    res = SC.inspector_for(scene).inspect(scene.image, name=scene.condition.name)
    t = pd.DataFrame(scene.truth["dots"])
    t = t[t["side"] == "recto"]
    placed = res.dots[res.dots["line"] >= 0]
    m = SC._match(placed[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                  SC.MATCH_MM * t["scale_px_per_mm"].to_numpy())
    return res, len(t), len(m)


@pytest.mark.parametrize("side,gap_mm", [("top", 2.0), ("bottom", 2.0)])
def test_every_dot_read_2_mm_from_a_black_area(side, gap_mm):
    """Every dot read and PASS (int27: top 349 of 362 read, PASS; bottom 349, PASS)."""
    res, n, read = _inspect(_scene(side, gap_mm))
    assert read == n, (read, n)
    assert res.summary["verdict"] == "pass"


def test_a_black_area_left_of_the_text_2_mm_off():
    """At least 358 of 362 read (int27: 345, PASS without a word)."""
    res, n, read = _inspect(_scene("left", 2.0))
    assert read >= n - 4, (read, n)


@pytest.mark.parametrize("side,gap_mm,level,name", [("top", 1.0, 0.0, "nominal"), ("top", 0.0, 0.0, "nominal"),
                                                     ("top", 1.0, 0.15, "bg_wood")])
def test_dots_by_a_black_area_read_or_said(side, gap_mm, level, name):
    """The dots whose disc is on the paper read but for a few, and never a PASS with dots lost (int27, level 0: 339 read
    at 1 mm, PASS; 334 at 0 mm and 5 sites said hidden). (A 0.15 area over the nominal's dark table is as dark as the
    table: not told from it, not fixed.)"""
    scene = _scene(side, gap_mm, level, name)
    under = scene.truth["occluder"]["dots"]
    res, n, read = _inspect(scene)
    assert read >= n - under - 10, (read, n, under)
    if read < n:
        assert res.summary["verdict"] != "pass"
        assert "hidden" in (res.summary.get("incomplete") or {}).get("causes", [])


def test_the_clean_view_unchanged():
    """Without a dark area: all 362 read, PASS, nothing said hidden (the dark table round the sheet is no band)."""
    base = {c.name: c for c in SC.capture_matrix()}["nominal"]
    res, n, read = _inspect(SC.render_condition(base, seed=101))
    assert read == n
    assert res.summary["verdict"] == "pass"
    assert not (res.summary.get("incomplete") or {}).get("hidden")

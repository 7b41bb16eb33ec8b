"""Paper that is not plain white (synth.PAPER_KINDS): recycled paper's dark flecks are neither dots, weak "low"
dots nor part of a dot's diameter; a real small dot among them is still found and measured small; ruled paper
reads clean (session 20's sweep: 11-22 false violations and 3 false low_dot rows on recycled paper, 1 false
dot_diameter on ruled paper)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.errors import BrailleCheckError

DPI = 300.0


def _scan(tmp_path, paper: str, seed: int, defects=()):
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, paper=paper, defects=[S.parse_defect(d) for d in defects])
    truth = S.render_scanner_sheet(tmp_path, "sheet", spec, dpi=DPI, seed=seed)
    t = pd.DataFrame(truth["dots"])
    return t[t["side"] == "recto"], Inspector(dpi=DPI).inspect(tmp_path / truth["file"])


def _matched(t: pd.DataFrame, res) -> tuple[int, int, np.ndarray]:
    """True dots found (placed within 0.4 mm), placed dots that are none, and the found dots' diameter errors (mm)."""
    from scipy.spatial import cKDTree

    placed = res.dots[res.dots["line"] >= 0]
    d, j = cKDTree(placed[["x_px", "y_px"]].to_numpy(float)).query(t[["x_px", "y_px"]].to_numpy(float))
    hit = d <= 0.4 * DPI / 25.4
    err = placed["diameter_mm"].to_numpy()[j[hit]] - t["diameter_mm"].to_numpy()[hit]
    return int(hit.sum()), len(placed) - len(set(j[hit])), err[np.isfinite(err)]


def test_paper_kinds_parse_and_plain_has_no_layer():
    assert S.paper_layer("plain", ((0, 0), (10, 10)), np.random.default_rng(0)) is None
    p = S.parse_paper("recycled:fleck_density_per_cm2=6,fleck_contrast_max=0.3")
    assert p["fleck_density_per_cm2"] == 6 and p["fleck_contrast_max"] == 0.3 and p["fleck_contrast_min"] == 0.2
    for bad in ("cardboard", "recycled:flecks=2", "recycled:fleck_min_mm=2", "ruled:rule_contrast=1.2",
                "recycled:fleck_density_per_cm2=x"):
        with pytest.raises(BrailleCheckError):
            S.parse_paper(bad)
    grid, _, res = S.paper_layer("ruled", ((0, 0), (20, 20)), np.random.default_rng(0))
    rows = grid.min(axis=1)
    assert rows.min() == pytest.approx(0.75, abs=0.01) and np.isclose(rows, 1).mean() > 0.9  # 0.3 mm lines, 25 %


def test_plain_paper_camera_view_renders_as_before():
    a = SC.render_condition(SC.NOMINAL.replace(width_px=400, height_px=300, share=1.2), seed=4).image
    b = SC.render_condition(SC.NOMINAL.replace(width_px=400, height_px=300, share=1.2, paper="plain"), seed=4).image
    assert np.array_equal(a, b)
    c = SC.render_condition(SC.NOMINAL.replace(width_px=400, height_px=300, share=1.2, paper="recycled"), seed=4).image
    assert (c.astype(int) - a).min() < -20  # flecks darken the paper


def test_mark_arcs_by_the_dots_own_shape():
    """A dot's rays on a mark touching it: an arc far outside a round circle. A dot embossed large is round at its
    own size (no arc), a dot whose edge scatters all round (hand-embossed) is not round enough to tell: neither
    loses a ray (review 21: a cut against every dot's circle moved DSBI's diameters and broke --detector threshold)."""
    from braillecheck.dots.base_circle import MARK_OUT_MM, mark_arcs

    ppm = DPI / 25.4
    off = np.zeros((3, 32))
    off[0, 18:21] = 2 * MARK_OUT_MM * ppm  # a fleck on three adjacent rays of a round dot
    off[1] = 0.2 * ppm * np.cos(np.arange(32))  # a hand-embossed dot: 0.2 mm scatter all round
    off[1, 5] = 2 * MARK_OUT_MM * ppm
    off[2] = 0.01 * ppm  # a round dot (a dot embossed large: its own circle, whatever its size)
    ok = np.ones_like(off, bool)
    cut = mark_arcs(off, ok, ppm)
    assert list(np.flatnonzero(cut[0])) == [18, 19, 20]
    assert not cut[1:].any()
    two = off[:1].copy()
    two[0, 2:5] = two[0, 18:21]  # two arcs apart: no single mark
    assert not mark_arcs(two, ok[:1], ppm).any()


def test_recycled_scan_flecks_are_no_violations(tmp_path):
    """2 flecks per cm^2, 0.2-1.0 mm, 20-50 % darker on a 300 dpi scan (main: flecks placed as dots, 7 false
    violations; without the marks' rays left out of the fit two dots beside flecks read 1.70-1.74 mm): every dot
    found, none added, no violation, nothing withheld, and the flecks not taken for dots are said."""
    t, res = _scan(tmp_path, "recycled", 1)
    found, false, err = _matched(t, res)
    assert found == len(t) == 362 and false == 0
    assert len(res.violations) == 0 and res.summary["pass"]
    marks = res.summary["detection"]["unlit_marks"]
    assert marks["as_strong_as_dots"] > 0
    assert [w for w in res.summary["warnings"] if "dark mark" in w and "not taken for dots" in w]
    assert np.abs(err).max() < 0.2  # (a dot beside a fleck: 1.70-1.74 mm read without the arcs left out)
    assert not (res.measurements["status"] == "withheld").any()


def test_recycled_camera_view_no_false_low_dots():
    """The nominal camera view on recycled paper, seed 1 (main: 3 flecks on empty sites read as worn-pin low_dot
    violations, 20 false violations in all). Left: one dot beside a fleck still reads 1.93 mm (its other rays
    scatter 0.06 mm about its circle, over base_circle.MARK_ROUND_MM: the fleck's rays are not told apart)."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="recycled", paper="recycled"), seed=1)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["tp"] == ev["n_true"] == 362 and ev["n_det"] == 362
    assert not (res.violations["kind"] == "low_dot").any()
    assert list(res.violations["kind"]) in ([], ["dot_diameter"])


def test_small_and_oversized_dots_among_flecks_stay_violations(tmp_path):
    """On recycled paper an undersized dot (0.9 mm, line 3 cell 0 dot 1) and two oversized ones (1.85 mm, review
    21's H2: paper21 withheld them and the sheet PASSed): found, each its dot_diameter violation, no other."""
    big = ("undersized_dot:line=2,cell=2,dot=1,diameter_mm=1.85", "undersized_dot:line=5,cell=1,dot=1,diameter_mm=1.85")
    t, res = _scan(tmp_path, "recycled", 2, defects=("undersized_dot",) + big)
    found, false, _ = _matched(t, res)
    assert found == len(t) and false == 0
    v = res.violations.sort_values(["line", "cell"])
    assert list(v["kind"]) == ["dot_diameter"] * 3 and not res.summary["pass"]
    assert [tuple(r) for r in v[["line", "cell", "dot_a"]].to_numpy()] == [(2, 2, 1), (3, 0, 1), (5, 1, 1)]
    assert list(v["value_mm"] > 1.7) == [True, False, True] and v["value_mm"].min() < 1.1
    assert not (res.measurements["status"] == "withheld").any()

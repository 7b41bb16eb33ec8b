"""An object over the text's corner, and an object's rim (new user 27 HIGH 1, MED 3; session 27).

HIGH 1: a hand over the text's bottom-right corner (33 of 362 dots under it) PASSed silently, and with --expect its
dots were missing_dot rows: unread.covered_sites wanted the text to go on round the object (dots read after it on
a line, or below it in a cell). Now the text read beside it reaching under it both ways (a line through it read
before it, a cell through it read above it) is enough, where a site's centre lies inside the object. MED 3: a grey
coin was said hidden AND 9 sites "crossed by a shadow's edge": its rim is its own edge (one cause, one warning)."""

from __future__ import annotations

import pytest
from conftest import box_px, lattice_4x8, unread_under

from braillecheck import scenes as SC
from braillecheck import synth as S


def _inspect(scene, **kw):
    return SC.inspector_for(scene, **kw).inspect(scene.image, name="sheet")


@pytest.fixture(scope="module")
def corner_label():
    """A white label (1.25 of the paper) over the text's top-right corner: line 0's last cells under it."""
    cond = SC.NOMINAL.replace(name="corner_label", occluder="label", occluder_level=1.25, occluder_width_mm=22,
                              occluder_height_mm=14, occluder_at=0.97, occluder_at_y=0.05)
    return SC.render_condition(cond, seed=101)


def test_an_object_over_the_texts_corner_is_said(corner_label):
    """int27: PASS, nothing said (5 true dots under it unread). Now incomplete, cause 'hidden', every true dot
    under it not read on a site said hidden, the evidence the text read beside it."""
    res = _inspect(corner_label)
    s = res.summary
    under = unread_under(res, corner_label)
    assert len(under) >= 3
    assert s["verdict"] == "incomplete" and "hidden" in s["incomplete"]["causes"]
    side = s["incomplete"]["hidden"]["sides"]["recto"]
    sites = {tuple(map(int, x)) for x in side["hidden"]}
    from conftest import lattice_offset

    dl, dc = lattice_offset(res, corner_label)
    assert all((int(a) + dl, int(b) + dc, int(c)) in sites for a, b, c in under[["line", "cell", "dot"]].to_numpy())
    assert any("reaching under it" in e for e in side["evidence"])
    assert [w for w in s["warnings"] if "lying on the sheet" in w]


def test_with_expect_the_jobs_dots_under_a_corner_object_are_hidden_not_missing(corner_label, tmp_path):
    """int27: FAIL, a missing_dot row per job's dot under it. Now none: counted hidden in outside_view."""
    job = tmp_path / "job.brf"
    job.write_text(S.DEFAULT_TEXT)
    res = _inspect(corner_label, expect=job)
    v = res.violations
    assert int((v["kind"] == "missing_dot").sum()) == 0
    assert res.summary["content"]["outside_view"].get("hidden", 0) >= len(unread_under(res, corner_label))
    assert res.summary["verdict"] == "incomplete"


def test_covered_sites_corner_and_beside_the_text():
    """The rule on a lattice of known extent (4 lines of 8 cells, 10 px/mm): a patch over the bottom-right corner,
    line 3's cells 6-7 not read: int27 None, now those cells' sites hidden, only there. A patch beside the text
    (right of its last cells, no site's centre in it) and one below its last line hide nothing."""
    from braillecheck.pipeline import Inspector
    from braillecheck.unread import covered_sites

    p = Inspector(dpi=200).profile
    ppm = 10.0
    dots, box = lattice_4x8(), box_px
    corner = {"area_mm2": 400.0, "step_log": -0.25, "outline_px": box(440, 270, 640, 500)}
    gone = dots["line"].isin([2, 3]) & dots["cell"].isin([6, 7])
    got = covered_sites(dots[~gone].reset_index(drop=True), ["recto"], p, [corner], ppm)
    assert got and got["sides"]["recto"]["lines"] == [2, 3] and got["sides"]["recto"]["cells"] == [6, 7]
    assert got["sites"] == 24
    # a short last line (its text ends at cell 3) with an object on its blank tail (cells 6-7): the text's end, not
    # its corner (late review 27 M1: 12 sites said hidden)
    short = (dots["line"] == 3) & (dots["cell"] >= 4)
    tail = {"area_mm2": 200.0, "step_log": -0.25, "outline_px": box(440, 370, 640, 500)}
    assert covered_sites(dots[~short].reset_index(drop=True), ["recto"], p, [tail], ppm) is None
    for far in (box(580, 100, 700, 400), box(100, 480, 600, 560)):  # (beside the text, below it)
        patch = {"area_mm2": 200.0, "step_log": -0.25, "outline_px": far}
        assert covered_sites(dots, ["recto"], p, [patch], ppm) is None


@pytest.mark.parametrize("kind,level", [("coin", 0.6), ("coin", 0.7), ("label", 0.7)])
def test_an_objects_rim_is_not_a_shadows_edge(kind, level):
    """int27: a grey coin / label on the text said hidden AND 7-14 sites 'crossed by a shadow's edge ... move what
    casts it (a hand, a phone ...)'. Now one cause, one warning: hidden; no shadow_edge."""
    cond = SC.NOMINAL.replace(name=f"{kind}{level}", occluder=kind, occluder_level=level,
                              occluder_width_mm=22 if kind == "coin" else 20,
                              occluder_height_mm=0 if kind == "coin" else 11, occluder_at=0.5, occluder_at_y=0.5)
    res = _inspect(SC.render_condition(cond, seed=101))
    s = res.summary
    assert s["verdict"] == "incomplete" and s["incomplete"]["causes"] == ["hidden"]
    assert not [w for w in s["warnings"] if "shadow's edge" in w]
    assert "outline_px" not in str(s)

"""An object lying on the text and a glare with --expect (new user 25 H1, H2; session 26).

H2: a white label or a grey coin over part of the text PASSed with only "... hold no dots: its dots are not
inspected nor reported missing"; with --expect its dots were missing_dot rows and content.outside_view null. Now the
sites under it are hidden (incomplete, cause 'hidden', counted) where the text goes on round it, and the job's dots
there are the hidden ones, not missing. H1: under a hot spot, printed dots invisible at full white were missing_dot
rows of --expect; a job's dot is missing only where the paper round its site was seen (not at the sensor's white)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box_px, lattice_4x8, lattice_offset, unread_under

from braillecheck import scenes as SC
from braillecheck import synth as S


def _inspect(scene, **kw):
    return SC.inspector_for(scene, **kw).inspect(scene.image, name="sheet")


def _missing(res) -> int:
    v = res.violations
    return int((v["kind"] == "missing_dot").sum()) if "kind" in v else 0


def _job(tmp_path, text=S.DEFAULT_TEXT):
    job = tmp_path / "job.brf"
    job.write_text(text)
    return job


OBJECTS = {"label": dict(occluder="label", occluder_level=1.2, occluder_width_mm=20, occluder_height_mm=11,
                         occluder_at=0.45, occluder_at_y=0.5),
           "coin": dict(occluder="coin", occluder_level=0.6, occluder_width_mm=22, occluder_at=0.55,
                        occluder_at_y=0.45)}


@pytest.fixture(scope="module", params=sorted(OBJECTS))
def on_text(request):
    return SC.render_condition(SC.NOMINAL.replace(name=request.param, **OBJECTS[request.param]), seed=101)


def test_an_object_on_the_text_hides_its_sites(on_text):
    """Main: PASS, exit 0, "... hold no dots". Now incomplete, cause 'hidden': every true dot under it lies on a site
    said hidden, the sites 0-based in summary.json and 1-based in the warning."""
    res = _inspect(on_text)
    s = res.summary
    under = unread_under(res, on_text)
    assert len(under) >= 4
    assert s["verdict"] == "incomplete" and "hidden" in s["incomplete"]["causes"]
    h = s["incomplete"]["hidden"]
    dl, dc = lattice_offset(res, on_text)
    sites = {tuple(map(int, x)) for x in h["sides"]["recto"]["hidden"]}
    assert all((int(a) + dl, int(b) + dc, int(c)) in sites for a, b, c in under[["line", "cell", "dot"]].to_numpy())
    assert h["covered"] and h["covered"][0]["sites"] > 0
    assert s["counts"]["unread_sites"] >= len(sites)
    said = [w for w in s["warnings"] if "lying on the sheet" in w]
    assert said and "take away what lies on it" in said[0]
    side = h["sides"]["recto"]
    c0, c1 = side["cells"][0] + 1, side["cells"][1] + 1
    assert f"cells {c0}-{c1}" in said[0] and side["lines"] == sorted({a for a, _, _ in sites})
    assert not [w for w in s["warnings"] if "hold no dots" in w]  # (one object, one warning)


def test_with_expect_the_jobs_dots_under_an_object_are_hidden_not_missing(on_text, tmp_path):
    """Main: FAIL with a missing_dot row per dot under it (label 5, coin 15), outside_view null. Now incomplete, no
    missing_dot, the job's dots under it counted as hidden in outside_view."""
    res = _inspect(on_text, expect=_job(tmp_path))
    under = len(unread_under(res, on_text))
    assert under >= 4
    assert _missing(res) == 0
    out = res.summary["content"]["outside_view"]
    assert out.get("hidden", 0) >= under and out["dots"] == out.get("hidden", 0) + out.get("unread", 0)
    assert res.summary["verdict"] == "incomplete" and "outside_view" in res.summary["incomplete"]["causes"]


@pytest.mark.parametrize("hot", [1.2, 3.0])
def test_a_glares_invisible_dots_are_unread_not_missing_with_expect(tmp_path, hot):
    """Main: under the project's hot spot at 3 x white 7 printed dots invisible at full white were missing_dot rows
    of the nominal scene (at 1.2 x none here: a guard; 8 on the bundled photo). Now none: they are counted in
    outside_view.unread, the sheet incomplete."""
    scene = SC.render_condition(SC.NOMINAL.replace(name=f"hot{hot}", hotspot=hot), seed=101)
    res = _inspect(scene, expect=_job(tmp_path))
    assert _missing(res) == 0
    assert res.summary["content"]["outside_view"].get("unread", 0) > 0
    assert res.summary["verdict"] == "incomplete"


def test_a_missing_dot_on_paper_seen_beside_a_glare_is_still_missing(tmp_path):
    """The rule takes only the sites at the sensor's white: the job's last cell with two dots more than the sheet's
    (far from the hot spot, on paper seen) is still two missing_dot rows."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="hot12", hotspot=1.2), seed=101)
    text = S.DEFAULT_TEXT.rstrip("\n")
    assert text.endswith("R")  # (dots 1235; '=' is all six)
    res = _inspect(scene, expect=_job(tmp_path, text[:-1] + "=\n"))
    v = res.violations
    miss = v[v["kind"] == "missing_dot"]
    assert len(miss) == 2 and sorted(miss["dot_a"].tolist()) == [4, 6]
    assert res.summary["verdict"] == "fail"


def test_the_nominal_sheet_with_its_job_has_nothing_hidden(tmp_path):
    """Clean: the nominal scene (its blank cells and lines) with and without the job: PASS, nothing hidden or unread."""
    scene = SC.render_condition(SC.NOMINAL, seed=101)
    for kw in ({}, {"expect": _job(tmp_path)}):
        res = _inspect(scene, **kw)
        assert res.summary["verdict"] == "pass" and not res.summary.get("incomplete")


def test_a_patch_holding_dots_or_beside_the_text_hides_nothing():
    """covered_sites' evidence: a patch with a dot read inside it is a stain the dots show through; one with no text
    round it (beyond the text's end) hides nothing."""
    from braillecheck.pipeline import Inspector
    from braillecheck.unread import covered_sites

    p = Inspector(dpi=200).profile
    ppm = 10.0
    dots, box = lattice_4x8(), box_px
    # over cells 3-4 of line 1, their dots read inside it: a stain
    stain = {"area_mm2": 100.0, "step_log": -0.3, "outline_px": box(270, 180, 400, 260)}
    assert covered_sites(dots, ["recto"], p, [stain], ppm) is None
    # the same with those dots gone (hidden), the text round it: hidden
    inside = (dots["line"] == 1) & dots["cell"].isin([3, 4])
    got = covered_sites(dots[~inside].reset_index(drop=True), ["recto"], p, [stain], ppm)
    assert got and got["sites"] >= 12 and got["sides"]["recto"]["lines"] == [1]
    # a patch past the text's last line and cell: nothing round it
    beyond = {"area_mm2": 100.0, "step_log": 0.3, "outline_px": box(560, 390, 700, 470)}
    assert covered_sites(dots, ["recto"], p, [beyond], ppm) is None


def test_clipped_at_is_the_sensors_white_or_black():
    from braillecheck.pipeline import Inspector
    from braillecheck.unread import clipped_at

    p = Inspector(dpi=200).profile
    rect = np.full((100, 100), 0.8, np.float32)
    rect[:, :50] = 1.0
    rect[:30, 50:] = 0.0
    assert clipped_at(rect, np.array([[20.0, 50.0], [75.0, 60.0], [75.0, 13.0]]), p, 10.0).tolist() == [
        True, False, True]


def test_the_reports_verdict_names_an_object_on_the_sheet():
    """The report's INCOMPLETE names what hides the braille: a dark area (as before), an object, or both."""
    from braillecheck.report import _verdict

    def s(hidden):
        return {"verdict": "incomplete", "pass": False, "incomplete": {"causes": ["hidden"], "hidden": hidden}}

    assert _verdict(s({"sites": 3, "dark_level_pct": 5.0})) == "INCOMPLETE (braille hidden by a dark area)"
    assert _verdict(s({"sites": 3, "covered": [{}]})) == "INCOMPLETE (braille hidden by an object on the sheet)"
    assert _verdict(s({"sites": 3, "dark_level_pct": 5.0, "covered": [{}]})) == (
        "INCOMPLETE (braille hidden by a dark area and an object on the sheet)")

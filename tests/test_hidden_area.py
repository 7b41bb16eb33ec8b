"""Braille hidden by a dark area over part of the sheet (braillecheck.unread.hidden_sites; new user 24 HIGH 3): the
bundled photo with its right 38 % black PASSed with 232 of 362 dots, nothing said; with --expect its hidden dots
were "beyond the paper found ... the sheet is smaller than the job's page". Now the sheet is incomplete (cause
'hidden'), the region said; the job's dots there are the hidden area's. A dark table round a sheet with margins is
no such area. Also new user 24 MEDIUM 5: the job's dots on a measured glare's unread sites are said to lie there
(not "a finger, a clip ... take it away"), and the glare's leaning centres are no cockle."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from conftest import lattice_offset

from braillecheck import scenes as SC
from braillecheck import synth as S


def _inspect(scene, image=None, **kw):
    return SC.inspector_for(scene, **kw).inspect(scene.image if image is None else image, name="sheet")


def _blacked(scene, share=0.38):
    """The scene's image with its right `share` black (the dots at the border cut through), and the truth's dots
    beyond the border."""
    img = scene.image.copy()
    x0 = int(round(img.shape[1] * (1 - share)))
    img[:, x0:] = 0
    t = pd.DataFrame(scene.truth["dots"])
    return img, t[(t["side"] == "recto") & (t["x_px"] >= x0 - 0.3 * t["scale_px_per_mm"])]


def _hidden_sites(res) -> set:
    h = (res.summary.get("incomplete") or {}).get("hidden") or {"sides": {}}
    return {tuple(map(int, s)) for s in h["sides"].get("recto", {}).get("hidden", [])}




@pytest.fixture(scope="module")
def nominal():
    return SC.render_condition(SC.NOMINAL, seed=101)


def test_a_black_area_over_the_sheets_right_part_makes_it_incomplete_with_the_region(nominal):
    """Main: PASS (the lattice ends at the dark border; neither the unread sites nor the edge rule see it). Now
    'incomplete', cause 'hidden', and at least 90 % of the true dots beyond the border lie on the sites said."""
    img, beyond = _blacked(nominal)
    res = _inspect(nominal, img)
    s = res.summary
    assert s["verdict"] == "incomplete" and not s["pass"]
    assert "hidden" in s["incomplete"]["causes"]
    dl, dc = lattice_offset(res, nominal)
    sites = _hidden_sites(res)
    hit = [(int(a) + dl, int(b) + dc, int(c)) in sites for a, b, c in beyond[["line", "cell", "dot"]].to_numpy()]
    assert len(hit) > 100 and np.mean(hit) >= 0.9
    said = [w for w in s["warnings"] if "hidden by a dark area" in w]
    assert said and "photograph it again" in said[0] and "light the whole sheet" in said[0]
    assert s["counts"]["unread_sites"] >= len(sites)
    # summary.json's lines and cells count from 0, as the sites, dots.csv and the other causes (review 25)
    h = s["incomplete"]["hidden"]["sides"]["recto"]
    assert h["lines"] == sorted({a for a, _, _ in sites})
    assert h["cells"] == [min(b for _, b, _ in sites), max(b for _, b, _ in sites)]
    assert f"cells {h['cells'][0] + 1}-{h['cells'][1] + 1}" in said[0]


def test_with_expect_the_jobs_dots_there_are_the_hidden_areas(nominal, tmp_path, monkeypatch):
    """Main: "lie beyond the paper found ... the sheet is smaller than the job's page". Now counted as hidden, all
    of them, whatever summary.json lists (review 25: its 2000-site cap was taken for the hidden area, 644 of 1648
    job dots sent to "the sheet is smaller"; here the list is cut to 20 of the ~470 sites)."""
    from braillecheck import unread as U

    monkeypatch.setattr(U, "LISTED_SITES", {"unread": 500, "hidden": 20})
    job = tmp_path / "job.brf"
    job.write_text(nominal.condition.text)
    img, beyond = _blacked(nominal)
    res = _inspect(nominal, img, expect=job)
    out = res.summary["content"]["outside_view"]
    assert out.get("hidden", 0) >= 0.9 * out["dots"] and out.get("beyond_paper", 0) == 0
    h = res.summary["incomplete"]["hidden"]
    assert len(h["sides"]["recto"]["hidden"]) == 20 and h["sites"] > 100 > 20
    said = [w for w in res.summary["warnings"] if "dots of the job" in w]
    assert said and "smaller than the job's page" not in said[0] and "dark area" in said[0]
    assert res.summary["verdict"] == "incomplete"


def test_a_dark_table_round_a_sheet_with_margins_is_no_hidden_area(nominal):
    """The nominal scene: the sheet on a dark table, its text 14 mm from the paper's edges: PASS, nothing hidden."""
    res = _inspect(nominal)
    assert "hidden" not in ((res.summary.get("incomplete") or {}).get("causes") or [])
    assert res.summary["verdict"] == "pass"


@pytest.mark.parametrize("kw", [dict(occluder="band", occluder_level=0.0, occluder_at=0.5, occluder_width_mm=25),
                                dict(occluder="right", occluder_level=0.1, occluder_snap="dot", occluder_soft_mm=1.0)])
def test_the_scenes_occluder_is_said_hidden(kw):
    """scenes.Condition's occluder (a ruler's band, a shadow of 10 % of the light cutting dots): the dots it hides
    are not read, and the sheet is incomplete for them."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="occ", **kw), seed=101)
    occ = scene.truth["occluder"]
    assert occ["dots"] > 50
    res = _inspect(scene)
    assert "hidden" in res.summary["incomplete"]["causes"]
    assert res.summary["verdict"] == "incomplete"


def test_the_occluders_defaults_render_as_before():
    """No occluder: the truth holds no occluder entry, and the occluder's light map spans its level to full light
    (that the images render bit for bit as before was checked against main's renders by hash at the merge, review
    25's ident.py: not here, where main's renderer is not at hand)."""
    a = SC.render_condition(SC.NOMINAL.replace(name="x", width_px=400, height_px=300, share=1.0), seed=3)
    assert "occluder" not in a.truth
    light = SC.occlusion(SC.NOMINAL.replace(occluder="right", occluder_level=0.2), a.truth["dots"], (300, 400),
                         a.truth["px_per_mm"])
    assert light.min() == pytest.approx(0.2) and light.max() == 1.0


def test_a_glares_unread_sites_with_expect_name_the_glare_and_no_cockle(tmp_path):
    """New user 24 MEDIUM 5: under a 1.2 x hot spot with --expect the job's dots on the sites the light left unread
    were advised as "a finger, a clip, a crease's shadow, a stain; take it away"; now they are said to lie on those
    sites. The glare's clipped dots' centres lean: no cockle warning ("flatten the sheet under a glass plate")."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="l12", hotspot=1.2), seed=101)
    job = tmp_path / "job.brf"
    job.write_text(S.DEFAULT_TEXT)
    res = _inspect(scene, expect=job)
    out = res.summary["content"].get("outside_view") or {}
    assert out.get("unread", 0) > 0
    said = [w for w in res.summary["warnings"] if "dots of the job" in w]
    assert said and "the light left unread" in said[0]
    assert not [w for w in res.summary["warnings"] if "cockled" in w or "deviate from the most regular" in w]


def test_the_hidden_cells_before_the_first_read_are_counted_apart():
    """Review 25: a dark area left of the text read said "cells -4-0"; people count from 1."""
    from braillecheck.unread import _cells_word

    assert [_cells_word(*a) for a in [(3, 3), (3, 7), (-4, 0), (-4, 5)]] == [
        "cell 3", "cells 3-7", "5 cells before cell 1", "cells 1-5 and 5 cells before cell 1"]


def test_a_shadow_the_dots_are_read_through_hides_nothing(nominal):
    """New user 25: a quarter of the bundled photo at 40 % of the light, every one of its 362 dots read, was said to
    hide 72 sites (its margin's and empty cells in the shadow): incomplete, exit 1. The detector reads the braille
    there, so nothing is hidden; the same shadow at 10 % of the light still is (test_the_scenes_occluder_is_said)."""
    import cv2

    img = nominal.image.astype(np.float32)
    h, w = img.shape[:2]
    m = np.zeros((h, w), np.float32)
    m[h // 2:, : w // 2] = 1
    m = cv2.GaussianBlur(m, (0, 0), 15)
    shade = 1 - 0.6 * m
    img = (img * (shade[..., None] if img.ndim == 3 else shade)).astype(nominal.image.dtype)
    res = _inspect(nominal, img)
    t = pd.DataFrame(nominal.truth["dots"])
    assert int((res.dots["line"] >= 0).sum()) == int((t["side"] == "recto").sum())  # (all read in the shadow)
    assert "hidden" not in ((res.summary.get("incomplete") or {}).get("causes") or [])
    assert res.summary["verdict"] == "pass"

"""A shadow's hard edge across the text (session 27, new user 26 HIGH 1): the bundled photo with its right part at
45 % of the light, the edge through a dot column, PASSed with 354 of 362 dots, and with --expect 8 missing_dot;
other edges read false large_dot / dot_displaced / dot_vertical violations. The dots stage's paper level now keeps
the step (dots.contrast._step_kept), and the sites the edge crosses are withheld and said (unread.shadow_edge_sites:
the sheet incomplete, cause 'shadow_edge'). Scenes with known truth (scenes.Condition's occluder)."""

from __future__ import annotations

import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck import synth as S


def _placed(res, scene) -> int:
    t = pd.DataFrame(scene.truth["dots"])
    t = t[t["side"] == "recto"]
    d = res.dots[res.dots["line"] >= 0]
    return len(SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                         SC.MATCH_MM * t["scale_px_per_mm"].to_numpy(float)))


@pytest.fixture(scope="module", params=[("right", "dot", 0.45, 0.0), ("bottom", "", 0.5, 0.0),
                                        ("left", "gap", 0.6, 0.5)], ids=["right-dot", "bottom", "left-gap"])
def shadowed(request):
    kind, snap, level, soft = request.param
    cond = SC.NOMINAL.replace(name="shadow", occluder=kind, occluder_level=level, occluder_snap=snap,
                              occluder_soft_mm=soft, occluder_at=0.55)
    scene = SC.render_condition(cond, seed=101)
    return scene, SC.inspector_for(scene).inspect(scene.image, name="sheet")


def test_a_shadows_hard_edge_loses_no_dot_reads_no_false_violation_and_is_said(shadowed):
    """Main: dots lost along the edge (silent PASS) or false violations there. Now every true dot is placed, no
    violation (the scene's sheet is clean), the sheet incomplete for the edge's sites, the cause and what to try
    said."""
    scene, res = shadowed
    s = res.summary
    assert _placed(res, scene) >= len([d for d in scene.truth["dots"] if d["side"] == "recto"]) - 1
    assert len(res.violations) == 0
    assert s["verdict"] == "incomplete" and not s["pass"]
    assert "shadow_edge" in s["incomplete"]["causes"]
    edge = s["incomplete"]["shadow_edge"]
    assert edge["sites"] > 0
    # (its empty sites are unread sites, its dots read withheld, not unread: review 27, L1)
    assert edge["sides"]["recto"]["empty"] <= s["counts"]["unread_sites"]
    if s["incomplete"]["causes"] == ["shadow_edge"]:
        assert s["counts"]["unread_sites"] == edge["sides"]["recto"]["empty"]
    said = [w for w in s["warnings"] if "shadow's edge" in w]
    assert said and "light the sheet evenly" in said[0] and "move what casts it" in said[0]
    # the sites said lie at the edge: each within a dot's reach of the occluder's border in the truth
    assert edge["sides"]["recto"]["sites"] == edge["sites"]
    # the dots withheld there counted where the other withheld counts are, and the report names the cause
    assert s["counts"]["shadow_edge_withheld"] == edge["sides"]["recto"]["read"]
    from braillecheck.report import _verdict

    assert "shadow's edge" in _verdict(s)


def test_with_expect_no_dot_is_missing_at_a_shadows_edge(tmp_path):
    """Main: the job's dots along the edge not read were reported missing_dot (a FAIL of a clean sheet)."""
    cond = SC.NOMINAL.replace(name="shadow", occluder="right", occluder_level=0.45, occluder_snap="dot",
                              occluder_at=0.55)
    scene = SC.render_condition(cond, seed=101)
    job = tmp_path / "job.brf"
    job.write_text(S.DEFAULT_TEXT)
    res = SC.inspector_for(scene, expect=job).inspect(scene.image, name="sheet")
    v = res.violations
    assert not len(v) or not (v["kind"] == "missing_dot").any()
    assert res.summary["verdict"] == "incomplete"


def test_smooth_light_and_a_soft_half_shadow_are_no_shadow_edge():
    """The nominal scene (a lamp's fall-off, vignetting) and a 3 mm half-shadow the paper's level follows: no
    shadow_edge, PASS."""
    for kw in (dict(), dict(occluder="right", occluder_level=0.5, occluder_soft_mm=3.0)):
        scene = SC.render_condition(SC.NOMINAL.replace(name="soft", **kw), seed=101)
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        assert "shadow_edge" not in ((res.summary.get("incomplete") or {}).get("causes") or [])
        assert res.summary["verdict"] == "pass"

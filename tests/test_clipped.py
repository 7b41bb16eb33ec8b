"""Dots whose highlights clip at the sensor's white on nearly white paper (braillecheck.dots.clipped)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from braillecheck import scenes as SC
from braillecheck.dots.clipped import CLIP_OFFSET_MAX_MM, CLIPPED_SHARE_MIN
from braillecheck.pipeline import user_warnings

#: inside the capture matrix's hot spot (line, cell, dot, true diameter mm): one 0.2 mm below the
#: standard's 1.3 mm, one 0.1 mm above its 1.6 mm
DEFECTS = ((2, 6, 5, 1.1), (3, 7, 3, 1.7))


def test_a_hot_spot_gives_no_false_diameter_and_finds_the_defects_in_it():
    """The matrix's hotspot condition, seed 9 (one of the seeds tuned on, benchmarks/README.md) with a
    1.1 and a 1.7 mm dot in the hot spot's clipped area: before dots.clipped a clean dot there read
    1.87 mm (true 1.45: a false violation; the largest error +0.43 mm). Now the clipped dots' diameters
    are as close to the truth as the others', with a larger uncertainty, both defects and nothing else
    are reported, and the summary names the over-exposure."""
    cond = SC.condition_by_name("hotspot").replace(
        defects=tuple(f"undersized_dot:line={li},cell={ce},dot={do},diameter_mm={d}" for li, ce, do, d in DEFECTS),
        clean=False)
    scene = SC.render_condition(cond, seed=9)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    truth = pd.DataFrame(scene.truth["dots"])
    dots = res.dots[res.dots["line"] >= 0].reset_index(drop=True)
    pairs = SC._match(dots[["x_px", "y_px"]].to_numpy(), truth[["x_px", "y_px"]].to_numpy(),
                      SC.MATCH_MM * truth["scale_px_per_mm"].to_numpy())
    assert len(pairs) >= 0.99 * len(truth)
    # each dot's clipped share (all_dots, by its rectified position) and its diameter's U
    rect = res.rectifier.plane_to_rect_px(res.dot_plane.loc[dots["dot_id"]].to_numpy())
    dist, k = cKDTree(res.all_dots[["x_rect_px", "y_rect_px"]].to_numpy()).query(rect)
    assert dist.max() < 1.0  # (the plane positions have had the lean taken off: tenths of a pixel)
    share = res.all_dots["clipped_share"].to_numpy()[k]
    m = res.measurements
    U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    defect = {(li, ce, do) for li, ce, do, _ in DEFECTS}
    rows = []
    for i, j in pairs:
        t = truth.iloc[j]
        rows.append(dict(defect=(t["line"], t["cell"], t["dot"]) in defect, share=share[i],
                         err=dots.loc[i, "diameter_mm"] - t["diameter_mm"], U=U.get(dots.loc[i, "dot_id"], np.nan)))
    r = pd.DataFrame(rows)
    clipped, clean = r[(r["share"] >= CLIPPED_SHARE_MIN) & ~r["defect"]], r[(r["share"] == 0) & ~r["defect"]]
    assert len(clipped) >= 30 and len(clean) >= 200
    # the clipped dots' diameters: their worst error as the clean dots' (their median is set to the clean
    # dots' by the offset, which is clipping's: outwards and small)
    offset = res.summary["detection"]["clipped"]["offset_mm"]["bumps"]
    assert 0 <= offset <= CLIP_OFFSET_MAX_MM, res.summary["detection"]["clipped"]
    worst = clipped["err"].abs().max(), clean["err"].abs().max()
    assert max(worst) < 0.1, worst
    assert (clipped["U"] > clean["U"].median()).all()
    # every defect reported where it was put, and no other violation
    v = res.violations
    for d in scene.truth["defects"]:
        assert len(SC.defect_violations(v, d)) == 1, d
    assert len(v) == len(DEFECTS), v[["kind", "line", "cell", "dot_a", "value_mm"]]
    # both defects lie in the hot spot's clipped area
    assert (r.loc[r["defect"], "share"] >= CLIPPED_SHARE_MIN).all(), r[r["defect"]]
    said = [w for w in user_warnings(res.summary) if w.startswith("over-exposed")]
    assert said and "lower the exposure" in said[0]
    assert res.summary["detection"]["clipped"]["clipped_dots"] >= len(clipped)


def test_a_cluster_of_oversized_dots_in_the_hot_spot_is_reported_not_offset_away():
    """35 dots round the hot spot's centre printed 1.75 mm (limit 1.60; the sheet's 1.45): the clipped dots'
    offset to the others is theirs then, not clipping's, and must not be taken off (review of session 11:
    it was, and all 35 read 1.42-1.55 mm while 18 clean dots there were reported undersized)."""
    cond = SC.condition_by_name("hotspot")
    # (only the truth's image positions of this first render are used: they are the geometry's, the same at one
    # sample a pixel as at the 3 x 3 of the scene inspected, which is rendered at its own ss below)
    first = SC.render_condition(cond, seed=9, ss=1)
    t = pd.DataFrame(first.truth["dots"])
    h, w = first.image.shape[:2]
    # the hot spot's centre and width (scenes.render_condition)
    near = np.hypot(t["x_px"] - 0.38 * w, t["y_px"] - 0.42 * h) / (0.12 * np.hypot(w, h))
    big = t.loc[near.sort_values().index[:35]]
    scene = SC.render_condition(cond.replace(clean=False, defects=tuple(
        f"undersized_dot:line={r.line},cell={r.cell},dot={r.dot},diameter_mm=1.75" for r in big.itertuples())), seed=9)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    v = res.violations
    m = res.measurements
    dia = m[(m["kind"] == "dot_diameter") & ((m["status"] == "violation") | (m["status"] == "uncertain")
                                             & (m["value_mm"] > m["max_mm"]))]
    hit = dia.merge(big[["line", "cell", "dot"]], left_on=["line", "cell", "dot_a"], right_on=["line", "cell", "dot"])
    found = res.dots.merge(big[["line", "cell", "dot"]], on=["line", "cell", "dot"])
    # every big dot found is reported over the limit, and nothing else: a violation, or where it reads over by
    # less than its U (ISO 14253-1: not proven) uncertain, not in violations; the 5 nearest the hot spot's
    # centre are not found (1.75 mm dots 0.75 mm apart in the clipped glare: README "Known limits")
    assert len(found) >= 30 and len(hit) == len(found), (len(found), len(hit), sorted(dia["value_mm"].round(3)))
    unproven = hit[hit["status"] == "uncertain"]
    assert (unproven["value_mm"] - unproven["max_mm"] <= unproven["uncertainty_mm"]).all()
    assert unproven["ok"].isna().all() and res.summary["counts"]["uncertain_outside"] == len(unproven)
    if len(unproven):  # and what to do, for a camera: a sharper, finer photograph
        assert any("photograph the sheet sharper" in w for w in res.summary["warnings"])
    assert len(v) == (hit["status"] == "violation").sum(), v[["kind", "line", "cell", "dot_a", "value_mm"]]
    clipped = res.summary["detection"]["clipped"]
    assert clipped["clipped_dots"] >= 20 and not clipped["offset_mm"] and clipped["offset_kept_mm"]["bumps"] > 0.1


def test_a_diameter_that_could_not_be_measured_is_said(tmp_path):
    """An over-exposed scan (the sweep of session 21: a 300 dpi scan x1.35, its highlights clipped): a dot whose
    base edge is too little seen gets no diameter (NaN), and the diameter tolerance then skipped it unsaid (an
    undersized dot PASSed). Such dots are counted and named in a warning with what to try; the same scan at its
    normal exposure has none."""
    import cv2

    from braillecheck import synth as S
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, defects=[
        dict(kind="undersized_dot", line=3, cell=0, dot=1, diameter_mm=0.9)])
    t = S.render_scanner_sheet(tmp_path, "small", spec, dpi=200, seed=2)
    grey = cv2.imread(str(tmp_path / t["file"]), 0).astype(np.float32)
    cv2.imwrite(str(tmp_path / "over.png"), np.clip(grey * 1.35, 0, 255).astype(np.uint8))
    ins = Inspector(dpi=200, dot_options=DotOptions(light="top"))
    for name, over in (("over.png", True), (t["file"], False)):
        res = ins.inspect(tmp_path / name)
        placed = res.dots[res.dots["line"] >= 0]
        n = int(placed["diameter_mm"].isna().sum())
        said = [w for w in res.summary["warnings"] if "base diameter could not be measured" in w]
        if over:
            assert n >= 1 and res.summary["counts"]["diameters_not_measured"] == n, res.summary["counts"]
            assert len(said) == 1 and "not checked against the diameter tolerance" in said[0]
            assert "lower the exposure" in said[0], said
            r = placed[placed["diameter_mm"].isna()].iloc[0]
            assert f"line {r['line'] + 1} cell {r['cell'] + 1} dot {r['dot']}" in said[0]
        else:
            assert n == 0 and not said and "diameters_not_measured" not in res.summary["counts"]

"""Capture conditions (braillecheck.scenes): the renderer's truth, and a few conditions through the pipeline."""

import functools

import numpy as np
import pytest

from braillecheck import scenes as SC
from braillecheck.dots.base_circle import SOFT_EDGES
from braillecheck.errors import BrailleCheckError


def _quiet_ink(name):
    """The condition with ink dots on a noiseless, untextured, unvignetted sheet: dots are dark discs."""
    return SC.condition_by_name(name).replace(ink=True, noise=0.0, vignetting=0.0, texture=0.0, jpeg=None)


def _centroid_errors(scene):
    """Distance (px) from each whole dot's dark-weighted centroid in the image to where truth says it is."""
    img = scene.image.astype(np.float64)
    H, W = img.shape
    errs = []
    for d in scene.truth["dots"]:
        if not d["in_frame"]:
            continue
        x, y, sc = d["x_px"], d["y_px"], d["scale_px_per_mm"]
        r = int(np.ceil(1.2 * sc)) + 2
        x0, y0 = int(x) - r, int(y) - r
        if x0 < 0 or y0 < 0 or x0 + 2 * r + 1 > W or y0 + 2 * r + 1 > H:
            continue
        patch = img[y0:y0 + 2 * r + 1, x0:x0 + 2 * r + 1]
        paper = np.median(np.concatenate([patch[0], patch[-1], patch[:, 0], patch[:, -1]]))
        yy, xx = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
        w = np.where((xx + x0 - x) ** 2 + (yy + y0 - y) ** 2 < (1.1 * sc) ** 2, np.clip(paper - patch, 0, None), 0)
        errs.append(np.hypot((w * (xx + x0)).sum() / w.sum() - x, (w * (yy + y0)).sum() / w.sum() - y))
    return np.array(errs)


@pytest.mark.parametrize("name", ["curl_150", "tilt_15", "cut_by_edge", "k1_-0.4"])
def test_rendered_dots_land_where_truth_projects_them(name):
    """Curl, a 15 deg perspective, a sheet cut by the frame's edge, strong barrel distortion: every
    whole dot's centroid is within 0.07 px of its true image position (what is left is the 3 x 3
    sub-sampling: it halves at 6 x 6)."""
    scene = SC.render_condition(_quiet_ink(name), seed=2)
    e = _centroid_errors(scene)
    assert len(e) >= 0.97 * sum(d["in_frame"] for d in scene.truth["dots"]) > 300
    assert e.max() < 0.07 and np.median(e) < 0.03, (e.max(), np.median(e))
    if name == "cut_by_edge":
        cut = [d for d in scene.truth["dots"] if not d["in_frame"]]
        assert cut and all(d["x_px"] > scene.image.shape[1] - 3 * d["scale_px_per_mm"] for d in cut)
        assert scene.truth["paper_share"] < 0.7


def test_curl_bows_the_lines_in_the_image_and_not_on_the_sheet():
    small = dict(rotation_deg=0.0, tilt_deg=(0.0, 0.0), k1=0.0, width_px=800, height_px=600)
    scene = SC.render_condition(SC.condition_by_name("curl_150").replace(**small), seed=1)
    flat = SC.render_condition(SC.NOMINAL.replace(**small), seed=1)

    def bow(sc, key):
        d = [x for x in sc.truth["dots"] if x["line"] == 0 and x["dot"] == 1]
        xs = np.array([x["x_" + key] for x in d])
        ys = np.array([x["y_" + key] for x in d])
        return np.ptp(ys - np.polyval(np.polyfit(xs, ys, 1), xs))

    assert bow(scene, "mm") < 0.05 and bow(flat, "mm") < 0.05  # straight on the sheet (jitter only)
    assert bow(flat, "px") < 0.2 < 4 < bow(scene, "px")  # the curled sheet's line is bowed in the image


def test_faces_sides_and_line_geometry_in_truth():
    def truth(name):  # small frames: only the truth is looked at
        return SC.render_condition(SC.condition_by_name(name).replace(width_px=640, height_px=480), seed=1).truth

    back = truth("back_face")
    assert back["sides"] == ["verso"] and len(back["dots"]) > 300  # a one-sided sheet from its back: pits only
    ip = truth("interpoint")
    assert ip["sides"] == ["recto", "verso"]
    shifted = truth("line_shift_skew")
    geo = {g["line"]: g for g in shifted["line_geometry"]}
    assert len(geo) == 7 and any(abs(g["shift_mm"]) > 0.02 for g in geo.values())
    # the truth carries the shift: a line's dot 1 sits at line * pitch + its shift (+ its skew's part)
    nominal = truth("nominal")
    for a, b in zip(nominal["dots"], shifted["dots"]):
        assert (a["line"], a["cell"], a["dot"]) == (b["line"], b["cell"], b["dot"])
    d = [(a, b) for a, b in zip(nominal["dots"], shifted["dots"]) if a["line"] == 3 and a["cell"] == 0]
    assert d and all(abs((b["y_mm"] - a["y_mm"]) - geo[3]["shift_mm"]) < 0.02 for a, b in d)


def test_conditions_render_deterministically_and_reject_bad_parameters():
    c = SC.condition_by_name("hard_uneven").replace(width_px=400, height_px=300)
    a, b = SC.render_condition(c, seed=4), SC.render_condition(c, seed=4)
    assert np.array_equal(a.image, b.image)
    assert not np.array_equal(a.image, SC.render_condition(c, seed=5).image)
    with pytest.raises(BrailleCheckError, match="unknown capture condition"):
        SC.condition_by_name("underwater")
    with pytest.raises(BrailleCheckError, match="unknown background"):
        SC.render_condition(SC.NOMINAL.replace(background="marble", width_px=200, height_px=150))


def test_the_matrix_covers_the_issues_ranges():
    m = SC.capture_matrix()
    shares = [SC.scale_for(c) ** 2 * SC.PAPER_SIZE_MM[0] * SC.PAPER_SIZE_MM[1] / (c.width_px * c.height_px)
              for c in m if c.px_per_mm is None]
    assert min(shares) <= 0.2 + 1e-9 and max(shares) >= 1.0
    assert {c.background for c in m} == set(SC.BACKGROUNDS)
    assert {c.tint for c in m} == set(SC.TINTS)
    assert min(c.k1 for c in m) <= -0.4 and max(c.k1 for c in m) >= -0.05
    assert min(c.light_elevation_deg for c in m) <= 15 and any(c.light_elevation_deg >= 60 for c in m)
    assert {c.jpeg for c in m} >= {70, 95}
    assert any(c.curl_radius_mm for c in m) and any(not c.calibrated for c in m)
    assert any(c.face == "back" for c in m) and any(c.interpoint for c in m)


# ------------------------------------------------------------------ the pipeline on a few conditions
# Seeds 11-12 are kept for these tests (the benchmark tunes on 1-3 and reports on 101+).

XFAIL_TODAY: dict = {}  # back_face (a one-sided sheet from its back) meets the bar with --side verso since session 10


@functools.lru_cache(maxsize=None)  # the pipeline cases and the message checks share one inspection
def _meets(name, seed):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import capture_matrix as CM

    cond = SC.condition_by_name(name)
    row = CM.run_one((cond, seed, None))
    return CM.summarise(cond, [row]), row


#: the conditions that two tests inspect (through `_meets`, cached per process): their tests go to one
#: pytest-xdist worker (`--dist loadgroup`), so that the condition is rendered and inspected once
SHARED = {"flat_light": pytest.mark.xdist_group("scenes-flat_light"),
          "nominal": pytest.mark.xdist_group("scenes-nominal")}


def _case(name):
    marks = [pytest.mark.xfail(strict=True, reason=XFAIL_TODAY[name])] if name in XFAIL_TODAY else []
    return pytest.param(name, marks=marks + ([SHARED[name]] if name in SHARED else []), id=name)


@pytest.mark.parametrize("name", [_case(n) for n in ("nominal", "back_face", "flat_light", "gradient_2to1",
                                                                 "handheld", "cut_by_edge")])
def test_capture_condition_through_the_pipeline(name):
    """The condition meets #15's bar (recall, precision, rms, pitch p95, no violations on a clean
    sheet, every defect found; a flat-lit sheet refused with a message naming the light)."""
    s, row = _meets(name, 11)
    assert s["meets"], s


def test_a_one_sided_sheet_says_the_lights_sign_is_a_guess_and_names_the_parameter():
    """#15 item 3: a sheet with one kind of dot cannot tell bumps lit from one side from pits lit
    from the other; the summary says so and names `side` (the CLI shows it as --side verso), which
    reads its pits (test_sign)."""
    scene = SC.render_condition(SC.condition_by_name("back_face"), seed=11)
    notes = SC.inspector_for(scene, side="both").inspect(scene.image).summary["warnings"]  # the face not said
    assert any("light's sign is a guess" in n and "side='verso'" in n for n in notes), notes
    # its cells (synth's English sample) read mirrored: inspected as the verso its pits are lit from the top
    assert any("cells read mirrored" in n and "from top" in n for n in notes), notes


def test_a_steep_light_is_read_as_embossed_not_ink():
    """#15: under light 60 deg high the darkest contrast is 4.5 times the brightest, as for ink; read
    as ink the centres were 0.027 mm rms off. The shading's asymmetry tells it is embossed. Its
    centres lean away from the light with the dots' size (pitch p95 0.022 mm on this seed); the
    lean is measured on the sheet's lattice and taken off (dots.lean): 0.018 mm. Since session 21 the along-light
    centre comes from the shadow side's circle where its lattice weight is the stronger (dots.lean.blend_correction):
    the lean is then not left to take off (t 1.4), or it is taken off as before."""
    s, row = _meets("elevation_60", 11)
    assert row["outcome"] == "ok" and s["recall"] == 1.0 and s["precision"] == 1.0, s
    assert s["rms_mm"] <= 0.015 and s["pitch_p95_mm"] <= 0.02, s
    lean = row["centre_lean"]["recto"]
    along = row["centre_blend"]["recto"]["along"]
    assert ((along.get("circle") == "shadow_side" and along["applied"] > 0 and abs(lean["t"]) < 5)
            or (lean["t"] <= -5 and -0.4 < lean["applied_mm_per_mm"] < -0.15)), (lean, along)  # away from the light
    # the shading's ramp along the light (edges 0.2 mm wide there, 0.12 mm across) is not blur
    assert not any(SOFT_EDGES in n for n in row["warnings"] + row["notes"]), row["warnings"]


@SHARED["nominal"]
def test_the_centre_lean_is_left_alone_under_a_lower_light():
    """dots.lean measures no lean on the nominal sheet (light 35 deg high) and leaves its centres."""
    s, row = _meets("nominal", 11)
    lean = row["centre_lean"]["recto"]
    assert abs(lean["t"]) < 5 and "applied_mm_per_mm" not in lean, lean


@SHARED["flat_light"]
def test_flat_light_is_refused_with_the_cause_and_what_to_try():
    s, row = _meets("flat_light", 11)
    assert row["outcome"] == "refused"
    assert "no raking light" in row["message"] and "low angle" in row["message"], row["message"]


@pytest.mark.parametrize("name", ["k1_-0.4", "curl_150"])
def test_sub_sample_sheet_coordinates_are_exact(name):
    """The dots are shaded at sheet coordinates interpolated bilinearly from the per-pixel map;
    against rays cast exactly through the same points they agree to 2e-4 mm."""
    import cv2
    from scipy.ndimage import map_coordinates

    from braillecheck import synth as S

    cond = SC.condition_by_name(name)  # at the condition's own size: the error grows with the pixel's size
    W, H = cond.width_px, cond.height_px
    cam = S.SynthCamera(name, W, H, cond.f_rel * W, cond.f_rel * W, W / 2, H / 2, (cond.k1, 0, 0, 0, 0), 0.0)
    rvec, tvec = SC._pose(cond, cam, SC.scale_for(cond), (cam.cx, cam.cy))
    geo = SC._Geometry(cond, (58.0, 32.0), rvec, tvec)
    X, Y, _, hit, _ = geo.intersect(S._sample_rays(cam, 1))
    pts = np.random.default_rng(0).uniform([20, 20], [W - 20, H - 20], (500, 2))
    n = cv2.undistortPoints(pts.reshape(-1, 1, 2), cam.K, cam.D, criteria=(3, 200, 1e-12)).reshape(1, -1, 2)
    Xe, Ye, _, he, _ = geo.intersect(n)
    ok = he[0] & hit[pts[:, 1].astype(int), pts[:, 0].astype(int)]
    err = np.hypot(map_coordinates(X, pts.T[::-1], order=1) - Xe[0], map_coordinates(Y, pts.T[::-1], order=1) - Ye[0])
    assert ok.sum() > 400 and err[ok].max() < 2e-4, err[ok].max()


def test_a_colour_scene_is_the_grey_scene_in_the_papers_and_the_desks_colours():
    """Condition(colour=True): BGR whose luminance is the grey scene's; cream paper bluer-poorer than the white desk,
    the mat green; the grey draws of the same seed are unchanged by the option."""
    import cv2

    c = SC.NOMINAL.replace(width_px=480, height_px=360, px_per_mm=2.5, tint="cream", background="white", noise=0.0,
                           text="braille check")
    grey = SC.render_condition(c, seed=4)
    col = SC.render_condition(c.replace(colour=True), seed=4)
    assert col.image.shape == grey.image.shape + (3,)
    assert np.abs(cv2.cvtColor(col.image, cv2.COLOR_BGR2GRAY).astype(int) - grey.image).mean() < 1.0
    b, g, r = (col.image[..., i].astype(float) for i in range(3))
    paper, desk = col.paper_mask, ~col.paper_mask
    assert np.median(b[paper] / g[paper]) < 0.9 and abs(np.median(b[desk] / g[desk]) - 1) < 0.02
    mat = SC.render_condition(c.replace(colour=True, background="mat", tint="white"), seed=4).image
    assert np.median(mat[..., 1][~col.paper_mask]) > 1.5 * np.median(mat[..., 2][~col.paper_mask])
    with pytest.raises(BrailleCheckError, match="unknown background"):
        SC.render_condition(c.replace(background="marble"), seed=4)

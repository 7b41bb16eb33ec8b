"""A curled sheet's surface fitted as a cylinder and the dots measured along it (#15, braillecheck.lattice.curl).

The geometry tests take the dots' true image positions (the capture matrix's exact camera and
cylinder, no rendering) back onto the calibrated plane, as a perfect detector would see them."""

import numpy as np
import pandas as pd
import pytest

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.lattice import curl as CU


def _seen(cond_name: str, rng_seed: int = 1, defects=(), drift_per_cell_mm: float = 0.0):
    """The true dots of a condition, their plane points as the calibrated camera sees them, and the
    camera's centre. `drift_per_cell_mm` grows the cell pitch along every line (a real pitch error)."""
    cond = SC.condition_by_name(cond_name).replace(defects=tuple(defects))
    rng = np.random.default_rng(rng_seed)
    dots, _ = SC.sheet_truth_dots(cond, rng)
    t = pd.DataFrame(dots)
    t = t[t["side"] == "recto"].reset_index(drop=True)
    if drift_per_cell_mm:
        t["x_mm"] = t["x_mm"] + drift_per_cell_mm * t["cell"] * (t["cell"] - 1) / 2
    W, H = cond.width_px, cond.height_px
    cam = S.SynthCamera("t", W, H, cond.f_rel * W, cond.f_rel * W, W / 2, H / 2, (cond.k1, 0, 0, 0, 0), 0.0)
    rvec, tvec = SC._pose(cond, cam, SC.scale_for(cond), (cam.cx, cam.cy))
    xy = t[["x_mm", "y_mm"]].to_numpy()
    geo = SC._Geometry(cond, (xy.min(0) + xy.max(0)) / 2, rvec, tvec)
    px = geo.project_sheet(cam, xy)
    from braillecheck.camera import CameraModel

    model = CameraModel(W, H, cam.K, cam.D, np.asarray(rvec, float), np.asarray(tvec, float))
    plane = model.pixel_to_plane(px)
    # the true scale of paper lengths on the plane at each dot (mean of the principal scales)
    h = 0.05
    jx = (model.pixel_to_plane(geo.project_sheet(cam, xy + [h, 0])) - plane) / h
    jy = (model.pixel_to_plane(geo.project_sheet(cam, xy + [0, h])) - plane) / h
    sv = np.linalg.svd(np.stack([jx, jy], -1), compute_uv=False)
    t["plane_scale"] = sv.mean(1)
    return t, plane, CU.camera_centre_mm(model)


def _rigid_rms(a, b):
    return float(np.sqrt(np.mean(np.sum(SC._fit(a, b, similarity=False) ** 2, axis=1))))


@pytest.mark.parametrize("name,radius", [("curl_150", 150.0), ("curl_300", 300.0)])
def test_a_curled_sheet_is_unrolled_onto_its_true_positions(name, radius):
    t, plane, centre = _seen(name)
    truth = t[["x_mm", "y_mm"]].to_numpy()
    cf = CU.fit_curl(plane, t["line"], t["cell"], t["dot"], centre)
    assert cf.found and abs(cf.radius_mm - radius) < 0.01 * radius, cf.as_dict()
    assert _rigid_rms(plane, truth) > 0.5  # on the plane: far off
    assert _rigid_rms(cf.unroll(plane), truth) < 0.002
    # the paper's lengths as they read on the plane (longer where it rises towards the camera,
    # shorter across its slope): what the diameters are divided by
    scale = cf.surface_scale(plane)
    assert np.ptp(t["plane_scale"]) > 0.03 and np.abs(scale - t["plane_scale"]).max() < 0.002


def test_defects_on_a_curled_sheet_stay_where_they_are():
    """A displaced dot (0.35 mm) and a shifted line (0.5 mm) are not bent away by the fitted
    surface: the unrolled dots are where the (defective) truth has them, to 0.01 mm, so the defects
    remain deviations of that size."""
    t, plane, centre = _seen("curl_150", defects=("displaced_dot", "shifted_line"))
    cf = CU.fit_curl(plane, t["line"], t["cell"], t["dot"], centre)
    assert cf.found and abs(cf.radius_mm - 150) < 2
    truth = t[["x_mm", "y_mm"]].to_numpy()
    err = np.hypot(*SC._fit(cf.unroll(plane), truth, similarity=False).T)
    defect = ((t["line"] == 2) | ((t["line"] == 1) & (t["cell"] == 4) & (t["dot"] == 1))).to_numpy()
    assert defect.sum() > 20 and err[defect].max() < 0.01 and np.sqrt(np.mean(err ** 2)) < 0.003


def test_a_pitch_drift_on_a_flat_sheet_is_not_taken_for_a_curl():
    """A cell pitch growing by 0.01 mm per cell (6.0 -> 6.2 mm over the line) bends the lattice along
    the lines, as a curl does; but a cylinder's effect is not linear in the pitch, so none is fitted
    and the drift stays in the measured positions."""
    t, plane, centre = _seen("nominal", drift_per_cell_mm=0.01)
    truth = t[["x_mm", "y_mm"]].to_numpy()
    cf = CU.fit_curl(plane, t["line"], t["cell"], t["dot"], centre)
    assert not cf.found, cf.as_dict()
    assert np.allclose(cf.unroll(plane), plane)
    assert _rigid_rms(plane, truth) < 0.002
    t0, plane0, _ = _seen("nominal")
    assert not CU.fit_curl(plane0, t0["line"], t0["cell"], t0["dot"], centre).found


def test_a_curled_photo_is_measured_along_the_paper_and_says_so():
    """curl_150 at a smaller frame: the curl is found and named (radius, on stderr's warnings and in
    summary.json), positions are within 0.02 mm of the truth and no pitch is a violation (flat-plane
    measurement: rms about 1 mm and hundreds of violations)."""
    cond = SC.condition_by_name("curl_150").replace(width_px=1200, height_px=900)
    scene = SC.render_condition(cond, seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    surf = res.summary["surface"]["recto"]
    assert surf["found"] and 140 < surf["radius_mm"] < 160, surf
    assert any("curled" in w and "radius" in w for w in res.summary["warnings"]), res.summary["warnings"]
    ev = SC.evaluate(scene, res)
    assert ev["recall"] > 0.99 and float(np.sqrt(np.mean(np.square(ev["resid"])))) < 0.02
    kinds = set(res.violations["kind"])
    assert not kinds & {"dot_horizontal", "dot_vertical", "cell", "line", "position"}, res.violations


def _diameter_errors(scene, res):
    t = pd.DataFrame(scene.truth["dots"])
    t = t[t["side"] == "recto"]
    d = res.dots[res.dots["line"] >= 0]
    m = SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                  0.6 * t["scale_px_per_mm"].to_numpy())
    i, j = np.array(m).T
    return d["diameter_mm"].to_numpy()[i] - t["diameter_mm"].to_numpy()[j]


@pytest.fixture(scope="module")
def defocus_101():
    """The matrix's defocus condition (a 0.2 mm disc, at its own 9 px/mm: edge widths in mm depend on it), seed
    101: one render for the three tests that inspect it (each its own way: as it is, with a deconvolution that
    reads the dots larger, without a PSF). render_condition is deterministic (test_scenes), so the same pixels
    as the three renders they made before; each test inspects a copy of the image."""
    return SC.render_condition(SC.condition_by_name("defocus"), seed=101)


def _copy(scene):
    import copy
    import dataclasses

    return dataclasses.replace(scene, image=scene.image.copy(), truth=copy.deepcopy(scene.truth))


@pytest.mark.slow
def test_blur_is_measured_and_its_bias_taken_off_without_overcorrecting(defocus_101):
    """Defocus (a 0.2 mm disc): the blur's bias is measured on the sheet and taken off; the
    diameters read within 0.02 mm of the truth (median; before session 16 +0.04) and none is a
    violation. A 0.3 mm disc is too much blur for a 0.1 mm tolerance: said so, naming the focus."""
    cond = SC.condition_by_name("defocus")  # at its own scale (9 px/mm): edge widths in mm depend on it
    scene = _copy(defocus_101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    blur = res.summary["detection"]["blur"]
    err = np.median(_diameter_errors(scene, res))
    assert blur["diameter_correction_mm"] < -0.005 and not blur["too_blurred"], blur
    assert "psf" in blur and "psf_rejected" not in blur, blur  # the PSF measured on the camera view's dots
    assert abs(err) < 0.02, err
    assert not (res.violations["kind"] == "dot_diameter").any()
    scene = SC.render_condition(cond.replace(defocus_mm=0.3), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    assert res.summary["detection"]["blur"]["too_blurred"]
    assert any("blurred" in w and "focus" in w for w in res.summary["detection"]["warnings"])


def test_the_blur_warning_reads_the_pits_where_only_pits_were_measured_and_advises_a_scan():
    """--side verso measures the pits' blur only (under blur["pits"]): that is what is judged; a scan
    (--dpi) is advised to be scanned again, a photo to be focused."""
    from braillecheck.dots.base_circle import blur_warning

    pits = {"edge_width_mm": 0.22, "widest_edge_mm": 0.23, "blur_sigma_mm": 0.16, "diameter_correction_mm": -0.02,
            "too_blurred": True}
    assert "focus" in blur_warning({"pits": pits})
    assert "300 dpi" in blur_warning({"pits": pits}, scanner=True)
    assert "focus" not in blur_warning({"pits": pits}, scanner=True)
    # a scale given in px/mm is a scan's or an uncalibrated photo's: both told (review 19: a photo told to scan)
    both = blur_warning({"pits": pits}, scanner=True, photo_too=True)
    assert "300 dpi" in both and "for a photo, focus on the sheet" in both
    assert blur_warning({"pits": dict(pits, too_blurred=False)}) is None
    sharp = dict(pits, too_blurred=False)
    assert blur_warning(dict(sharp, pits=pits)) is None  # both kinds measured: the bumps' blur is judged
    # a correction of nothing (heavy blur: the radii no longer grow with the probe) is said as such, not "-0.000 mm"
    said = blur_warning(dict(pits, diameter_correction_mm=-0.0001))
    assert "-0.000" not in said and "nothing was taken off" in said
    assert "(-0.020 mm)" in blur_warning({"pits": pits})



def test_a_curled_sheet_under_a_low_light_has_one_detection_per_dot():
    """Under a 17 deg light on a sheet curled away from it (300 mm), each bump's long shadow ends in a
    second, weaker detection 1.1 mm from the dot, farther than half the smallest pitch (before: 30 such
    detections, 4 dots lost to them, the lattice's waves taking the far ends for sites). Two detections
    of one side closer than a dot's diameter overlap on paper: one dot. Every dot is read, once."""
    cond = SC.Condition(name="low_light_curl", width_px=1200, height_px=900, curl_radius_mm=300.0,
                        light_elevation_deg=16.8, light_azimuth_deg=134.2)
    scene = SC.render_condition(cond, seed=1)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0, ev
    assert ev["stray"] == 0, ev["stray"]
    assert float(np.sqrt(np.mean(np.square(ev["resid"])))) < 0.015


def test_the_psf_model_is_a_camera_views_and_no_wider_than_the_edges():
    """A scan keeps the Gaussian probe (its blur is the scanner's own; on DSBI's real scans the PSF fitted on the
    dots took their shading for a 0.3 mm sigma and a 0.9 mm streak and read the diameters 0.09 mm small), and a
    PSF's step response is as wide as its parts make it (the gate that refuses a PSF wider than the edges)."""
    from braillecheck.dots import base_circle as bc

    g = bc.psf_step_width_px(dict(sigma_px=2.0, defocus_px=0.0, motion_px=0.0, motion_rad=0.0))
    assert abs(g - 1.349 * 2.0) < 0.05, g  # a Gaussian's 75-25 % width
    streak = bc.psf_step_width_px(dict(sigma_px=0.3, defocus_px=0.0, motion_px=12.0, motion_rad=0.0))
    assert 3.0 < streak < 6.0, streak  # a 12 px streak: half of it on the directions' median, less at right angles
    cond = SC.condition_by_name("defocus")
    scene = SC.render_condition(cond, seed=102)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    assert "psf" in res.summary["detection"]["blur"]
    px_per_mm = scene.truth["px_per_mm"]
    from braillecheck.pipeline import Inspector

    scan = Inspector(px_per_mm=px_per_mm).inspect(scene.image, name="sheet")  # the same pixels as a scan's
    blur = scan.summary["detection"]["blur"]
    assert "psf" not in blur and "psf_rejected" not in blur and "diameter_correction_mm" in blur, blur


def test_a_deconvolution_that_reads_the_dots_larger_is_not_taken(monkeypatch, defocus_101):
    """Blur only moves a dot's steepest descent outwards: where the circles on the deconvolved image read larger
    than on the image (ringing on a sharp view: a held-out random capture read its diameters 0.17 mm larger and
    reported a false violation), the Gaussian probe's correction is taken instead, never a growth."""
    import cv2

    from braillecheck.dots import base_circle as bc

    monkeypatch.setattr(bc, "wiener_deconvolve", lambda box, kernel: cv2.GaussianBlur(box, (0, 0), 2.0))
    scene = _copy(defocus_101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    blur = res.summary["detection"]["blur"]
    assert "psf_rejected" in blur and "psf" not in blur, blur
    assert blur["diameter_correction_mm"] <= 0, blur
    assert not (res.violations["kind"] == "dot_diameter").any()


def test_a_true_streak_is_taken_at_a_fine_scale_and_without_a_psf_the_probe_corrects(defocus_101):
    """A 0.5 mm motion streak at 16.5 px/mm (a 12 MP view's rectified scale): the PSF's step response was judged
    against the edges' median width, which narrows in mm as the resolution grows, and the true streak was
    refused there (review 17: +0.139 mm left on the diameters, 37 % within U); judged against the edges' widest
    direction it is taken: within 0.03 mm. And where no PSF can be fitted at all the Gaussian probe's
    correction is taken, and said, not nothing (review 17: a correction of 0, no note)."""
    from braillecheck.dots import base_circle as bc

    scene = SC.render_condition(SC.NOMINAL.replace(name="motion fine", motion_mm=0.5, px_per_mm=16.5), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    blur = res.summary["detection"]["blur"]
    err = float(np.median(_diameter_errors(scene, res)))
    assert "psf" in blur and abs(blur["psf"]["motion_mm"] - 0.5) < 0.1, blur
    assert abs(err) < 0.03, err
    scene = _copy(defocus_101)  # a 0.2 mm disc, 9 px/mm
    orig = bc.fit_psf
    try:
        bc.fit_psf = lambda *a, **k: None
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    finally:
        bc.fit_psf = orig
    blur = res.summary["detection"]["blur"]
    assert "psf" not in blur and "no PSF could be fitted" in blur["psf_rejected"]["why"], blur
    assert blur["diameter_correction_mm"] < -0.01, blur  # the probe's (0.0 before)


def test_the_centres_blend_and_lean_measured_again_on_the_unrolled_paper_place_the_dots_better(monkeypatch):
    """A curled sheet (the matrix's curl_150): on the flat plane the curl's distortion is in every dot's lattice
    residual and hides the centres' blend and lean; measured again on the unrolled paper they take the positions'
    rms from 0.0086 to 0.0074 mm (seed 101; curl_300 0.0073 -> 0.0060 on 101, 102: a `/tmp` A/B, session 17)."""
    from braillecheck.pipeline import Inspector

    scene = SC.render_condition(SC.condition_by_name("curl_150"), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    assert "recto" in res.summary["detection"]["centre_on_surface"], res.summary["detection"].keys()
    monkeypatch.setattr(Inspector, "_lean_on_surface", staticmethod(lambda *a, **k: None))
    flat = SC.inspector_for(scene).inspect(scene.image, name="sheet")

    def rms(r):
        return float(np.sqrt(np.mean(np.square(SC.evaluate(scene, r)["resid"]))))

    assert rms(res) < rms(flat) - 0.0005, (rms(res), rms(flat))


@pytest.mark.parametrize("light", [(1.0, 0.0), (0.0, 1.0)])
def test_the_centres_lean_with_the_magnification_is_fitted_not_taken_for_height(light):
    """Detected on the flat plane's image, a dot on the raised paper is seen magnified and its centre
    leans along the light with it (capture_random's curled sheets: 0.3-0.6 mm per unit of
    magnification, the radius fitted 1 % short). The same lean put on the true plane points (0.5 mm
    per unit, along and across the curl's axis) is fitted as its own term when the light's direction
    is given: the radius within 0.3 %, the lean within 10 %, the dots unrolled to their true positions;
    without the light the same points give a radius well off."""
    t, plane, centre = _seen("curl_300")
    truth = t[["x_mm", "y_mm"]].to_numpy()
    lu = np.asarray(light, float)
    leaned = plane + 0.5 * (t["plane_scale"].to_numpy() - 1)[:, None] * lu
    plain = CU.fit_curl(leaned, t["line"], t["cell"], t["dot"], centre)
    cf = CU.fit_curl(leaned, t["line"], t["cell"], t["dot"], centre, light_unit=lu)
    assert cf.found and abs(cf.radius_mm - 300) < 0.003 * 300 and abs(cf.lean_mm - 0.5) < 0.05, cf.as_dict()
    assert abs(plain.radius_mm - 300) > 3 * abs(cf.radius_mm - 300), (plain.radius_mm, cf.radius_mm)
    assert _rigid_rms(cf.unroll(leaned), truth) < 0.002 < _rigid_rms(plain.unroll(leaned), truth)
    # a pitch drift along the lines on the curled sheet (0.0005 mm per cell, 6.000 -> 6.015 mm) has the lean's
    # shape when the light is across the axis too: 95 % of it stays in the unrolled positions (without the lean
    # term 93 %: the cylinder's own terms take a little of a drift as well)
    td, pd_, _ = _seen("curl_300", drift_per_cell_mm=0.0005)
    cd = CU.fit_curl(pd_, td["line"], td["cell"], td["dot"], centre, light_unit=lu)
    drifted = td[["x_mm", "y_mm"]].to_numpy()
    assert cd.found and abs(cd.radius_mm - 300) < 0.005 * 300, cd.as_dict()
    assert _rigid_rms(cd.unroll(pd_), truth) > 0.9 * _rigid_rms(drifted, truth) > 0.02


def test_a_flat_sheet_skips_the_surface_search_and_a_curled_one_does_not(monkeypatch):
    """The surface is searched (18 starts, least squares) only where a smooth field takes SMOOTH_SHARE off the flat
    lattice's residual (session 20, #17): on the flat nominal sheet (and one with a drifting pitch, which the field
    takes but no cylinder explains) no least squares runs and the sag is not measured; the curled sheets are
    searched and found as before."""
    calls = []
    real = CU.least_squares

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(CU, "least_squares", counted)
    for drift in (0.0, 0.01):
        t, plane, centre = _seen("nominal", drift_per_cell_mm=drift)
        cf = CU.fit_curl(plane, t["line"], t["cell"], t["dot"], centre)
        assert not cf.found
        if drift == 0.0:  # the field takes nothing off the dots' noise: no search
            assert not calls and not cf.fitted and cf.as_dict()["sag_mm"] is None and cf.warning is None, cf.as_dict()
        else:  # the drift is smooth: searched, and no cylinder taken for it
            assert calls and cf.fitted
    for name, radius in (("curl_150", 150.0), ("curl_300", 300.0)):
        calls.clear()
        t, plane, centre = _seen(name)
        cf = CU.fit_curl(plane, t["line"], t["cell"], t["dot"], centre)
        assert calls and cf.fitted and cf.found and abs(cf.radius_mm - radius) < 0.01 * radius, cf.as_dict()

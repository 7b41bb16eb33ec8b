"""Inspection accuracy against synthetic truth (both cameras, embossed and ink), defects, scanner mode."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import rigid_fit, truth_frame
from scipy.spatial import cKDTree

from braillecheck import synth as S
from braillecheck.dots import DotOptions
from braillecheck.errors import BrailleCheckError, InspectionFailed
from braillecheck.measure import measure
from braillecheck.pipeline import Inspector, inspect_sheet, user_warnings
from braillecheck.scenes import defect_violations


def _match(res, sheet):
    t = truth_frame(sheet)
    det = res.dots[["x_px", "y_px"]].to_numpy()
    tp = t[["x_px", "y_px"]].to_numpy()
    d, i = cKDTree(det).query(tp)
    ok = d < 0.6 * 10  # 0.6 mm at ~10 px/mm
    return t, det, i, ok


def test_the_joint_fit_takes_the_dots_not_the_noise(inspected):
    # candidates are maxima of the dots' lobes, the paper's texture and the sensor's noise (the
    # wide camera's clean sheet: about 7 per dot); only the significant ones enter the template
    # fit, whose cost then follows the dots (the wide camera: about 3 per dot)
    root, truth, results = inspected
    d = results["clean"].summary["detection"]
    n_dots = len(truth_frame(next(s for s in truth["sheets"] if s["name"] == "clean")))
    assert d["candidates_fitted"] <= min(d["candidates"] + d["candidates_from_residual"], 4 * n_dots)


@pytest.mark.parametrize("name", ["clean", "ink"])
def test_detection_recall_precision_and_position_accuracy(inspected, name):
    root, truth, results = inspected
    sheet = next(s for s in truth["sheets"] if s["name"] == name)
    res = results[name]
    t, det, i, ok = _match(res, sheet)
    recall = ok.mean()
    precision = len(set(i[ok])) / len(det)
    assert recall >= 0.995 and precision >= 0.995, (recall, precision)
    m = res.dots.iloc[i[ok]]
    resid, scale = rigid_fit(m[["x_mm", "y_mm"]].to_numpy(), t.loc[ok, ["x_mm", "y_mm"]].to_numpy())
    rms = np.sqrt(np.mean(np.sum(resid**2, 1)))
    derr0 = m["diameter_mm"].to_numpy() - t.loc[ok, "diameter_mm"].to_numpy()
    print(f"\nPOSITION {name} rms {rms:.4f} mm, scale {scale - 1:+.2e}, "
          f"diameter bias {np.nanmean(derr0):+.4f} sd {np.nanstd(derr0):.4f}")
    assert rms <= 0.015, rms
    assert abs(scale - 1) < 3e-4, scale
    # labels agree with the truth (same line, cell and dot number)
    assert (m["line"].to_numpy() == t.loc[ok, "line"].to_numpy()).all()
    assert (m["cell"].to_numpy() == t.loc[ok, "cell"].to_numpy()).all()
    assert (m["dot"].to_numpy() == t.loc[ok, "dot"].to_numpy()).all()
    # diameters within 0.1 mm, their median within 0.025 mm (session 17: the PSF model fitted to ink dots' plain
    # step edges read them 0.031-0.036 mm small; ink keeps the Gaussian probe, -0.015)
    derr = m["diameter_mm"].to_numpy() - t.loc[ok, "diameter_mm"].to_numpy()
    assert np.abs(derr).max() < 0.1, np.abs(derr).max()
    assert abs(np.nanmedian(derr)) < 0.025, np.nanmedian(derr)
    if name == "ink":
        assert "psf" not in res.summary["detection"]["blur"], res.summary["detection"]["blur"]


@pytest.mark.parametrize("name", ["clean", "ink"])
def test_pitches_match_truth(inspected, name):
    root, truth, results = inspected
    sheet = next(s for s in truth["sheets"] if s["name"] == name)
    res = results[name]
    t = truth_frame(sheet).rename(columns={"x_mm": "plane_x_mm_", "y_mm": "plane_y_mm_"})
    t = t.assign(dot_id=np.arange(len(t)), plane_x_mm=t["plane_x_mm_"], plane_y_mm=t["plane_y_mm_"], deviation_mm=0.0)
    true_m = measure(t)
    got = res.measurements
    keys = ["kind", "line", "cell", "dot_a", "dot_b"]
    pitch = ["dot_horizontal", "dot_vertical", "cell", "line"]
    j = got[got.kind.isin(pitch)].merge(true_m[true_m.kind.isin(pitch)], on=keys, suffixes=("", "_true"))
    assert len(j) > 500
    assert len(j) == (true_m.kind.isin(pitch)).sum()
    err = np.abs(j["value_mm"] - j["value_mm_true"])
    assert np.percentile(err, 95) <= 0.02, np.percentile(err, 95)


@pytest.mark.parametrize("name", ["clean", "ink"])
def test_clean_sheet_has_no_violations(inspected, name):
    root, truth, results = inspected
    res = results[name]
    assert res.passed, res.violations.head()
    assert res.summary["counts"]["lines"] == 7


def test_every_injected_defect_is_found_where_it_was_put(inspected):
    root, truth, results = inspected
    sheet = next(s for s in truth["sheets"] if s["name"] == "defects")
    v = results["defects"].violations
    assert not results["defects"].passed
    for d in sheet["defects"]:
        hit = defect_violations(v, d)
        assert len(hit) >= 1, (d, v[v["kind"] == d["violation_kind"]].head())
    # violations appear only where a defect was injected
    near = np.zeros(len(v), bool)
    for d in sheet["defects"]:
        near |= (v["line"] - d["line"]).abs().le(1) if d["kind"] == "shifted_line" else (v["line"] == d["line"]) & (
            (v["cell"] - d.get("cell", 0)).abs().le(1) if d["kind"] != "shifted_cells" else v["cell"] >= d["cell"] - 1)
    assert near.all(), v[~near]


def test_scanner_mode_measures_a_flat_scan(tmp_path):
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=-0.8)
    t = S.render_scanner_sheet(tmp_path, "scan", spec, dpi=254, seed=3)
    res = inspect_sheet(tmp_path / t["file"], dpi=254)
    truth = pd.DataFrame(t["dots"])
    d, i = cKDTree(res.dots[["x_px", "y_px"]].to_numpy()).query(truth[["x_px", "y_px"]].to_numpy())
    assert (d < 3).mean() >= 0.995
    resid, scale = rigid_fit(res.dots[["x_mm", "y_mm"]].to_numpy()[i], truth[["x_mm", "y_mm"]].to_numpy())
    assert np.sqrt(np.mean(np.sum(resid**2, 1))) < 0.015
    assert abs(scale - 1) < 3e-4
    assert res.passed
    assert res.summary["flat_scan_check"]["flat"] is True  # no warning of a photo's changing scale on a scan


def test_a_camera_photo_given_dpi_is_said_not_flat(tmp_path):
    # session 22: a camera's photo (the sample sheet: the bench camera, the sheet tilted 4 and 3 deg) given --dpi was
    # read as a flat scan unsaid; its cell pitch changes 4.7 % from one side of the sheet to the other
    sample = Path(__file__).parents[1] / "sample_data" / "sheet-clean.jpg"
    res = inspect_sheet(sample, dpi=252)
    flat = res.summary["flat_scan_check"]
    assert flat["flat"] is False and "x" in flat["changes"], flat
    said = [w for w in res.summary["warnings"] if w.startswith("not a flat scan?")]
    assert len(said) == 1 and "perspective" in said[0] and "dpi=252" in said[0] and "calibration=" in said[0]


@pytest.fixture(scope="module")
def shallow_interpoint(tmp_path_factory):
    # interpoint pits a quarter as deep as the bumps, each 1.8 mm from a bump: beside the bump's
    # shadow a pit is no maximum of its own, and only the pass over the fit's residual finds it
    tmp = tmp_path_factory.mktemp("interpoint")
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, back_text=S.DEFAULT_TEXT, back_height_mm=0.12, rotation_deg=0.6)
    t = S.render_scanner_sheet(tmp, "ip", spec, dpi=200, seed=5)
    return tmp / t["file"], pd.DataFrame(t["dots"])


@pytest.fixture(scope="module")
def shallow_inspected(shallow_interpoint):
    """The shallow interpoint sheet inspected once per side (recto, verso, both), the light given: pits
    this shallow are wider than the bumps, and would fool the automatic light sign
    (dots.light.bump_sign_from_templates). The tests of this sheet share these inspections."""
    path, _ = shallow_interpoint
    return {side: inspect_sheet(path, dpi=200, side=side, dot_options=DotOptions(light="top"))
            for side in ("recto", "verso", "both")}


@pytest.mark.parametrize("side", ["recto", "verso"])
def test_shallow_pits_beside_bumps_are_found_on_their_side(shallow_interpoint, shallow_inspected, side):
    path, truth = shallow_interpoint
    res = shallow_inspected[side]
    tr = truth.loc[truth.side == side, ["x_px", "y_px"]].to_numpy()
    other = truth.loc[truth.side != side, ["x_px", "y_px"]].to_numpy()
    det = res.dots[["x_px", "y_px"]].to_numpy()
    tol_px = 0.6 * 200 / 25.4
    d_truth, _ = cKDTree(det).query(tr)
    d_det, _ = cKDTree(tr).query(det)
    d_other, _ = cKDTree(other).query(det)
    assert (d_truth < tol_px).mean() >= 0.99  # recall
    assert (d_det < tol_px).mean() >= 0.99  # precision
    assert (d_other < tol_px).sum() == 0  # no dot of the other side reported as this side's
    rms_mm = np.sqrt(np.mean(d_truth[d_truth < tol_px] ** 2)) / (200 / 25.4)
    assert rms_mm < 0.05


@pytest.mark.parametrize("light", ["top", "left"])
def test_interpoint_sheet_with_the_light_found_automatically(tmp_path, light):
    # as many pits as bumps: the sign comes from the templates' widths (dots.light.bump_sign_from_templates)
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, back_text=S.DEFAULT_TEXT, light=light, rotation_deg=0.8)
    t = S.render_scanner_sheet(tmp_path, "ip", spec, dpi=200, seed=4)
    truth = pd.DataFrame(t["dots"])
    res = inspect_sheet(tmp_path / t["file"], dpi=200, side="both")
    assert "wider template" in res.summary["detection"]["light"]
    lx, ly = res.summary["detection"]["light_vector"]
    expect = {"top": (0, -1), "left": (-1, 0)}[light]
    assert lx * expect[0] + ly * expect[1] > 0.98
    # normally exposed (the paper at 0.82 of white): no dot is clipped, nothing said of over-exposure (the
    # other side's neighbouring highlights passed for near-white paper: 39-40 of 724 dots, session 11)
    assert res.summary["detection"]["clipped"]["clipped_dots"] == 0, res.summary["detection"]["clipped"]
    assert not [w for w in user_warnings(res.summary) if w.startswith("over-exposed")]
    tol_px = 0.6 * 200 / 25.4
    for side in ("recto", "verso"):
        tr = truth.loc[truth.side == side, ["x_px", "y_px"]].to_numpy()
        det = res.dots.loc[res.dots.side == side, ["x_px", "y_px"]].to_numpy()
        assert (cKDTree(det).query(tr)[0] < tol_px).mean() >= 0.99, side
        assert (cKDTree(tr).query(det)[0] < tol_px).mean() >= 0.99, side


def test_named_light_gives_the_sign_and_the_axis_is_measured(tmp_path):
    # the sheet lies turned by 6 deg on the scanner, and its light with it: "top" is 6 deg off
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=6.0)
    t = S.render_scanner_sheet(tmp_path, "turned", spec, dpi=200, seed=2)
    res = inspect_sheet(tmp_path / t["file"], dpi=200, dot_options=DotOptions(light="top"))
    lx, ly = res.summary["detection"]["light_vector"]
    assert abs(np.degrees(np.arctan2(ly, lx)) - (-90 + 6.0)) < 1.0, res.summary["detection"]["light"]
    # an angle is taken as given
    res = inspect_sheet(tmp_path / t["file"], dpi=200, dot_options=DotOptions(light="-90"))
    assert np.allclose(res.summary["detection"]["light_vector"], [0, -1], atol=1e-9)


def test_blank_sheet_is_a_failing_inspection_not_a_crash(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "blank.png"), np.full((400, 600), 200, np.uint8))
    with pytest.raises(InspectionFailed, match="no .*dots"):
        inspect_sheet(tmp_path / "blank.png", dpi=200)


def test_too_few_dots(tmp_path):
    spec = S.SheetSpec(pages_text="A\n")
    t = S.render_scanner_sheet(tmp_path, "a", spec, dpi=200, seed=1)
    with pytest.raises(InspectionFailed, match="too few"):
        inspect_sheet(tmp_path / t["file"], dpi=200)


def test_unknown_standard_and_bad_profile(tmp_path):
    with pytest.raises(BrailleCheckError, match="unknown standard"):
        Inspector(dpi=200, standard="braille-2099")
    p = tmp_path / "p.yaml"
    p.write_text("dot_pitch_mm: {nominal: 2.5, min: 2.6, max: 2.4}\n")
    with pytest.raises(BrailleCheckError, match="missing required key|greater than max"):
        Inspector(dpi=200, standard=str(p))
    p.write_text("dot_pitch_mm: [oops\n")
    with pytest.raises(BrailleCheckError, match="not valid YAML"):
        Inspector(dpi=200, standard=str(p))


def test_calibration_without_plane_needs_dpi(tmp_path):
    from test_calibration import OPENCV_SAMPLE

    p = tmp_path / "c.yml"
    p.write_text(OPENCV_SAMPLE)
    with pytest.raises(BrailleCheckError, match="no inspection plane"):
        Inspector(calibration=p)


def test_image_of_another_size_is_refused(calibrated, tmp_path):
    import cv2

    root, truth, result = calibrated
    cv2.imwrite(str(tmp_path / "small.png"), np.full((301, 401), 200, np.uint8))
    with pytest.raises(BrailleCheckError, match="calibration"):
        Inspector(calibration=root / "camera.yaml").inspect(tmp_path / "small.png")


def test_the_calibrations_reference_view_inspected_by_mistake_is_refused(calibrated):
    """The reference view (the board lying where the sheets go) given to inspect: refused by name (a new user:
    29 "dots" on the board's corners, line shifts of 0.6-1.2 mm, FAIL blaming the printer)."""
    from braillecheck.errors import InspectionFailed

    root, truth, result = calibrated
    with pytest.raises(InspectionFailed, match=r"a view of the calibration's checkerboard \(\d+x\d+ inner corners"):
        Inspector(calibration=root / "camera.yaml").inspect(root / "reference.png")


def test_side_both_on_a_one_sided_sheet_measures_the_side_there_is(tmp_path):
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=0.5)
    t = S.render_scanner_sheet(tmp_path, "one", spec, dpi=200, seed=6)
    res = inspect_sheet(tmp_path / t["file"], dpi=200, side="both", dot_options=DotOptions(light="top"))
    assert set(res.summary["lattice"]) == {"recto"}
    assert any(n.startswith("no verso braille") for n in res.summary["notes"]), res.summary["notes"]
    recto = res.dots[res.dots.side == "recto"]
    assert (recto.line >= 0).mean() > 0.99 and len(recto) >= 0.99 * len(t["dots"])
    assert (res.dots.loc[res.dots.side == "verso", "line"] == -1).all()
    assert res.passed


def test_one_side_is_measured_as_with_both(shallow_inspected):
    # only the inspected side's dots are refined at full resolution; the sides do not interact
    both = shallow_inspected["both"].dots
    # (a clean interpoint sheet: no pit hidden in a bump's shadow is warned of, review 24)
    assert not [w for w in shallow_inspected["both"].summary["warnings"] if "may be hidden where a recto bump" in w]
    for side in ("recto", "verso"):
        one = shallow_inspected[side].dots
        mine = both[both.side == side].drop(columns=["side", "dot_id"]).reset_index(drop=True)
        pd.testing.assert_frame_equal(one.drop(columns=["dot_id"]).reset_index(drop=True), mine)

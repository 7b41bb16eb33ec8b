"""Measurement uncertainty: the calibration's covariance, its propagation, the stated
interval's coverage against synthetic truth, and the ok / uncertain / violation status."""

import numpy as np
import pandas as pd
import pytest
from conftest import truth_frame
from scipy.spatial import cKDTree

from braillecheck.check import decide
from braillecheck.uncertainty import (
    K_COVERAGE,
    calibration_std_mm,
    intrinsics_covariance,
    plane_covariance,
    sample_cameras,
)


def test_intrinsics_covariance_matches_opencv(calibrated):
    root, truth, result = calibrated
    meta = result.camera.meta
    mine = np.sqrt(np.diag(meta["intrinsics_covariance"]))
    opencv = np.asarray(meta["std_deviations_intrinsics"]).ravel()[:mine.size]
    assert np.allclose(mine, opencv, rtol=1e-3), (mine, opencv)
    C = meta["parameter_covariance"]
    assert C.shape == (15, 15) and np.all(np.linalg.eigvalsh((C + C.T) / 2) > -1e-12)


def test_calibration_part_matches_repeated_calibrations(scene):
    """Noise on every corner (views and reference), calibrated 40 times: the spread of a long
    distance mapped onto the plane agrees with what the covariance of one calibration says."""
    import cv2

    from braillecheck.camera import CameraModel

    root, truth = scene
    b = truth["board"]
    obj = np.zeros((b["cols"] * b["rows"], 3))
    obj[:, :2] = np.mgrid[0:b["cols"], 0:b["rows"]].T.reshape(-1, 2) * b["square_mm"]
    views = [np.array(v["corners_px"]) for v in truth["views"]]
    ref = np.array(truth["reference"]["corners_px"])
    size = (truth["camera"]["image_width"], truth["camera"]["image_height"])
    dots = truth_frame(truth["sheets"][0])
    far = dots.iloc[[dots["x_px"].idxmin(), dots["x_px"].idxmax()]]  # two dots ~130 mm apart
    px = far[["x_px", "y_px"]].to_numpy()
    rng = np.random.default_rng(7)
    sigma_px = 0.1
    lengths, predicted = [], None
    for _ in range(40):
        noisy = [v + rng.normal(0, sigma_px, v.shape) for v in views]
        rn = ref + rng.normal(0, sigma_px, ref.shape)
        rms, K, D, rv, tv = cv2.calibrateCamera([obj.astype(np.float32)] * len(noisy),
                                                [v.astype(np.float32).reshape(-1, 1, 2) for v in noisy],
                                                size, None, None)
        D = D.ravel()
        ok, prv, ptv = cv2.solvePnP(obj, rn, K, D, flags=cv2.SOLVEPNP_IPPE)
        prv, ptv = cv2.solvePnPRefineLM(obj, rn, K, D, prv, ptv)
        cam = CameraModel(size[0], size[1], K, D, prv.ravel(), ptv.ravel())
        lengths.append(float(np.linalg.norm(np.subtract(*cam.pixel_to_plane(px)))))
        if predicted is None:
            Ci, _ = intrinsics_covariance(obj, noisy, K, D, rv, tv)
            cam.meta["parameter_covariance"] = plane_covariance(obj, rn, K, D, prv, ptv, Ci)
            m = pd.DataFrame({"kind": ["cell"], "id_a": [0], "id_b": [1], "value_mm": [lengths[0]]})
            d = pd.DataFrame({"dot_id": [0, 1], "x_px": px[:, 0], "y_px": px[:, 1]})
            predicted = calibration_std_mm(m, d, sample_cameras(cam, 400, 1))[0]
    observed = float(np.std(lengths, ddof=1))
    assert lengths[0] > 100 and predicted > 0
    assert 0.65 < predicted / observed < 1.5, (predicted, observed)


def _matched(res, sheet):
    td = truth_frame(sheet)
    dist, idx = cKDTree(td[["x_px", "y_px"]].to_numpy()).query(res.dots[["x_px", "y_px"]].to_numpy())
    assert np.percentile(dist, 99) < 1.0
    tmap = dict(zip(res.dots["dot_id"], idx))
    m = res.measurements
    txy = td[["plane_x_mm", "plane_y_mm"]].to_numpy()
    return m, td, tmap, txy


def test_stated_interval_holds_the_truth_about_95_percent(inspected):
    root, truth, results = inspected
    sheet = next(s for s in truth["sheets"] if s["name"] == "clean")
    res = results["clean"]
    m, td, tmap, txy = _matched(res, sheet)
    pitches = m[m["kind"].isin(["dot_horizontal", "dot_vertical", "cell", "line"])]
    true = np.array([np.linalg.norm(txy[tmap[a]] - txy[tmap[b]]) for a, b in zip(pitches["id_a"], pitches["id_b"])])
    covered = np.abs(pitches["value_mm"].to_numpy() - true) <= pitches["uncertainty_mm"].to_numpy()
    assert 0.92 <= covered.mean() <= 1.0, covered.mean()
    assert pitches["uncertainty_mm"].mean() < 0.05  # a fraction of the 0.1 mm dot pitch tolerance, not inflated
    dia = m[m["kind"] == "dot_diameter"]
    true_d = td["diameter_mm"].to_numpy()[[tmap[a] for a in dia["id_a"]]]
    assert np.mean(np.abs(dia["value_mm"].to_numpy() - true_d) <= dia["uncertainty_mm"].to_numpy()) >= 0.85
    s = res.summary
    assert s["uncertainty"]["k"] == K_COVERAGE and "covariance" in s["uncertainty"]["calibration"]
    assert s["counts"]["uncertain"] == int((m["status"] == "uncertain").sum())
    assert (m["ok"] == (m["status"] != "violation")).all()


def test_status_follows_iso_14253_1():
    m = pd.DataFrame({"kind": ["cell", "cell", "cell", "cell", "position", "position"],
                      "value_mm": [6.0, 6.18, 6.25, 5.83, 0.01, 0.19],
                      "min_mm": [5.8, 5.8, 5.8, 5.8, 0.0, 0.0], "max_mm": [6.2, 6.2, 6.2, 6.2, 0.2, 0.2],
                      "ok": [True, True, False, True, True, True],
                      "uncertainty_mm": [0.03, 0.03, 0.03, 0.05, 0.03, 0.03]})
    assert decide(m).tolist() == ["ok", "uncertain", "violation", "uncertain", "ok", "uncertain"]


def test_scanner_mode_states_what_is_included(tmp_path):
    from braillecheck import synth as S
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text="the quick brown fox\njumps over the lazy dog\nbraille check", light="top")
    info = S.render_scanner_sheet(tmp_path, "scan", spec, dpi=200.0, seed=3, ss=2)
    res = Inspector(dpi=200.0).inspect(tmp_path / info["file"])
    u = res.summary["uncertainty"]
    assert u["calibration"].startswith("not included: scanner mode")
    m = res.measurements
    pitch = m[m["kind"] == "dot_vertical"]
    assert len(pitch) > 10 and (pitch["uncertainty_mm"] > 0).all() and pitch["uncertainty_mm"].max() < 0.1
    assert set(m["status"]) <= {"ok", "uncertain", "violation"}


# ----------------------------------------------------------------- the measuring system's, not the printer's

_TEXT = "the quick brown fox\njumps over the lazy dog\nbraille check 0123"


@pytest.fixture(scope="module")
def printed(tmp_path_factory):
    """One text scanned twice at 200 dpi: printed exactly, and printed badly (dots moved by
    N(0, 0.1) mm per axis, diameters by N(0, 0.075) mm). Returns {name: (truth dots, result)}."""
    from braillecheck import synth as S
    from braillecheck.pipeline import Inspector

    root = tmp_path_factory.mktemp("printed")
    out = {}
    for name, pos, dia in (("exact", 0.0, 0.0), ("jittered", 0.1, 0.15)):
        spec = S.SheetSpec(pages_text=_TEXT, light="top", position_jitter_mm=pos, diameter_jitter_mm=dia)
        info = S.render_scanner_sheet(root, name, spec, dpi=200.0, seed=11, ss=2)
        out[name] = (pd.DataFrame(info["dots"]), Inspector(dpi=200.0).inspect(root / info["file"]))
    return out


def test_centre_noise_is_the_fits_spread_across_the_light(printed):
    """Across the light (no shading asymmetry, no method term to speak of) the stated centre
    sigma is the spread of the centres' errors against the rendered truth."""
    td, res = printed["jittered"]
    f = res.all_dots[res.all_dots["side"] == "recto"]
    dist, idx = cKDTree(td[["plane_x_mm", "plane_y_mm"]].to_numpy()).query(f[["plane_x_mm", "plane_y_mm"]].to_numpy())
    good = dist < 0.5
    assert good.mean() > 0.98
    err = f["plane_x_mm"].to_numpy()[good] - td["plane_x_mm"].to_numpy()[idx[good]]  # light from the top: x is across
    err -= np.median(err)
    sigma = np.sqrt(f["centre_var_x_mm2"].to_numpy()[good])
    assert np.all(np.isfinite(sigma)) and 0.001 < np.median(sigma) < 0.02
    z = err / sigma
    assert 0.7 < np.std(z) < 1.4, np.std(z)


def test_badly_printed_sheet_gets_violations_not_a_larger_uncertainty(printed):
    """The uncertainty is the measuring system's: printing the same text badly leaves U across
    the light as it was (the sheet's own scatter does not enter), its pitches' intervals still
    hold the truth, and its bad positions are violations, not 'uncertain'."""
    u = {}
    for name, (_, res) in printed.items():
        m = res.measurements
        u[name] = float(m.loc[m["kind"].isin(["dot_horizontal", "cell"]), "uncertainty_mm"].median())
    assert u["jittered"] < 1.25 * u["exact"], u
    td, res = printed["jittered"]
    m, _, tmap, txy = _matched(res, {"dots": td.to_dict("records")})
    pitches = m[m["kind"].isin(["dot_horizontal", "dot_vertical", "cell", "line"])]
    true = np.array([np.linalg.norm(txy[tmap[a]] - txy[tmap[b]]) for a, b in zip(pitches["id_a"], pitches["id_b"])])
    covered = np.abs(pitches["value_mm"].to_numpy() - true) <= pitches["uncertainty_mm"].to_numpy()
    assert 0.9 <= covered.mean() <= 1.0, covered.mean()
    pos = m[m["kind"] == "position"]
    assert (pos["status"] == "violation").sum() > 5
    assert (pos["status"] == "uncertain").mean() < 0.25, pos["status"].value_counts()
    assert "image" in res.summary["uncertainty"]["centre"]


def test_centre_noise_is_the_sheets_own_whatever_the_table_under_it():
    """The centre noise comes from patches of the sheet's bare paper: the same sheet through the same
    camera on a wood table and on a light one gets the same noise (it took the table's patches too:
    7.1 um on wood, 2.5 um on the light table, 5.1 on the dark one, for 3.3 um on the paper)."""
    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    sigma_um = {}
    for name in ("bg_wood", "bg_light"):
        scene = SC.render_condition(SC.condition_by_name(name), seed=7)
        res = Inspector(calibration=scene.camera_model()).inspect(scene.image)
        sigma_um[name] = 1000 * float(np.sqrt(np.nanmedian(res.all_dots["centre_noise_var_mm2"])))
    assert abs(sigma_um["bg_wood"] / sigma_um["bg_light"] - 1) < 0.1, sigma_um


# ----------------------------------------------------------------- capture conditions combined at random


def _random_capture(seed):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import capture_random as CR

    row = CR.run_one((seed, None, False))
    assert row["outcome"] == "ok" and row["recall"] >= 0.995, row
    return row


@pytest.mark.parametrize("seed", [1, 31])
def test_pitch_uncertainty_covers_the_truth_where_the_paper_noise_varies_or_neighbours_leak(seed):
    """benchmarks/capture_random.py tuning seeds against their truth. Seed 1: the back face, the
    sheet on a second sheet under a 1.4:1 gradient and JPEG 87; the paper near the dots is noisier
    than the sheet's median (the centre noise taken from the whole sheet's paper covered 91.6 % of
    the pitches). Seed 31: interpoint under an 18.5 deg light, the other side's lobes reach into
    the pits' fit (89.2 %). Now >= 95 % of the pitches' true errors lie within U, and U is not
    inflated: its median is at most 1.5 times the 95th percentile of the errors' size. (Seed 31: 2.5
    times. Session 14's centre blend, dots.lean.blend_correction, halved its errors, p95 0.023 -> 0.011 mm,
    while U's along-light method term, uncertainty.CENTRE_METHOD_MM, was measured on the peaks before the
    blend: U 0.022 mm is 2.1 times the p95 there, on the safe side; U does not yet follow the blend.)"""
    row = _random_capture(seed)
    assert row["pitch_within_u"] >= 0.95, row["pitch_within_u"]
    bound = {1: 1.5, 31: 2.5}[seed]
    assert row["pitch_u_mm"] <= bound * row["pitch_p95_mm"], (row["pitch_u_mm"], row["pitch_p95_mm"])


def test_pitch_uncertainty_is_not_inflated_by_a_lobe_the_model_took_off_twice():
    """capture_random tuning seed 56: interpoint under an 18 deg light on a second sheet, paper noise x1.7.
    Most pits have a bump of the other side beside them at the same offset, so the pits' median patch holds
    that bump's shadow; with it as the template the bump's shadow was taken off twice, and the odd residual
    left on every pit was read as noise of its energy: U 0.045 mm for pitch errors of p95 0.023 mm (1.9
    times; the held-out seed 1012 was 3.5 times). U now follows the errors: at most 1.75 times their p95
    (1.5 before session 14's centre blend took the errors' p95 from 0.023 to 0.017 mm: U 0.026 mm, as the
    test on seed 31 says), and >= 95 % of the pitches still within it."""
    row = _random_capture(56)
    assert row["pitch_within_u"] >= 0.95, row["pitch_within_u"]
    assert row["pitch_u_mm"] <= 1.75 * row["pitch_p95_mm"], (row["pitch_u_mm"], row["pitch_p95_mm"])


def test_honest_intrinsics_widens_each_parameter_to_the_views_spread_only_where_wider():
    from braillecheck.uncertainty import honest_intrinsics

    C = np.array([[4.0, 1.0], [1.0, 1.0]])  # sd 2 and 1, correlation 0.5
    jk = np.diag([1.0, 9.0])  # the views' spread: narrower for the first, 3 times wider for the second
    cov, std, s = honest_intrinsics(C, np.array([2.0, 1.0, 0.0]), jk)
    assert np.allclose(s, [1.0, 3.0]) and np.allclose(std, [2.0, 3.0, 0.0])
    assert np.allclose(np.sqrt(np.diag(cov)), [2.0, 3.0])
    assert np.isclose(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1]), 0.5)  # the analytic correlation kept

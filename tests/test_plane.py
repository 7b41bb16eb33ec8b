"""The inspection plane: computed for existing intrinsics (plane only), moved by the plane
offset (the sheet's surface above the reference board's), and the CLI's bad combinations."""

import copy

import numpy as np
import pytest
from conftest import camera_truth, run

from braillecheck.calibration import plane_only
from braillecheck.camera import load_camera
from braillecheck.errors import BrailleCheckError

ROS = """image_width: {w}
image_height: {h}
camera_name: synth
camera_matrix:
  rows: 3
  cols: 3
  data: {K}
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: {D}
"""


def _shifted_truth(truth, offset_mm):
    """The true camera with its plane moved offset_mm towards the camera (the sheet's surface)."""
    tru = camera_truth(truth)
    tru.plane_offset_mm = offset_mm
    return tru


def _pairwise(xy):
    return np.linalg.norm(xy[:, None] - xy[None], axis=2)


def test_plane_offset_measured_on_the_sheet_surface(calibrated):
    """Points on a surface 2.8 mm above the board: with the offset their distances are right
    (as right as on the board's own plane); without it they come out ~1 % long (the surface is nearer),
    as the issue says."""
    root, truth, result = calibrated
    d = 2.8
    tru = _shifted_truth(truth, d)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-20, 120, (200, 2))
    px = tru.plane_to_pixel(xy)
    W, H = tru.image_size
    inside = (px[:, 0] > 20) & (px[:, 0] < W - 20) & (px[:, 1] > 20) & (px[:, 1] < H - 20)
    xy, px = xy[inside][:60], px[inside][:60]
    assert len(xy) == 60
    est = copy.deepcopy(result.camera)
    est.plane_offset_mm = d
    iu = np.triu_indices(60, 1)
    err = _pairwise(est.pixel_to_plane(px))[iu] - _pairwise(xy)[iu]
    # the same error as the calibration makes on the board's own plane (distances up to ~150 mm)
    base = copy.deepcopy(result.camera)
    px0 = camera_truth(truth).plane_to_pixel(xy)
    err0 = _pairwise(base.pixel_to_plane(px0))[iu] - _pairwise(xy)[iu]
    assert np.abs(err - err0).max() < 0.002, np.abs(err - err0).max()
    est.plane_offset_mm = 0.0
    ratio0 = _pairwise(est.pixel_to_plane(px))[iu] / _pairwise(xy)[iu]
    dist = truth["camera"]["sheet_distance_mm"]
    assert abs(np.median(ratio0) - (1 + d / dist)) < 0.002  # the uncorrected scale error: d / distance
    # towards the camera: closer, so more pixels per mm
    est.plane_offset_mm = d
    assert est.plane_scale_px_per_mm() > result.camera.plane_scale_px_per_mm() * (1 + 0.8 * d / dist)


def test_rectification_map_uses_the_offset(calibrated):
    from braillecheck.rectify import Rectifier

    root, truth, result = calibrated
    cam = copy.deepcopy(result.camera)
    cam.plane_offset_mm = -1.5
    r = Rectifier.for_camera(cam)
    rng = np.random.default_rng(2)
    i, j = rng.integers(0, r.height_px, 1000), rng.integers(0, r.width_px, 1000)
    keep = r.valid[i, j]
    px = cam.plane_to_pixel(r.rect_px_to_plane(np.stack([j, i], 1)[keep]))
    got = np.stack([r.map_x[i, j][keep], r.map_y[i, j][keep]], 1)
    assert keep.sum() > 500 and np.abs(got - px).max() < 1e-3


def test_plane_only_from_ros_camera_info_matches_full_calibration(calibrated, tmp_path):
    """Intrinsics imported as ROS camera_info + the reference view: the same plane as the
    full calibration, the offset stored in the YAML and read back."""
    root, truth, result = calibrated
    cam = result.camera
    p = tmp_path / "ros.yaml"
    p.write_text(ROS.format(w=cam.image_width_px, h=cam.image_height_px, K=cam.camera_matrix.ravel().tolist(),
                            D=cam.dist_coeffs.tolist()))
    b = truth["board"]
    got, info = plane_only(p, root / "reference.png", (b["cols"], b["rows"]), b["square_mm"], plane_offset_mm=0.3)
    assert np.allclose(got.plane_tvec, cam.plane_tvec, atol=1e-6) and np.allclose(got.plane_rvec, cam.plane_rvec)
    assert info["rms_px"] < 0.2 and not info["intrinsics_covariance"]
    C = got.meta["parameter_covariance"]
    assert C.shape == (15, 15) and np.all(np.diag(C)[:9] == 0) and np.all(np.diag(C)[9:] > 0)
    out = tmp_path / "cam.yaml"
    got.save(out)
    again = load_camera(out)
    assert again.plane_offset_mm == 0.3 and np.allclose(again.meta["parameter_covariance"], C)


def test_cli_plane_only_and_bad_combinations(calibrated, tmp_path, capsys):
    root, truth, result = calibrated
    cam = result.camera
    intr = tmp_path / "intr.yaml"
    plain = copy.deepcopy(cam)
    plain.plane_rvec = plain.plane_tvec = None
    plain.save(intr)
    b = truth["board"]
    board = ["--board", f"{b['cols']}x{b['rows']}", "--square", b["square_mm"]]
    out = tmp_path / "cam.yaml"
    code, stdout, err = run(capsys, "calibrate", "--intrinsics", intr, "--reference", root / "reference.png",
                            "--plane-offset-mm", "-0.4", "-o", out, *board)
    assert code == 0, err
    got = load_camera(out)
    assert got.plane_offset_mm == -0.4 and np.allclose(got.plane_tvec, cam.plane_tvec, atol=1e-6)
    # the intrinsics' covariance travels with braillecheck's own file
    assert np.diag(got.meta["parameter_covariance"])[0] > 0
    bad = [
        (["calibrate", root / "views", "--intrinsics", intr, "--reference", root / "reference.png"], "not both"),
        (["calibrate", "--intrinsics", intr], "needs --reference"),
        (["calibrate", "--intrinsics", intr, "--reference", root / "reference.png", "--radial", "2"], "--radial"),
        (["calibrate"], "give the calibration views"),
        (["calibrate", root / "views", "--plane-offset-mm", "1"], "needs --reference"),
        (["calibrate", "--intrinsics", tmp_path / "nope.yaml", "--reference", root / "reference.png"],
         "no such calibration file"),
        (["calibrate", "--intrinsics", intr, "--reference", root / "reference.png", "--plane-offset-mm", "nan"],
         "plane-offset-mm"),
    ]
    for args, message in bad:
        out2 = tmp_path / "never.yaml"
        code, stdout, err = run(capsys, *args, "-o", out2, *board)
        assert code == 2, (args, err)
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert not out2.exists()


def test_plane_offset_must_be_a_number(tmp_path):
    from test_calibration import OPENCV_SAMPLE

    p = tmp_path / "c.yaml"
    p.write_text(OPENCV_SAMPLE + "plane_offset_mm: thick\n")
    with pytest.raises(BrailleCheckError, match="plane_offset_mm"):
        load_camera(p)

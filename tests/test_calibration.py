"""Calibration accuracy against synthetic truth and OpenCV's published results; file formats; bad input."""

import numpy as np
import pytest
from conftest import camera_truth, truth_frame

from braillecheck.calibration import calibrate, parse_board
from braillecheck.camera import load_camera
from braillecheck.errors import BrailleCheckError


def test_intrinsics_match_truth(calibrated):
    root, truth, result = calibrated
    K = result.camera.camera_matrix
    Kt = np.array(truth["camera"]["camera_matrix"])
    assert abs(K[0, 0] / Kt[0, 0] - 1) < 0.003
    assert abs(K[1, 1] / Kt[1, 1] - 1) < 0.003
    assert abs(K[0, 2] - Kt[0, 2]) < 3
    assert abs(K[1, 2] - Kt[1, 2]) < 3
    assert result.camera.rms_px <= 0.25
    assert all(v.used for v in result.views)
    assert result.ok


def test_undistortion_matches_true_model_inside_covered_area(calibrated):
    from scipy.spatial import Delaunay

    root, truth, result = calibrated
    est = result.camera
    tru = camera_truth(truth)
    corners = np.concatenate([v.corners_px for v in result.views if v.used])
    W, H = est.image_size
    gx, gy = np.meshgrid(np.linspace(0, W - 1, 60), np.linspace(0, H - 1, 45))
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    inside = Delaunay(corners).find_simplex(pts) >= 0
    pts = pts[inside]
    assert len(pts) > 500

    def ideal_px(cam, p):
        n = cam.undistort_normalized(p)
        K = cam.camera_matrix
        return np.stack([n[:, 0] * K[0, 0] + K[0, 2], n[:, 1] * K[1, 1] + K[1, 2]], 1)

    err = np.hypot(*(ideal_px(est, pts) - ideal_px(tru, pts)).T)
    assert err.max() < 0.2, err.max()


def test_plane_locates_points_within_10_micrometres(calibrated):
    root, truth, result = calibrated
    est = result.camera
    tru = camera_truth(truth)
    sheet = next(s for s in truth["sheets"] if s["name"] == "clean")
    t = truth_frame(sheet)
    plane_true = t[["plane_x_mm", "plane_y_mm"]].to_numpy()
    px = tru.plane_to_pixel(plane_true)
    plane_est = est.pixel_to_plane(px)
    # the estimated frame is the board's own: the detector may have started from the opposite
    # corner (a half turn about the board centre), and the frame is then turned about its
    # origin by k x 90 deg to be upright. Both are exact: no fitted translation hides an error.
    b = truth["board"]
    far = np.array([(b["cols"] - 1) * b["square_mm"], (b["rows"] - 1) * b["square_mm"]])
    best = np.inf
    for start in (plane_true, far - plane_true):
        for k in range(4):
            a = np.radians(90 * k)
            R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            best = min(best, np.sqrt(np.mean(np.sum((plane_est - start @ R.T) ** 2, 1))))
    assert best < 0.01, best


def test_plane_to_pixel_matches_opencv_projectpoints(calibrated):
    import cv2

    root, truth, result = calibrated
    cam = result.camera
    xy = np.random.default_rng(0).uniform(-50, 150, (500, 2))
    obj = np.concatenate([xy, np.zeros((500, 1))], 1)
    ref, _ = cv2.projectPoints(obj, cam.plane_rvec, cam.plane_tvec, cam.camera_matrix, cam.dist_coeffs)
    assert np.abs(cam.plane_to_pixel(xy) - ref.reshape(-1, 2)).max() < 1e-6
    px = cam.plane_to_pixel(xy)
    W, H = cam.image_size
    inside = (px[:, 0] >= 0) & (px[:, 0] < W) & (px[:, 1] >= 0) & (px[:, 1] < H)
    assert inside.sum() > 50
    back = cam.pixel_to_plane(px[inside])
    assert np.abs(back - xy[inside]).max() < 1e-6


def test_calibration_file_is_opencv_filestorage_and_round_trips(calibrated, tmp_path):
    import cv2

    root, truth, result = calibrated
    path = tmp_path / "cam.yaml"
    result.camera.save(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    D = fs.getNode("distortion_coefficients").mat()
    assert np.allclose(K, result.camera.camera_matrix)
    assert np.allclose(D.ravel(), result.camera.dist_coeffs)
    assert fs.getNode("image_width").real() == result.camera.image_width_px
    assert abs(fs.getNode("avg_reprojection_error").real() - result.camera.rms_px) < 1e-12
    assert fs.getNode("plane_rvec").mat() is not None
    fs.release()
    again = load_camera(path)
    assert np.allclose(again.plane_tvec, result.camera.plane_tvec)
    assert not list(tmp_path.glob(".*tmp*"))


@pytest.fixture(scope="module")
def opencv_left(shared_datasets):
    """OpenCV's left*.jpg (the folder's every image) calibrated once for the two tests of it. The square's
    size only scales the board's points: 25 mm and 1 mm (OpenCV's sample) give the same camera to 1e-7 px
    and the same views used, so both tests take the one calibration."""
    folder = shared_datasets / "opencv-left"
    if not folder.is_dir():
        pytest.skip("../shared/datasets/opencv-left not present")
    views = sorted(folder.glob("*.jpg"))
    assert views == sorted(folder.glob("left*.jpg"))
    return calibrate(views, (9, 6), 25.0)


def test_real_opencv_left_views(opencv_left):
    result = opencv_left
    used = sum(v.used for v in result.views)
    assert len(result.views) == 13 and used >= 12
    K = result.camera.camera_matrix
    assert result.camera.rms_px <= 0.25
    assert abs(K[0, 0] / 532.810 - 1) < 0.01 and abs(K[1, 1] / 532.933 - 1) < 0.01
    assert abs(K[0, 2] - 342.495) < 3 and abs(K[1, 2] - 233.888) < 3


def test_real_opencv_left_u_holds_opencvs_published_values(opencv_left):
    # session 22: the stated U (2 sd, the analytic covariance of independent corner errors) was narrower than
    # the spread: OpenCV's published calibration lay outside it on 4 of 9 parameters (fx by 1.55 U). Neighbouring
    # corners' residuals correlate (+0.5-0.6) there: the leave-one-view-out spread, 2.2-4.4 times wider, is stated
    cam = opencv_left.camera
    K, D = cam.camera_matrix, cam.dist_coeffs
    est = np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], D[:5]]
    published = np.array([532.810, 532.933, 342.495, 233.888, -0.28133, 0.02911, 0.001212, -0.000141, 0.15487])
    sd = np.asarray(cam.meta["std_deviations_intrinsics"], float).ravel()[:9]
    z = (published - est) / (2 * sd)
    assert np.all(np.abs(z) <= 1), z.round(2)
    assert "leave-one-view-out" in cam.meta["intrinsics_uncertainty"]
    C = np.asarray(cam.meta["intrinsics_covariance"], float)  # the covariance the inspection samples, as wide
    assert np.allclose(np.sqrt(np.diag(C))[:9], sd, rtol=1e-3)


OPENCV_SAMPLE = """%YAML:1.0
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 535.9, 0., 342.28, 0., 535.9, 235.57, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.266, -0.0386, 0.00178, -0.00028, 0.238 ]
avg_reprojection_error: 0.3926
"""

ROS_INFO = """image_width: 640
image_height: 480
camera_name: left
camera_matrix:
  rows: 3
  cols: 3
  data: [532.8, 0.0, 342.5, 0.0, 532.9, 233.9, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.281, 0.029, 0.0012, -0.00014, 0.155]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [532.8, 0, 342.5, 0, 0, 532.9, 233.9, 0, 0, 0, 1, 0]
"""


def test_reads_opencv_sample_and_ros_camera_info(tmp_path):
    (tmp_path / "a.yml").write_text(OPENCV_SAMPLE)
    (tmp_path / "b.yaml").write_text(ROS_INFO)
    a = load_camera(tmp_path / "a.yml")
    b = load_camera(tmp_path / "b.yaml")
    assert a.camera_matrix[0, 0] == 535.9 and a.dist_coeffs[4] == 0.238 and not a.has_plane
    assert b.camera_matrix[1, 1] == 532.9 and b.dist_coeffs.size == 5


@pytest.mark.parametrize("text,message", [
    (OPENCV_SAMPLE.replace("camera_matrix", "camera_mat"), "missing required key 'camera_matrix'"),
    (OPENCV_SAMPLE.replace("image_height: 480\n", ""), "missing required key 'image_height'"),
    ("camera_matrix: [1, 2\n", "not a valid YAML"),
    ("just text", "expected a YAML mapping"),
    (OPENCV_SAMPLE.replace("535.9, 0., 342.28", "0., 0., 342.28"), "not a valid"),
])
def test_bad_calibration_files(tmp_path, text, message):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(BrailleCheckError, match=message):
        load_camera(p)


@pytest.mark.parametrize("spec", ["0x0", "1x5", "axb", "9", "9x", "-3x4"])
def test_bad_board_specs(spec):
    with pytest.raises(BrailleCheckError, match="board="):
        parse_board(spec)


def test_views_without_board_and_bad_square(tmp_path):
    import cv2

    img = np.full((240, 320), 200, np.uint8)
    for i in range(4):
        cv2.imwrite(str(tmp_path / f"v{i}.png"), img)
    with pytest.raises(BrailleCheckError, match="not found in any"):
        calibrate([tmp_path], (9, 6), 10.0)
    with pytest.raises(BrailleCheckError, match="positive"):
        calibrate([tmp_path], (9, 6), 0.0)


def test_reference_without_board_is_an_error(calibrated, tmp_path):
    import cv2

    root, truth, result = calibrated
    W, H = result.camera.image_size
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((H, W), 180, np.uint8))
    b = truth["board"]
    with pytest.raises(BrailleCheckError, match=r"not found in the reference view \(check --board"):
        calibrate([root / "views"], (b["cols"], b["rows"]), b["square_mm"], reference=blank)


def test_nearly_parallel_views_are_refused(scene, tmp_path):
    """Views of one fronto-parallel pose: the focal length is undetermined, an error, not a bad model."""
    import shutil

    root, truth = scene
    for i in range(4):
        shutil.copy(root / "reference.png", tmp_path / f"r{i}.png")
    b = truth["board"]
    # the check is on the calibration's poses with or without the refinement rounds; without them
    # (most of this test's time) the same views are refused the same way
    with pytest.raises(BrailleCheckError, match="ill-posed"):
        calibrate([tmp_path], (b["cols"], b["rows"]), b["square_mm"], refine_rounds=0)


def test_rectification_map_is_the_exact_forward_model(calibrated):
    """The map from initUndistortRectifyMap equals projecting each rectified pixel's plane point."""
    from braillecheck.rectify import Rectifier

    root, truth, result = calibrated
    r = Rectifier.for_camera(result.camera)
    rng = np.random.default_rng(1)
    i = rng.integers(0, r.height_px, 2000)
    j = rng.integers(0, r.width_px, 2000)
    keep = r.valid[i, j]
    plane = r.rect_px_to_plane(np.stack([j, i], 1)[keep])
    px = result.camera.plane_to_pixel(plane)
    got = np.stack([r.map_x[i, j][keep], r.map_y[i, j][keep]], 1)
    assert keep.sum() > 1000
    assert np.abs(got - px).max() < 1e-3


@pytest.mark.slow
def test_fronto_refinement_brings_corners_closer_to_truth():
    """Corners refined on each view's fronto-parallel board image (the true camera and pose:
    the refinement itself) are closer to the true corners than those refined in the view,
    with strong distortion (k1 = -0.40) and JPEG 92."""
    import cv2

    from braillecheck import synth as S
    from braillecheck.calib_refine import board_crop, refine_view
    from braillecheck.calibration import detect_board

    w, h = 1200, 900
    f = 0.75 * w
    cam = S.SynthCamera("strong", w, h, f, f * 1.0008, (w - 1) / 2 + 0.013 * w, (h - 1) / 2 - 0.009 * h,
                        (-0.40, 0.16, 0.0010, -0.0008, -0.02), 120.0)
    board = S.Board(9, 6, 12.0)
    rng = np.random.default_rng(11)
    before, after = [], []
    for rv, tv in S.calibration_poses(cam, board, 4, rng):
        img = S.render_board(cam, board, rv, tv, S.SensorModel(), rng, ss=2)
        img = cv2.imdecode(cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 92])[1], cv2.IMREAD_GRAYSCALE)
        truth = S.project(cam, rv, tv, board.object_points())
        c, _ = detect_board(img, (9, 6))
        c = c[np.linalg.norm(c[:, None] - truth[None], axis=2).argmin(0)]  # in the truth's order
        crop, origin = board_crop(img, c, (9, 6))
        r = refine_view(crop, c, (9, 6), 12.0, cam.K, cam.D, np.asarray(rv), np.asarray(tv), origin)
        before.append(np.linalg.norm(c - truth, axis=1))
        after.append(np.linalg.norm(r - truth, axis=1))
    rms_before = np.sqrt(np.mean(np.concatenate(before) ** 2))
    rms_after = np.sqrt(np.mean(np.concatenate(after) ** 2))
    assert rms_after < 0.93 * rms_before, (rms_before, rms_after)



def _strong_views(n, seed, cut_outer_rows=False):
    """Views through a strongly distorting camera (k1 = -0.40), JPEG 92, with the truth;
    cut_outer_rows: the board's outer rows of squares printed only 0.45 square deep."""
    import cv2

    from braillecheck import synth as S

    w, h = 1200, 900
    f = 0.75 * w
    cam = S.SynthCamera("strong", w, h, f, f * 1.0008, (w - 1) / 2 + 0.013 * w, (h - 1) / 2 - 0.009 * h,
                        (-0.40, 0.16, 0.0010, -0.0008, -0.02), 120.0)
    board = S.Board(9, 6, 12.0)
    rng = np.random.default_rng(seed)
    for rv, tv in S.calibration_poses(cam, board, n, rng):
        X, Y, valid = S.plane_coords(cam, rv, tv, 2)
        rad = np.where(valid, S.board_radiance(board, X, Y), 0.3)
        if cut_outer_rows:
            s = board.square_mm
            cut = valid & (X > -1.6 * s) & (X < 9.6 * s) & ((Y < -0.45 * s) & (Y > -1.6 * s) |
                                                            (Y > 5.45 * s) & (Y < 6.6 * s))
            rad = np.where(cut, 0.95, rad)
        img = S._sensor(S._downsample(rad, 2), S.SensorModel(), rng)
        img = cv2.imdecode(cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 92])[1], cv2.IMREAD_GRAYSCALE)
        yield cam, board, rv, tv, img, S.project(cam, rv, tv, board.object_points())


def _refined_errors(method, views, start_sigma_px=None):
    """Corner errors (views x 54, px) after refining on the board plane with the true camera and
    pose, from detect_board's corners or (start_sigma_px) the truth plus Gaussian noise."""
    from braillecheck.calib_refine import board_crop, refine_corners
    from braillecheck.calibration import detect_board

    out = []
    rng = np.random.default_rng(5)
    for cam, _board, rv, tv, img, truth in views:
        if start_sigma_px is None:
            c, _ = detect_board(img, (9, 6))
            c = c[np.linalg.norm(c[:, None] - truth[None], axis=2).argmin(0)]  # in the truth's order
        else:
            c = truth + rng.normal(0, start_sigma_px, truth.shape)
        crop, origin = board_crop(img, c, (9, 6))
        r = refine_corners(crop, c, (9, 6), 12.0, cam.K, cam.D, np.asarray(rv), np.asarray(tv), origin, method)
        out.append(np.linalg.norm(r - truth, axis=1))
    return np.array(out)


def test_symmetry_refinement_is_closer_to_truth_than_subpix():
    """The point-symmetry fit on the board plane (the true camera and pose: the refinement
    itself) puts the corners closer to the truth than cornerSubPix on the fronto-parallel
    image, with strong distortion and JPEG 92 (benchmarks/bench_corners.py --part refine:
    about a third of the error)."""
    views = list(_strong_views(3, 11))
    sub = np.sqrt(np.mean(_refined_errors("subpix", views) ** 2))
    sym = np.sqrt(np.mean(_refined_errors("symmetry", views) ** 2))
    assert sym < 0.6 * sub and sym < 0.035, (sub, sym)


def test_symmetry_refinement_ignores_an_outer_square_cut_short():
    """Printed boards often end in a part of a square (OpenCV's left*.jpg does): the
    symmetry window of an edge corner then holds a region with no mirror image. The
    robust second fit keeps those corners within a tenth of a pixel (started 0.3 px
    off: cornerSubPix in the view, detect_board's last step, is pulled several px off by such a
    square; the refinement is what is tested here)."""
    e = _refined_errors("symmetry", list(_strong_views(2, 12, cut_outer_rows=True)), start_sigma_px=0.3)
    rows = np.arange(54) // 9
    edge = e[:, (rows == 0) | (rows == 5)]
    inner = e[:, (rows > 0) & (rows < 5)]
    # measured: edge 0.062 px rms (0.14 max), inner 0.010 px; without the robust weights edge 0.48 px rms
    assert np.sqrt(np.mean(edge**2)) < 0.1 and edge.max() < 0.2, (np.sqrt(np.mean(edge**2)), edge.max())
    assert np.sqrt(np.mean(inner**2)) < 0.035


def test_real_opencv_left_views_meet_the_issue_bar(opencv_left):
    """Issue 18's bar on OpenCV's left*.jpg: 12 or more views used, RMS <= 0.2 px, fx and fy
    within 0.5 % of OpenCV's published calibration (532.810, 532.933)."""
    result = opencv_left
    K = result.camera.camera_matrix
    assert sum(v.used for v in result.views) >= 12
    assert result.camera.rms_px <= 0.2
    assert abs(K[0, 0] / 532.810 - 1) < 0.005 and abs(K[1, 1] / 532.933 - 1) < 0.005


@pytest.mark.slow
def test_a_wrong_board_size_fails_the_calibration_and_says_to_check_board(shared_datasets, tmp_path, capsys):
    """OpenCV's left*.jpg show a 9x6 board: given as 7x5, 3 of the views pass (parts of it) and the camera is
    wrong (RMS 2.2 px, fx twice fy). It was written with exit 0 and nothing named --board (a new user).
    Seven of the 13 views (linked into tmp_path): the three a 7x5 board is found in, as with all 13 (left02,
    left07, left09: the same RMS 2.24 px), and four it is not (the searches that find nothing, about 1 s of
    CPU each, are most of this test's time): most views still miss the board, which is what the hint is for."""
    from braillecheck.cli import main

    folder = shared_datasets / "opencv-left"
    if not folder.is_dir():
        pytest.skip("../shared/datasets/opencv-left not present")
    views = tmp_path / "views"
    views.mkdir()
    for name in ("left02", "left07", "left09", "left03", "left04", "left11", "left13"):
        (views / f"{name}.jpg").symlink_to(folder / f"{name}.jpg")
    with pytest.raises(SystemExit) as e:
        main(["calibrate", str(views), "--board", "7x5", "--square", "25", "-o", str(tmp_path / "c.yaml")])
    out, err = capsys.readouterr()
    assert e.value.code == 1, (out, err)
    assert (tmp_path / "c.yaml").is_file() and "FAIL: the calibration did not pass every check" in out
    assert "is --board right? It counts the inner corners" in err, err
    assert "calibrated from 3 of 7 views: RMS 2.2" in out, out
    from braillecheck.camera import load_camera  # the failed checks are kept: inspect says them on every sheet

    assert load_camera(tmp_path / "c.yaml").meta.get("calibration_failed_checks"), "not kept in the file"

"""The renderer against its own truth."""

import json

import cv2
import numpy as np
import pytest
from conftest import truth_frame

from braillecheck import synth as S


@pytest.mark.slow
def test_ink_dot_centroids_land_on_projected_truth(scene, tmp_path):
    """A noiseless ink sheet: every dot's centroid is where the true camera projects its centre."""
    root, truth = scene
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, ink=True, paper_texture=0.0)
    quiet = S.SensorModel(read_noise=0.0, shot_noise=0.0, vignetting=0.0)
    t2 = S.generate(tmp_path, seed=1, preset=truth["camera"]["name"], n_views=0, sheets=[("ink", spec)], sensor=quiet)
    sheet = t2["sheets"][0]
    img = cv2.imread(str(tmp_path / sheet["file"]), cv2.IMREAD_GRAYSCALE).astype(np.float64)
    dots = truth_frame(sheet)
    errs = []
    for d in dots.itertuples():
        x, y = d.x_px, d.y_px
        r = 14
        x0, y0 = int(x) - r, int(y) - r
        patch = img[y0:y0 + 2 * r + 1, x0:x0 + 2 * r + 1]
        paper = np.median(np.concatenate([patch[0], patch[-1], patch[:, 0], patch[:, -1]]))
        w = np.clip(paper - patch, 0, None)
        yy, xx = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
        w = np.where((xx + x0 - x) ** 2 + (yy + y0 - y) ** 2 < 11 ** 2, w, 0)
        cx, cy = (w * (xx + x0)).sum() / w.sum(), (w * (yy + y0)).sum() / w.sum()
        errs.append(np.hypot(cx - x, cy - y))
    errs = np.array(errs)
    assert len(errs) > 300
    assert errs.max() < 0.05, errs.max()


def test_calibrate_camera_on_rendered_views_recovers_the_camera(scene):
    root, truth = scene
    b = truth["board"]
    obj = np.zeros((b["cols"] * b["rows"], 3), np.float32)
    obj[:, :2] = np.mgrid[0:b["cols"], 0:b["rows"]].T.reshape(-1, 2) * b["square_mm"]
    obj_pts, img_pts = [], []
    for v in truth["views"]:
        g = cv2.imread(str(root / v["file"]), cv2.IMREAD_GRAYSCALE)
        ok, c = cv2.findChessboardCornersSB(g, (b["cols"], b["rows"]), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
        assert ok, v["file"]
        obj_pts.append(obj)
        img_pts.append(c)
    W, H = truth["camera"]["image_width"], truth["camera"]["image_height"]
    rms, K, D, *_ = cv2.calibrateCamera(obj_pts, img_pts, (W, H), None, None)
    Kt = np.array(truth["camera"]["camera_matrix"])
    assert abs(K[0, 0] / Kt[0, 0] - 1) < 0.002
    assert abs(K[1, 1] / Kt[1, 1] - 1) < 0.002
    assert abs(K[0, 2] - Kt[0, 2]) < 2
    assert abs(K[1, 2] - Kt[1, 2]) < 2


def test_true_corners_are_where_the_board_is_rendered(scene):
    """The detector finds the rendered corners at the truth's projected positions."""
    root, truth = scene
    b = truth["board"]
    v = truth["views"][0]
    from braillecheck.calibration import detect_board

    g = cv2.imread(str(root / v["file"]), cv2.IMREAD_GRAYSCALE)
    c, _ = detect_board(g, (b["cols"], b["rows"]))
    t = np.array(v["corners_px"])
    e = min((np.hypot(*(c - t).T), np.hypot(*(c[::-1] - t).T)), key=lambda a: a.mean())
    assert np.median(e) < 0.06 and e.max() < 0.3, (np.median(e), e.max())


@pytest.mark.parametrize("preset", ["bench", "wide"])
def test_sample_rays_reproject_onto_their_samples(preset):
    """The interpolated sample rays (synth._sample_rays) are the distortion's inverse: projected by
    OpenCV's forward model each lands on its own sub-pixel sample, and each is the iterated inverse's."""
    cam = S.make_camera(preset, 320, 240)
    ss = 3
    rays = S._sample_rays(cam, ss)
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    xs = (np.arange(cam.width_px)[:, None] + offs).ravel()
    ys = (np.arange(cam.height_px)[:, None] + offs).ravel()
    gx, gy = np.meshgrid(xs, ys)
    pts = np.concatenate([rays.reshape(-1, 2), np.ones((rays[..., 0].size, 1))], 1)
    px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.D)
    err_px = np.hypot(*(px.reshape(-1, 2) - np.stack([gx.ravel(), gy.ravel()], 1)).T)
    assert err_px.max() < 1e-7, err_px.max()
    iterated = S._undistort(cam, gx, gy)
    assert np.abs(rays - iterated).max() * cam.fx < S.RAY_TOLERANCE_PX


def test_rendering_is_deterministic_for_a_seed(tmp_path):
    a = S.render_scanner_sheet(tmp_path / "a", "s", S.SheetSpec(pages_text="AB\nCD\n"), dpi=150, seed=4)
    b = S.render_scanner_sheet(tmp_path / "b", "s", S.SheetSpec(pages_text="AB\nCD\n"), dpi=150, seed=4)
    assert (tmp_path / "a" / "s.png").read_bytes() == (tmp_path / "b" / "s.png").read_bytes()
    assert json.dumps(a["dots"]) == json.dumps(b["dots"])
    S.render_scanner_sheet(tmp_path / "c", "s", S.SheetSpec(pages_text="AB\nCD\n"), dpi=150, seed=5)
    assert (tmp_path / "c" / "s.png").read_bytes() != (tmp_path / "a" / "s.png").read_bytes()


def test_truth_json_lists_every_dot_and_defect(scene):
    root, truth = scene
    saved = json.loads((root / "truth.json").read_text())
    assert saved["camera"]["camera_matrix"] == truth["camera"]["camera_matrix"]
    defects = next(s for s in saved["sheets"] if s["name"] == "defects")
    assert {d["kind"] for d in defects["defects"]} == {"displaced_dot", "shifted_line", "shifted_cells",
                                                       "undersized_dot"}
    for d in defects["dots"][:5]:
        assert {"line", "cell", "dot", "x_mm", "y_mm", "x_px", "y_px", "diameter_mm"} <= set(d)


def test_unknown_defect_and_preset_are_clear_errors():
    from braillecheck.errors import BrailleCheckError

    with pytest.raises(BrailleCheckError, match="unknown defect"):
        S.parse_defect("smudge")
    with pytest.raises(BrailleCheckError, match="unknown parameter"):
        S.parse_defect("displaced_dot:colour=3")
    with pytest.raises(BrailleCheckError, match="unknown camera preset"):
        S.make_camera("fisheye")


@pytest.mark.parametrize("ss", [2, 3])
def test_board_view_is_the_mean_of_every_sample(ss):
    """render_board samples only the pixels near an edge ss x ss times: its view is the one rendered from every
    sample of every pixel (the board's radiance at each sample's plane point, each pixel's mean), byte for byte,
    at the strongest distortion and the steepest tilts the calibration poses take."""
    cam = S.SynthCamera("strong", 320, 240, 240.0, 240.2, 161.0, 117.0, (-0.40, 0.16, 0.0010, -0.0008, -0.02), 40.0)
    board = S.Board(9, 6, 4.0)
    for rv, tv in S.calibration_poses(cam, board, 3, np.random.default_rng(4)):
        fast = S.render_board(cam, board, rv, tv, S.SensorModel(), np.random.default_rng(1), ss)
        X, Y, valid = S.plane_coords(cam, rv, tv, ss)
        rad = np.where(valid, S.board_radiance(board, X, Y), 0.3)
        mean = rad.reshape(240, ss, 320, ss).mean(axis=(1, 3))
        assert np.allclose(S._downsample(rad, ss), mean, rtol=1e-15, atol=0)
        full = S._sensor(S._downsample(rad, ss), S.SensorModel(), np.random.default_rng(1))
        assert np.array_equal(fast, full)

"""Iterative refinement of the board corners in the fronto-parallel board image.

After a first calibration, every view is resampled onto the board's own plane (the
"canonical" fronto-parallel image: undistorted and unprojected with the current camera
and that view's pose), where each corner is an undistorted, square, symmetric saddle.
The corners are refined there with cornerSubPix, mapped back into the view through the
same camera and pose (so the mapping back is the exact inverse of the resampling,
however wrong the model still is), and the camera is calibrated again; repeated a few
times. This removes the bias that lens distortion and perspective give to a corner
refined in the view itself (Datta, Kim & Kanade 2009, "Accurate camera calibration
using iterative refinement of control points").

    refine_view      -> one view's corners, refined on its board plane
    calibrate_refined -> calibrateCameraExtended, refined corners, repeated
"""

from __future__ import annotations

import numpy as np

#: Canonical image resolution: CANON_OVERSAMPLE x the view's own largest corner spacing
#: per square (so that the resampling loses nothing the view holds), kept within
#: CANON_MIN_PX_PER_SQUARE - CANON_MAX_PX_PER_SQUARE.
CANON_OVERSAMPLE = 1.0
CANON_MIN_PX_PER_SQUARE = 40
CANON_MAX_PX_PER_SQUARE = 400
#: Resampling ("linear", "cubic" or "lanczos"); chosen by corner error against synthetic
#: truth (benchmarks/bench_corners.py, benchmarks/README.md).
CANON_INTERP = "linear"
_INTERP = {"linear": 1, "cubic": 2, "lanczos": 4}  # cv2.INTER_LINEAR, INTER_CUBIC, INTER_LANCZOS4

#: cornerSubPix half window in the canonical image, as a share of the square there
#: (chosen as CANON_INTERP).
CANON_WINDOW_SHARE = 0.3

#: Refinement rounds (resample, refine, calibrate again).
REFINE_ROUNDS = 3


def _spacing_px(corners_px: np.ndarray, pattern: tuple[int, int]) -> float:
    g = corners_px.reshape(pattern[1], pattern[0], 2)
    return float(max(np.linalg.norm(np.diff(g, axis=1), axis=2).max(),
                     np.linalg.norm(np.diff(g, axis=0), axis=2).max()))


def refine_view(gray_u8: np.ndarray, corners_px: np.ndarray, pattern: tuple[int, int], square_mm: float,
                camera_matrix: np.ndarray, dist_coeffs: np.ndarray, rvec, tvec,
                origin_px: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Refine one view's corners on its fronto-parallel board image.

    Parameters
    ----------
    gray_u8 : numpy.ndarray
        The view (or a crop of it starting at ``origin_px``), uint8.
    corners_px : numpy.ndarray
        (N, 2) current corners in full-view pixels, in the order of the board's object points.
    pattern : tuple of int
        Inner corners (cols, rows).
    square_mm : float
        Square size, mm.
    camera_matrix, dist_coeffs : numpy.ndarray
        The current camera (OpenCV model).
    rvec, tvec : array_like
        The view's current board pose.
    origin_px : tuple of float
        Full-view pixel of the crop's pixel (0, 0).

    Returns
    -------
    numpy.ndarray
        (N, 2) refined corners, full-view pixels.
    """
    import cv2

    cols, rows = pattern
    s = float(np.clip(CANON_OVERSAMPLE * _spacing_px(corners_px, pattern),
                      CANON_MIN_PX_PER_SQUARE, CANON_MAX_PX_PER_SQUARE))
    px_per_mm = s / square_mm
    # canonical image: the inner corners plus half a square around them (the window stays on the board)
    margin = 0.5 * s
    w = int(np.ceil((cols - 1) * s + 2 * margin)) + 1
    h = int(np.ceil((rows - 1) * s + 2 * margin)) + 1
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    X = (u - margin) / px_per_mm
    Y = (v - margin) / px_per_mm
    obj = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)
    img, _ = cv2.projectPoints(obj, np.asarray(rvec, np.float64), np.asarray(tvec, np.float64),
                               camera_matrix, dist_coeffs)
    img = img.reshape(h, w, 2)
    map_x = (img[..., 0] - origin_px[0]).astype(np.float32)
    map_y = (img[..., 1] - origin_px[1]).astype(np.float32)
    canon = cv2.remap(gray_u8, map_x, map_y, _INTERP[CANON_INTERP], borderMode=cv2.BORDER_REPLICATE)
    # where the current corners are in the canonical image: their plane points under the current pose
    from .geometry import board_object_points

    grid = board_object_points(cols, rows, square_mm)[:, :2] * px_per_mm + margin
    start = _to_canonical(corners_px, camera_matrix, dist_coeffs, rvec, tvec, px_per_mm, margin)
    half = max(2, int(round(CANON_WINDOW_SHARE * s)))
    ref = cv2.cornerSubPix(canon, np.ascontiguousarray(start, np.float32).reshape(-1, 1, 2), (half, half), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 60, 1e-4)).reshape(-1, 2)
    ref = ref.astype(np.float64)
    # a corner that wandered off by more than a quarter square keeps its detected position
    bad = np.linalg.norm(ref - grid, axis=1) > 0.25 * s
    XY = (ref - margin) / px_per_mm
    back, _ = cv2.projectPoints(np.concatenate([XY, np.zeros((len(XY), 1))], 1),
                                np.asarray(rvec, np.float64), np.asarray(tvec, np.float64),
                                camera_matrix, dist_coeffs)
    out = back.reshape(-1, 2)
    out[bad] = corners_px[bad]
    return out


def _to_canonical(corners_px, K, D, rvec, tvec, px_per_mm, margin):
    """View pixels -> canonical pixels (the board plane under the pose, scaled)."""
    import cv2

    R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64))
    t = np.asarray(tvec, np.float64).reshape(3)
    Hp = np.column_stack([R[:, 0], R[:, 1], t])
    n = cv2.undistortPoints(corners_px.reshape(-1, 1, 2).astype(np.float64), K, D,
                            criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)).reshape(-1, 2)
    q = np.linalg.solve(Hp, np.concatenate([n, np.ones((len(n), 1))], 1).T).T
    XY = q[:, :2] / q[:, 2:3]
    return XY * px_per_mm + margin


def calibrate_refined(obj: np.ndarray, corner_sets: list[np.ndarray], crops: list[tuple[np.ndarray, tuple]],
                      pattern: tuple[int, int], square_mm: float, size: tuple[int, int], flags: int = 0,
                      rounds: int = REFINE_ROUNDS):
    """calibrateCameraExtended on the corners, then ``rounds`` times: refine every view's
    corners on its board plane (:func:`refine_view`) and calibrate again.

    Parameters
    ----------
    obj : numpy.ndarray
        (N, 3) board object points, mm.
    corner_sets : list of numpy.ndarray
        (N, 2) detected corners per view, px.
    crops : list of (numpy.ndarray, tuple)
        Per view: the uint8 image (or a crop holding the board) and the crop's origin in px.
    pattern, square_mm, size, flags
        Board, square (mm), image size (w, h, px) and OpenCV calibration flags.
    rounds : int
        Refinement rounds; 0 calibrates once on the corners as given.

    Returns
    -------
    tuple
        (calibrateCameraExtended's return tuple, the refined corner sets).
    """
    import cv2

    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    objs = [obj.astype(np.float32)] * len(corner_sets)

    def run(cs):
        return cv2.calibrateCameraExtended(objs, [c.astype(np.float32).reshape(-1, 1, 2) for c in cs], size,
                                           None, None, flags=flags, criteria=crit)

    sets = [np.asarray(c, np.float64) for c in corner_sets]
    ret = run(sets)
    for _ in range(rounds):
        K, D, rvecs, tvecs = ret[1], ret[2], ret[3], ret[4]
        sets = [refine_view(img, c, pattern, square_mm, K, D, rv, tv, org)
                for c, (img, org), rv, tv in zip(sets, crops, rvecs, tvecs)]
        ret = run(sets)
    return ret, sets


def board_crop(gray_u8: np.ndarray, corners_px: np.ndarray, pattern: tuple[int, int]):
    """The part of the view holding the board (corners plus 1.5 corner spacings), and its origin (px)."""
    s = _spacing_px(corners_px, pattern)
    h, w = gray_u8.shape
    x0 = int(max(0, np.floor(corners_px[:, 0].min() - 1.5 * s)))
    y0 = int(max(0, np.floor(corners_px[:, 1].min() - 1.5 * s)))
    x1 = int(min(w, np.ceil(corners_px[:, 0].max() + 1.5 * s) + 1))
    y1 = int(min(h, np.ceil(corners_px[:, 1].max() + 1.5 * s) + 1))
    return np.ascontiguousarray(gray_u8[y0:y1, x0:x1]), (float(x0), float(y0))

"""Iterative refinement of the board corners on the board's own plane.

After a first calibration, every view is looked at on the board's own plane (through the
current camera and that view's pose: undistorted and unprojected), where each corner is
an undistorted, square, symmetric saddle. The corners are refined there, mapped back
into the view through the same camera and pose (so the mapping back is the exact
inverse of the sampling, however wrong the model still is), and the camera is
calibrated again; repeated a few times. This removes the bias that lens distortion and perspective give to a corner
refined in the view itself (Datta, Kim & Kanade 2009, "Accurate camera calibration
using iterative refinement of control points").

Two refinements on the board plane:

- ``"symmetry"`` (the default, :func:`refine_view_symmetric`): a checkerboard is point
  symmetric about each of its corners, and so is its image under any blur with a
  symmetric PSF and any locally affine mapping. Sample pairs at board points c + s and
  c - s around each corner (a square window of SYM_HALF_SHARE of a square), map them
  into the view through the current camera and pose, and move c on the board plane
  until the two samples agree (Gauss-Newton on sum (I(c + s) - I(c - s))^2, with a
  linear gain across the window for shading; the feature refinement of Schoeps, Larsson,
  Pollefeys & Sattler 2020, "Why having 10,000 parameters in your camera model is better
  than twelve", with the local homography given by the camera model). It uses every
  pixel of the window rather than the gradients' orthogonality alone.
- ``"subpix"`` (:func:`refine_view`): resample the view into a fronto-parallel image and
  run cornerSubPix there.

    refine_view_symmetric -> one view's corners, point-symmetry fit on its board plane
    refine_view           -> one view's corners, cornerSubPix on its fronto-parallel image
    calibrate_refined     -> calibrateCameraExtended, refined corners, repeated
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

#: Refinement rounds (refine, calibrate again).
REFINE_ROUNDS = 3

#: Refinement method: "symmetry" (:func:`refine_view_symmetric`) or "subpix" (:func:`refine_view`),
#: chosen by corner error against synthetic truth (benchmarks/bench_corners.py, benchmarks/README.md).
REFINE_METHOD = "symmetry"
#: Symmetry window half size as a share of the square (on the board plane), and the most
#: sample pairs per corner (the window's grid is about one view pixel apart, coarser when
#: that would exceed this).
SYM_HALF_SHARE = 0.6
#: The first fit's window (a share of the square), before the full window with robust weights,
#: and the robust weights' scale (Tukey's biweight) as a share of the local black-white contrast.
SYM_START_SHARE = 0.3
SYM_ROBUST_SHARE = 0.7
SYM_MAX_PAIRS = 900
SYM_START_PAIRS = 300
SYM_ITERATIONS = 10
#: A corner whose last Gauss-Newton step still moved it this far (view px) did not converge.
SYM_CONVERGED_PX = 0.05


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


def _board_points(corners_px, K, D, rvec, tvec) -> np.ndarray:
    """View pixels -> board plane points (mm) under the camera and pose."""
    return _to_canonical(corners_px, K, D, rvec, tvec, 1.0, 0.0)


def _sample(img: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of the float32 image at (M, 2) pixel positions (edge pixels beyond)."""
    import cv2

    n = len(pts)
    cols = 1024
    m = np.zeros((-(-n // cols) * cols, 2), np.float32)
    m[:n] = pts
    out = cv2.remap(img, m[:, 0].reshape(-1, cols), m[:, 1].reshape(-1, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.ravel()[:n]


def _poly_terms(u: np.ndarray, degree: int = 4) -> np.ndarray:
    """The monomials x^i y^j, i + j <= degree, of (M, 2) points, by degree: 1, x, y, x^2, xy, y^2, ..."""
    x, y = u[:, 0], u[:, 1]
    return np.column_stack([x ** (d - j) * y**j for d in range(degree + 1) for j in range(d + 1)])


def refine_view_symmetric(gray_u8: np.ndarray, corners_px: np.ndarray, pattern: tuple[int, int], square_mm: float,
                          camera_matrix: np.ndarray, dist_coeffs: np.ndarray, rvec, tvec,
                          origin_px: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Refine one view's corners by the board's point symmetry about each corner.

    For every corner c (on the board plane, mm) the view is sampled at the images of
    c + s and c - s for a grid of offsets s in a square window of ``SYM_HALF_SHARE`` of a
    square, through the current camera and pose; c and a linear gain g across the window
    are found by Gauss-Newton on ``sum_s (I(c + s) - I(c - s) - (g . s) (I(c + s) + I(c - s)))^2``.
    An error of the camera or pose that is locally affine leaves the fit unbiased (an
    affine map keeps a point-symmetric pattern point-symmetric about the same point).

    Parameters
    ----------
    gray_u8, corners_px, pattern, square_mm, camera_matrix, dist_coeffs, rvec, tvec, origin_px
        As :func:`refine_view`.

    Returns
    -------
    numpy.ndarray
        (N, 2) refined corners, full-view pixels; a corner whose fit moved it by more than a
        quarter square, or did not converge, keeps its given position.
    """
    import cv2

    K = np.asarray(camera_matrix, np.float64)
    D = np.asarray(dist_coeffs, np.float64)
    R = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3))[0]
    t = np.asarray(tvec, np.float64).reshape(3)
    org = np.asarray(origin_px, np.float64)

    def project(P):
        p, _ = cv2.projectPoints(np.column_stack([P, np.zeros(len(P))]), R, t, K, D)
        return p.reshape(-1, 2) - org

    corners_px = np.asarray(corners_px, np.float64).reshape(-1, 2)
    XY = _board_points(corners_px, K, D, rvec, tvec)
    N = len(XY)
    img = gray_u8.astype(np.float32)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=1, scale=0.5)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=1, scale=0.5)
    # each corner's map from board offsets (mm) to view pixels: a polynomial of degree 4 fitted to
    # a 7 x 7 stencil projected through the camera (instead of projecting every sample)
    reach = 1.1 * SYM_HALF_SHARE * square_mm
    g7 = np.linspace(-1.0, 1.0, 7)
    st = np.column_stack([a.ravel() for a in np.meshgrid(g7, g7)])
    mono = _poly_terms(st)
    pts = project((XY[:, None] + reach * st[None]).reshape(-1, 2)).reshape(N, len(st), 2)
    coef = np.linalg.pinv(mono) @ pts  # (N, 15, 2)
    J = coef[:, 1:3, :].transpose(0, 2, 1) / reach  # (N, 2 px, 2 mm): the linear terms
    px_per_mm = float(np.linalg.svd(J, compute_uv=False)[:, 0].max())

    def fit(half_mm, delta, gain, robust):
        # the offsets: a grid about one view pixel apart (at the view's largest scale), one of each +-s pair
        cap = SYM_MAX_PAIRS if robust else SYM_START_PAIRS
        n_side = int(min(np.ceil(half_mm * px_per_mm), np.floor(np.sqrt(2 * cap) / 2)))
        g = np.linspace(-half_mm, half_mm, 2 * max(n_side, 3) + 1)
        sx, sy = np.meshgrid(g, g)
        off = np.column_stack([sx.ravel(), sy.ravel()])
        off = off[np.arange(len(off)) > len(off) // 2]  # the grid's second half: no centre, one of each pair
        M = len(off)
        # sample positions at the board points XY +- off (moved by J delta while delta changes)
        base = np.stack([_poly_terms(off / reach) @ coef, _poly_terms(-off / reach) @ coef])  # (2, N, M, 2)
        on = off / half_mm
        moved_px = np.full(N, np.inf)  # the last step, view px
        contrast = None
        for _ in range(SYM_ITERATIONS):
            pts = (base + (J @ delta[..., None])[None, :, None, :, 0]).reshape(-1, 2)
            v = _sample(img, pts).reshape(2, N, M)
            grad = np.stack([_sample(gx, pts), _sample(gy, pts)], -1).reshape(2, N, M, 2)
            total = v[0] + v[1]
            r = v[0] - v[1] - (gain @ on.T) * total
            A = np.concatenate([(grad[0] - grad[1]) @ J, -on[None] * total[..., None]], 2)
            if robust:
                # Tukey's biweight: samples whose partner differs by a good part of the black-white
                # contrast are not a mirror image (an outer square cut short, glare, an occluder)
                if contrast is None:
                    q = np.percentile(v.transpose(1, 0, 2).reshape(N, -1), [5, 95], axis=1)
                    contrast = np.maximum(q[1] - q[0], 1.0)
                u = r / (SYM_ROBUST_SHARE * contrast[:, None])
                w = np.where(np.abs(u) < 1, (1 - u**2) ** 2, 0.0)
            else:
                w = np.ones_like(r)
            Aw = A * w[..., None]
            H = Aw.transpose(0, 2, 1) @ A + 1e-9 * np.eye(4)
            step = np.linalg.solve(H, -(Aw.transpose(0, 2, 1) @ r[..., None]))[..., 0]
            delta = delta + step[:, :2]
            gain = gain + step[:, 2:]
            moved_px = np.linalg.norm((J @ step[:, :2, None])[..., 0], axis=1)
            if moved_px.max() < 1e-3:
                break
        return delta, gain, moved_px

    # a small window first (clear of an outer square cut short), then the full window, robustly
    delta, gain, moved_px = fit(SYM_START_SHARE * square_mm, np.zeros((N, 2)), np.zeros((N, 2)), False)
    delta, gain, moved_px = fit(SYM_HALF_SHARE * square_mm, delta, gain * (SYM_HALF_SHARE / SYM_START_SHARE), True)
    out = project(XY + delta) + org
    bad = ~np.isfinite(out).all(1) | (np.linalg.norm(delta, axis=1) > 0.25 * square_mm) | ~(moved_px < SYM_CONVERGED_PX)
    out[bad] = corners_px[bad]
    return out


def refine_corners(gray_u8, corners_px, pattern, square_mm, camera_matrix, dist_coeffs, rvec, tvec,
                   origin_px=(0.0, 0.0), method: str | None = None) -> np.ndarray:
    """One view's corners refined on its board plane by ``method`` ("symmetry" or "subpix";
    default REFINE_METHOD); arguments as :func:`refine_view`."""
    method = method or REFINE_METHOD
    if method == "symmetry":
        f = refine_view_symmetric
    elif method == "subpix":
        f = refine_view
    else:
        raise ValueError(f"unknown corner refinement {method!r} (choose 'symmetry' or 'subpix')")
    return f(gray_u8, corners_px, pattern, square_mm, camera_matrix, dist_coeffs, rvec, tvec, origin_px)


def calibrate_refined(obj: np.ndarray, corner_sets: list[np.ndarray], crops: list[tuple[np.ndarray, tuple]],
                      pattern: tuple[int, int], square_mm: float, size: tuple[int, int], flags: int = 0,
                      rounds: int = REFINE_ROUNDS, method: str | None = None):
    """calibrateCameraExtended on the corners, then ``rounds`` times: refine every view's
    corners on its board plane (:func:`refine_corners`) and calibrate again.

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
    method : str, optional
        "symmetry" or "subpix" (:func:`refine_corners`); default REFINE_METHOD.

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
        sets = [refine_corners(img, c, pattern, square_mm, K, D, rv, tv, org, method)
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

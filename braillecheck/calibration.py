"""Camera calibration (Zhang's method via OpenCV) and the inspection plane.

    detect_board  -> sub-pixel inner corners of one view
    calibrate     -> CalibrationResult (camera model, errors, quality verdict)
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .calib_refine import REFINE_ROUNDS, board_crop, calibrate_refined, refine_corners
from .camera import CameraModel
from .errors import BrailleCheckError
from .fileio import collect_images, image_size, read_gray
from .geometry import board_object_points, rotation_z
from .options import bad_value

#: Detection runs on a copy no larger than this (pixels, long side); corners are
#: then refined at full resolution. Keeps 12 MP views fast.
DETECT_MAX_SIDE_PX = 2000


def parse_board(spec: str) -> tuple[int, int]:
    """'9x6' -> (9, 6): inner corners along the columns and rows, as OpenCV's patternSize."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(spec))
    if not m:
        raise bad_value("board", spec, "expected COLSxROWS of inner corners, e.g. 9x6")
    cols, rows = int(m.group(1)), int(m.group(2))
    if cols < 2 or rows < 2:
        raise bad_value("board", spec, "a board needs at least 2x2 inner corners")
    if cols > 200 or rows > 200:
        raise bad_value("board", spec, "more than 200 corners per side is not a real board")
    return cols, rows


def to_u8(gray: np.ndarray) -> np.ndarray:
    return np.clip(np.round(gray * 255), 0, 255).astype(np.uint8)


#: cornerSubPix half window as a share of the smallest corner spacing (and its limits, px).
#: Chosen by corner error against synthetic truth (benchmarks/bench_corners.py): the
#: error falls as the window grows up to 0.4 of the spacing, for moderate and strong
#: distortion alike; the window must stay clear of the next corner.
SUBPIX_WINDOW_SHARE = 0.4
SUBPIX_HALF_PX = (2, 25)


def detect_board(gray_u8: np.ndarray, pattern: tuple[int, int]) -> tuple[np.ndarray | None, str]:
    """Inner corners (N, 2) in full-resolution pixels, or (None, reason).

    Found on a copy of at most DETECT_MAX_SIDE_PX (findChessboardCornersSB; then SB with
    CALIB_CB_EXHAUSTIVE; then the classic detector for views SB cannot find), then refined
    at full resolution by cornerSubPix with a window of SUBPIX_WINDOW_SHARE of the corner
    spacing."""
    import cv2

    h, w = gray_u8.shape
    scale = min(1.0, DETECT_MAX_SIDE_PX / max(h, w))
    small = gray_u8 if scale == 1.0 else cv2.resize(gray_u8, (round(w * scale), round(h * scale)),
                                                    interpolation=cv2.INTER_AREA)
    sx, sy = small.shape[1] / w, small.shape[0] / h
    attempts = (
        ("sb", lambda: cv2.findChessboardCornersSB(small, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)),
        ("sb-exhaustive", lambda: cv2.findChessboardCornersSB(
            small, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY)),
        ("classic", lambda: cv2.findChessboardCorners(
            small, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)),
    )
    for method, attempt in attempts:  # noqa: B007 (method is returned: the detector that found the board)
        ok, corners = attempt()
        if ok:
            break
    else:
        return None, "board not found"
    c = corners.reshape(-1, 2).astype(np.float64)
    c[:, 0] = (c[:, 0] + 0.5) / sx - 0.5
    c[:, 1] = (c[:, 1] + 0.5) / sy - 0.5
    grid = c.reshape(pattern[1], pattern[0], 2)
    spacing = min(np.linalg.norm(np.diff(grid, axis=1), axis=2).min(),
                  np.linalg.norm(np.diff(grid, axis=0), axis=2).min())
    half = int(np.clip(spacing * SUBPIX_WINDOW_SHARE, *SUBPIX_HALF_PX))
    refined = cv2.cornerSubPix(gray_u8, c.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 60, 1e-4))
    c = refined.reshape(-1, 2).astype(np.float64)
    return c, method



#: the quick look at a view for the board is on a copy at most this many pixels on its longer side
BOARD_CHECK_SIDE_PX = 1000


def board_in_view(gray: np.ndarray, pattern: tuple[int, int]) -> bool:
    """Whether the checkerboard of `pattern` (inner corners, columns x rows) is in the grey view `gray`
    (float in [0, 1] or 8-bit): the reference view or a calibration view given to ``inspect`` by mistake.
    A quick look (OpenCV's classic detector with its fast check, on a copy of at most
    :data:`BOARD_CHECK_SIDE_PX`: 5-20 ms; findChessboardCornersSB took 0.2-0.3 s on views without a board): the
    board need not be found to the corner, only seen."""
    import cv2

    g = np.asarray(gray)
    u8 = g if g.dtype == np.uint8 else np.clip(np.asarray(g, np.float32) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    h, w = u8.shape[:2]
    scale = min(1.0, BOARD_CHECK_SIDE_PX / max(h, w))
    small = u8 if scale == 1.0 else cv2.resize(u8, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
    ok, _ = cv2.findChessboardCorners(small, tuple(int(v) for v in pattern), flags=cv2.CALIB_CB_FAST_CHECK
                                      | cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    return bool(ok)

@dataclass
class ViewResult:
    path: str
    used: bool
    reason: str = ""
    corners_px: np.ndarray | None = None
    rms_px: float | None = None
    method: str = ""


@dataclass
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes
    ----------
    camera : CameraModel
        The calibrated camera (with the inspection plane when a reference view was given).
    views : list of ViewResult
        Every view, used or not and why.
    std_intrinsics : dict
        Standard deviations of the intrinsics (pixels).
    coverage : numpy.ndarray
        10 x 10 counts of corners per frame cell.
    verdict : list of tuple
        (check, ok, detail) of each quality check.
    warnings : list of str
    """

    camera: CameraModel
    views: list[ViewResult]
    std_intrinsics: dict
    coverage: np.ndarray  # 10 x 10 counts of corners per frame cell
    verdict: list[tuple[str, bool, str]]  # (check, ok, detail)
    warnings: list[str] = field(default_factory=list)
    reference: dict | None = None
    pattern: tuple[int, int] = (0, 0)
    square_mm: float = 0.0

    @property
    def ok(self) -> bool:
        return all(ok for _, ok, _ in self.verdict)

    def summary(self) -> dict:
        K = self.camera.camera_matrix
        out = {
            "rms_px": self.camera.rms_px,
            "fx_px": K[0, 0], "fy_px": K[1, 1], "cx_px": K[0, 2], "cy_px": K[1, 2],
            "distortion": self.camera.dist_coeffs.tolist(),
            "std": self.std_intrinsics,
            "views_used": sum(v.used for v in self.views),
            "views_total": len(self.views),
            "rejected": {v.path: v.reason for v in self.views if not v.used},
            "verdict": [{"check": c, "ok": ok, "detail": d} for c, ok, d in self.verdict],
            "warnings": self.warnings,
        }
        if self.reference:
            out["reference"] = self.reference
        return out


_STD_NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]


def calibration_flags(radial_terms: int = 3, tangential: bool = True, fix_aspect: bool = False,
                      rational: bool = False) -> int:
    import cv2

    if radial_terms not in (1, 2, 3):
        raise bad_value("radial_terms", radial_terms, "choose 1, 2 or 3 radial terms")
    flags = 0
    if rational:
        flags |= cv2.CALIB_RATIONAL_MODEL
    if radial_terms <= 2:
        flags |= cv2.CALIB_FIX_K3
    if radial_terms <= 1:
        flags |= cv2.CALIB_FIX_K2
    if not tangential:
        flags |= cv2.CALIB_ZERO_TANGENT_DIST
    if fix_aspect:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
    return flags


def _coverage(all_corners: list[np.ndarray], size: tuple[int, int], n: int = 10) -> np.ndarray:
    w, h = size
    cov = np.zeros((n, n), dtype=int)
    for c in all_corners:
        ix = np.clip((c[:, 0] / w * n).astype(int), 0, n - 1)
        iy = np.clip((c[:, 1] / h * n).astype(int), 0, n - 1)
        np.add.at(cov, (iy, ix), 1)
    return cov


def calibrate(views, pattern: tuple[int, int], square_mm: float, *, reference=None, flags: int = 0,
              progress=None, min_views: int = 3, plane_offset_mm: float = 0.0,
              refine_rounds: int = REFINE_ROUNDS) -> CalibrationResult:
    """Calibrate a camera from checkerboard views (Zhang's method), and its inspection plane.

    Parameters
    ----------
    views : list
        View images: files, folders or globs.
    pattern : tuple of int
        Inner corners (cols, rows), as OpenCV's patternSize.
    square_mm : float
        Square size, mm.
    reference : str or pathlib.Path, optional
        A view of the board lying flat where the sheets will lie: defines the inspection plane.
    flags : int
        OpenCV calibration flags (:func:`calibration_flags`).
    progress : callable, optional
        ``progress(i, n, name)`` per view.
    min_views : int
        Views with a board needed.
    plane_offset_mm : float
        The sheet's surface above the reference board's surface (negative: below), mm; stored
        with the plane and used when rectifying.
    refine_rounds : int, optional
        Rounds of corner refinement on each view's fronto-parallel board image, each
        followed by a new calibration (:mod:`braillecheck.calib_refine`); default
        ``calib_refine.REFINE_ROUNDS`` (3, chosen by accuracy against synthetic truth,
        ``benchmarks/bench_corners.py``); 0: the corners as detected.
        The reference view's corners get the same rounds.

    Returns
    -------
    CalibrationResult
        The camera (``.camera``, save with ``.camera.save(path)``), every view's outcome, and a
        verdict on the calibration's quality.
    """
    import cv2

    if not (square_mm > 0) or not math.isfinite(square_mm):
        raise bad_value("square_mm", square_mm, "the square size must be a positive number of mm")
    paths = collect_images(views)
    if not paths:
        raise BrailleCheckError("no calibration views given")
    cols, rows = pattern
    # the reference view's board found first: a reference without it fails before the views' long work
    ref_view = _reference_board(reference, pattern) if reference is not None else None
    obj = board_object_points(cols, rows, square_mm, np.float32)
    results: list[ViewResult] = []
    crops: dict[int, tuple] = {}  # id(ViewResult) -> (board crop of the view, its origin px)
    # views must share one image size; a minority of odd-sized views is set aside, a tie is an error
    sizes = {}
    for p in paths:
        if p.is_dir():
            raise BrailleCheckError(f"{p}: is a folder, expected a view image")
        sizes[p] = image_size(p) if p.exists() else None
    counts: dict = {}
    for sz in sizes.values():
        if sz is not None:
            counts[sz] = counts.get(sz, 0) + 1
    ranked = sorted(counts.items(), key=lambda kv: -kv[1])
    if len(ranked) > 1 and ranked[0][1] == ranked[1][1]:
        listing = ", ".join(f"{w}x{h} px ({n} views)" for (w, h), n in ranked)
        raise BrailleCheckError(f"the views have different sizes ({listing}); "
                                "all views must come from one camera setting")
    size = ranked[0][0] if ranked else None
    for i, p in enumerate(paths):
        if sizes[p] is not None and sizes[p] != size:
            w, h = sizes[p]
            results.append(ViewResult(str(p), False,
                                      f"image is {w}x{h} px, the other views are {size[0]}x{size[1]} px"))
        else:
            gray = read_gray(p, "view")
            size = size or (gray.shape[1], gray.shape[0])
            corners, method = detect_board(to_u8(gray), pattern)
            if corners is None:
                results.append(ViewResult(str(p), False, f"{cols}x{rows} board not found"))
            else:
                results.append(ViewResult(str(p), True, corners_px=corners, method=method))
                crops[id(results[-1])] = board_crop(to_u8(gray), corners, pattern)
        if progress:
            progress(i + 1, len(paths), p.name)
    used = [r for r in results if r.used]
    if not used:
        raise BrailleCheckError(f"the {cols}x{rows} board was not found in any of the {len(paths)} views "
                                "(check --board: it counts inner corners)")
    if len(used) < min_views:
        raise BrailleCheckError(f"the {cols}x{rows} board was found in only {len(used)} of the {len(paths)} view(s); "
                                f"calibration needs at least {min_views} (10 or more recommended; check --board too: "
                                f"it counts inner corners)")

    rounds = int(refine_rounds)

    def run(rs, rounds=0):
        ret, sets = calibrate_refined(obj, [r.corners_px for r in rs], [crops[id(r)] for r in rs], pattern,
                                      square_mm, size, flags, rounds)
        return ret, sets

    ret, _ = run(used)
    # reject views whose error is far above the others, and calibrate again
    errs = np.asarray(ret[7]).ravel()
    med = float(np.median(errs))
    bad = [r for r, e in zip(used, errs) if e > max(3.0 * med, med + 0.3)]
    if bad and len(used) - len(bad) >= min_views:
        for r, e in zip(used, errs):
            if r in bad:
                r.used = False
                r.reason = f"outlier: view error {e:.2f} px vs median {med:.2f} px"
        used = [r for r in used if r.used]
    if rounds or bad:
        ret, sets = run(used, rounds)
        for r, c in zip(used, sets):
            r.corners_px = c
    rms, K, D, rvecs, tvecs, std_in, _std_ex, per_view = ret
    for r, e in zip(used, np.asarray(per_view).ravel()):
        r.rms_px = float(e)
    std = np.asarray(std_in).ravel()
    from .uncertainty import JACKKNIFE_MIN_VIEWS, honest_intrinsics, intrinsics_covariance, jackknife_intrinsics

    cov_in, _ = intrinsics_covariance(obj, [r.corners_px for r in used], K, D.ravel(), rvecs, tvecs, flags)
    # the corners' errors are not independent on real views: the spread over the views, where wider, is stated
    jk = None
    if len(used) >= JACKKNIFE_MIN_VIEWS:
        try:
            jk = jackknife_intrinsics(obj, [r.corners_px for r in used], size, K, D, flags)
        except cv2.error as exc:  # a set of one view less that OpenCV cannot solve: said, the analytic kept
            u_method = f"analytic only (a calibration without one of the views failed: {str(exc).strip()[-80:]})"
        else:
            if not np.all(np.isfinite(jk)):
                jk, u_method = None, "analytic only (a calibration without one of the views did not converge)"
    if jk is not None:
        cov_in, std, widened = honest_intrinsics(cov_in, std, jk)
        u_method = (f"analytic, widened to the leave-one-view-out spread ({len(used)} views; "
                    f"sd x {widened.min():.2f}-{widened.max():.2f})")
    elif len(used) < JACKKNIFE_MIN_VIEWS:
        u_method = f"analytic only (fewer than {JACKKNIFE_MIN_VIEWS} views for the leave-one-view-out spread)"
    std_d = {f"{n}_std": float(v) for n, v in zip(_STD_NAMES, std)}

    # ill-posed sets: all boards nearly parallel to each other leave the focal length undetermined
    normals = np.array([cv2.Rodrigues(rv)[0][:, 2] for rv in rvecs])
    spread = max(math.degrees(math.acos(np.clip(abs(a @ b), -1, 1))) for a in normals for b in normals)
    if spread < 5.0:
        raise BrailleCheckError(
            f"ill-posed view set: all {len(used)} boards are within {spread:.1f} deg of each other; "
            "tilt the board by 20-40 deg in different directions")

    cov = _coverage([r.corners_px for r in used], size)
    verdict = []
    verdict.append(("rms", bool(rms < 0.5), f"RMS reprojection error {rms:.3f} px (limit 0.5 px)"))
    for name, idx, val in (("fx", 0, K[0, 0]), ("fy", 1, K[1, 1]), ("cx", 2, K[0, 2]), ("cy", 3, K[1, 2])):
        rel = 1.96 * std[idx] / abs(val) if val else float("inf")
        verdict.append((f"{name}_uncertainty", bool(rel < 0.05),
                        f"{name} = {val:.2f} px +- {1.96 * std[idx]:.2f} (95 %), {rel * 100:.2f} % (limit 5 %)"))
    verdict.append(("views", len(used) >= 8, f"{len(used)} views used (8 or more needed, 10-20 best)"))
    outer = np.concatenate([cov[0, :], cov[-1, :], cov[1:-1, 0], cov[1:-1, -1]])
    covered = float((cov > 0).mean())
    warnings = []
    if (outer > 0).mean() < 0.5:
        warnings.append(f"corners reached only {int((outer > 0).sum())} of the {outer.size} outer cells of the frame: "
                        "distortion near the image border is extrapolated; add views with the board near the edges")
    verdict.append(("coverage", bool(covered >= 0.5),
                    f"corners covered {covered * 100:.0f} % of a 10x10 grid of the frame"))
    if len(used) < 8:
        warnings.append(f"only {len(used)} views used; 10-20 views give a more reliable calibration")
    missed = sum(r.reason.endswith("board not found") for r in results if not r.used)
    if missed * 2 > len(results):  # most views without the board: most often the board's size is given wrong
        warnings.append(f"the {cols}x{rows} board was not found in {missed} of the {len(results)} views: is --board "
                        f"right? It counts the inner corners, columns x rows (a board of 10 x 7 squares is 9x6); "
                        f"the views where a {cols}x{rows} board was found may hold part of a larger one")

    meta = {
        "calibration_time": _dt.datetime.now().isoformat(timespec="seconds"),
        "board_width": cols, "board_height": rows, "square_size_mm": float(square_mm),
        "calibration_flags": int(flags), "n_views": len(used),
        "per_view_reprojection_errors": [float(r.rms_px) for r in used],
        "std_deviations_intrinsics": std,
        "intrinsics_uncertainty": u_method,
        "views_used": [os.path.basename(r.path) for r in used],
        "views_rejected": [f"{os.path.basename(r.path)}: {r.reason}" for r in results if not r.used],
    }
    meta["intrinsics_covariance"] = cov_in
    camera = CameraModel(size[0], size[1], K, D.ravel(), rms_px=float(rms), meta=meta)
    result = CalibrationResult(camera, results, std_d, cov, verdict, warnings, pattern=pattern, square_mm=square_mm)
    if reference is not None:
        result.reference = set_reference_plane(camera, reference, pattern, square_mm, plane_offset_mm, rounds,
                                               found=ref_view)
    return result


def _upright_plane(camera: CameraModel, rvec, tvec):
    """Turn the plane frame by a multiple of 90 deg about its normal so that its X axis
    runs to the right and its Y axis down in the image (whichever corner the detector
    started from). The rectified image is then upright as the camera sees the sheet."""
    import cv2

    R, _ = cv2.Rodrigues(rvec)
    p0 = _project(camera, R, tvec, np.zeros(2))
    px = _project(camera, R, tvec, np.array([1.0, 0.0]))
    ang = np.degrees(np.arctan2(px[1] - p0[1], px[0] - p0[0]))
    k = int(np.round(ang / 90.0)) % 4
    if k:
        R = R @ rotation_z(-np.radians(90.0 * k))
    rv, _ = cv2.Rodrigues(R)
    return rv


def _project(camera: CameraModel, R, tvec, xy):
    import cv2

    obj = np.array([[xy[0], xy[1], 0.0]])
    rv, _ = cv2.Rodrigues(R)
    p, _ = cv2.projectPoints(obj, rv, np.asarray(tvec, float), camera.camera_matrix, camera.dist_coeffs)
    return p.reshape(2)


def _reference_board(reference, pattern) -> tuple[np.ndarray, np.ndarray]:
    """The reference view (grey, 0-1) and its board's corners (px); a view without the board is an error."""
    p = Path(reference)
    gray = read_gray(p, "reference view")
    corners, _ = detect_board(to_u8(gray), pattern)
    if corners is None:
        raise BrailleCheckError(f"{p}: the {pattern[0]}x{pattern[1]} board was not found in the reference view "
                                "(check --board: it counts inner corners; the reference is looked at first)")
    return gray, corners


def set_reference_plane(camera: CameraModel, reference, pattern, square_mm: float,
                        plane_offset_mm: float = 0.0, refine_rounds: int = 0, found=None) -> dict:
    """Find the board in the reference view and store its pose as the inspection plane.

    plane_offset_mm: the sheet's surface above the board's surface (towards the camera), mm.
    refine_rounds: rounds of corner refinement on the board's fronto-parallel image
    (:func:`braillecheck.calib_refine.refine_corners`) before the pose is solved again.
    The pose's covariance (with the intrinsics', when the camera carries it) goes into
    camera.meta['parameter_covariance']. found: (grey view, corners) of :func:`_reference_board`
    when the caller has them already."""
    import cv2

    if not math.isfinite(plane_offset_mm) or abs(plane_offset_mm) > 100:
        raise BrailleCheckError(f"--plane-offset-mm {plane_offset_mm}: expected a few mm (the sheet's surface above "
                                "the board's surface; negative below)")

    p = Path(reference)
    gray, corners = found if found is not None else _reference_board(p, pattern)
    if (gray.shape[1], gray.shape[0]) != camera.image_size:
        raise BrailleCheckError(f"{p}: reference view is {gray.shape[1]}x{gray.shape[0]} px, "
                                f"the calibration is for {camera.image_width_px}x{camera.image_height_px} px")
    obj = board_object_points(*pattern, square_mm)
    img = corners.reshape(-1, 1, 2).astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.camera_matrix, camera.dist_coeffs, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise BrailleCheckError(f"{p}: could not compute the pose of the reference board")
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.camera_matrix, camera.dist_coeffs, rvec, tvec, crit)
    # the corners refined on the board's fronto-parallel image under this camera and pose, as the views'
    u8 = to_u8(gray)
    for _ in range(int(refine_rounds)):
        corners = refine_corners(u8, corners, pattern, square_mm, camera.camera_matrix, camera.dist_coeffs, rvec, tvec)
        img = corners.reshape(-1, 1, 2).astype(np.float64)
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.camera_matrix, camera.dist_coeffs, rvec, tvec, crit)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.camera_matrix, camera.dist_coeffs)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - corners) ** 2, axis=1))))
    R0 = cv2.Rodrigues(rvec)[0]
    rvec = _upright_plane(camera, rvec, tvec)
    camera.plane_rvec = rvec.ravel()
    camera.plane_tvec = tvec.ravel()
    camera.plane_offset_mm = float(plane_offset_mm)
    # the covariance at the upright pose: the same camera points, board points turned with the frame
    from .uncertainty import plane_covariance

    Rz = R0.T @ cv2.Rodrigues(rvec)[0]
    n_int = 4 + camera.dist_coeffs.size
    cov_int = camera.meta.get("intrinsics_covariance")
    cov_int = np.zeros((n_int, n_int)) if cov_int is None else np.asarray(cov_int, np.float64)
    camera.meta["parameter_covariance"] = plane_covariance(obj @ Rz, corners, camera.camera_matrix,
                                                           camera.dist_coeffs, rvec, tvec, cov_int)
    info = {
        "file": str(p),
        "rms_px": err,
        "tilt_deg": camera.plane_tilt_deg(),
        "px_per_mm_centre": camera.plane_scale_px_per_mm(),
        "distance_mm": float(np.linalg.norm(tvec)),
        "plane_offset_mm": float(plane_offset_mm),
    }
    camera.meta["reference_view"] = os.path.basename(str(p))
    camera.meta["reference_rms_px"] = err
    return info


def plane_only(intrinsics, reference, pattern: tuple[int, int], square_mm: float,
               plane_offset_mm: float = 0.0, refine_rounds: int = REFINE_ROUNDS) -> tuple[CameraModel, dict]:
    """An existing calibration (braillecheck, OpenCV FileStorage or ROS camera_info YAML)
    plus a reference view: the inspection plane only. Returns (camera, plane info).
    The reference corners get `refine_rounds` of refinement on the board's plane, as in
    :func:`calibrate` (the same plane as a full calibration with the same intrinsics).

    The intrinsics are taken as they are; their uncertainty is carried into the
    measurements only when the file holds `intrinsics_covariance` (braillecheck's own)."""
    from .camera import load_camera

    if not (square_mm > 0) or not math.isfinite(square_mm):
        raise BrailleCheckError(f"--square {square_mm}: the square size must be a positive number of mm")
    camera = load_camera(intrinsics)
    camera.meta.pop("parameter_covariance", None)
    had_plane = camera.has_plane
    info = set_reference_plane(camera, reference, pattern, square_mm, plane_offset_mm, refine_rounds)
    camera.meta["intrinsics_from"] = str(intrinsics)
    if "calibration_time" not in camera.meta:
        camera.meta["calibration_time"] = _dt.datetime.now().isoformat(timespec="seconds")
    info["replaced_plane"] = had_plane
    info["intrinsics_covariance"] = "intrinsics_covariance" in camera.meta
    return camera, info

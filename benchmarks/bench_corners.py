"""Checkerboard corner detection and refinement chosen by accuracy against truth.

    python benchmarks/bench_corners.py [--quick] [--cache DIR] [--real ../shared/datasets/opencv-left]
        [--part corners,window,fronto,refine,floor,calib,real] [--seeds 1,2,3] [--methods 0,5] [--refined 1,3]
        [--floor-sigma 0.06] [--floor-views 14] [--floor-draws 5] [--floor-flags 0,3]

Views are rendered with `braillecheck.synth` through a known camera (exact truth for
every corner). Parts:

1. Corner error vs truth (rms and p95, px) per method and condition: blur, noise,
   JPEG 70-95, oblique views up to 60 deg, strong distortion (k1 = -0.40), small
   (~14 px) and large (~90 px) squares.
2. Calibration from 14-view sets (``calibrateCameraExtended``, default flags) on
   held-out seeds (methods were tuned on other seeds): RMS, max undistortion-field
   error vs truth inside the corner hull, fx / fy / cx / cy error, for a moderate
   2000x1500 and a strong-distortion 2400x1800 camera, JPEG 92.
3. The refinements alone (``--part refine``): cornerSubPix on the fronto-parallel image
   against the point-symmetry fit (braillecheck.calib_refine), with the true camera and pose,
   per condition of part 1.
4. The floor (``--part floor``): the true corners of the same calibration views plus
   Gaussian noise of a given rms, calibrated with several sets of OpenCV flags: what the
   corner noise alone allows with those views, whatever the detector.

Methods marked "+ fronto refinement" start from another method's corners and refine them
on each view's fronto-parallel board image, calibrating again (braillecheck.calib_refine;
braillecheck.calibration.calibrate does this by default). The field error is also given up to a
homography of the ideal image: two cameras whose ideal images differ by a homography
(K' R K^-1) are the same camera for every measurement on a plane, so a K / distortion
trade-off costs nothing there, while the plain field error counts it.

And on OpenCV's real left*.jpg views against OpenCV's published calibration.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import time
from pathlib import Path

import cv2
import numpy as np

from braillecheck import synth as S
from braillecheck.calibration import DETECT_MAX_SIDE_PX, detect_board

PATTERN = (9, 6)

# ----------------------------------------------------------------------------- methods


def legacy(u8, pattern):
    """The pipeline before this benchmark: SB on a copy of at most 2000 px, then cornerSubPix
    at full resolution with a window of 0.3 x the corner spacing (2-25 px half size)."""
    h, w = u8.shape
    scale = min(1.0, DETECT_MAX_SIDE_PX / max(h, w))
    small = u8 if scale == 1.0 else cv2.resize(u8, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
    sx, sy = small.shape[1] / w, small.shape[0] / h
    ok, c = cv2.findChessboardCornersSB(small, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        ok, c = cv2.findChessboardCorners(small, pattern,
                                          flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            return None
    c = c.reshape(-1, 2).astype(np.float64)
    c[:, 0] = (c[:, 0] + 0.5) / sx - 0.5
    c[:, 1] = (c[:, 1] + 0.5) / sy - 0.5
    half = int(np.clip(_spacing(c, pattern) * 0.3, 2, 25))
    return _subpix(u8, c, half)


def _spacing(c, pattern):
    g = c.reshape(pattern[1], pattern[0], 2)
    return min(np.linalg.norm(np.diff(g, axis=1), axis=2).min(), np.linalg.norm(np.diff(g, axis=0), axis=2).min())


def _subpix(u8, c, half):
    r = cv2.cornerSubPix(u8, c.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1),
                         (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 60, 1e-4))
    return r.reshape(-1, 2).astype(np.float64)


SB_FLAGS = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY


def sb_acc(u8, pattern):
    ok, c = cv2.findChessboardCornersSB(u8, pattern, flags=SB_FLAGS)
    return c.reshape(-1, 2).astype(np.float64) if ok else None


def sb_acc_subpix(half):
    def f(u8, pattern):
        c = sb_acc(u8, pattern)
        return None if c is None else _subpix(u8, c, half)
    f.__name__ = f"sb_acc+subpix{half}"
    return f


def classic_subpix(u8, pattern):
    ok, c = cv2.findChessboardCorners(u8, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        return None
    c = c.reshape(-1, 2).astype(np.float64)
    return _subpix(u8, c, int(np.clip(_spacing(c, pattern) * 0.25, 3, 11)))


def current(u8, pattern):
    """braillecheck.calibration.detect_board as it is now."""
    c, _ = detect_board(u8, pattern)
    return c


METHODS = {
    "legacy (SB small + subpix <=25)": legacy,
    "SB ACCURACY full": sb_acc,
    "SB ACCURACY + subpix 3": sb_acc_subpix(3),
    "SB ACCURACY + subpix 5": sb_acc_subpix(5),
    "classic + subpix": classic_subpix,
    "braillecheck now (SB small + subpix 0.4 x spacing)": current,
}

#: Methods whose corners are then refined on each view's board plane and the camera
#: calibrated again (braillecheck.calib_refine), by the detector they start from and the
#: refinement ("subpix": cornerSubPix on the fronto-parallel image; "symmetry": the
#: point-symmetry fit, braillecheck's default).
REFINED = {
    "SB ACCURACY full + fronto refinement": ("SB ACCURACY full", "subpix"),
    "braillecheck now + fronto refinement": ("braillecheck now (SB small + subpix 0.4 x spacing)", "subpix"),
    "SB ACCURACY full + symmetry refinement": ("SB ACCURACY full", "symmetry"),
    "braillecheck now + symmetry refinement": ("braillecheck now (SB small + subpix 0.4 x spacing)", "symmetry"),
}

PRESET_METHODS = ("legacy (SB small + subpix <=25)", "SB ACCURACY full",
                  "braillecheck now (SB small + subpix 0.4 x spacing)")

# ----------------------------------------------------------------------------- scenes


def camera(kind: str, w: int, h: int) -> S.SynthCamera:
    if kind == "moderate":
        f, dist, z = 1.2 * w, (-0.16, 0.11, 0.0006, -0.0004, 0.0), 200.0
    else:  # strong barrel
        f, dist, z = 0.75 * w, (-0.40, 0.16, 0.0010, -0.0008, -0.02), 120.0
    return S.SynthCamera(kind, w, h, f, f * 1.0008, (w - 1) / 2 + 0.013 * w, (h - 1) / 2 - 0.009 * h, dist, z)


def jpeg(u8, q):
    if not q:
        return u8
    ok, buf = cv2.imencode(".jpg", u8, [cv2.IMWRITE_JPEG_QUALITY, int(q)])
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


def render(cache: Path | None, cam, board, rvec, tvec, sensor, seed, ss=2):
    key = hashlib.sha1(repr((cam, board, np.round(rvec, 9).tolist(), np.round(tvec, 6).tolist(),
                             sensor, seed, ss)).encode()).hexdigest()[:16]
    if cache is not None:
        p = cache / f"{key}.png"
        if p.exists():
            return cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    q = sensor.jpeg_quality
    import dataclasses

    img = S.render_board(cam, board, rvec, tvec, dataclasses.replace(sensor, jpeg_quality=None),
                         np.random.default_rng(seed), ss)
    img = jpeg(img, q)
    if cache is not None:
        cv2.imwrite(str(cache / f"{key}.png"), img)
    return img


def match(det, truth):
    """Per-corner error: each truth corner against the detected corner nearest to it."""
    d = np.linalg.norm(det[:, None, :] - truth[None, :, :], axis=2)
    return d.min(axis=0)


def oblique_pose(cam, board, tilt_deg, rng):
    for _ in range(2000):
        ax = rng.uniform(0, 2 * math.pi)
        rvec, tvec = S.look_at_pose(cam, board.centre_mm, tilt_deg * math.cos(ax), tilt_deg * math.sin(ax),
                                    rng.uniform(-20, 20), cam.sheet_distance_mm * rng.uniform(0.9, 1.3))
        px = S.project(cam, rvec, tvec, board.outline_mm(1.1))
        if (px[:, 0].min() > 2 and px[:, 0].max() < cam.width_px - 3
                and px[:, 1].min() > 2 and px[:, 1].max() < cam.height_px - 3):
            return rvec, tvec
    raise RuntimeError("no pose")


def conditions(quick):
    base = S.SensorModel(jpeg_quality=92)
    import dataclasses as dc

    c = [
        ("reference (blur 0.55, JPEG 92)", "moderate", 12.0, base, 35.0),
        ("blur sigma 1.2 px", "moderate", 12.0, dc.replace(base, blur_sigma_px=1.2), 35.0),
        ("blur sigma 2.5 px", "moderate", 12.0, dc.replace(base, blur_sigma_px=2.5), 35.0),
        ("noise x4", "moderate", 12.0, dc.replace(base, read_noise=0.016, shot_noise=0.024), 35.0),
        ("JPEG 70", "moderate", 12.0, dc.replace(base, jpeg_quality=70), 35.0),
        ("JPEG 95", "moderate", 12.0, dc.replace(base, jpeg_quality=95), 35.0),
        ("oblique 50 deg", "moderate", 12.0, base, ("tilt", 50.0)),
        ("oblique 60 deg", "moderate", 12.0, base, ("tilt", 60.0)),
        ("strong distortion k1 -0.40", "strong", 12.0, base, 35.0),
        ("small squares (3.5 mm)", "moderate", 3.5, base, 30.0),
        ("large squares (22 mm)", "moderate", 22.0, base, 30.0),
    ]
    return c[:4] if quick else c


def condition_views(cam_kind, square, tilt, n_views, seed0, w=1600, h=1200):
    """A corner condition's camera, board and view poses (an oblique tilt is a tuple)."""
    cam = camera(cam_kind, w, h)
    board = S.Board(9, 6, square)
    rng = np.random.default_rng(seed0)
    if isinstance(tilt, tuple):
        poses = [oblique_pose(cam, board, tilt[1], rng) for _ in range(n_views)]
    else:
        poses = S.calibration_poses(cam, board, n_views, rng, max_tilt_deg=tilt)
    return cam, board, poses


def corner_table(cache, quick, n_views, seed0=1000):
    rows = []
    w, h = 1600, 1200
    for label, cam_kind, square, sensor, tilt in conditions(quick):
        cam, board, poses = condition_views(cam_kind, square, tilt, n_views, seed0, w, h)
        errs = {m: [] for m in METHODS}
        missed = {m: 0 for m in METHODS}
        spacing = []
        for i, (rv, tv) in enumerate(poses):
            img = render(cache, cam, board, rv, tv, sensor, seed0 + i)
            truth = S.project(cam, rv, tv, board.object_points())
            spacing.append(_spacing(truth, PATTERN))
            for m, f in METHODS.items():
                c = f(img, PATTERN)
                if c is None:
                    missed[m] += 1
                else:
                    errs[m].append(match(c, truth))
        for m in METHODS:
            e = np.concatenate(errs[m]) if errs[m] else np.array([np.nan])
            rows.append((label, m, float(np.sqrt(np.mean(e**2))), float(np.percentile(e, 95)), missed[m],
                         float(np.median(spacing))))
    return rows


# ----------------------------------------------------------------------------- calibration


def ideal_px(K, D, pts):
    n = cv2.undistortPoints(pts.reshape(-1, 1, 2), K, D, criteria=(3, 200, 1e-10)).reshape(-1, 2)
    return np.stack([n[:, 0] * K[0, 0] + K[0, 2], n[:, 1] * K[1, 1] + K[1, 2]], 1)


def field_error(K, D, cam, corners):
    from scipy.spatial import Delaunay

    W, H = cam.width_px, cam.height_px
    gx, gy = np.meshgrid(np.linspace(0, W - 1, 80), np.linspace(0, H - 1, 60))
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    pts = pts[Delaunay(np.concatenate(corners)).find_simplex(pts) >= 0]
    return float(np.hypot(*(ideal_px(K, D, pts) - ideal_px(cam.K, cam.D, pts)).T).max())


def field_error_h(K, D, cam, corners):
    """As field_error, but up to a homography of the ideal image: what a plane measurement
    sees (a K / distortion trade-off that a plane's pose absorbs costs nothing there).
    The estimated ideal image is mapped onto the true one by the least-squares homography."""
    from scipy.spatial import Delaunay

    W, H = cam.width_px, cam.height_px
    gx, gy = np.meshgrid(np.linspace(0, W - 1, 80), np.linspace(0, H - 1, 60))
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    pts = pts[Delaunay(np.concatenate(corners)).find_simplex(pts) >= 0]
    a, b = ideal_px(K, D, pts), ideal_px(cam.K, cam.D, pts)
    Hm, _ = cv2.findHomography(a, b, 0)
    m = cv2.perspectiveTransform(a.reshape(-1, 1, 2), Hm).reshape(-1, 2)
    return float(np.hypot(*(m - b).T).max())


def calibrate_set(corner_sets, size, square):
    obj = np.zeros((PATTERN[0] * PATTERN[1], 3), np.float32)
    obj[:, :2] = np.mgrid[0:PATTERN[0], 0:PATTERN[1]].T.reshape(-1, 2) * square
    ret = cv2.calibrateCameraExtended([obj] * len(corner_sets),
                                      [c.astype(np.float32).reshape(-1, 1, 2) for c in corner_sets], size, None, None,
                                      criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12))
    return ret[0], ret[1], ret[2].ravel()


def calib_table(cache, seeds, n_views, presets=False, ss=2, methods=None):
    """presets: the synth presets as `braillecheck synth` renders them (bench 2000x1500, wide
    2400x1800, 3x3 samples per pixel), the issue's set-up; else this benchmark's cameras."""
    from braillecheck.calib_refine import board_crop, calibrate_refined

    out = []
    methods = methods or METHODS
    refined = {m: bm for m, bm in REFINED.items() if bm[0] in methods}
    names = list(methods) + list(refined)
    for cam_kind, (w, h) in (("moderate", (2000, 1500)), ("strong", (2400, 1800))):
        if presets:
            cam = S.make_camera({"moderate": "bench", "strong": "wide"}[cam_kind], w, h)
            cam_kind = f"{cam.name} preset {w}x{h} ss {ss}"
        else:
            cam = camera(cam_kind, w, h)
        board = S.Board(9, 6, 12.0)
        obj = np.zeros((PATTERN[0] * PATTERN[1], 3), np.float32)
        obj[:, :2] = np.mgrid[0:PATTERN[0], 0:PATTERN[1]].T.reshape(-1, 2) * board.square_mm
        sensor = S.SensorModel(jpeg_quality=92)
        per = {m: [] for m in names}
        for seed in seeds:
            rng = np.random.default_rng(seed)
            poses = S.calibration_poses(cam, board, n_views, rng)
            found = {m: [] for m in methods}
            truth = {m: [] for m in methods}
            crops = {m: [] for m in methods}
            for i, (rv, tv) in enumerate(poses):
                img = render(cache, cam, board, rv, tv, sensor, seed * 100 + i, ss)
                t = S.project(cam, rv, tv, board.object_points())
                for m, f in methods.items():
                    c = f(img, PATTERN)
                    if c is not None:
                        found[m].append(c)
                        truth[m].append(t)
                        if m in {b for b, _ in refined.values()}:
                            crops[m].append(board_crop(img, c, PATTERN))
            results = {}
            for m in methods:
                results[m] = calibrate_set(found[m], (w, h), board.square_mm), found[m], truth[m]
            cpu = {}
            for m, (base, how) in refined.items():
                t0 = time.process_time()
                ret, sets = calibrate_refined(obj, found[base], crops[base], PATTERN, board.square_mm, (w, h),
                                              method=how)
                cpu[m] = time.process_time() - t0
                results[m] = (ret[0], ret[1], ret[2].ravel()), sets, truth[base]
            for m, ((rms, K, D), cs, ts) in results.items():
                ce = float(np.sqrt(np.mean(np.concatenate([match(c, t) for c, t in zip(cs, ts)]) ** 2)))
                fe = field_error(K, D, cam, cs)
                fh = field_error_h(K, D, cam, cs)
                per[m].append((len(cs), rms, fe, abs(K[0, 0] / cam.fx - 1) * 100, abs(K[1, 1] / cam.fy - 1) * 100,
                               abs(K[0, 2] - cam.cx), abs(K[1, 2] - cam.cy), ce, fh, cpu.get(m, np.nan)))
        for m in names:
            a = np.array(per[m])
            out.append((cam_kind, m, int(a[:, 0].min()), a[:, 1].mean(), a[:, 2].mean(), a[:, 2].max(), a[:, 3].mean(),
                        a[:, 4].mean(), a[:, 5].mean(), a[:, 6].mean(), a[:, 7].mean(), a[:, 8].mean(),
                        a[:, 9].mean()))
    return out


def window_table(cache, seed, n_views=14, shares=(0.1, 0.15, 0.2, 0.25, 0.3, 0.4), cap_px=25):
    """Corner error vs truth of cornerSubPix by its half window (a share of the corner
    spacing, clipped to 2-cap_px), started from the legacy detection, on one seed's
    calibration views; and SB ACCURACY alone."""
    out = []
    for kind, (w, h) in (("moderate", (2000, 1500)), ("strong", (2400, 1800))):
        cam = camera(kind, w, h)
        board = S.Board(9, 6, 12.0)
        sensor = S.SensorModel(jpeg_quality=92)
        errs = {}
        for i, (rv, tv) in enumerate(S.calibration_poses(cam, board, n_views, np.random.default_rng(seed))):
            img = render(cache, cam, board, rv, tv, sensor, seed * 100 + i)
            truth = S.project(cam, rv, tv, board.object_points())
            c0 = legacy(img, PATTERN)
            sp = _spacing(c0, PATTERN)
            for f in shares:
                errs.setdefault(f, []).append(match(_subpix(img, c0, int(np.clip(sp * f, 2, cap_px))), truth))
            errs.setdefault("SB ACCURACY alone", []).append(match(sb_acc(img, PATTERN), truth))
        out.append((kind, {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in errs.items()}))
    return out


def fronto_table(cache, seed, n_views=6,
                 variants=((1.0, 0.4, "cubic"), (1.0, 0.4, "linear"), (0.75, 0.4, "linear"),
                           (1.0, 0.5, "linear"), (1.0, 0.3, "linear"))):
    """Corner error vs truth (px rms) of the fronto-parallel refinement
    (braillecheck.calib_refine.refine_view) with the true camera and pose, which isolates
    the refinement from the calibration, by (canonical resolution / view's corner spacing,
    cornerSubPix half window / square, resampling), started from detect_board's corners
    (also listed), on the first n_views views of one seed."""
    from braillecheck import calib_refine as R

    saved = R.CANON_OVERSAMPLE, R.CANON_WINDOW_SHARE, R.CANON_INTERP
    out = []
    try:
        for kind, (w, h) in (("moderate", (2000, 1500)), ("strong", (2400, 1800))):
            cam = camera(kind, w, h)
            board = S.Board(9, 6, 12.0)
            sensor = S.SensorModel(jpeg_quality=92)
            errs = {}
            poses = S.calibration_poses(cam, board, 14, np.random.default_rng(seed))[:n_views]
            for i, (rv, tv) in enumerate(poses):
                img = render(cache, cam, board, rv, tv, sensor, seed * 100 + i)
                t = S.project(cam, rv, tv, board.object_points())
                c = current(img, PATTERN)
                c = c[np.linalg.norm(c[:, None] - t[None], axis=2).argmin(0)]  # in the truth's order
                errs.setdefault("detect_board", []).append(match(c, t))
                crop, org = R.board_crop(img, c, PATTERN)
                for ov, share, ip in variants:
                    R.CANON_OVERSAMPLE, R.CANON_WINDOW_SHARE, R.CANON_INTERP = ov, share, ip
                    r = R.refine_view(crop, c, PATTERN, 12.0, cam.K, cam.D, np.asarray(rv), np.asarray(tv), org)
                    errs.setdefault(f"{ov} / {share} / {ip}", []).append(match(r, t))
            out.append((kind, {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in errs.items()}))
    finally:
        R.CANON_OVERSAMPLE, R.CANON_WINDOW_SHARE, R.CANON_INTERP = saved
    return out


def refine_table(cache, n_views=4, seed0=1000):
    """Corner error vs truth (px rms, p95) of the two refinements on the board plane
    (braillecheck.calib_refine: "subpix", cornerSubPix on the fronto-parallel image, and
    "symmetry", the point-symmetry fit) with the true camera and pose, which isolates the
    refinement from the calibration, started from detect_board's corners, per condition of
    the corner part (its first n_views views), and their CPU time per view."""
    from braillecheck import calib_refine as R

    out = []
    for label, cam_kind, square, sensor, tilt in conditions(False):
        cam, board, poses = condition_views(cam_kind, square, tilt, n_views, seed0)
        errs, cpu = {}, {}
        for i, (rv, tv) in enumerate(poses):
            img = render(cache, cam, board, rv, tv, sensor, seed0 + i)
            t = S.project(cam, rv, tv, board.object_points())
            c = current(img, PATTERN)
            if c is None:
                continue
            c = c[np.linalg.norm(c[:, None] - t[None], axis=2).argmin(0)]  # in the truth's order
            errs.setdefault("detect_board", []).append(match(c, t))
            crop, org = R.board_crop(img, c, PATTERN)
            for how in ("subpix", "symmetry"):
                t0 = time.process_time()
                r = R.refine_corners(crop, c, PATTERN, square, cam.K, cam.D, np.asarray(rv), np.asarray(tv), org, how)
                cpu[how] = cpu.get(how, 0.0) + (time.process_time() - t0) / n_views
                errs.setdefault(how, []).append(match(r, t))
        e = {k: np.concatenate(v) for k, v in errs.items()}
        out.append((label, float(np.median([_spacing(S.project(cam, rv, tv, board.object_points()), PATTERN)
                                             for rv, tv in poses])),
                    {k: (float(np.sqrt(np.mean(v**2))), float(np.percentile(v, 95))) for k, v in e.items()}, cpu))
    return out


FLOOR_FLAGS = {"default (k1 k2 p1 p2 k3)": 0, "k3 fixed at 0": cv2.CALIB_FIX_K3,
               "no tangential": cv2.CALIB_ZERO_TANGENT_DIST, "rational (k1-k6)": cv2.CALIB_RATIONAL_MODEL}


def floor_table(seeds, draws=5, sigmas=(0.06,), n_views=(14,), flags=None):
    """What the corner noise alone allows: the true corners of each seed's calibration views
    plus isotropic Gaussian noise (sigma: the rms of the 2-D corner error, px), calibrated
    with each set of OpenCV flags; the field error and principal point error against truth,
    mean and 90th percentile over seeds x draws. No rendering, no detector: any detector
    with that corner error does no better (on average) with these views."""
    out = []
    for kind, (w, h) in (("moderate", (2000, 1500)), ("strong", (2400, 1800))):
        cam = camera(kind, w, h)
        board = S.Board(9, 6, 12.0)
        obj = np.zeros((PATTERN[0] * PATTERN[1], 3), np.float32)
        obj[:, :2] = board.object_points()
        for nv in n_views:
            for sigma in sigmas:
                res = {f: [] for f in (flags or FLOOR_FLAGS)}
                for seed in seeds:
                    poses = S.calibration_poses(cam, board, nv, np.random.default_rng(seed))
                    truth = [S.project(cam, rv, tv, board.object_points()) for rv, tv in poses]
                    rng = np.random.default_rng(1000 + seed)
                    for _ in range(draws):
                        noisy = [t + rng.normal(0, sigma / math.sqrt(2), t.shape) for t in truth]
                        for f in res:
                            fl = FLOOR_FLAGS[f]
                            ret = cv2.calibrateCameraExtended(
                                [obj] * nv, [c.astype(np.float32).reshape(-1, 1, 2) for c in noisy], (w, h),
                                None, None, flags=fl,
                                criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12))
                            K, D = ret[1], ret[2].ravel()
                            res[f].append((ret[0], field_error(K, D, cam, noisy), abs(K[0, 0] / cam.fx - 1) * 100,
                                           abs(K[0, 2] - cam.cx), abs(K[1, 2] - cam.cy)))
                for f, r in res.items():
                    a = np.array(r)
                    out.append((kind, nv, sigma, f, a[:, 0].mean(), a[:, 1].mean(), float(np.percentile(a[:, 1], 90)),
                                a[:, 2].mean(), a[:, 3].mean(), a[:, 4].mean()))
    return out


# ----------------------------------------------------------------------------- real views


def real_table(folder: Path):
    """OpenCV's left*.jpg: published calibration (OpenCV test_calibration.py, square 1, cornerSubPix 5x5):
    RMS 0.196 px, fx 532.81, fy 532.93."""
    import glob

    from braillecheck.calibration import calibrate

    views = sorted(glob.glob(str(folder / "left*.jpg")))
    if not views:
        return None
    ref = _published(folder)
    rows = []
    for m, f in METHODS.items():
        sets, size = [], None
        for v in views:
            img = cv2.imread(v, cv2.IMREAD_GRAYSCALE)
            if size is None:
                size = img.shape[::-1]
            if img.shape[::-1] != size:
                continue
            c = f(img, PATTERN)
            if c is not None:
                sets.append(c)
        rms, K, D = calibrate_set(sets, size, 1.0)
        rows.append((m, len(sets), rms, K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    from braillecheck import calib_refine as R

    saved = R.REFINE_METHOD
    try:
        for how in ("subpix", "symmetry"):
            R.REFINE_METHOD = how
            r = calibrate([folder / Path(v).name for v in views], PATTERN, 1.0, refine_rounds=R.REFINE_ROUNDS)
            K = r.camera.camera_matrix
            name = f"braillecheck calibrate (outlier rejection, refine_rounds={R.REFINE_ROUNDS}, {how} refinement)"
            rows.append((name,
                         sum(v.used for v in r.views), r.camera.rms_px, K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    finally:
        R.REFINE_METHOD = saved
    return rows, ref


def _published(folder: Path):
    readme = folder / "README.md"
    return readme.read_text() if readme.exists() else ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer conditions and seeds")
    ap.add_argument("--cache", type=Path, default=None, help="cache rendered views here (PNG)")
    ap.add_argument("--real", type=Path, default=Path(__file__).resolve().parents[2] / "shared/datasets/opencv-left")
    ap.add_argument("--seeds", default="1,2,3", help="held-out calibration seeds")
    ap.add_argument("--part", default="corners,calib,real")
    ap.add_argument("--views", type=int, default=5, help="views per corner condition")
    ap.add_argument("--methods", default=None, help="comma-separated method numbers (0-based, as listed) to run")
    ap.add_argument("--refined", default=None, help="comma-separated refined methods (0-based, as in REFINED) to run")
    ap.add_argument("--presets", action="store_true", help="calibration part on the synth presets (bench, wide) "
                    "rendered with 3x3 samples per pixel, as the issue measured; three methods")
    ap.add_argument("--floor-sigma", default="0.06", help="floor part: corner noise levels (px rms, 2-D)")
    ap.add_argument("--floor-views", default="14", help="floor part: views per set")
    ap.add_argument("--floor-draws", type=int, default=5, help="floor part: noise draws per seed")
    ap.add_argument("--floor-flags", default=None, help="floor part: flag sets (0-based, as in FLOOR_FLAGS)")
    a = ap.parse_args()
    if a.cache:
        a.cache.mkdir(parents=True, exist_ok=True)
    parts = a.part.split(",")
    if a.methods:
        keep = [list(METHODS)[int(i)] for i in a.methods.split(",")]
        for k in list(METHODS):
            if k not in keep:
                del METHODS[k]
    if a.refined is not None:
        keep = [list(REFINED)[int(i)] for i in a.refined.split(",") if i != ""]
        for k in list(REFINED):
            if k not in keep:
                del REFINED[k]
    t0 = time.process_time()
    if "corners" in parts:
        n = 3 if a.quick else a.views
        rows = corner_table(a.cache, a.quick, n)
        print(f"\n## Corner error vs truth (px), 1600x1200, {n} views per condition\n")
        print("| condition | median spacing px | method | rms px | p95 px | not found |")
        print("|---|---|---|---|---|---|")
        for label, m, rms, p95, missed, sp in rows:
            print(f"| {label} | {sp:.0f} | {m} | {rms:.3f} | {p95:.3f} | {missed} |")
    if "window" in parts:
        seed = int(a.seeds.split(",")[0])
        rows = window_table(a.cache, seed)
        keys = list(rows[0][1])
        print(f"\n## Corner error vs truth (px rms) by cornerSubPix half window / spacing, seed {seed}\n")
        print("| camera | " + " | ".join(str(k) for k in keys) + " |")
        print("|---|" + "---|" * len(keys))
        for kind, d in rows:
            print(f"| {kind} | " + " | ".join(f"{d[k]:.3f}" for k in keys) + " |")
    if "fronto" in parts:
        seed = int(a.seeds.split(",")[0])
        rows = fronto_table(a.cache, seed)
        keys = list(rows[0][1])
        print(f"\n## Fronto-parallel refinement, true camera and pose: corner error vs truth (px rms), seed {seed}, "
              "first 6 views (resolution / window / resampling)\n")
        print("| camera | " + " | ".join(keys) + " |")
        print("|---|" + "---|" * len(keys))
        for kind, d in rows:
            print(f"| {kind} | " + " | ".join(f"{d[k]:.4f}" for k in keys) + " |")
    if "refine" in parts:
        rows = refine_table(a.cache, a.views)
        print(f"\n## Refinement on the board plane, true camera and pose: corner error vs truth (px), 1600x1200, "
              f"{a.views} views per condition\n")
        print("| condition | median spacing px | detect_board rms / p95 | subpix rms / p95 | symmetry rms / p95 | "
              "CPU s per view subpix / symmetry |")
        print("|---|---|---|---|---|---|")
        for label, sp, d, cpu in rows:
            cells = " | ".join(f"{d[k][0]:.4f} / {d[k][1]:.4f}" for k in ("detect_board", "subpix", "symmetry"))
            print(f"| {label} | {sp:.0f} | {cells} | {cpu['subpix']:.2f} / {cpu['symmetry']:.2f} |")
    if "floor" in parts:
        seeds = [int(s) for s in a.seeds.split(",")]
        sigmas = [float(x) for x in a.floor_sigma.split(",")]
        nvs = [int(x) for x in a.floor_views.split(",")]
        flags = [list(FLOOR_FLAGS)[int(i)] for i in a.floor_flags.split(",")] if a.floor_flags else None
        rows = floor_table(seeds, a.floor_draws, sigmas, nvs, flags)
        print(f"\n## What corner noise alone allows: true corners + Gaussian noise, seeds {seeds}, "
              f"{a.floor_draws} draws each (field error: max inside the corner hull)\n")
        print("| camera | views | corner noise px rms | flags | RMS px | field err px (mean) | field err px (p90) | "
              "fx err % | cx err px | cy err px |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r[0]} | {r[1]} | {r[2]:.3f} | {r[3]} | {r[4]:.3f} | {r[5]:.3f} | {r[6]:.3f} | {r[7]:.3f} | "
                  f"{r[8]:.2f} | {r[9]:.2f} |")
    if "calib" in parts:
        seeds = [int(s) for s in a.seeds.split(",")]
        rows = calib_table(a.cache, seeds[:1] if a.quick else seeds, 14, a.presets, 3 if a.presets else 2,
                           {k: METHODS[k] for k in METHODS if not a.presets or k in PRESET_METHODS})
        print(f"\n## Calibration, 14 views per set, JPEG 92, seeds {seeds} (mean over sets; field error: max inside "
              "the corner hull)\n")
        print("| camera | method | views found (min) | corner err px rms | RMS px | field err px (mean) | "
              "field err px (worst set) | field err up to a homography px | fx err % | fy err % | cx err px | "
              "cy err px | refinement CPU s per set |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            cpu = "" if np.isnan(r[12]) else f"{r[12]:.1f}"
            print(f"| {r[0]} | {r[1]} | {r[2]} | {r[10]:.3f} | {r[3]:.3f} | {r[4]:.3f} | {r[5]:.3f} | {r[11]:.3f} | "
                  f"{r[6]:.3f} | {r[7]:.3f} | {r[8]:.2f} | {r[9]:.2f} | {cpu} |")
    if "real" in parts and a.real.exists():
        out = real_table(a.real)
        if out:
            rows, _ = out
            print("\n## OpenCV left*.jpg (published, OpenCV test_calibration.py: "
                  "RMS 0.196, fx 532.81, fy 532.93, cx 342.50, cy 233.89)\n")
            print("| method | views used | RMS px | fx | fy | cx | cy |")
            print("|---|---|---|---|---|---|---|")
            for m, n, rms, fx, fy, cx, cy in rows:
                print(f"| {m} | {n} | {rms:.3f} | {fx:.2f} | {fy:.2f} | {cx:.2f} | {cy:.2f} |")
    print(f"\nCPU time {time.process_time() - t0:.0f} s")


if __name__ == "__main__":
    main()

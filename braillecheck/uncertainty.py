"""Measurement uncertainty: the calibration's covariance and the dots' centre noise.

Parameters are ordered ``[fx, fy, cx, cy, d_1 .. d_n, r_1, r_2, r_3, t_1, t_2, t_3]``:
the intrinsics (px, distortion dimensionless) and the inspection plane's pose (rvec in
rad, tvec in mm). Their joint covariance comes from the Jacobians of the reprojection
(``cv2.projectPoints``): the intrinsics' block by a Schur complement over every view's
pose, the plane pose from the reference view, given the intrinsics (the intrinsics'
uncertainty propagated into the pose, and the cross terms kept).

A measurement's standard uncertainty combines

* the calibration: the camera parameters are sampled from their covariance and the dots'
  pixel positions are mapped onto the plane through every sample;
* every dot's centre covariance, the measuring system's and not the printer's
  (:func:`centre_noise`): the template fit's noise, its linear estimator applied to the
  sheet's bare paper (the Cramer-Rao bound with the image's own noise, texture and
  correlation), over the dot's amplitude squared, read on the paper nearest to the dot
  (:func:`_local_noise_factor`), and across the light widened by what the fit leaves on the dot
  beyond the paper's noise: the part odd under the mirror across the light that no change of the
  dot's size makes (:func:`_odd_residual_ratio`), or the shift the fit's own linear estimator makes
  of it (:func:`_projected_residual_mm`), whichever is larger, each less what every dot of its side
  has alike (that moves the lattice, not a pitch); plus the method's own error
  (:func:`centre_method_cov`, measured on rendered sheets against truth). A pitch takes both
  centres' covariance along the pair's direction, a position the mean per axis;
* for a diameter: sqrt(2) times the centre noise (the edge points' noise) and the method's
  error on rendered truth (`DIAMETER_METHOD_MM`; and `DIAMETER_CLIPPED_MM` for a dot whose
  highlight clips on nearly white paper, :mod:`braillecheck.dots.clipped`).

Only where a sheet gives no per-dot centre noise (too few dots or too little bare paper) the
sheet's own spread stands in, an upper bound that holds the printer's variation (stated in
the summary).

The expanded uncertainty is U = k u with k = 2 (about 95 %).
"""

from __future__ import annotations

import math

import numpy as np

from .lazy_pandas import pd

#: Coverage factor of the expanded uncertainty (about 95 % for a normal distribution).
K_COVERAGE = 2.0
#: Camera parameter samples drawn for the calibration part.
N_SAMPLES = 200
#: Fewest values of a kind for a spread of its own.
MIN_N = 5
#: Bare-paper patches nearest to a dot that give its local noise (the noise is not the same all over
#: a sheet: a light's gradient, vignetting, a hot spot; the median over them is robust to a stray patch).
LOCAL_PATCHES = 100
#: A dot's residual odd across the light counts as more than the paper's noise beyond this percentile
#: of the same ratio on the bare paper patches themselves (what the noise alone reaches).
ODD_NULL_PERCENTILE = 90
#: Most bare-paper patches the odd residual's null percentile (`ODD_NULL_PERCENTILE` of their ratio over their
#: own nearest patches', one number per sheet) is read on, evenly spread over them (a DSBI page has 1800-4500):
#: each dot's U moves by under 1 % against all of them (p1-p99 on five DSBI pages; benchmarks/README.md,
#: "Session 15, centre noise").
NULL_PATCHES = 1000
#: The centre method's systematic error per axis (mm, a standard uncertainty, type B): the rms
#: of (measured - true) centre on rendered sheets beyond the noise part (benchmarks/bench_uncertainty.py;
#: across the light 0.003 mm, the rms of that excess over the capture_random tuning scenes 1-40,
#: benchmarks/README.md "Session 13, uncertainty").
CENTRE_METHOD_MM = (0.003, 0.0084)
#: The template centre's shift along the light per mm of the dot's diameter over the sheet's
#: median (a larger dot's shadow reaches further): slope of (measured - true) centre along the
#: light on the dots' diameters on rendered sheets (benchmarks/bench_uncertainty.py). Not
#: corrected (real dots' shading need not follow the rendered caps): an uncertainty of its size.
CENTRE_DIAMETER_SLOPE = 0.035
#: The diameter method's error (mm, a standard uncertainty, type B): the rms of (measured - true)
#: base diameter on rendered sheets beyond the noise part (benchmarks/bench_uncertainty.py).
DIAMETER_METHOD_MM = 0.032
#: A clipped dot's diameter error beyond DIAMETER_METHOD_MM (mm, a standard uncertainty, type B): the
#: dots whose highlights clip at the sensor's white on nearly white paper (``clipped_share`` at least
#: :data:`braillecheck.dots.clipped.CLIPPED_SHARE_MIN`, :mod:`braillecheck.dots.clipped`), measured on the
#: rendered hot spot against truth: their rms error beyond that of the sheets' other dots (benchmarks/README.md).
DIAMETER_CLIPPED_MM = 0.01
#: A dot's diameter error beyond those whose diameter was measured again without its lit side (``clipped_blind``,
#: :func:`braillecheck.dots.clipped.clip_aware_radii`: too few rays see its edge outside its shadow, the paper round
#: it at the sensor's white in a glare, its radius from every ray, the shadow side's step cut at white: inwards):
#: the rendered hot spot at 0.5-1.2 x the paper's white, seeds 1-3, the dots with ``clipped_share`` >= 0.8 error
#: -0.040 to -0.058 mm mean, sd 0.028-0.044 (benchmarks/README.md, session 24); a dot as clipped whose own circle
#: gave its diameter is not widened (session 25)
DIAMETER_BLIND_MM = 0.06
#: A diameter's noise over its centre's (per axis): a circle through n edge points of noise s
#: has centre noise s sqrt(2 / n) per axis and radius noise s / sqrt(n), so the diameter's is
#: sqrt(2) times the centre's.
DIAMETER_NOISE_FACTOR = math.sqrt(2)
#: median of a 2-D isotropic normal's distance from its centre, in units of its sigma per axis
_RAYLEIGH_MEDIAN = math.sqrt(2 * math.log(2))

_PAIR_KINDS = ("dot_horizontal", "dot_vertical", "cell", "line")


# ----------------------------------------------------------------------------- calibration covariance


def free_intrinsics(flags: int, n_dist: int) -> np.ndarray:
    """Boolean mask over [fx, fy, cx, cy, d_1..d_n]: the parameters calibrateCamera estimated."""
    import cv2

    free = np.ones(4 + n_dist, bool)
    if flags & cv2.CALIB_FIX_PRINCIPAL_POINT:
        free[2:4] = False
    if flags & cv2.CALIB_FIX_FOCAL_LENGTH:
        free[0:2] = False
    names = {0: cv2.CALIB_FIX_K1, 1: cv2.CALIB_FIX_K2, 4: cv2.CALIB_FIX_K3, 5: cv2.CALIB_FIX_K4,
             6: cv2.CALIB_FIX_K5, 7: cv2.CALIB_FIX_K6}
    for i, f in names.items():
        if i < n_dist and flags & f:
            free[4 + i] = False
    if flags & cv2.CALIB_ZERO_TANGENT_DIST and n_dist >= 4:
        free[4 + 2:4 + 4] = False
    return free


def _jac(obj, rvec, tvec, K, D):
    import cv2

    p, J = cv2.projectPoints(np.asarray(obj, np.float64).reshape(-1, 1, 3), np.asarray(rvec, np.float64).reshape(3),
                             np.asarray(tvec, np.float64).reshape(3), K, D)
    return p.reshape(-1, 2), J[:, :6], J[:, 6:6 + 4 + D.size]


def _reduce(Ji, K, free, flags):
    """Columns of the free intrinsics; with a fixed aspect ratio fy = a fx is one parameter."""
    import cv2

    Ji = Ji.copy()
    if flags & cv2.CALIB_FIX_ASPECT_RATIO:
        Ji[:, 0] += Ji[:, 1] * K[1, 1] / K[0, 0]
        Ji[:, 1] = 0.0
        free = free.copy()
        free[1] = False
    return Ji[:, free], free


def intrinsics_covariance(obj, image_points, K, D, rvecs, tvecs, flags: int = 0):
    """Covariance of [fx, fy, cx, cy, d..] from a calibration (zeros for fixed parameters).

    obj: (N, 3) board points, mm; image_points: list of (N, 2) px per view; rvecs, tvecs: the
    calibrated view poses. Returns (covariance (p, p), sigma_px: residual standard deviation).
    """
    import cv2

    D = np.asarray(D, np.float64).ravel()
    free = free_intrinsics(flags, D.size)
    n_int = int(free.sum())
    M = None
    res2, n_obs, n_pose = 0.0, 0, 0
    for img, rv, tv in zip(image_points, rvecs, tvecs):
        p, Je, Ji = _jac(obj, rv, tv, K, D)
        Ji, fr = _reduce(Ji, K, free, flags)
        res2 += float(np.sum((p - np.asarray(img, np.float64).reshape(-1, 2)) ** 2))
        n_obs += p.size
        n_pose += 6
        A = Ji.T @ Ji - Ji.T @ Je @ np.linalg.solve(Je.T @ Je, Je.T @ Ji)
        M = A if M is None else M + A
    fr = free.copy()
    if flags & cv2.CALIB_FIX_ASPECT_RATIO:
        fr[1] = False
    sigma2 = res2 / max(1, n_obs - n_pose - int(fr.sum()))
    cov_f = sigma2 * np.linalg.pinv(M)
    full = np.zeros((free.size, free.size))
    idx = np.flatnonzero(fr)
    full[np.ix_(idx, idx)] = cov_f
    if flags & cv2.CALIB_FIX_ASPECT_RATIO:  # fy = a fx moves with fx
        a = K[1, 1] / K[0, 0]
        full[1, :] = a * full[0, :]
        full[:, 1] = a * full[:, 0]
        full[1, 1] = a * a * full[0, 0]
    del n_int
    return full, math.sqrt(sigma2)


#: Fewest views for the leave-one-view-out spread of the intrinsics (with fewer, a set of one view less is too
#: small to calibrate reliably and the analytic covariance alone is stated).
JACKKNIFE_MIN_VIEWS = 6


def jackknife_intrinsics(obj, image_points, size, K, D, flags: int = 0) -> np.ndarray:
    """Leave-one-view-out (jackknife) covariance of [fx, fy, cx, cy, d..]: calibrated again without each view
    in turn (from the full calibration's values), (n - 1) / n times the spread of those n calibrations.

    Unlike :func:`intrinsics_covariance` it does not assume the corners' errors independent: on real views
    they are not (OpenCV's left*.jpg: neighbouring corners' residuals correlate +0.5-0.6, a board not quite
    flat, each view's corners shifted alike), and the analytic covariance is then 2-4 times too narrow in sd.
    """
    import cv2

    D = np.asarray(D, np.float64).ravel()
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    o = np.asarray(obj, np.float32)
    pts = [np.asarray(c, np.float32).reshape(-1, 1, 2) for c in image_points]
    n = len(pts)
    est = []
    for i in range(n):
        rest = pts[:i] + pts[i + 1:]
        _, Ki, Di, _, _ = cv2.calibrateCamera([o] * (n - 1), rest, tuple(size), K.copy(), D.copy(),
                                              flags=flags | cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
        Di = Di.ravel()
        est.append(np.r_[Ki[0, 0], Ki[1, 1], Ki[0, 2], Ki[1, 2], Di[:D.size]])
    est = np.asarray(est)
    d = est - est.mean(axis=0)
    return (n - 1) / n * d.T @ d


def honest_intrinsics(cov_analytic, std_analytic, jackknife_cov):
    """The analytic covariance widened, parameter by parameter, to the leave-one-view-out spread where that is
    wider: C_ij s_i s_j with s_i = max(1, sd_jk_i / sd_i) (the analytic correlations kept). Returns
    (covariance, standard deviations (as long as std_analytic), the scale per parameter)."""
    C = np.asarray(cov_analytic, np.float64)
    sd = np.sqrt(np.clip(np.diag(C), 0, None))
    sd_jk = np.sqrt(np.clip(np.diag(np.asarray(jackknife_cov, np.float64)), 0, None))
    s = np.ones(len(C))
    ok = sd > 0
    s[ok] = np.maximum(1.0, sd_jk[ok] / sd[ok])
    std = np.asarray(std_analytic, np.float64).ravel().copy()
    m = min(std.size, s.size)
    std[:m] *= s[:m]
    return C * s[:, None] * s[None, :], std, s


def plane_covariance(obj, image_points, K, D, rvec, tvec, cov_intrinsics):
    """Joint covariance of [intrinsics, plane rvec, plane tvec] from the reference view.

    The pose is estimated given the intrinsics: its own noise (from the reference view's
    residuals) plus the intrinsics' uncertainty carried through, d pose = A d intrinsics.
    """
    D = np.asarray(D, np.float64).ravel()
    p, Je, Ji = _jac(obj, rvec, tvec, K, D)
    r = p - np.asarray(image_points, np.float64).reshape(-1, 2)
    dof = max(1, p.size - 6)
    sigma2 = float(np.sum(r**2)) / dof
    N = Je.T @ Je
    Ninv = np.linalg.inv(N)
    A = -Ninv @ Je.T @ Ji
    Ci = np.asarray(cov_intrinsics, np.float64)
    Cpose = sigma2 * Ninv + A @ Ci @ A.T
    Cx = A @ Ci
    n = Ci.shape[0]
    full = np.zeros((n + 6, n + 6))
    full[:n, :n] = Ci
    full[n:, n:] = Cpose
    full[n:, :n] = Cx
    full[:n, n:] = Cx.T
    return full


def sample_cameras(camera, n: int = N_SAMPLES, seed: int = 0):
    """Cameras drawn from the calibration's covariance (camera.meta['parameter_covariance']).

    Returns a list of CameraModel, or None when the calibration carries no covariance."""
    from .camera import CameraModel

    C = camera.meta.get("parameter_covariance")
    if C is None or not camera.has_plane:
        return None
    C = np.asarray(C, np.float64)
    nd = camera.dist_coeffs.size
    if C.shape != (4 + nd + 6, 4 + nd + 6):
        return None
    K = camera.camera_matrix
    mean = np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], camera.dist_coeffs, camera.plane_rvec,
                           camera.plane_tvec])
    w, V = np.linalg.eigh((C + C.T) / 2)
    L = V * np.sqrt(np.clip(w, 0, None))
    z = np.random.default_rng(seed).standard_normal((n, mean.size))
    out = []
    for s in mean + z @ L.T:
        Ks = K.copy()
        Ks[0, 0], Ks[1, 1], Ks[0, 2], Ks[1, 2] = s[:4]
        out.append(CameraModel(camera.image_width_px, camera.image_height_px, Ks, s[4:4 + nd], s[4 + nd:7 + nd],
                               s[7 + nd:], plane_offset_mm=camera.plane_offset_mm))
    return out


# ----------------------------------------------------------------------------- centre noise from the image


def _robust_cov(z: np.ndarray) -> np.ndarray:
    """Robust 2 x 2 covariance of (M, 2) samples: 1.4826 MAD along x, y and the two diagonals."""
    def var(v):
        return (1.4826 * np.median(np.abs(v - np.median(v)))) ** 2

    vx, vy = var(z[:, 0]), var(z[:, 1])
    cxy = (var(z[:, 0] + z[:, 1]) - var(z[:, 0] - z[:, 1])) / 4
    return np.array([[vx, cxy], [cxy, vy]])


def centre_noise(rect: np.ndarray, valid: np.ndarray, found: pd.DataFrame, px_per_mm: float,
                 nominal_diameter_mm: float, info: dict | None = None, light_vector=None,
                 method: bool = True, detection_copy: tuple[np.ndarray, np.ndarray] | None = None) -> pd.DataFrame:
    """Every dot's centre noise from the image itself: the spread of the template fit's shift.

    A matched dot's centre is where ``a T(x - p)`` best fits the local contrast (least squares
    on amplitude and shift within 1.5 dot radii, :func:`braillecheck.dots.templates.template_positions`),
    T the sheet's median dot of its sign at the detection scale. To first order its error is
    linear in the image noise e: ``dp = -(1/a) [G^-1 B e]_shift``, B = (T, dT/dx, dT/dy) over
    the disc, G = B B'. That linear map is applied to patches of the sheet's bare paper (no dot
    of either side within a patch and a dot radius), and the robust covariance (1.4826 MAD) of
    its outputs is the covariance of the shift of a dot of the template's strength: the
    Cramer-Rao bound of the fit, with the paper's texture, the sensor's noise and their
    correlation (interpolation, blur, JPEG) as they are on this sheet, and nothing of the
    printer's variation. A dot of amplitude a (its contrast over the template's) gets it over a^2.

    Parameters
    ----------
    rect, valid : numpy.ndarray
        The rectified grey image (float in [0, 1]) and its mask of the sheet's image data (the
        paper patches are taken inside it only: a table's texture is not the paper's).
    found : pandas.DataFrame
        The detections (x_rect_px, y_rect_px, response: > 0 this side's bumps, < 0 the other's pits).
    px_per_mm : float
        Scale of `rect`, pixels per mm.
    nominal_diameter_mm : float
        The profile's nominal dot diameter, mm.
    info : dict, optional
        Filled with what went in (noise patches, sigma of a template-strength dot).
    light_vector : array_like, optional
        (2,) unit vector towards the light (image x, y); None for ink (no light direction).
    method : bool
        Add the method's terms (:func:`centre_method_cov`) to the noise.
    detection_copy : tuple of numpy.ndarray, optional
        ``(contrast, inside)``: the local contrast of (`rect`, `valid`) reduced to the detection
        scale and its mask there, when the caller has them already (:func:`~braillecheck.dots.detect.detect_dots`
        keeps them, for `valid` its sheet mask): the same arrays as computed here.

    Returns
    -------
    pandas.DataFrame
        One row per detection (same index): centre_var_x_mm2, centre_var_y_mm2,
        centre_cov_xy_mm2, the covariance of its plane centre (mm^2), noise and method, and
        centre_noise_var_mm2, the noise part's mean variance per axis; NaN where the noise could
        not be estimated (fewer than 20 dots, or fewer than 50 paper patches).
    """
    from .dots.contrast import local_contrast
    from .dots.detect import detection_factor
    from .dots.filters import sample_patches, shrink, shrink_mask
    from .dots.templates import patch_half_width_px

    n = len(found)
    out = pd.DataFrame(np.full((n, 4), np.nan), index=found.index,
                       columns=["centre_var_x_mm2", "centre_var_y_mm2", "centre_cov_xy_mm2", "centre_noise_var_mm2"])
    info = {} if info is None else info
    if n < 20:
        info["centre_noise"] = "not estimated: fewer than 20 dots"
        return out
    factor = detection_factor(px_per_mm)  # the scale the centres were measured at
    s_ppm = px_per_mm / factor
    if detection_copy is not None:
        contrast, inside = detection_copy
    else:
        contrast = shrink(local_contrast(rect, valid, px_per_mm), factor)
        inside = shrink_mask(valid, factor)
    radius = nominal_diameter_mm / 2 * s_ppm
    h = patch_half_width_px(radius)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float64)
    in_disc = np.hypot(xx, yy) <= 1.5 * radius
    # the fit's disc: the estimator G^-1 B, the amplitudes and the odd residual's energy are zero outside it, so
    # every patch but the templates' is read on the disc's pixels only (a third of the patch)
    dx, dy = xx[in_disc], yy[in_disc]
    xy = (found[["x_rect_px", "y_rect_px"]].to_numpy(dtype=float) - (factor - 1) / 2) / factor
    sign = np.where(found["response"].to_numpy(dtype=float) >= 0, 1, -1)
    # bare paper: grid points with no detection within a patch half width and a dot radius
    from scipy.spatial import cKDTree

    gy, gx = np.mgrid[h:contrast.shape[0] - h:2 * h + 1, h:contrast.shape[1] - h:2 * h + 1]
    g = np.stack([gx.ravel(), gy.ravel()], 1).astype(float)
    g = g[inside[g[:, 1].astype(int), g[:, 0].astype(int)]]
    if len(g):
        corners = [inside[np.clip(g[:, 1] + dy_, 0, inside.shape[0] - 1).astype(int),
                          np.clip(g[:, 0] + dx_, 0, inside.shape[1] - 1).astype(int)]
                   for dx_ in (-h, h) for dy_ in (-h, h)]
        g = g[np.all(corners, axis=0)]
    if len(g):
        d, _ = cKDTree(xy).query(g)
        g = g[d > np.sqrt(2) * h + radius]
    info["paper_patches"] = int(len(g))
    if len(g) < 50:
        info["centre_noise"] = f"not estimated: {len(g)} patches of bare paper (50 needed)"
        return out
    # each sign's template: the median patch of its stronger half, of the dots with no comparable dot of the
    # other sign whose own template would reach into their fit's disc (on an interpoint sheet the other side's
    # dot beside most pits put its lobe into the pits' median patch; the model then took that lobe off twice,
    # and the residual left on the dots was the model's, not the fit's)
    strength = np.abs(found["response"].to_numpy(dtype=float))
    clean = _clean_of_other_sign(xy, sign, strength, h + 1.5 * radius)
    learn = {}
    for sg in (1, -1):
        if (sign == sg).sum() >= 20:
            own = (sign == sg) & (strength >= np.median(strength[sign == sg]))
            if (own & clean).sum() >= 20:
                own &= clean
            learn[sg] = np.flatnonzero(own)
    if not learn:
        info["centre_noise"] = "not estimated: fewer than 20 dots of either sign"
        return out
    # whole patches of the templates' dots, the disc's pixels of the others (the same samples where they meet)
    whole = np.zeros(n, bool)
    for own in learn.values():
        whole[own] = True
    row = np.cumsum(whole) - 1
    patches = sample_patches(contrast, xy[whole], xx, yy, cubic=True)
    templates = {sg: np.median(patches[row[own]], axis=0) for sg, own in learn.items()}
    disc_patches = np.empty((n, dx.size))
    disc_patches[whole] = patches[:, in_disc]
    disc_patches[~whole] = sample_patches(contrast, xy[~whole], dx, dy, cubic=True)
    del patches
    for sg in (1, -1):  # a sign with too few dots of its own: the other's with light and shadow swapped
        if sg not in templates:
            templates[sg] = -templates[-sg]
    scale2 = 1.0 / s_ppm**2
    info["template_dot_sigma_mm"] = {}
    values = out.to_numpy(copy=True)  # filled per sign, a table again at the end
    # every dot's amplitude (<patch, T> / <T, T> over the disc) and the sheet's model of all of them: the
    # paper's noise is read on what the model leaves (a dot's shadow reaching into a patch near it is
    # the dot's, not the paper's noise)
    amp_all = np.zeros(n)
    for sg, T in templates.items():
        mine = sign == sg
        if mine.any():
            Td = T[in_disc]
            amp_all[mine] = (disc_patches[mine] @ Td) / float(Td @ Td)
    from .dots.templates import render_model

    resid = render_model(contrast.shape, xy, amp_all, sign, templates)
    np.subtract(contrast, resid, out=resid)  # what the model leaves (in the model's image: no second page)
    # the paper patches are centred on whole pixels: their pixels are the image's own, no interpolation
    gi = g.astype(np.intp)
    paper = resid[gi[:, 1, None] + dy.astype(np.intp), gi[:, 0, None] + dx.astype(np.intp)].astype(np.float64)
    # each dot's nearest bare-paper patches: its local noise, and its odd residual's reference
    paper_tree = cKDTree(g)
    near = paper_tree.query(xy, k=min(LOCAL_PATCHES, len(g)))[1].reshape(n, -1)
    resid_dots = sample_patches(resid, xy, dx, dy, cubic=True)  # what the model leaves on each dot
    shift_left = np.zeros((n, 2))  # the fit's shift (px, a template-strength dot) from what is left on the dot
    for sg, T in templates.items():
        gy_, gx_ = np.gradient(T)
        B = np.stack([T[in_disc], gx_[in_disc], gy_[in_disc]])
        Ginv = np.linalg.inv(B @ B.T)
        z = (paper @ B.T) @ Ginv.T  # (M, 3) = G^-1 B e per paper patch
        mine = sign == sg
        if not mine.any():
            continue
        shift_left[mine] = ((resid_dots[mine] @ B.T) @ Ginv.T)[:, 1:]
        C = _robust_cov(z[:, 1:]) * scale2  # mm^2, a dot of the template's strength
        amp = amp_all[mine]
        inv_a2 = 1.0 / np.clip(amp, 0.1, None) ** 2
        local = _local_noise_factor(z[:, 1:] * math.sqrt(scale2), C, near[mine])
        inv_a2 = inv_a2 * local
        values[mine, 0] = C[0, 0] * inv_a2
        values[mine, 1] = C[1, 1] * inv_a2
        values[mine, 2] = C[0, 1] * inv_a2
        values[mine, 3] = (C[0, 0] + C[1, 1]) / 2 * inv_a2
        info["template_dot_sigma_mm"]["bump" if sg > 0 else "pit"] = [float(np.sqrt(C[0, 0])),
                                                                        float(np.sqrt(C[1, 1]))]
    info["centre_noise"] = ("the template fit's Cramer-Rao bound from the sheet's bare paper "
                            f"({len(g)} patches)")
    if light_vector is not None:  # across the light: what the fit leaves on the dot beyond the paper's noise
        rho = _odd_residual_ratio(resid, resid_dots, paper, xy, g, light_vector, dx, dy, near, paper_tree,
                                  sign)
        lu = np.asarray(light_vector, float) / max(float(np.linalg.norm(light_vector)), 1e-12)
        nx, ny = -lu[1], lu[0]
        var_across = values[:, 0] * nx * nx + values[:, 1] * ny * ny + 2 * values[:, 2] * nx * ny
        left = _projected_residual_mm(shift_left @ np.array([nx, ny]), amp_all, sign, math.sqrt(scale2))
        # the larger of: the odd residual's energy as noise of that energy, and its effect on the centre
        # through the fit's own estimator beyond what the noise gives (an uneven rim, a lobe it leaves)
        extra = np.maximum((rho - 1) * var_across, left**2 - var_across)
        values[:, 0] += extra * nx * nx
        values[:, 1] += extra * ny * ny
        values[:, 2] += extra * nx * ny
        info["odd_residual_excess"] = {"dots": int((rho > 1).sum()), "median_of_those": float(np.median(rho[rho > 1]))
                                       if (rho > 1).any() else 1.0}
        wider = extra > 0
        info["across_residual_mm"] = {"dots": int(wider.sum()), "median_of_those": float(np.sqrt(np.median(
            extra[wider]))) if wider.any() else 0.0}
    if method:
        values[:, :3] = values[:, :3] + centre_method_cov(found, light_vector)
    return pd.DataFrame(values, index=out.index, columns=out.columns)


def _spread_sample(mask: np.ndarray, most: int) -> np.ndarray:
    """Indices of the True entries of `mask`, at most `most` of them evenly spread over their order (all when
    there are no more): the sample a sheet-wide statistic is read on."""
    idx = np.flatnonzero(mask)
    if len(idx) <= most:
        return idx
    return idx[(np.arange(most) * len(idx)) // most]


def _clean_of_other_sign(xy: np.ndarray, sign: np.ndarray, strength: np.ndarray, reach_px: float) -> np.ndarray:
    """Per dot: no dot of the other sign at least 0.6 times as strong within `reach_px` (as
    :func:`braillecheck.dots.templates.fit_templates` learns its templates from, over the reach of a
    neighbour's template into the dot's fit disc)."""
    from scipy.spatial import cKDTree

    clean = np.ones(len(xy), bool)
    pairs = cKDTree(xy).query_pairs(reach_px, output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        opposite = sign[i] != sign[j]
        i, j = i[opposite], j[opposite]
        clean[i[strength[j] >= 0.6 * strength[i]]] = False
        clean[j[strength[i] >= 0.6 * strength[j]]] = False
    return clean


def _projected_residual_mm(shift_px: np.ndarray, amplitude: np.ndarray, sign: np.ndarray, mm_per_px: float
                           ) -> np.ndarray:
    """Per dot, the shift across the light (mm) the fit's linear estimator ``G^-1 B`` makes of what the model
    leaves on the dot (`shift_px`: for a dot of the template's strength, over the dot's amplitude here), less
    its sign's median: a shift common to every dot of a side moves the lattice, not a pitch (the model's
    template a little off the fit's, a lobe every dot has alike). What the noise alone gives is taken off by
    the caller."""
    s = shift_px / np.clip(amplitude, 0.1, None) * mm_per_px
    for sg in (1, -1):
        mine = sign == sg
        if mine.sum() >= MIN_N:
            s[mine] -= np.median(s[mine])
    return s


def _odd_residual_ratio(resid: np.ndarray, resid_dots: np.ndarray, paper: np.ndarray, xy: np.ndarray,
                        paper_xy: np.ndarray, light_vector, dx: np.ndarray, dy: np.ndarray, near: np.ndarray,
                        paper_tree, sign: np.ndarray) -> np.ndarray:
    """Per dot, the factor (>= 1) on its across-light centre variance from what the fit leaves on it.

    The sheet's model of all dots (each its amplitude times its sign's template) taken off, a dot's
    residual within the fit's disc is split into its even and odd parts under the mirror across the
    light through its centre. A dot embossed larger, smaller, higher or lower than the template keeps
    that mirror symmetry (its shading is symmetric about the light's plane): its difference is even
    and moves no centre across the light, so the printer's size variation does not enter. What is odd
    moves the fitted centre across the light as noise of that energy would: a neighbour's lobe the
    model misses (the other side's dots of an interpoint sheet under a low light), an uneven rim,
    the noise itself. Its energy is compared with the same odd energy on the nearest bare paper
    patches (their median), and only the excess beyond what the noise alone reaches on the paper
    (`ODD_NULL_PERCENTILE` of the paper patches' own ratio) counts: factor 1 + max(0, ratio - that).
    `resid_dots`, `paper`: the residual `resid` at the disc's offsets (`dx`, `dy`: the disc is its own
    mirror image) round each dot (`xy`) and each paper patch (`paper_xy`); `near`: each dot's nearest paper
    patches (indices into `paper_xy`, whose cKDTree is `paper_tree`)."""
    from .dots.filters import sample_patches

    lu = np.asarray(light_vector, float) / max(float(np.linalg.norm(light_vector)), 1e-12)
    nx, ny = -lu[1], lu[0]
    d = dx * nx + dy * ny
    xm, ym = dx - 2 * d * nx, dy - 2 * d * ny

    def odd_part(a, c):
        return (a - sample_patches(resid, c, xm, ym, cubic=True)) / 2

    odd = odd_part(resid_dots, xy)
    for sg in (1, -1):  # a pattern every dot of a side has alike moves them all alike: no pitch sees it
        mine = sign == sg
        if mine.sum() >= MIN_N:
            odd[mine] -= np.median(odd[mine], axis=0)
    e_dot = np.sum(odd**2, axis=1)
    e_paper = np.sum(odd_part(paper, paper_xy) ** 2, axis=1)
    ref = np.median(e_paper[near], axis=1)
    some = _spread_sample(np.ones(len(paper_xy), bool), NULL_PATCHES)  # a percentile: a sample of the patches
    nn_p = paper_tree.query(paper_xy[some], k=near.shape[1])[1].reshape(len(some), -1)
    null = e_paper[some] / np.maximum(np.median(e_paper[nn_p], axis=1), 1e-30)
    q = float(np.percentile(null, ODD_NULL_PERCENTILE))  # what the noise alone reaches on bare paper
    return 1.0 + np.maximum(0.0, e_dot / np.maximum(ref, 1e-30) - q)


def _local_noise_factor(z: np.ndarray, C: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Every dot's noise variance over the sheet's: the fit's outputs z (M, 2) on the bare-paper patches,
    as chi^2 against the sheet's covariance C, their median over each dot's `near` ones (its
    `LOCAL_PATCHES` nearest, indices into z's rows) over that of a chi^2 with 2 degrees of freedom
    (2 ln 2). 1 where the noise is the same all over the sheet."""
    q = np.einsum("ni,ij,nj->n", z, np.linalg.pinv(C), z)  # chi^2 with 2 degrees of freedom for the sheet's noise
    return np.median(q[near], axis=1) / (2 * math.log(2))


def centre_method_cov(found: pd.DataFrame, light_vector=None) -> np.ndarray:
    """The centre method's own error, per dot: (N, 3) [var_x, var_y, cov_xy] in mm^2.

    Across the light `CENTRE_METHOD_MM[0]`; along it `CENTRE_METHOD_MM[1]` and
    `CENTRE_DIAMETER_SLOPE` times the dot's diameter over its side's median (a dot without a
    diameter: the side's 1.4826 MAD of diameters). Without a light direction (ink) the larger
    term on both axes.
    """
    n = len(found)
    across, along = CENTRE_METHOD_MM
    if light_vector is None:
        return np.tile([along**2, along**2, 0.0], (n, 1))
    lu = np.asarray(light_vector, float) / max(float(np.linalg.norm(light_vector)), 1e-12)
    dia = found["diameter_mm"].to_numpy(dtype=float) if "diameter_mm" in found.columns else np.full(n, np.nan)
    side = found["side"].to_numpy() if "side" in found.columns else np.zeros(n)
    excess = np.full(n, np.nan)
    for s_ in np.unique(side):
        k = side == s_
        d = dia[k]
        fin = np.isfinite(d)
        if fin.sum() >= MIN_N:
            med = np.median(d[fin])
            excess[k] = np.where(fin, np.abs(d - med), robust_std_mm(d))
    excess = np.where(np.isfinite(excess), excess, 0.0)
    var_along = along**2 + (CENTRE_DIAMETER_SLOPE * excess) ** 2
    var_across = across**2
    ox, oy = -lu[1], lu[0]  # across the light
    return np.stack([var_along * lu[0] ** 2 + var_across * ox**2, var_along * lu[1] ** 2 + var_across * oy**2,
                     var_along * lu[0] * lu[1] + var_across * ox * oy], 1)


# ----------------------------------------------------------------------------- per sheet


def centre_sigma_mm(dots: pd.DataFrame) -> float:
    """Dot centre noise per axis (mm): the median distance of the sheet's dots from their
    fitted lattice sites over the median of a 2-D normal's distance (sqrt(2 ln 2) sigma)."""
    d = dots.loc[dots["line"] >= 0, "deviation_mm"].to_numpy(dtype=float)
    d = d[np.isfinite(d)]
    if len(d) < 5:
        return float("nan")
    return float(np.median(d) / _RAYLEIGH_MEDIAN)


def robust_std_mm(values: np.ndarray) -> float:
    """1.4826 x the median absolute deviation (mm); NaN for fewer than MIN_N values."""
    v = values[np.isfinite(values)]
    if len(v) < MIN_N:
        return float("nan")
    return float(1.4826 * np.median(np.abs(v - np.median(v))))


def diameter_sigma_mm(dots: pd.DataFrame) -> float:
    """Spread of the sheet's base diameters (1.4826 MAD, mm): an upper bound of the
    diameter measurement's noise (it includes the printer's own variation)."""
    return robust_std_mm(dots.loc[dots["line"] >= 0, "diameter_mm"].to_numpy(dtype=float))


def calibration_std_mm(measurements: pd.DataFrame, dots: pd.DataFrame, cameras) -> np.ndarray:
    """Standard uncertainty (mm) of every measurement due to the calibration alone.

    dots: with dot_id, x_px, y_px (input image pixels), diameter_mm. Pairs: the spread of
    their plane distance over the sampled cameras; a diameter: the spread of the plane
    length of a segment as long as the diameter through the dot's centre (along x and y,
    averaged); positions (deviations from the lattice): 0 (a lattice fitted to the same dots
    moves with them)."""
    out = np.zeros(len(measurements))
    if not cameras or len(measurements) == 0:
        return out
    d = dots.set_index("dot_id")
    ids = d.index.to_numpy()
    px = d[["x_px", "y_px"]].to_numpy(dtype=float)
    pos = {i: k for k, i in enumerate(ids)}
    kinds = measurements["kind"].to_numpy()
    ia = np.array([pos.get(int(i), -1) for i in measurements["id_a"]])
    ib = np.array([pos.get(int(i), -1) for i in measurements["id_b"]])
    pair = np.isin(kinds, _PAIR_KINDS) & (ia >= 0) & (ib >= 0)
    dia = (kinds == "dot_diameter") & (ia >= 0)
    # a diameter: a segment of its length in pixels centred on the dot, along x and along y
    j = ia[dia]
    v = measurements.loc[dia, "value_mm"].to_numpy(dtype=float)
    if dia.any():
        c0 = cameras[0]  # local px per mm at each dot: one pixel step along x and y on the plane
        p0 = c0.pixel_to_plane(px[j])
        step = (np.linalg.norm(c0.pixel_to_plane(px[j] + [1.0, 0.0]) - p0, axis=1)
                + np.linalg.norm(c0.pixel_to_plane(px[j] + [0.0, 1.0]) - p0, axis=1)) / 2
        scale = 1.0 / step
        half = (v * scale / 2)[:, None]
        ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        ends = [px[j] - half * ex, px[j] + half * ex, px[j] - half * ey, px[j] + half * ey]
    else:
        ends = []
    allpx = np.concatenate([px] + ends)
    planes = np.stack([c.pixel_to_plane(allpx) for c in cameras])  # (S, N + 4 M, 2)
    n, k = len(px), len(j)
    if pair.any():
        dots_pl = planes[:, :n]
        dist = np.linalg.norm(dots_pl[:, ib[pair]] - dots_pl[:, ia[pair]], axis=2)
        out[pair] = dist.std(axis=0, ddof=1)
    if dia.any():
        e = [planes[:, n + i * k:n + (i + 1) * k] for i in range(4)]
        rel = []
        for a, b in ((e[0], e[1]), (e[2], e[3])):
            lengths = np.linalg.norm(b - a, axis=2)
            rel.append(lengths.std(axis=0, ddof=1) / lengths.mean(axis=0))
        out[dia] = v * np.mean(rel, axis=0)
    return out


def add_uncertainty(measurements: pd.DataFrame, dots: pd.DataFrame, camera=None, *, seed: int = 0,
                    n_samples: int = N_SAMPLES) -> tuple[pd.DataFrame, dict]:
    """Add `uncertainty_mm` (expanded, k = 2) and `status` (ok / uncertain / violation).

    measurements: after check.apply_profile (value_mm, min_mm, max_mm, ok); dots: dot_id, line,
    x_px, y_px, plane_x_mm, plane_y_mm, diameter_mm, deviation_mm (and side, when both sides are
    measured), and the centre covariance of :func:`centre_noise` (centre_var_x_mm2,
    centre_var_y_mm2, centre_cov_xy_mm2, centre_noise_var_mm2; without them the sheet's own
    spread stands in). camera: the CameraModel (None in scanner mode: the centre terms only).
    Returns (measurements, summary dict of what went in)."""
    m = measurements.copy()
    cameras = sample_cameras(camera, n_samples, seed) if camera is not None else None
    u_cal = calibration_std_mm(m, dots, cameras)
    u = np.zeros(len(m))
    # the sheet's own spread of centres and diameters: only where a dot has no centre noise of its own
    info = {"k": K_COVERAGE, "fallback_centre_sigma_mm": {}, "pitch_sigma_mm": {}, "fallback_diameter_sigma_mm": {},
            "diameter_method_mm": DIAMETER_METHOD_MM, "diameter_clipped_mm": DIAMETER_CLIPPED_MM,
            "diameter_blind_mm": DIAMETER_BLIND_MM}
    per_dot = {"centre_var_x_mm2", "centre_var_y_mm2", "centre_cov_xy_mm2"} <= set(dots.columns)
    if per_dot:
        d = dots.set_index("dot_id")
        pos = {i: k for k, i in enumerate(d.index.to_numpy())}
        C = np.stack([d["centre_var_x_mm2"], d["centre_cov_xy_mm2"], d["centre_cov_xy_mm2"],
                      d["centre_var_y_mm2"]], 1).reshape(-1, 2, 2).astype(float)
        noise_var = (d["centre_noise_var_mm2"].to_numpy(dtype=float) if "centre_noise_var_mm2" in d.columns
                     else (C[:, 0, 0] + C[:, 1, 1]) / 2)
        P = d[["plane_x_mm", "plane_y_mm"]].to_numpy(dtype=float) if "plane_x_mm" in d.columns else None
        from .dots.clipped import CLIPPED_BLIND_SHARE, CLIPPED_SHARE_MIN

        clipped = (d["clipped_share"].to_numpy(dtype=float) >= CLIPPED_SHARE_MIN if "clipped_share" in d.columns
                   else np.zeros(len(d), bool))
        # where the diameter was measured again without its lit side (dots.clipped.clip_aware_radii's blind
        # remeasure, the paper round the dot at white), and only there: a dot as clipped whose own circle gave its
        # diameter (paper below white) keeps its uncertainty (a table without the column: the blinded share)
        blind = (d["clipped_blind"].to_numpy(dtype=bool) if "clipped_blind" in d.columns else
                 d["clipped_share"].to_numpy(dtype=float) >= CLIPPED_BLIND_SHARE if "clipped_share" in d.columns
                 else np.zeros(len(d), bool))
        ia = np.array([pos.get(int(i), -1) for i in m["id_a"]])
        ib = np.array([pos.get(int(i), -1) for i in m["id_b"]])
    sides = dots["side"].unique() if "side" in dots.columns else [None]
    side_of = m["side"].to_numpy() if "side" in m.columns else np.array([None] * len(m))
    kinds = m["kind"].to_numpy()
    info["centre"] = ("per dot, from the image (uncertainty.centre_noise)" if per_dot else
                      "the sheet's own spread (no per-dot centre noise: an upper bound, printer's variation included)")
    info["centre_method_mm"] = CENTRE_METHOD_MM
    for side in sides:
        sd = dots if side is None or "side" not in dots.columns else dots[dots["side"] == side]
        sel = np.ones(len(m), bool) if "side" not in m.columns else (side_of == side)
        sc, sdia = centre_sigma_mm(sd), diameter_sigma_mm(sd)
        info["fallback_centre_sigma_mm"][str(side or "sheet")] = sc
        info["fallback_diameter_sigma_mm"][str(side or "sheet")] = sdia
        sc = 0.0 if not np.isfinite(sc) else sc
        sdia = 0.0 if not np.isfinite(sdia) else sdia
        for kind in _PAIR_KINDS:
            k = sel & (kinds == kind)
            if per_dot and P is not None and k.any():
                a, b = ia[k], ib[k]
                nv = P[b] - P[a]
                nv /= np.maximum(np.linalg.norm(nv, axis=1, keepdims=True), 1e-12)
                var = np.einsum("ni,nij,nj->n", nv, C[a] + C[b], nv)
                u[k] = np.sqrt(var)
                bad = ~np.isfinite(u[k])
            else:
                bad = np.ones(int(k.sum()), bool)
            if bad.any():  # no per-dot noise: the sheet's own spread of this pitch (an upper bound)
                spread = robust_std_mm(m.loc[k, "value_mm"].to_numpy(dtype=float))
                uk = u[k]
                uk[bad] = spread if np.isfinite(spread) else math.sqrt(2) * sc
                u[k] = uk
            info["pitch_sigma_mm"][f"{side or 'sheet'}:{kind}"] = float(np.median(u[k])) if k.any() else None
        for kind in ("position", "dot_diameter"):
            k = sel & (kinds == kind)
            if per_dot and k.any():
                a = ia[k]
                # a position is a distance from the site, in an unknown direction: the centre's
                # mean variance per axis; a diameter: see DIAMETER_NOISE_FACTOR
                if kind == "position":
                    uk = np.sqrt((C[a, 0, 0] + C[a, 1, 1]) / 2)
                else:  # the edge points' noise (not the centre method's terms) and the diameter's method
                    uk = np.sqrt(DIAMETER_NOISE_FACTOR**2 * noise_var[a] + DIAMETER_METHOD_MM**2
                                 + (DIAMETER_CLIPPED_MM * clipped[a]) ** 2 + (DIAMETER_BLIND_MM * blind[a]) ** 2)
                fallback = sc if kind == "position" else math.hypot(sdia, DIAMETER_METHOD_MM)
                u[k] = np.where(np.isfinite(uk), uk, fallback)
            elif k.any():
                u[k] = sc if kind == "position" else math.hypot(sdia, DIAMETER_METHOD_MM)
    u = np.sqrt(u**2 + u_cal**2)
    m["uncertainty_mm"] = K_COVERAGE * u
    from .check import decide

    m["status"] = decide(m)
    info["calibration"] = ("sampled from the calibration's covariance (intrinsics and plane pose)" if cameras else
                           "not included: " + ("scanner mode (the scale given by --dpi / --px-per-mm is taken as "
                                               "exact)" if camera is None else "the calibration file carries no "
                                               "covariance (recalibrate with this version)"))
    info["calibration_u_max_mm"] = float(K_COVERAGE * u_cal.max()) if len(u_cal) else 0.0
    info["plane_offset"] = "taken as exact (its measurement's uncertainty is not included)"
    return m, info

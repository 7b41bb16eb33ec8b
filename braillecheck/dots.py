"""Dot detection: from a rectified (metric) image to dot centres and diameters in mm.

Two detectors share one refinement:

* ``threshold`` (the original method): threshold a dot-ness map (Otsu, adaptive or a
  fixed value), remove objects smaller than a given area in mm^2, label connected
  components (8-connectivity) and take their centroids;
* ``matched`` (default for embossed dots): correlate the local contrast with the
  light-and-shadow signature of a bump under raking light (an odd kernel along the
  light direction), so that the highlight and the shadow of one dot make a single
  response; bumps respond positively and the other side's pits negatively.

The matched detector's candidates get their strength from a joint fit of the sheet's
own learned dot templates (_explain), and each kept dot's position from a shift of
its template (_template_positions). Every dot is then refined the same way: along
32 rays from its centre the outer half-maximum of the local contrast marks the dot's
base edge; a robust circle fit through those edge points gives the base diameter
(and the centre, for the threshold detector or ``centre="circle"``; the matched
detector keeps its template position, moved by the sheet's median offset to the
circles, see _peak_centres). Rays that see a cast shadow or a highlight crossover
are rejected as outliers.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import BrailleCheckError

LIGHTS = {"top": (0.0, -1.0), "bottom": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}


@dataclass
class DotOptions:
    mode: str = "auto"  # auto | embossed | ink
    detector: str = "auto"  # auto | matched | threshold
    threshold: str = "otsu"  # otsu | adaptive | a number in (0, 1)
    min_dot_mm: float = 0.5  # smallest dot diameter considered a dot
    nominal_diameter_mm: float = 1.45
    min_pitch_mm: float = 2.0  # two dots are never closer than this
    light: str = "auto"  # auto | top | bottom | left | right | an angle in degrees
    weighted_centroid: bool = False
    centre: str = "peak"  # peak | circle: how a dot's centre is measured (see _peak_centres)
    min_strength: float = 0.4  # matched detector: a dot answers at least this share of the sheet's typical dot


def paper_mask(img: np.ndarray, valid: np.ndarray, px_per_mm: float, margin_mm: float = 2.5) -> np.ndarray:
    """The sheet itself: the largest connected region at paper brightness, holes (stains) filled,
    shrunk by a margin. Scanner lids, dark page edges and the table around a sheet are left out,
    so that their edges are not taken for dots."""
    import cv2
    from scipy.ndimage import binary_fill_holes

    f = max(1, int(round(px_per_mm)))  # work at ~1 px/mm
    h, w = img.shape
    small = cv2.resize(np.where(valid, img, 0).astype(np.float32), (max(1, w // f), max(1, h // f)),
                       interpolation=cv2.INTER_AREA)
    vs = cv2.resize(valid.astype(np.float32), (small.shape[1], small.shape[0]), interpolation=cv2.INTER_AREA) > 0.99
    if not vs.any():
        return valid
    level = float(np.median(small[vs]))
    smooth = cv2.medianBlur(np.clip(small / max(2 * level, 1e-6) * 255, 0, 255).astype(np.uint8), 5)
    paper = (np.abs(smooth.astype(np.float32) / 127.5 - 1.0) < 0.2) & vs
    n, lab, stats, _ = cv2.connectedComponentsWithStats(paper.astype(np.uint8), connectivity=8)
    if n <= 1:
        return valid
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    sheet = binary_fill_holes(lab == biggest)
    k = max(1, int(round(margin_mm * px_per_mm / f)))
    # the image's own border counts as the sheet's edge: a sheet cut off by the image (a torn or
    # perforated edge a few pixels wide is lost in the downsampling) keeps the same margin
    sheet = cv2.erode(sheet.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)),
                      borderType=cv2.BORDER_CONSTANT, borderValue=0)
    full = cv2.resize(sheet, (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
    return valid & full


def local_contrast(img: np.ndarray, valid: np.ndarray, px_per_mm: float, window_mm: float = 6.0) -> np.ndarray:
    """Relative deviation from the local paper level: img / background - 1 (0 on paper)."""
    import cv2

    work = img.copy()
    fill = float(np.median(img[valid])) if valid.any() else 0.5
    work[~valid] = fill
    # the median of a ~6 mm window ignores dots (they cover well under half of any window)
    f = max(1, int(round(px_per_mm / 2.0)))  # work at ~2 px/mm
    small = cv2.resize(work, (max(1, work.shape[1] // f), max(1, work.shape[0] // f)), interpolation=cv2.INTER_AREA)
    k = int(round(window_mm * px_per_mm / f)) | 1
    k = max(3, min(k, 255))
    s8 = np.clip(small / max(fill * 2, 1e-6) * 255, 0, 255).astype(np.uint8)
    bg8 = cv2.medianBlur(s8, k)
    bg = bg8.astype(np.float32) / 255 * max(fill * 2, 1e-6)
    bg = cv2.GaussianBlur(bg, (0, 0), k / 4)
    bg = cv2.resize(bg, (work.shape[1], work.shape[0]), interpolation=cv2.INTER_LINEAR)
    out = work / np.maximum(bg, 1e-4) - 1.0
    out[~valid] = 0.0
    return out.astype(np.float32)


def _half_responses(contrast: np.ndarray, u, radius_px: float, resp=None):
    """Weighted mean contrast over the half of a disc towards the light (lit) and the half away
    from it (far), weights growing linearly with the distance along the light axis: lit - far
    is the odd matched filter of `_odd_kernels` along u. `resp`: that filter's x and y responses
    (from light_direction), if already at hand; lit - far is then their combination along u,
    and only lit + far is filtered."""
    import cv2

    kx, ky = _odd_kernels(radius_px)
    k = kx * u[0] + ky * u[1]
    if resp is None:
        lit = cv2.filter2D(contrast, -1, np.clip(k, 0, None), borderType=cv2.BORDER_REPLICATE)
        far = cv2.filter2D(contrast, -1, np.clip(-k, 0, None), borderType=cv2.BORDER_REPLICATE)
        return lit, far
    odd = resp[0] * np.float32(u[0]) + resp[1] * np.float32(u[1])
    both = cv2.filter2D(contrast, -1, np.abs(k), borderType=cv2.BORDER_REPLICATE)
    return (both + odd) * 0.5, (both - odd) * 0.5


def _odd_kernels(radius_px: float):
    """Kernels (x * disc, y * disc) / norm: their combination cos*Kx + sin*Ky is the bump signature."""
    r = int(np.ceil(radius_px * 1.25))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float32)
    rr = np.hypot(xx, yy)
    w = np.clip(radius_px * 1.15 - rr, 0, 1)  # soft disc a little larger than the dot
    kx, ky = xx * w, yy * w
    norm = np.sqrt((kx * kx).sum())
    return kx / norm, ky / norm


def light_direction(contrast: np.ndarray, px_per_mm: float, nominal_diameter_mm: float, light: str = "auto"):
    """Unit vector (in image x, y) pointing towards the light, and how it was found."""
    import cv2

    given = None
    if light in LIGHTS:
        given = np.array(LIGHTS[light])
    else:
        try:
            ang = float(light)
            a = np.radians(ang)
            return np.array([np.cos(a), np.sin(a)]), f"given ({ang:g} deg)", None
        except ValueError:
            if light != "auto":
                raise BrailleCheckError(f"--light '{light}': use auto, top, bottom, left, right or an angle in degrees")
    kx, ky = _odd_kernels(nominal_diameter_mm / 2 * px_per_mm)
    rx = cv2.filter2D(contrast, -1, kx, borderType=cv2.BORDER_REPLICATE)
    ry = cv2.filter2D(contrast, -1, ky, borderType=cv2.BORDER_REPLICATE)
    # towards the light a bump is bright: its response vector (rx, ry) points to the light, a
    # pit's away from it. The axis is the mode of the response directions (mod 180 deg) at the
    # peaks of the response magnitude: every dot shares it, while the long edges of stains, folds
    # and page borders spread over all directions and would pull a mean. It is then refined by
    # the doubled-angle mean of the peaks within 20 deg of the mode.
    r = nominal_diameter_mm / 2 * px_per_mm
    k = max(3, int(r * 3.2) | 1)
    mag = np.hypot(rx, ry)
    mx = cv2.dilate(mag, np.ones((k, k), np.uint8))
    ys, xs = np.nonzero((mag >= mx) & (mag > 6 * _noise_sigma(rx)))
    if len(xs) == 0:
        if given is not None:
            return given, f"given ({light})", (rx, ry)
        return np.array([0.0, -1.0]), "auto (no dots seen; assumed top)", (rx, ry)
    ang = np.mod(np.degrees(np.arctan2(ry[ys, xs], rx[ys, xs])), 180.0)
    w = mag[ys, xs]
    hist = np.bincount(np.minimum((ang / 5).astype(int), 35), weights=w, minlength=36)
    hist = hist + np.roll(hist, 1) + np.roll(hist, -1)
    mode = (np.argmax(hist) + 0.5) * 5
    near = np.abs((ang - mode + 90) % 180 - 90) < 20
    z = ((rx[ys, xs] + 1j * ry[ys, xs])[near]) ** 2
    axis = np.angle(z.sum()) / 2
    u = np.array([np.cos(axis), np.sin(axis)])
    if given is not None:
        # a named side gives the sign and roughly the axis: the axis itself is measured, within
        # 20 deg of it (a scanner's lamp is rarely square to the page: 3 deg off on DSBI's scans)
        if abs(u @ given) < np.cos(np.radians(20)):
            return given, f"given ({light}; the dots' own axis is more than 20 deg away, not used)", (rx, ry)
        u = u if u @ given > 0 else -u
        return u, f"given ({light}), axis measured at {np.degrees(np.arctan2(u[1], u[0])):.1f} deg", (rx, ry)
    # the sign: a bump lit from one side looks, to first order, like a pit lit from the other,
    # so the image alone does not tell them apart. This side's dots are taken to be the majority
    # of the main lobes (after side-lobe suppression). On interpoint sheets with as many pits as
    # bumps this is a guess: give --light there (cues tried and rejected on DSBI: see README).
    resp = rx * u[0] + ry * u[1]
    pts = np.concatenate([_peak_positions(resp, r), _peak_positions(-resp, r)])
    vals = resp[pts[:, 1], pts[:, 0]]
    pts, vals = _drop_side_lobes(pts.astype(np.float64), vals, u, r)
    npos, nneg = int((vals > 0).sum()), int((vals < 0).sum())
    how = f"majority, {max(npos, nneg)} of {npos + nneg} main lobes"
    if nneg > npos:
        u = -u
    return u, f"auto ({np.degrees(np.arctan2(u[1], u[0])):.0f} deg in the rectified image; sign: {how})", (rx, ry)


def _peak_positions(resp: np.ndarray, radius_px: float) -> np.ndarray:
    """Main lobes of the signed response: maxima of |resp| (side lobes are weaker) with resp > 0.
    Returns (N, 2) integer x, y."""
    import cv2

    k = max(3, int(radius_px * 3.2) | 1)
    a = np.abs(resp)
    mx = cv2.dilate(a, np.ones((k, k), np.uint8))  # square window: O(1) per pixel in OpenCV
    thr = 6 * _noise_sigma(resp)
    ys, xs = np.nonzero((a >= mx) & (resp > thr))
    return np.stack([xs, ys], 1)


def _noise_sigma(a: np.ndarray) -> float:
    v = a[::3, ::3].ravel()
    return float(1.4826 * np.median(np.abs(v - np.median(v)))) + 1e-9


def _threshold_mask(score: np.ndarray, valid: np.ndarray, method: str, px_per_mm: float) -> np.ndarray:
    import cv2
    from skimage.filters import threshold_otsu

    if method == "otsu":
        vals = score[valid]
        vals = vals[vals > 0]
        if vals.size < 10:
            return np.zeros_like(valid)
        t = threshold_otsu(vals)
        t = max(t, 5 * _noise_sigma(score))
        return (score > t) & valid
    if method == "adaptive":
        block = int(px_per_mm * 4) | 1
        local = cv2.GaussianBlur(score, (block, block), 0)
        return (score > local + 5 * _noise_sigma(score)) & valid
    try:
        value = float(method)
    except ValueError:
        raise BrailleCheckError(f"--threshold '{method}': use otsu, adaptive or a number between 0 and 1")
    if not 0 < value < 1:
        raise BrailleCheckError(f"--threshold {value}: a fixed threshold is a grey level between 0 and 1")
    return None  # fixed thresholds apply to the grey image itself (handled by the caller)


def _components(mask: np.ndarray, score: np.ndarray, px_per_mm: float, min_dot_mm: float, weighted: bool):
    from skimage.measure import label, regionprops
    from skimage.morphology import remove_small_objects

    min_area_px = np.pi * (min_dot_mm / 2) ** 2 * px_per_mm**2 * 0.5
    mask = remove_small_objects(mask, max_size=max(1, int(min_area_px)))
    lab = label(mask, connectivity=2)
    props = regionprops(lab, intensity_image=np.clip(score, 0, None))
    out = []
    for p in props:
        cy, cx = p.centroid_weighted if weighted else p.centroid
        out.append((cx, cy, p.area))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def _refine(contrast_abs: np.ndarray, centres: np.ndarray, radius_px: float, n_rays: int = 32, iterations: int = 3,
            shadow_dir=None, shadow_half_angle_deg: float = 55.0):
    """Robust circle fit to the outer half-maximum edge of |contrast| around each centre.

    `shadow_dir` (N, 2): for bumps, the direction away from the light, where the cast
    shadow hides the base edge; rays within the half angle of it are not used.
    Returns (centres (N, 2), radii (N,), n_inliers (N,)); NaN where the fit failed.
    """

    N = len(centres)
    if N == 0:
        return centres.reshape(0, 2), np.zeros(0), np.zeros(0, int)
    theta = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    step = 0.25
    r_max = radius_px * 1.9
    rs = np.arange(0, r_max, step)
    c = centres.copy()
    radii = np.full(N, np.nan)
    inl = np.zeros(N, int)
    for _ in range(iterations):
        X = c[:, 0, None, None] + rs[None, None, :] * np.cos(theta)[None, :, None]
        Y = c[:, 1, None, None] + rs[None, None, :] * np.sin(theta)[None, :, None]
        prof = _sample(contrast_abs, X, Y, replicate=True)
        inner = rs >= radius_px * 0.25
        p = np.where(inner[None, None, :], prof, 0)
        jmax = p.argmax(axis=2)
        pmax = np.take_along_axis(p, jmax[..., None], 2)[..., 0]
        half = pmax / 2
        below = (p < half[..., None]) & (np.arange(len(rs))[None, None, :] > jmax[..., None])
        has = below.any(axis=2)
        j1 = np.where(has, below.argmax(axis=2), len(rs) - 1)
        j0 = np.maximum(j1 - 1, 0)
        p1 = np.take_along_axis(p, j1[..., None], 2)[..., 0]
        p0 = np.take_along_axis(p, j0[..., None], 2)[..., 0]
        frac = np.clip((p0 - half) / np.maximum(p0 - p1, 1e-9), 0, 1)
        r_half = rs[j0] + frac * step
        # The base edge is where the profile falls fastest. The half-maximum crossing alone is biased
        # outwards by blur: the profile peaks at the edge, so blur lowers the peak more than the step.
        # Search the steepest descent between the peak and just beyond the half-maximum crossing.
        g = np.diff(p, axis=2)  # g[j] is the slope between samples j and j + 1
        jj = np.arange(g.shape[2])[None, None, :]
        win = (jj >= jmax[..., None]) & (jj <= (j1 + int(round(1.5 / step)))[..., None])
        gw = np.where(win, g, np.inf)
        jm = np.clip(gw.argmin(axis=2), 1, g.shape[2] - 2)
        gm = np.take_along_axis(g, jm[..., None], 2)[..., 0]
        ga = np.take_along_axis(g, (jm - 1)[..., None], 2)[..., 0]
        gb = np.take_along_axis(g, (jm + 1)[..., None], 2)[..., 0]
        den = ga - 2 * gm + gb
        off = np.where(np.abs(den) > 1e-12, np.clip(0.5 * (ga - gb) / np.where(np.abs(den) > 1e-12, den, 1), -0.5, 0.5), 0)
        r_steep = rs[jm] + step / 2 + off * step
        ok = has & (pmax > 0)
        if shadow_dir is not None:
            cosang = np.cos(theta)[None, :] * shadow_dir[:, 0:1] + np.sin(theta)[None, :] * shadow_dir[:, 1:2]
            ok &= cosang < np.cos(np.radians(shadow_half_angle_deg))
        # the centre from the half-maximum edge points (precise); the radius from the steepest
        # descent (unbiased by blur), as the median over the rays that agree with the circle
        ex = c[:, 0, None] + r_half * np.cos(theta)[None, :]
        ey = c[:, 1, None] + r_half * np.sin(theta)[None, :]
        cc, rr, nin = _robust_circles(ex, ey, ok)
        dist = np.hypot(ex - cc[:, 0:1], ey - cc[:, 1:2])
        agree = ok & (np.abs(dist - rr[:, None]) < 1.0) & np.isfinite(r_steep)
        shift = np.where(agree, r_steep - r_half, np.nan)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            corr = np.nanmedian(np.where(agree.any(1)[:, None], shift, 0.0), axis=1)
        rr = rr + np.where(np.isfinite(corr), corr, 0.0)
        good = np.isfinite(rr)
        c[good] = cc[good]
        radii = rr
        inl = nin
    return c, radii, inl


def _fit_circles(x, y, w):
    """Weighted algebraic (Kasa) circle fits, one per row. Returns (cx, cy, r)."""
    A11 = (w * x * x).sum(1); A12 = (w * x * y).sum(1); A13 = (w * x).sum(1)
    A22 = (w * y * y).sum(1); A23 = (w * y).sum(1); A33 = w.sum(1)
    z = x * x + y * y
    b1 = (w * x * z).sum(1); b2 = (w * y * z).sum(1); b3 = (w * z).sum(1)
    A = np.stack([np.stack([A11, A12, A13], -1), np.stack([A12, A22, A23], -1), np.stack([A13, A23, A33], -1)], -2)
    b = np.stack([b1, b2, b3], -1)
    det = np.linalg.det(A)
    okm = np.abs(det) > 1e-12
    sol = np.full((len(x), 3), np.nan)
    if okm.any():
        sol[okm] = np.linalg.solve(A[okm], b[okm][..., None])[..., 0]
    cx, cy = sol[:, 0] / 2, sol[:, 1] / 2
    r = np.sqrt(np.clip(sol[:, 2] + cx * cx + cy * cy, 0, None))
    return cx, cy, r


def _robust_circles(ex, ey, ok):
    """Fit, keep the 60 % best edge points, refit, reject beyond 2.5 robust sigma, refit."""
    w = ok.astype(np.float64)
    ex0 = np.where(ok, ex, 0.0)
    ey0 = np.where(ok, ey, 0.0)
    # centre the coordinates per dot for numerical stability
    mx = (ex0 * w).sum(1) / np.maximum(w.sum(1), 1)
    my = (ey0 * w).sum(1) / np.maximum(w.sum(1), 1)
    x, y = ex0 - mx[:, None], ey0 - my[:, None]
    cx, cy, r = _fit_circles(x, y, w)
    res = np.abs(np.hypot(x - cx[:, None], y - cy[:, None]) - r[:, None])
    res = np.where(ok, res, np.inf)
    k = np.maximum((ok.sum(1) * 0.75).astype(int), 3)
    order = np.sort(res, axis=1)
    cut = np.take_along_axis(order, (k - 1)[:, None], 1)
    w = (ok & (res <= cut)).astype(np.float64)
    cx, cy, r = _fit_circles(x, y, w)
    res = np.abs(np.hypot(x - cx[:, None], y - cy[:, None]) - r[:, None])
    res = np.where(ok, res, np.inf)
    inl_res = np.where(w > 0, res, np.nan)
    with warnings.catch_warnings():  # rows without inliers give NaN: those fits fail below
        warnings.simplefilter("ignore", RuntimeWarning)
        sigma = 1.4826 * np.nanmedian(inl_res, axis=1)
    sigma = np.maximum(sigma, 0.15)
    w = (ok & (res <= 2.5 * sigma[:, None] + 0.1)).astype(np.float64)
    cx, cy, r = _fit_circles(x, y, w)
    n = w.sum(1).astype(int)
    bad = n < 8
    r[bad] = np.nan
    return np.stack([cx + mx, cy + my], 1), r, n


#: Candidates are found on a copy at about this scale (px/mm); centres and diameters are
#: then refined at full resolution. Keeps 12 MP sheets fast without losing accuracy.
DETECT_PX_PER_MM = 8.0


def _shrink(img: np.ndarray, f: int) -> np.ndarray:
    import cv2

    if f == 1:
        return img
    return cv2.resize(img, (img.shape[1] // f, img.shape[0] // f), interpolation=cv2.INTER_AREA)


def detect_dots(rect: np.ndarray, valid: np.ndarray, px_per_mm: float, opts: DotOptions | None = None,
                sides=("recto", "verso")):
    """Detect dots in a rectified image. Returns (DataFrame, info dict).

    The DataFrame has one row per dot: x_rect_px, y_rect_px (pixel centres at integers),
    diameter_mm, response (signed: > 0 this side's bumps, < 0 the other side's pits or
    ink), side ('recto' or 'verso'), contrast. Only the dots of `sides` get the full-resolution
    refinement (diameter, centre offset); the others keep their detection-copy centres and no
    diameter, for overlays (the two sides' dots do not interact after the template fit).
    """
    import cv2
    from scipy.ndimage import map_coordinates

    opts = opts or DotOptions()
    if opts.min_dot_mm <= 0:
        raise BrailleCheckError(f"--min-dot-mm {opts.min_dot_mm}: must be positive")
    info: dict = {}
    valid = paper_mask(rect, valid, px_per_mm)
    info["sheet_area_share"] = round(float(valid.mean()), 4)
    contrast = local_contrast(rect, valid, px_per_mm)
    # --- candidates, on a copy at about DETECT_PX_PER_MM
    f = max(1, int(px_per_mm // DETECT_PX_PER_MM))
    s_mm = px_per_mm / f
    con_s = _shrink(contrast, f)
    valid_s = _shrink(valid.astype(np.float32), f) > 0.999
    info["detection_px_per_mm"] = float(s_mm)
    sample = con_s[valid_s][::3]
    mode = opts.mode
    if mode == "auto":
        hi = float(np.percentile(sample, 99.95)) if sample.size else 0.0
        lo = float(np.percentile(sample, 0.05)) if sample.size else 0.0
        mode = "ink" if -lo > 3.0 * max(hi, 1e-6) else "embossed"
    info["mode"] = mode
    detector = opts.detector
    if detector == "auto":
        detector = "threshold" if mode == "ink" else "matched"
    if detector == "matched" and mode == "ink":
        raise BrailleCheckError("the matched detector finds embossed dots by their highlight and shadow; "
                                "ink dots have neither: use --detector threshold (or auto)")
    info["detector"] = detector
    radius_s = opts.nominal_diameter_mm / 2 * s_mm
    radius_px = opts.nominal_diameter_mm / 2 * px_per_mm
    sign = None
    if mode == "ink":
        score = -con_s
    else:
        u, how, resp = light_direction(con_s, s_mm, opts.nominal_diameter_mm, opts.light)
        info["light"] = how
        info["light_vector"] = [float(u[0]), float(u[1])]
        if detector == "matched":
            lit, far = _half_responses(con_s, u, radius_s, resp)
            sign = lit - far
            # a bump shows a highlight towards the light and a pit away from it: the edge of a
            # stroke of ink, a stain or the page, and the dark side of a pit's shadow, have none
            score = np.clip(np.maximum(np.minimum(lit, sign), np.minimum(far, -sign)), 0, None)
        else:
            if resp is None:
                kx, ky = _odd_kernels(radius_s)
                resp = (cv2.filter2D(con_s, -1, kx, borderType=cv2.BORDER_REPLICATE),
                        cv2.filter2D(con_s, -1, ky, borderType=cv2.BORDER_REPLICATE))
            sign = resp[0] * u[0] + resp[1] * u[1]
            score = np.abs(cv2.GaussianBlur(con_s, (0, 0), radius_s / 3))
    score = np.where(valid_s, score, 0).astype(np.float32)
    s0 = None
    if detector == "matched":
        # generous candidates (3 sigma of the response noise, each sign on its own: a faint bump
        # beside a strong pit is a maximum of its own sign only), then every candidate's strength
        # from a joint fit of the sheet's own dot templates (_explain): a side lobe or a shadow
        # explained by a stronger neighbour gets no strength of its own
        inner = cv2.erode(valid_s.astype(np.uint8), np.ones((2 * int(radius_s * 1.25) + 1,) * 2, np.uint8)) > 0
        mask = (score > 3 * _noise_sigma(sign)) & inner
        centres = np.concatenate([_peaks(sign, mask, s_mm, opts.min_pitch_mm),
                                  _peaks(-sign, mask, s_mm, opts.min_pitch_mm)])
        info["candidates"] = int(len(centres))
        if len(centres) > 200_000:
            raise BrailleCheckError("more than 200,000 dot candidates: this does not look like a braille sheet")
        s0 = sign[centres[:, 1].astype(int), centres[:, 0].astype(int)] if len(centres) else np.zeros(0)
        peak_s = _subpixel_peaks(sign, centres, s0)
        fit = _explain(con_s, peak_s, s0, radius_s, s_mm)
        if fit.templates is not None and opts.light == "auto":
            flip, how = _bump_sign_from_templates(fit.templates, fit.learned)
            if flip:  # the other sign's dots are the bumps: the light comes from the other side
                u, s0 = -u, -s0
                lit, far = far, lit
                fit.swap_signs()
                info["light_vector"] = [float(u[0]), float(u[1])]
            if how:
                info["light"] = (f"auto ({np.degrees(np.arctan2(u[1], u[0])):.0f} deg in the rectified image; "
                                 f"sign: {how})")
        if fit.templates is not None:
            # dots hidden by a stronger neighbour's lobe (a faint pit beside a bump's shadow is no
            # maximum of its own): candidates again on what the fitted dots leave unexplained,
            # then one joint fit of all with the same templates
            p_new, s_new = _residual_candidates(con_s, valid_s, inner, u, radius_s, peak_s, s0, fit, s_mm,
                                                opts.min_pitch_mm)
            info["candidates_from_residual"] = int(len(p_new))
            if len(p_new):
                peak_s = np.concatenate([peak_s, p_new])
                s0 = np.concatenate([s0, s_new])
                fit = _explain(con_s, peak_s, s0, radius_s, s_mm, previous=fit)
        strength = fit.amplitude
        keep = strength >= opts.min_strength
        if fit.templates is not None:
            # each dot where the sheet's own template fits it best, not where the generic odd
            # filter peaks (_template_positions)
            peak_s = _template_positions(con_s, peak_s, strength, np.where(s0 >= 0, 1, -1), fit.templates, keep,
                                         weight_radius_px=1.5 * radius_s, max_shift_px=0.5 * radius_s)
            info["centres"] = "template fit"
        keep &= ~_pits_without_shadow(lit, peak_s, s0, keep)
        centres, s0 = peak_s[keep], s0[keep]
    else:
        mask = _threshold_mask(score, valid_s, opts.threshold, s_mm)
        if mask is None:  # fixed grey-level threshold of the original method
            fixed = float(opts.threshold)
            mask = ((_shrink(rect, f) < fixed) if mode == "ink" else (np.abs(con_s) > fixed)) & valid_s
        if mode != "ink":
            # both crescents of an embossed dot: close the gap so the dot is found as a whole
            k = max(3, int(radius_s) | 1)
            mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE,
                                    cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))).astype(bool)
        comps = _components(mask, score, s_mm, opts.min_dot_mm, opts.weighted_centroid)
        info["candidates"] = int(len(comps))
        if len(comps) > 200_000:
            raise BrailleCheckError("more than 200,000 dot candidates: this does not look like a braille sheet")
        centres = comps[:, :2]
        if sign is not None and len(centres):
            s0 = map_coordinates(sign, [centres[:, 1], centres[:, 0]], order=1)
            centres, s0 = _drop_side_lobes(centres, s0, u, radius_s)
    # detection copy -> full-resolution pixel centres; the matched filter's sub-pixel peak is
    # close enough to the centre that two refinement passes converge
    centres = centres * f + (f - 1) / 2
    peak = centres if detector == "matched" and len(centres) else None
    passes = 2 if peak is not None else 3
    # --- refinement at full resolution, of the inspected sides' dots
    if s0 is not None and mode != "ink" and set(sides) != {"recto", "verso"}:
        mine = (s0 >= 0) if "recto" in sides else (s0 < 0)
    else:
        mine = np.ones(len(centres), bool)
    others = (centres[~mine], s0[~mine] if s0 is not None else None)
    centres = centres[mine]
    s0 = s0[mine] if s0 is not None else None
    peak = peak[mine] if peak is not None else None
    cabs = cv2.GaussianBlur(np.abs(contrast), (0, 0), max(0.5, 0.04 * px_per_mm))
    # a bump's cast shadow lies away from the light; a pit's shadow stays inside it
    shadow_dir = None if s0 is None else np.where((s0 > 0)[:, None], -u[None, :], 0.0)
    cen, rad, nin = _refine(cabs, centres, radius_px, iterations=passes, shadow_dir=shadow_dir)
    # a fit that failed, or that wandered off its seed, is not trusted: the dot keeps its seed
    # position and gets no diameter (NaN) rather than a made-up one
    moved = np.hypot(*(cen - centres).T) > 0.6 * radius_px if len(cen) else np.zeros(0, bool)
    untrusted = ~np.isfinite(rad) | moved
    # the filter's peak sits off the dot's centre along the light axis by about the same amount
    # for every dot of a sheet: a seed that keeps its place gets the median offset of the others
    if (~untrusted).sum() >= 10:
        seed_bias = np.median(cen[~untrusted] - centres[~untrusted], axis=0)
    else:
        seed_bias = np.zeros(2)
    cen = np.where(untrusted[:, None], centres + seed_bias, cen)
    if peak is not None and opts.centre == "peak":
        cen = _peak_centres(peak, cen, untrusted, s0)
    rad = np.where(untrusted, np.nan, rad)
    keep = ~(np.isfinite(rad) & (rad * 2 / px_per_mm < opts.min_dot_mm))
    cen, rad = cen[keep], rad[keep]
    if s0 is not None:
        s = s0[keep]  # the side from the seed: the filter's peak is where its sign is clearest
    else:
        s = -np.ones(len(cen))
    if len(others[0]):
        cen = np.concatenate([cen, others[0]])
        rad = np.concatenate([rad, np.full(len(others[0]), np.nan)])
        s = np.concatenate([s, others[1]])
    con = map_coordinates(contrast, [cen[:, 1], cen[:, 0]], order=1) if len(cen) else np.zeros(0)
    df = pd.DataFrame({
        "x_rect_px": cen[:, 0], "y_rect_px": cen[:, 1],
        "diameter_mm": rad * 2 / px_per_mm,
        "response": s, "contrast": con,
    })
    df["side"] = np.where((df["response"] >= 0) | (mode == "ink"), "recto", "verso")
    df = _merge_close(df, px_per_mm * opts.min_pitch_mm * 0.5)
    info["dots"] = int(len(df))
    return df.reset_index(drop=True), info


def _sample(img: np.ndarray, X: np.ndarray, Y: np.ndarray, replicate: bool = False, cubic: bool = False) -> np.ndarray:
    """Bilinear (or bicubic) samples of img at (X, Y) (pixel centres at integers), any shape;
    outside the image the border value (replicate) or 0. cv2.remap, in chunks of rows it can take."""
    import cv2

    shape = X.shape
    n = shape[0] if X.ndim > 1 else 1
    X2 = np.ascontiguousarray(X, dtype=np.float32).reshape(n, -1)
    Y2 = np.ascontiguousarray(Y, dtype=np.float32).reshape(n, -1)
    out = np.empty(X2.shape, np.float32)
    border = cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT
    src = np.ascontiguousarray(img, dtype=np.float32)
    for a in range(0, n, 30000):
        out[a:a + 30000] = cv2.remap(src, X2[a:a + 30000], Y2[a:a + 30000], cv2.INTER_CUBIC if cubic else cv2.INTER_LINEAR,
                                     borderMode=border, borderValue=0)
    return out.reshape(shape).astype(np.float64)


@dataclass
class _TemplateFit:
    """What _explain found: every candidate's amplitude, the sheet's templates ({+1: bumps,
    -1: pits}, or None when there were too few dots to learn from), how many strong dots each
    was learned from (0: borrowed), and the candidates' contrast patches."""

    amplitude: np.ndarray
    templates: dict | None
    learned: dict
    patches: np.ndarray

    def swap_signs(self):
        """The same fit with the light from the other side: bumps and pits trade places."""
        if self.templates is not None:
            self.templates = {1: self.templates[-1], -1: self.templates[1]}
        self.learned = {1: self.learned.get(-1, 0), -1: self.learned.get(1, 0)}


def _explain(contrast, centres, s0, radius_px, px_per_mm, exclusive_mm: float = 1.6, comparable: float = 0.6,
             previous: _TemplateFit | None = None) -> _TemplateFit:
    """Strength of every candidate, in units of the sheet's typical dot of its sign.

    The sheet's own templates, the median contrast patch of its strong bumps and of its strong
    pits, are fitted to the contrast image jointly at all candidates (non-negative least squares
    on amplitudes: contrast ~ sum_i a_i T_i(x - p_i)). Where a strong pit's shadow looks like a
    faint bump beside it, the pit's template already explains it and the bump's amplitude goes to
    zero; a real faint dot beside a strong one keeps the part of the image only it explains.

    The templates are learned only from candidates with no candidate of the other sign within
    `exclusive_mm` whose filter response is at least `comparable` times theirs: a bump and a pit
    cannot overlap on paper (on DSBI 99.9 % of annotated recto dots are 1.09 mm or more from the
    nearest verso dot), so such a pair is one dot and its opposite-sign lobe. On a sheet with
    many more pits than bumps the strong 'bumps' are otherwise largely the pits' lobes, and the
    bump template learns to explain pits (DSBI M+6: recto precision 88 % -> 94 %).

    `previous`: a fit of the first candidates of `centres`; its templates are kept, its patches
    reused, and all candidates are fitted again.
    """
    from scipy.spatial import cKDTree

    n = len(centres)
    h = int(np.ceil(2.2 * radius_px))
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    if n == 0:
        return _TemplateFit(np.zeros(0), None, {1: 0, -1: 0}, np.zeros((0, 2 * h + 1, 2 * h + 1)))
    sgn = np.where(s0 >= 0, 1, -1)
    strength = np.abs(s0)
    done = 0 if previous is None else len(previous.patches)
    P = _sample(contrast, centres[done:, 0, None, None] + xx, centres[done:, 1, None, None] + yy)
    if previous is not None:
        P = np.concatenate([previous.patches, P])
        return _TemplateFit(_fit_amplitudes(P, previous.templates, centres, sgn, h), previous.templates,
                            previous.learned, P)
    clean = np.ones(n, bool)
    pr = cKDTree(centres).query_pairs(exclusive_mm * px_per_mm, output_type="ndarray")
    if len(pr):
        i, j = pr[:, 0], pr[:, 1]
        opp = sgn[i] != sgn[j]
        i, j = i[opp], j[opp]
        clean[i[strength[j] >= comparable * strength[i]]] = False
        clean[j[strength[i] >= comparable * strength[j]]] = False
    T, learned = _learn_templates(P, sgn, strength, clean)
    if T is None:  # too few dots to learn from: strength relative to the strongest candidate
        return _TemplateFit(strength / max(float(strength.max()), 1e-12), None, learned, P)
    return _TemplateFit(_fit_amplitudes(P, T, centres, sgn, h), T, learned, P)


def _residual_candidates(con_s, valid_s, inner, u, radius_px, centres, s0, fit, px_per_mm, min_pitch_mm):
    """Candidates (sub-pixel centres, signed responses) on the contrast the fitted dots leave
    unexplained, found as the first ones were; none that is the same sign and closer than half
    the smallest pitch to a candidate already there (that is an imperfect template fit's rest)."""
    from scipy.spatial import cKDTree

    sgn = np.where(s0 >= 0, 1, -1)
    resid = con_s - _render(con_s.shape, centres, fit.amplitude, sgn, fit.templates)
    lit, far = _half_responses(resid, u, radius_px)
    sign = lit - far
    score = np.where(valid_s, np.maximum(np.minimum(lit, sign), np.minimum(far, -sign)), 0)
    mask = (score > 3 * _noise_sigma(sign)) & inner
    new = np.concatenate([_peaks(sign, mask, px_per_mm, min_pitch_mm), _peaks(-sign, mask, px_per_mm, min_pitch_mm)])
    if not len(new):
        return np.zeros((0, 2)), np.zeros(0)
    s_new = sign[new[:, 1].astype(int), new[:, 0].astype(int)]
    p_new = _subpixel_peaks(sign, new, s_new)
    d_nn, j_nn = cKDTree(centres).query(p_new)
    fresh = ~((d_nn < 0.5 * min_pitch_mm * px_per_mm) & (np.sign(s0[j_nn]) == np.sign(s_new)))
    return p_new[fresh], s_new[fresh]


def _pits_without_shadow(lit, centres, s0, kept, min_share: float = 0.1):
    """Kept pits whose half towards the light is not darker than the paper by at least
    min_share of the sheet's typical pit. A pit's wall towards the light is in shadow, inside
    the pit, whatever lies around it; what looks like a pit's lit half without that shadow is
    mostly a bump's highlight seen from just above it (DSBI verso: 49 such detections more than
    1.2 mm from any pit, against 16 real pits this faint). Bumps are not held to it: a bump's
    shadow falls on the paper beyond its base, where a pit's lit wall can fill it."""
    from scipy.ndimage import map_coordinates

    pits = kept & (s0 < 0)
    if pits.sum() < 20:
        return np.zeros(len(centres), bool)
    dark = map_coordinates(lit, [centres[:, 1], centres[:, 0]], order=1)
    typical = float(np.median(dark[pits]))
    if typical >= 0:
        return np.zeros(len(centres), bool)
    return pits & (dark / typical < min_share)


def _template_positions(contrast, centres, amp, sgn, T, which, weight_radius_px: float, iterations: int = 2,
                        max_shift_px: float = 3.0):
    """Sub-pixel positions of the candidates `which`: where amplitude times the sheet's template
    of their sign, shifted, best fits the contrast left by all the other fitted dots, within
    weight_radius_px of the dot (Gauss-Newton on amplitude and shift, `iterations` steps of at
    most 1 px each). Returns all centres, with those refined; one whose fit moves it more than
    max_shift_px keeps its filter peak.

    The odd filter is one fixed shape for every sheet; the template is this sheet's median dot,
    highlight, shadow and all. On the 15 machine-embossed DSBI pages the same physical dots, seen
    as bumps on one face's scan and as pits on the other's, then agree to 0.054 mm RMS across the
    light (0.071 mm from the filter's peaks) and 0.056 mm along it (0.057 mm), the two scans
    mapped onto each other by an affine fit (benchmarks/dsbi.py --cross-face). On braillecheck's
    own renderings, where every dot is alike, the two are within 0.001 mm of each other (RMS over
    interpoint scans lit at 20-50 deg: 0.0057 / 0.0078 mm across / along the light, against
    0.0060 / 0.0071 mm from the filter's peaks).
    """
    h = T[1].shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float64)
    wdisc = (np.hypot(xx, yy) <= weight_radius_px).astype(np.float64)
    resid = contrast - _render(contrast.shape, centres, amp, sgn, T)
    out = centres.copy()
    for sg in (1, -1):
        idx = np.nonzero(which & (sgn == sg) & (amp > 0))[0]
        if not len(idx):
            continue
        Ts = T[sg]
        gy, gx = np.gradient(Ts)
        # the Jacobian of a * T(x - shift) in (a, shift) is (T, -a dT/dx, -a dT/dy): the same
        # three images for every dot, scaled by its amplitude
        K = np.stack([Ts * wdisc, gx * wdisc, gy * wdisc]).reshape(3, -1)
        G = K @ K.T
        c0, a0 = centres[idx], amp[idx]
        q, a = c0.copy(), a0.copy()
        for it in range(iterations):
            d = q - c0
            # the contrast at the dot with every other fitted dot taken away: the residual plus
            # this dot's own rendered part (at c0), both seen from the patch grid around q
            # (bicubic: bilinear samples of a shifted patch are smoothed by an amount that depends on
            # the sub-pixel phase, and pull the fit towards whole pixels)
            own = Ts[None] if it == 0 else _sample(Ts, xx + d[:, 0, None, None] + h, yy + d[:, 1, None, None] + h,
                                                   cubic=True)
            data = _sample(resid, q[:, 0, None, None] + xx, q[:, 1, None, None] + yy, cubic=True) + a0[:, None, None] * own
            e = (data - a[:, None, None] * Ts).reshape(len(idx), -1)
            g = e @ K.T  # (n, 3): <e, T>, <e, dT/dx>, <e, dT/dy>
            S = np.stack([np.ones_like(a), -a, -a], 1)
            A = S[:, :, None] * G[None] * S[:, None, :]
            b = S * g
            ok = np.abs(np.linalg.det(A)) > 1e-12
            step = np.zeros((len(idx), 3))
            step[ok] = np.linalg.solve(A[ok], b[ok, :, None])[..., 0]
            a = a + step[:, 0]
            q = q + np.clip(step[:, 1:], -1.0, 1.0)
        far = np.hypot(*(q - c0).T) > max_shift_px
        out[idx] = np.where(far[:, None], c0, q)
    return out


def _render(shape, centres, amp, sgn, T):
    """The fitted model sum_i a_i T_sgn_i(x - p_i) as an image: bilinear impulses at the
    candidates, convolved with each sign's template."""
    import cv2

    out = np.zeros(shape, np.float32)
    for sg in (1, -1):
        m = (sgn == sg) & (amp > 0)
        if not m.any():
            continue
        canvas = np.zeros(shape, np.float64)
        x, y, a = centres[m, 0], centres[m, 1], amp[m]
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        fx, fy = x - x0, y - y0
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            xi, yi = x0 + dx, y0 + dy
            ok = (xi >= 0) & (xi < shape[1]) & (yi >= 0) & (yi < shape[0])
            np.add.at(canvas, (yi[ok], xi[ok]), (a * w)[ok])
        # filter2D correlates: the flipped template makes it a convolution
        out += cv2.filter2D(canvas.astype(np.float32), -1, np.ascontiguousarray(T[sg][::-1, ::-1], dtype=np.float32),
                            borderType=cv2.BORDER_CONSTANT)
    return out


def _template_radius_px(T, floor: float = 0.2) -> float:
    """RMS radius of a template's energy about its centroid, above a floor of its peak (so that a
    template learned from few noisy patches is not made wide by its noise)."""
    a = np.abs(T)
    w = np.clip(a - floor * a.max(), 0, None) ** 2
    h = T.shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    cy, cx = (w * yy).sum() / w.sum(), (w * xx).sum() / w.sum()
    return float(np.sqrt((w * ((yy - cy) ** 2 + (xx - cx) ** 2)).sum() / w.sum()))


#: strong dots each sign needs before its template's width is trusted to tell bumps from pits
SIGN_CUE_MIN_DOTS = 40


def _bump_sign_from_templates(T, learned) -> tuple[bool, str]:
    """Whether the dots of negative response are this side's bumps, from the width of each sign's
    learned template. Returns (flip, how); how is '' when the cue does not apply.

    To first order a bump lit from one side looks like a pit lit from the other (the crater
    illusion), which is why the light's sign is hard. The second-order difference: a bump casts
    its shadow onto the paper beyond its base, and the die's cavity makes it wider than the pin's
    dent on the other face, while a pit's shading stays inside its rim. So where both kinds of dot
    are on the sheet, the wider template is the bumps'. On DSBI's 24 pages with 40 or more strong
    dots of each kind it is the bumps' on all 24, by 0.2-1.3 px (0.03-0.17 mm) of RMS radius.
    A sheet with one kind of dot only keeps the majority rule of light_direction.

    This is an empirical cue, not a law: in braillecheck's own renderer, pits of the bumps' diameter
    but a quarter of their depth make the wider template (their gentle slopes shade the whole
    dent), and the sign comes out wrong. Where the light is known, give it (--light).
    """
    if learned.get(1, 0) < SIGN_CUE_MIN_DOTS or learned.get(-1, 0) < SIGN_CUE_MIN_DOTS:
        return False, ""
    rp, rn = _template_radius_px(T[1]), _template_radius_px(T[-1])
    flip = rn > rp
    wide, narrow = (rn, rp) if flip else (rp, rn)
    return flip, f"the wider template is the bumps' ({wide:.2f} px against {narrow:.2f} px RMS radius)"


def _learn_templates(P, sgn, strength, usable, strong_share: float = 0.5, n_min: int = 20):
    """The median patch of each sign's strong usable candidates ({+1: bumps, -1: pits}), or None,
    and how many strong candidates each was learned from (0: borrowed).

    'Strong': at least `strong_share` of the sign's 90th percentile and 0.35 of all candidates'.
    A side with too few strong dots of its own (a one-sided sheet), or whose template does not
    look like the other side's with light and shadow swapped, borrows the mirror image of the
    other: to first order a pit is a bump with light and shadow swapped.
    """
    top = float(np.percentile(strength[usable], 90)) if usable.any() else 0.0
    templates, learned = {}, {1: 0, -1: 0}
    for sg in (1, -1):
        sel = (sgn == sg) & usable
        if sel.sum() < n_min:
            continue
        strong = sel & (strength >= max(strong_share * np.percentile(strength[sel], 90), 0.35 * top))
        if strong.sum() < n_min:
            continue
        templates[sg] = np.median(P[np.nonzero(strong)[0][:3000]], axis=0)
        learned[sg] = int(strong.sum())
    if not templates:
        return None, learned
    for sg in (1, -1):
        other = templates.get(-sg)
        mine = templates.get(sg)
        if other is not None and (mine is None or np.corrcoef(mine.ravel(), -other.ravel())[0, 1] < 0.3):
            templates[sg] = -other
            learned[sg] = 0
    return {sg: t.astype(np.float64) for sg, t in templates.items()}, learned


def _fit_amplitudes(P, T, centres, sgn, h):
    """Non-negative amplitudes a minimising |contrast - sum_i a_i T_sgn_i(x - p_i)|^2 over the
    candidates' patches. The Gram matrix is the templates' cross-correlation at the candidates'
    offsets (sparse: patches further apart than their size do not overlap); FISTA solves it."""
    import scipy.sparse as sparse
    from scipy.ndimage import correlate, map_coordinates
    from scipy.spatial import cKDTree

    n = len(centres)
    b = np.where(sgn == 1, np.einsum("nij,ij->n", P, T[1]), np.einsum("nij,ij->n", P, T[-1]))
    pairs = cKDTree(centres).query_pairs(2 * h, output_type="ndarray")
    I = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    J = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    d = centres[J] - centres[I]
    vals = np.zeros(len(I))
    for a in (1, -1):
        for c in (1, -1):
            m = (sgn[I] == a) & (sgn[J] == c)
            if m.any():  # <T_a(x - p_i), T_c(x - p_j)> is the templates' cross-correlation at p_j - p_i
                # the full 2-D cross-correlation (scipy.signal.correlate2d(T_a, T_c, "full"), without
                # importing scipy.signal: 0.5 s at start-up)
                C = correlate(np.pad(T[a], 2 * h), T[c], mode="constant")[h:h + 4 * h + 1, h:h + 4 * h + 1]
                vals[m] = map_coordinates(C, [d[m, 1] + 2 * h, d[m, 0] + 2 * h], order=1, mode="constant")
    G = sparse.csr_matrix((vals, (I, J)), shape=(n, n))
    # accelerated projected gradient (FISTA) for min 1/2 a'Ga - b'a, a >= 0
    L = float(np.abs(G).sum(axis=1).max())
    a = np.zeros(n)
    y = a.copy()
    t = 1.0
    for _ in range(300):
        a_new = np.maximum(y - (G @ y - b) / L, 0)
        t_new = (1 + np.sqrt(1 + 4 * t * t)) / 2
        y = a_new + (t - 1) / t_new * (a_new - a)
        a, t = a_new, t_new
    # a = 1: as strong as the template (the median strong dot of that sign)
    return a


def _subpixel_peaks(resp, centres, s0):
    """Sub-pixel maxima of the signed response (minima for negative seeds) by a parabola
    through the 3 x 3 neighbourhood of each integer seed, separately along x and y."""
    h, w = resp.shape
    x = np.clip(centres[:, 0].astype(int), 1, w - 2)
    y = np.clip(centres[:, 1].astype(int), 1, h - 2)
    sg = np.where(s0 >= 0, 1.0, -1.0)
    c = resp[y, x] * sg
    l, r = resp[y, x - 1] * sg, resp[y, x + 1] * sg
    u, d = resp[y - 1, x] * sg, resp[y + 1, x] * sg
    dx = np.clip(0.5 * (l - r) / np.where(l - 2 * c + r < -1e-12, l - 2 * c + r, -np.inf), -0.5, 0.5)
    dy = np.clip(0.5 * (u - d) / np.where(u - 2 * c + d < -1e-12, u - 2 * c + d, -np.inf), -0.5, 0.5)
    return np.stack([x + dx, y + dy], 1).astype(np.float64)


def _peak_centres(peak, circle, untrusted, s0):
    """Dot centres from the matched filter's peak, shifted by the sheet's median offset between
    the peak and the fitted circle, per side (bumps and pits shade differently).

    The peak integrates the whole dot and is the steadier estimate on real paper; the circle fit
    is exact on clean images but follows fibres and the cast shadow's ragged edge on real scans.
    The offset between the two is a property of the lighting and the dot shape, the same over a
    sheet, so the median over many dots removes the peak's bias without adding the circle's noise.
    """
    out = peak.copy()
    for side in (s0 >= 0, s0 < 0):
        good = side & ~untrusted
        ref = good if good.sum() >= 10 else ~untrusted
        if ref.sum() >= 10:
            out[side] = peak[side] + np.median(circle[ref] - peak[ref], axis=0)
    return out


def _drop_side_lobes(centres, resp, u, radius_px):
    """Drop weak responses of the opposite sign that sit on a strong one's light axis.

    The odd matched filter answers a bump with a main lobe and two opposite-sign side
    lobes about 1.5 radii away along the light axis (and a pit likewise).
    """
    from scipy.spatial import cKDTree

    if len(centres) < 2:
        return centres, resp
    tree = cKDTree(centres)
    pairs = tree.query_pairs(radius_px * 2.6, output_type="ndarray")
    drop = np.zeros(len(centres), bool)
    for a, b in pairs:
        if np.sign(resp[a]) == np.sign(resp[b]):
            continue
        d = centres[b] - centres[a]
        along = abs(d @ u) / (np.hypot(*d) + 1e-9)
        if along < 0.8:
            continue
        strong, weak = (a, b) if abs(resp[a]) >= abs(resp[b]) else (b, a)
        if abs(resp[weak]) < 0.75 * abs(resp[strong]):
            drop[weak] = True
    return centres[~drop], resp[~drop]


def _peaks(score, mask, px_per_mm, min_pitch_mm):
    import cv2

    k = max(3, int(px_per_mm * min_pitch_mm * 0.6) | 1)
    mx = cv2.dilate(score, np.ones((k, k), np.uint8))
    pk = (score >= mx) & mask & (score > 0)
    ys, xs = np.nonzero(pk)
    return np.stack([xs, ys], 1).astype(np.float64)


def _merge_close(df: pd.DataFrame, dist_px: float) -> pd.DataFrame:
    """Two detections of one side closer than half the smallest pitch are one dot: keep the
    stronger. A bump and a pit are two dots however close they look: on interpoint sheets a
    pit lies about 1.1 mm from its nearest bump, and a pit's fitted centre is pulled a few
    tenths of a millimetre towards a bump beside it."""
    if len(df) < 2:
        return df
    from scipy.spatial import cKDTree

    pts = df[["x_rect_px", "y_rect_px"]].to_numpy()
    pairs = cKDTree(pts).query_pairs(dist_px, output_type="ndarray")
    side = df["side"].to_numpy()
    pairs = pairs[side[pairs[:, 0]] == side[pairs[:, 1]]] if len(pairs) else pairs
    if len(pairs) == 0:
        return df
    strength = np.abs(df["response"].to_numpy())
    drop = set()
    for a, b in pairs:
        if a in drop or b in drop:
            continue
        drop.add(b if strength[a] >= strength[b] else a)
    return df.drop(index=df.index[list(drop)])

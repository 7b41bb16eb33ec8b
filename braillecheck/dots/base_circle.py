"""The dots' base circles: edge points along rays, robust circle fits, centres and diameters.

Along 32 rays from a dot's centre the outer half-maximum of the local contrast marks the dot's
base edge; a robust circle fit through those edge points gives the centre, and the steepest
descent of the profile the radius. Rays that see a cast shadow or a highlight crossover are
rejected as outliers.
"""

from __future__ import annotations

import functools
import warnings

import cv2
import numpy as np

from .filters import sample_patches


def ray_circles(contrast_abs: np.ndarray, centres_px: np.ndarray, radius_px: float, n_rays: int = 32,
                iterations: int = 3, shadow_dir=None, shadow_half_angle_deg: float = 55.0, widths: bool = False,
                origin_px: tuple[int, int] = (0, 0), pits: np.ndarray | None = None,
                signed: np.ndarray | None = None, px_per_mm: float | None = None, capped: np.ndarray | None = None,
                lit_half_angle_deg: float | None = None):
    """Robust circle fit to the outer half-maximum edge of |contrast| around each centre.

    Parameters
    ----------
    contrast_abs : numpy.ndarray
        |local contrast|, lightly blurred, at full resolution.
    centres_px : numpy.ndarray
        (N, 2) starting centres, pixels.
    radius_px : float
        Nominal dot radius, pixels (rays reach 1.9 of it).
    n_rays, iterations : int
        Rays per dot; fit passes (each starting from the last centres).
    shadow_dir : numpy.ndarray, optional
        (N, 2) for bumps, the direction away from the light, where the cast shadow hides the base
        edge; rays within `shadow_half_angle_deg` of it are not used (a zero vector: all rays).
    lit_half_angle_deg : float, optional
        With `shadow_dir`: the rays within this angle of the light's direction (opposite `shadow_dir`) are not
        used either (:func:`shadow_side_circles`).
    origin_px : tuple of int
        `contrast_abs` is the window of the image starting at this pixel (x0, y0); centres are in
        the image's pixels (:func:`~braillecheck.dots.filters.sample`).
    pits : numpy.ndarray, optional
        (N,) bool, the pits: their edge is the outer lobe's where the shading changes sign inside the
        rim (:func:`outer_lobes`).
    signed : numpy.ndarray, optional
        With `pits`: the signed contrast, blurred as `contrast_abs` and on its window (the pits' shadow
        negative, their lit wall positive).
    px_per_mm : float, optional
        The image's scale: with it each edge point is weighted by its inverse variance
        (:func:`edge_weights`); without, every ray alike.
    capped : numpy.ndarray, optional
        `contrast_abs` with the bright side's contrast capped (:func:`clip_ceiling`: at the level where the
        brightest paper's highlights clip at the sensor's white), on the same window: the half-maximum edge
        points, and the centre, are read on it, so that every dot's highlight is cut alike; the radius is
        read as without it.

    Returns
    -------
    centres_px : numpy.ndarray
        (N, 2) fitted centres, pixels.
    radii_px : numpy.ndarray
        (N,) base radii, pixels; NaN where the fit failed.
    n_inliers : numpy.ndarray
        (N,) edge points the last fit used.
    edge_width_px : numpy.ndarray
        With `widths` only: (N, n_rays) per ray that agrees with the circle the distance from the
        outer 75 % to the outer 25 % crossing of the peak, pixels (NaN: none or not agreeing).
    """
    n = len(centres_px)
    if n == 0:
        empty = (centres_px.reshape(0, 2), np.zeros(0), np.zeros(0, int))
        return empty + (np.zeros(0),) if widths else empty
    theta = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    step = 0.25
    rs = np.arange(0, radius_px * 1.9, step)
    centres = centres_px.copy()
    radii = np.full(n, np.nan)
    inliers = np.zeros(n, int)
    # the rays' offsets from the centre (the same products as the positions' broadcast), and the
    # samples within a quarter radius, set to 0
    ray_x, ray_y = rs[None, :] * np.cos(theta)[:, None], rs[None, :] * np.sin(theta)[:, None]
    inner = int(np.count_nonzero(rs < radius_px * 0.25))
    for _ in range(iterations):
        profiles = sample_patches(contrast_abs, centres, ray_x, ray_y, replicate=True, origin_px=origin_px)
        profiles[:, :, :inner] = 0
        if pits is not None:
            sg = None if signed is None else sample_patches(signed, centres, ray_x, ray_y, replicate=True,
                                                            origin_px=origin_px)
            profiles = outer_lobes(profiles, rs, radius_px, pits, sg)
        r_half, r_steep, has_edge, peak, slope = _ray_edges(profiles, rs, step, slopes=True)
        ok = has_edge & (peak > 0)
        ok_rays = np.ones(ok.shape, bool)
        if shadow_dir is not None:
            cosang = np.cos(theta)[None, :] * shadow_dir[:, 0:1] + np.sin(theta)[None, :] * shadow_dir[:, 1:2]
            ok_rays = cosang < np.cos(np.radians(shadow_half_angle_deg))
            if lit_half_angle_deg is not None:
                ok_rays &= -cosang < np.cos(np.radians(lit_half_angle_deg))
            ok &= ok_rays
        # the centre from the half-maximum edge points (precise), each weighted by its inverse variance (the
        # paper's noise over the edge's slope, and the dots' own scatter about a circle); the radius from the
        # steepest descent (unbiased by blur), as the median over the rays that agree with the circle (the
        # median of the shifts is robust already: weighted, it follows the few strongest rays' blur)
        ex = centres[:, 0, None] + r_half * np.cos(theta)[None, :]
        ey = centres[:, 1, None] + r_half * np.sin(theta)[None, :]
        fitted, rr, n_in = robust_circles(ex, ey, ok)
        if px_per_mm is not None:
            off = np.hypot(ex - fitted[:, 0:1], ey - fitted[:, 1:2]) - rr[:, None]
            weight = edge_weights(profiles, rs, radius_px, slope, ok, px_per_mm, off, pits)
            fitted, rr, n_in = robust_circles(ex, ey, ok, weight)
        dist = np.hypot(ex - fitted[:, 0:1], ey - fitted[:, 1:2])
        agree = ok & (np.abs(dist - rr[:, None]) < 1.0) & np.isfinite(r_steep)
        shift = np.where(agree, r_steep - r_half, np.nan)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            correction = _rows_nanmedian(np.where(agree.any(1)[:, None], shift, 0.0))
        rr = rr + np.where(np.isfinite(correction), correction, 0.0)
        if capped is not None:  # the centre from the capped profiles' edge points; the radius as read
            cp = sample_patches(capped, centres, ray_x, ray_y, replicate=True, origin_px=origin_px)
            cp[:, :, :inner] = 0
            if pits is not None:
                cp = outer_lobes(cp, rs, radius_px, pits, sg)
            fitted = _capped_centres(cp, profiles, rs, step, centres, theta, ok_rays, px_per_mm, radius_px, slope,
                                     pits, fitted)
        good = np.isfinite(rr)
        centres[good] = fitted[good]
        radii = rr
        inliers = n_in
    if widths:
        return centres, radii, inliers, np.where(agree, _edge_widths(profiles, rs, step), np.nan)
    return centres, radii, inliers


def _capped_centres(capped, profiles, rs, step, centres, theta, ok_rays, px_per_mm, radius_px, slope, pits, fitted):
    """The circles' centres (N, 2) from the half-maximum edge points of the `capped` profiles (as :func:`ray_circles`
    fits them, weighted where `px_per_mm` is given); `fitted` where such a fit fails."""
    r_half, _, has_edge, peak = _ray_edges(capped, rs, step)
    ok = has_edge & (peak > 0) & ok_rays
    ex = centres[:, 0, None] + r_half * np.cos(theta)[None, :]
    ey = centres[:, 1, None] + r_half * np.sin(theta)[None, :]
    got, rr, _ = robust_circles(ex, ey, ok)
    if px_per_mm is not None:
        off = np.hypot(ex - got[:, 0:1], ey - got[:, 1:2]) - rr[:, None]
        got, rr, _ = robust_circles(ex, ey, ok, edge_weights(profiles, rs, radius_px, slope, ok, px_per_mm, off, pits))
    return np.where(np.isfinite(rr)[:, None] & np.isfinite(got), got, fitted)


#: a ray's edge is located no better than this (mm, a standard deviation) however strong its contrast: the
#: sampling (the rays of a noise-free rendered dot agree to about this); the least of :func:`edge_weights`'
#: shape term, so that on a clean image every ray counts alike
EDGE_FLOOR_MM = 0.02
#: rays beyond this many nominal radii are the paper around a dot, where its noise is read
PAPER_REACH = 1.5
#: quantile bins of the rays' predicted noise variance over which :func:`edge_variance_model` is fitted
EDGE_BINS = 6


def _sorted_median(v: np.ndarray) -> float:
    """``np.median(v)`` of a sorted 1-D array without NaNs, bit for bit: its middle value, or the mean of the
    two middle ones (numpy's mean of two values: their sum over 2)."""
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


def edge_variance_model(noise_var: np.ndarray, ok: np.ndarray, off_px: np.ndarray | None,
                        floor_var: float) -> tuple[float, float]:
    """(a, f^2) of the rays' edge variance a * noise_var + f^2 (:func:`edge_weights`), fitted to the edge
    points' distances from a circle `off_px` over EDGE_BINS quantile bins of `noise_var` (each bin's
    variance 1.4826 MAD squared); (1, floor_var) without `off_px` or with under 20 rays per bin."""
    if off_px is None:
        return 1.0, floor_var
    use = ok & np.isfinite(off_px) & np.isfinite(noise_var)
    if use.sum() < 20 * EDGE_BINS:
        return 1.0, floor_var
    nv, off = noise_var[use], off_px[use]
    order = np.argsort(nv)
    x, y = [], []
    for part in np.array_split(order, EDGE_BINS):
        x.append(float(_sorted_median(nv[part])))  # (nv[part] is sorted: its middle, as np.median gives it)
        y.append(float((1.4826 * np.median(np.abs(off[part] - np.median(off[part])))) ** 2))
    x, y = np.array(x), np.array(y)
    gain, shape = np.polyfit(x, y, 1) if np.ptp(x) > 0 else (0.0, float(np.mean(y)))
    if gain <= 0:
        gain, shape = 0.0, float(np.mean(y))
    return float(gain), float(max(shape, floor_var))


def edge_weights(profiles: np.ndarray, rs: np.ndarray, radius_px: float, slope: np.ndarray, ok: np.ndarray,
                 px_per_mm: float, off_px: np.ndarray | None = None, pits: np.ndarray | None = None) -> np.ndarray:
    """Each ray's edge point's inverse variance (N, rays): 1 / ((s / g)^2 + f^2), normalised per dot.

    A noise s displaces a step's crossing by s / g, g the profile's slope there (`slope`, per pixel):
    under a steep light a pit's far wall is a weak step (a quarter of the shadow side's contrast), and
    on a noisy image its rays scatter by 0.1-0.25 mm where the shadow side's scatter by 0.04 mm
    (capture_random seeds 3 and 5: pits read 0.12-0.18 mm small where the weak rays fell short). s is
    the paper's |contrast| around the dots (the median over the dots of their rays' samples beyond
    PAPER_REACH radii, / 0.674: a normal noise's median |x| is 0.674 sigma).

    That model is checked on the sheet itself: `off_px`, each ray's edge point's distance from the
    unweighted circle (pixels), has a variance a (s / g)^2 + f^2, fitted over the rays binned by their
    (s / g)^2 (EDGE_BINS quantile bins, each bin's robust variance, least squares, a >= 0, f >= EDGE_FLOOR_MM).
    a is near 1 where the noise places the edges (a steep light's weak walls on a noisy image); f is the dots'
    own scatter about a circle, whatever the noise: a hand-embossed dot is no circle (DSBI's pages, where the
    scatter does not follow 1 / g: weighted by the noise term alone, M+1's rays counted as 12 of 21 and 8 more
    of its paper's marks were placed). a and f are measured for each kind of dot on its own (`pits`: bumps and
    pits shade differently), so that a dot's weights do not depend on which other side is inspected with it.
    Without `off_px`, a = 1 and f = EDGE_FLOOR_MM.
    """
    w = np.zeros(ok.shape)
    if not len(profiles):
        return w
    far = rs > PAPER_REACH * radius_px
    floor_px = EDGE_FLOOR_MM * px_per_mm
    kinds = [np.ones(len(profiles), bool)] if pits is None else [~pits, pits]
    for kind in kinds:
        if not kind.any():
            continue
        if not far.any():
            w[kind] = ok[kind]
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # (the far samples taken before the kind's rows: the same values, a fifth of the copy)
            sigma = float(np.median(np.median(profiles[:, :, far][kind].reshape(int(kind.sum()), -1), axis=1))) / 0.674
        # (a crossing is displaced by at most a radius: the rays reach 1.9)
        noise_var = np.minimum((sigma / np.maximum(slope[kind], 1e-9)) ** 2, radius_px ** 2)
        gain, shape_var = edge_variance_model(noise_var, ok[kind], None if off_px is None else off_px[kind],
                                              floor_px ** 2)
        noise_var = gain * noise_var
        wk = np.where(ok[kind], 1.0 / (noise_var + shape_var), 0.0)
        norm = wk.max(axis=1, keepdims=True)
        w[kind] = np.where(norm > 0, wk / np.where(norm > 0, norm, 1.0), 0.0) + np.where(ok[kind], 1e-6, 0.0)
    return w


def _edge_widths(profiles: np.ndarray, rs: np.ndarray, step: float) -> np.ndarray:
    """Per ray: the outer 75 % to 25 % (of the peak) crossing distance, interpolated, pixels (NaN: none)."""
    j_max = profiles.argmax(axis=2)
    peak = np.take_along_axis(profiles, j_max[..., None], 2)[..., 0]
    after = np.arange(len(rs))[None, None, :] > j_max[..., None]
    out = []
    for level in (0.75, 0.25):
        lv = (level * peak)[..., None]
        below = (profiles < lv) & after
        j1 = below.argmax(axis=2)
        ok = below.any(axis=2) & (j1 > 0)
        j1 = np.maximum(j1, 1)
        p1 = np.take_along_axis(profiles, j1[..., None], 2)[..., 0]
        p0 = np.take_along_axis(profiles, (j1 - 1)[..., None], 2)[..., 0]
        frac = np.clip((p0 - lv[..., 0]) / np.maximum(p0 - p1, 1e-12), 0, 1)
        out.append(np.where(ok, rs[j1 - 1] + frac * step, np.nan))
    return out[1] - out[0]


#: a pit's lit far wall, beyond the zero crossing from its shadow, is its base edge's lobe when its peak
#: |contrast| is at least this share of the ray's peak (under a 21 deg light 0.62 of the shadow's, the wall
#: clipped at white; noise on the paper beyond the rim: under 0.05)
OUTER_LOBE_MIN = 0.25
#: and rises at least this share of the ray's peak above the dip between them (a blurred zero crossing is
#: not a zero; a ray that only falls beyond its edge has no rise)
OUTER_LOBE_RISE = 0.1
#: a pit's ray whose signed contrast turns positive (its lit wall) inside the nominal radius, to at least this
#: share of the ray's |contrast| peak, has its edge beyond that zero crossing (:func:`outer_lobes`)
WALL_LOBE_MIN = 0.1
#: and both stand out of the paper's |contrast| beyond the dot (its median beyond OUTER_LOBE_REACH radii) by
#: this factor (under a steep light a pit's shading is weak, and the paper's noise makes lobes of its own)
OUTER_LOBE_NOISE = 4.0
#: the outer lobe's peak lies within this many nominal radii of the centre (a neighbour's shading lies further)
OUTER_LOBE_REACH = 1.5


def outer_lobes(profiles: np.ndarray, rs: np.ndarray, radius_px: float, dots: np.ndarray,
                signed: np.ndarray | None = None) -> np.ndarray:
    """`profiles` with, on the rays of `dots` (N,) bool whose |contrast| rises again beyond its first
    half-maximum crossing to a second lobe (OUTER_LOBE_MIN of the ray's peak, within OUTER_LOBE_REACH
    nominal radii), the samples inside the dip between the lobes set to 0: the edge is then the outer lobe's.

    A pit's shading changes sign inside its rim: the cast shadow of the rim on the light's side covers
    its bottom (under a low light most of it), the far wall faces the light and is bright, up to the
    rim. |contrast| falls to zero where the shadow meets the lit wall, so the first half-maximum
    crossing beyond the ray's peak (the shadow's) lies inside the pit (0.6 radii on the rays away
    from a 21 deg light: pits read 0.3-0.4 mm small); the base edge is the outer edge of the wall's lobe.
    Where the image's blur fills the dip (7.7 px/mm, the rays oblique to the light, the wall's lobe weak),
    `signed` (the signed contrast along the same rays, (N, rays, samples)) still shows the sign change: a
    ray whose shadow turns bright (positive, WALL_LOBE_MIN of the ray's peak) inside the nominal radius has
    its samples up to that zero crossing set to 0 too.
    """
    if not dots.any():
        return profiles
    p = profiles[dots]
    j_max = p.argmax(axis=2)
    peak = np.take_along_axis(p, j_max[..., None], 2)[..., 0]
    idx = np.arange(len(rs))[None, None, :]
    below = (p < (peak / 2)[..., None]) & (idx > j_max[..., None])
    has = below.any(axis=2)
    j1 = np.where(has, below.argmax(axis=2), len(rs) - 1)
    beyond = (idx > j1[..., None]) & (rs <= OUTER_LOBE_REACH * radius_px)[None, None, :]
    outer = np.where(beyond, p, -np.inf)
    j2 = outer.argmax(axis=2)
    second = np.take_along_axis(p, j2[..., None], 2)[..., 0]
    # the dip between the two lobes: the lowest sample from the first crossing to the outer peak
    between = (idx >= j1[..., None]) & (idx <= j2[..., None])
    dip_j = np.where(between, p, np.inf).argmin(axis=2)
    dip = np.take_along_axis(p, dip_j[..., None], 2)[..., 0]
    # the paper's own |contrast| around the dots (its noise, JPEG, texture): a lobe must stand out of it
    far = rs > OUTER_LOBE_REACH * radius_px
    # (the sheet's median of the dots' own: a neighbour, the other side's dot, is no paper)
    paper = float(np.median(np.median((p[:, :, far] if far.any() else p).reshape(len(p), -1), axis=1)))
    floor = OUTER_LOBE_NOISE * paper
    lobe = (has & beyond.any(axis=2) & (second >= np.maximum(OUTER_LOBE_MIN * peak, floor))
            & (second - dip >= np.maximum(OUTER_LOBE_RISE * peak, floor / 2)))
    p = np.where(lobe[..., None] & (idx <= dip_j[..., None]), 0.0, p)
    if signed is not None:
        sg = signed[dots]
        j_neg = np.where(idx >= np.count_nonzero(rs < 0.25 * radius_px), -sg, -np.inf).argmax(axis=2)
        pos = (sg > 0) & (idx > j_neg[..., None])
        jz = np.where(pos.any(axis=2), pos.argmax(axis=2), len(rs) - 1)
        reach = (idx >= jz[..., None]) & (rs <= OUTER_LOBE_REACH * radius_px)[None, None, :]
        wall = np.where(reach, sg, 0.0).max(axis=2)
        turn = pos.any(axis=2) & (rs[jz] <= radius_px) & (wall >= np.maximum(WALL_LOBE_MIN * peak, floor)) & ~lobe
        p = np.where(turn[..., None] & (idx < jz[..., None]), 0.0, p)
    out = profiles.copy()
    out[dots] = p
    return out


def _rows_nanmedian(a: np.ndarray) -> np.ndarray:
    """``np.nanmedian(a, axis=1)`` of a 2-D float array, bit for bit: each row's sorted values (NaN sorts last), the
    middle one or the mean of the two middle ones; NaN for a row without values. numpy takes a row under 600 values
    through a masked array (``np.ma.median``), ~10x slower on the (dots, rays) arrays of :func:`ray_circles`
    (issue #17)."""
    s = np.sort(a, axis=1)
    n = s.shape[1] - np.isnan(s).sum(1)
    rows = np.arange(len(s))
    lo, hi = s[rows, np.maximum(n - 1, 0) // 2], s[rows, np.minimum(n // 2, s.shape[1] - 1)]
    return np.where(n == 0, np.nan, np.where(n % 2 == 1, lo, (lo + hi) / 2))


def _at(a: np.ndarray, j: np.ndarray) -> np.ndarray:
    """``np.take_along_axis(a, j[..., None], 2)[..., 0]``: the sample j (N, rays) of each ray of `a` (N, rays,
    samples), read through the flat index (the same values, without take_along_axis' index grids)."""
    flat = a.reshape(-1, a.shape[2])
    return flat[np.arange(len(flat)), j.reshape(-1)].reshape(j.shape)


def _ray_edges(profiles: np.ndarray, rs: np.ndarray, step: float, slopes: bool = False):
    """Edge radii of ray profiles (N, rays, samples at radii `rs`, `step` apart, pixels).

    Returns (r_half, r_steep, has_edge, peak): the outer half-maximum crossing beyond the peak,
    the steepest descent between the peak and 1.5 px beyond that crossing (sub-sample, by a
    parabola), whether the profile falls below half its peak at all, and the peak value; with
    `slopes` also the steepest descent's slope (profile units per pixel, >= 0).

    A block of dots at a time (2^17 samples, 1 MB a float64 array: every ray's numbers are its own, the same
    bit for bit; the dozen temporaries of a whole DSBI page's rays were 2-16 MB each, fresh each call, #17).
    """
    block = max(1, (1 << 17) // max(profiles.shape[1] * profiles.shape[2], 1))
    if len(profiles) > block:
        parts = [_ray_edges(profiles[a:a + block], rs, step, slopes) for a in range(0, len(profiles), block)]
        return tuple(np.concatenate(x) for x in zip(*parts))
    j_max = profiles.argmax(axis=2)
    peak = _at(profiles, j_max)
    half = peak / 2
    idx = np.arange(len(rs))[None, None, :]
    below = profiles < half[..., None]
    below &= idx > j_max[..., None]
    first = below.argmax(axis=2)
    has_edge = _at(below, first)  # (the first True, where there is one)
    j1 = np.where(has_edge, first, len(rs) - 1)
    j0 = np.maximum(j1 - 1, 0)
    p1 = _at(profiles, j1)
    p0 = _at(profiles, j0)
    frac = np.clip((p0 - half) / np.maximum(p0 - p1, 1e-9), 0, 1)
    r_half = rs[j0] + frac * step
    # The base edge is where the profile falls fastest. The half-maximum crossing alone is biased
    # outwards by blur: the profile peaks at the edge, so blur lowers the peak more than the step.
    slope = np.diff(profiles, axis=2)  # slope[j] is between samples j and j + 1
    jj = idx[..., :-1]
    window = jj >= j_max[..., None]
    window &= jj <= (j1 + int(round(1.5 / step)))[..., None]
    jm = np.clip(np.where(window, slope, np.inf).argmin(axis=2), 1, slope.shape[2] - 2)
    gm = _at(slope, jm)
    ga = _at(slope, jm - 1)
    gb = _at(slope, jm + 1)
    den = ga - 2 * gm + gb
    curved = np.abs(den) > 1e-12
    offset = np.where(curved, np.clip(0.5 * (ga - gb) / np.where(curved, den, 1), -0.5, 0.5), 0)
    r_steep = rs[jm] + step / 2 + offset * step
    if slopes:
        return r_half, r_steep, has_edge, peak, np.maximum(-gm, 0.0) / step
    return r_half, r_steep, has_edge, peak


def fit_circles(x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Weighted algebraic (Kasa) circle fits, one per row of the (N, M) point arrays.

    Returns (cx, cy, r), each (N,), in the units of x and y; NaN where singular.
    """
    wx, wy = w * x, w * y  # (w * x * x is (w * x) * x: the same products, each once)
    A11 = (wx * x).sum(1); A12 = (wx * y).sum(1); A13 = wx.sum(1)  # noqa: E702
    A22 = (wy * y).sum(1); A23 = wy.sum(1); A33 = w.sum(1)  # noqa: E702
    z = x * x + y * y
    b1 = (wx * z).sum(1); b2 = (wy * z).sum(1); b3 = (w * z).sum(1)  # noqa: E702
    A = np.stack([np.stack([A11, A12, A13], -1), np.stack([A12, A22, A23], -1), np.stack([A13, A23, A33], -1)], -2)
    b = np.stack([b1, b2, b3], -1)
    det = np.linalg.det(A)
    solvable = np.abs(det) > 1e-12
    sol = np.full((len(x), 3), np.nan)
    if solvable.any():
        sol[solvable] = np.linalg.solve(A[solvable], b[solvable][..., None])[..., 0]
    cx, cy = sol[:, 0] / 2, sol[:, 1] / 2
    r = np.sqrt(np.clip(sol[:, 2] + cx * cx + cy * cy, 0, None))
    return cx, cy, r


def robust_circles(ex: np.ndarray, ey: np.ndarray, ok: np.ndarray, weights: np.ndarray | None = None):
    """Robust circle per row of edge points: fit, keep the best 75 %, refit, reject beyond 2.5 sigma, refit.

    Parameters
    ----------
    ex, ey : numpy.ndarray
        (N, M) edge point coordinates, pixels.
    ok : numpy.ndarray
        (N, M) which points may be used.
    weights : numpy.ndarray, optional
        (N, M) each point's weight in the fits (its inverse variance, :func:`edge_weights`); 1 without.

    Returns
    -------
    centres : numpy.ndarray
        (N, 2) pixels.
    radii : numpy.ndarray
        (N,) pixels; NaN with fewer than 8 inliers.
    n_inliers : numpy.ndarray
        (N,) int.
    """
    wt = np.ones(ok.shape) if weights is None else np.where(ok, weights, 0.0)
    w = ok * wt
    ex0 = np.where(ok, ex, 0.0)
    ey0 = np.where(ok, ey, 0.0)
    # centre the coordinates per dot for numerical stability
    mx = (ex0 * w).sum(1) / np.maximum(w.sum(1), 1)
    my = (ey0 * w).sum(1) / np.maximum(w.sum(1), 1)
    x, y = ex0 - mx[:, None], ey0 - my[:, None]
    cx, cy, r = fit_circles(x, y, w)
    res = np.abs(np.hypot(x - cx[:, None], y - cy[:, None]) - r[:, None])
    res = np.where(ok, res, np.inf)
    k = np.maximum((ok.sum(1) * 0.75).astype(int), 3)
    cut = np.take_along_axis(np.sort(res, axis=1), (k - 1)[:, None], 1)
    w = (ok & (res <= cut)) * wt
    cx, cy, r = fit_circles(x, y, w)
    res = np.abs(np.hypot(x - cx[:, None], y - cy[:, None]) - r[:, None])
    res = np.where(ok, res, np.inf)
    inlier_res = np.where(w > 0, res, np.nan)
    with warnings.catch_warnings():  # rows without inliers give NaN: those fits fail below
        warnings.simplefilter("ignore", RuntimeWarning)
        sigma = 1.4826 * _rows_nanmedian(inlier_res)
    sigma = np.maximum(sigma, 0.15)
    inl = ok & (res <= 2.5 * sigma[:, None] + 0.1)
    cx, cy, r = fit_circles(x, y, inl * wt)
    n = inl.sum(1)
    r[n < 8] = np.nan
    return np.stack([cx + mx, cy + my], 1), r, n


def peak_centres(peak_px: np.ndarray, circle_px: np.ndarray, untrusted: np.ndarray, response: np.ndarray):
    """Dot centres from the filter's (template) peak, shifted by the sheet's peak-to-circle offset.

    Per side (bumps and pits shade differently). The peak integrates the whole dot and is the
    steadier estimate on real paper; the circle fit is exact on clean images but follows fibres
    and the cast shadow's ragged edge on real scans. The offset between the two is a property of
    the lighting and the dot shape, so a fit over many dots removes the peak's bias without
    adding the circle's noise: the median, or a field over the sheet where the light meets the
    paper at angles that vary (:func:`_offset_field`), plus a slope on the dot's strength over
    its neighbours' where that lowers the offsets' scatter by STRENGTH_GAIN (a taller dot's
    shading, and its peak, lean further). Returns (N, 2) pixels.
    """
    out = peak_px.copy()
    for side in (response >= 0, response < 0):
        good = side & ~untrusted
        reference = good if good.sum() >= 10 else ~untrusted
        if reference.sum() >= 10:
            off = _offset_field(peak_px[reference], circle_px[reference] - peak_px[reference], peak_px[side])
            # a stronger (taller) dot's peak leans further with its shading: the per-dot remainder,
            # regressed on the dot's strength over its neighbours' (robust; one slope per axis; the
            # neighbours': light that varies over the sheet, a hot spot, changes the strength too)
            rest = circle_px[reference] - peak_px[reference] - _offset_field(
                peak_px[reference], circle_px[reference] - peak_px[reference], peak_px[reference])
            if reference.sum() >= FIELD_MIN_DOTS:
                rel = _relative_strength(peak_px[reference], np.abs(response[reference]), peak_px[side],
                                         np.abs(response[side]))
                if rel is not None:
                    slope = _robust_slope(rel[0], rest)
                    before = float(np.median(np.hypot(*rest.T)))
                    after = float(np.median(np.hypot(*(rest - rel[0][:, None] * slope).T)))
                    if after < before * (1 - STRENGTH_GAIN):
                        off = off + rel[1][:, None] * slope
            out[side] = peak_px[side] + off
    return out


#: a dot's strength is compared with that of its this many nearest reference dots
STRENGTH_NEIGHBOURS = 12
#: the strength's slope is used where it lowers the offsets' robust scatter by this share
STRENGTH_GAIN = 0.05


def _relative_strength(ref_px, ref_amp, query_px, query_amp):
    """Strength over the median of the STRENGTH_NEIGHBOURS nearest reference dots, less 1: for the
    reference dots (themselves left out) and for the queries. None if a median is not positive."""
    from scipy.spatial import cKDTree

    k = min(STRENGTH_NEIGHBOURS + 1, len(ref_px))
    tree = cKDTree(ref_px)
    _, i_ref = tree.query(ref_px, k)
    m_ref = np.median(ref_amp[i_ref[:, 1:]], axis=1)
    _, i_q = tree.query(query_px, k)
    self_hit = np.hypot(*(ref_px[i_q[:, 0]] - query_px).T) < 1e-9  # a query that is a reference dot
    m_q = np.where(self_hit, np.median(ref_amp[i_q[:, 1:]], axis=1), np.median(ref_amp[i_q[:, :-1]], axis=1))
    if not (np.all(m_ref > 0) and np.all(m_q > 0)):
        return None
    return ref_amp / m_ref - 1, query_amp / m_q - 1


def _robust_slope(a: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Slope (per column of y) of y on a through the origin, fitted with the worst residuals left out."""
    keep = np.ones(len(a), bool)
    slope = np.zeros(y.shape[1])
    for _ in range(3):
        den = float((a[keep] ** 2).sum())
        if den <= 0:
            return np.zeros(y.shape[1])
        slope = (a[keep, None] * y[keep]).sum(0) / den
        r = np.hypot(*(y - a[:, None] * slope).T)
        keep = r <= max(3 * 1.4826 * np.median(r[keep]), 1e-6)
    return slope


#: fewest reference dots for an offset that varies over the sheet (below: the median offset)
FIELD_MIN_DOTS = 60
#: a field of more terms must lower the offsets' robust scatter by this share
FIELD_GAIN = 0.13


def _offset_field(at_px: np.ndarray, offset_px: np.ndarray, query_px: np.ndarray) -> np.ndarray:
    """The peak-to-circle offset at `query_px` from the reference dots' offsets: their median, or
    a robust linear or quadratic field over the sheet (per axis) where that is needed.

    Where the light meets the paper at one angle everywhere the offset is one vector (the
    median). Where it does not (a curled page: on its rising parts the light comes from the side;
    a lamp near the sheet) the shading, and with it the peak's offset, changes smoothly over the
    sheet. A field of more terms is taken only where it lowers the robust scatter of the offsets
    about it by FIELD_GAIN (a flat sheet's circle fits have patterns of their own, smaller than
    that, that the steadier peak does not share); with fewer than FIELD_MIN_DOTS dots, the median.
    """
    med = np.median(offset_px, axis=0)
    if len(at_px) < FIELD_MIN_DOTS:
        return np.broadcast_to(med, query_px.shape)
    c = np.median(at_px, axis=0)
    s = max(float(np.ptp(at_px, axis=0).max()) / 2, 1.0)
    A = _quadratic_terms((at_px - c) / s)
    best_k, best_coef = 1, med[None, :]
    best_scale = 1.4826 * float(np.median(np.hypot(*(offset_px - med).T)))
    for k in (3, 6):  # linear, then quadratic
        keep = np.ones(len(at_px), bool)
        for _ in range(3):  # a dot whose circle followed a fibre or a shadow does not bend the field
            coef, *_ = np.linalg.lstsq(A[keep, :k], offset_px[keep], rcond=None)
            r = np.hypot(*(offset_px - A[:, :k] @ coef).T)
            keep = r <= max(3 * 1.4826 * np.median(r[keep]), 1e-6)
        scale = 1.4826 * float(np.median(r))
        if scale > best_scale * (1 - FIELD_GAIN):
            break
        best_k, best_coef, best_scale = k, coef, scale
    return _quadratic_terms((query_px - c) / s)[:, :best_k] @ best_coef


def _quadratic_terms(n: np.ndarray) -> np.ndarray:
    x, y = n[:, 0], n[:, 1]
    return np.column_stack([np.ones(len(n)), x, y, x * x, x * y, y * y])


#: the sensor's white in the rectified image (float, 1.0 = white): a pixel this close to it is clipped (as
#: dots.clipped's CLIP_WHITE_TOL)
CEILING_WHITE_TOL = 1.5 / 255
#: a highlight clipped at white is a ceiling for the centres only where white lies this far above its paper
#: (|contrast| = white / paper - 1); below it the paper itself is near white (a hot spot, an over-exposed
#: scan), where dots.clipped measures the blinded dots instead
CEILING_MIN = 0.3
#: fewest clipped pixels over CEILING_MIN for a ceiling (a few glints are no highlight)
CEILING_MIN_PIXELS = 30
#: the ceiling is this quantile of the clipped pixels' |contrast|: the brightest paper's (a low quantile, not
#: the least: one noisy pixel does not set it)
CEILING_QUANTILE = 0.05


def clip_ceiling(contrast: np.ndarray, image: np.ndarray | None) -> float | None:
    """The contrast at which the dots' highlights clip on the sheet's brightest paper, or None (nothing clips,
    or only on paper near white).

    A pixel clipped at the sensor's white has contrast white / paper - 1 (`image` 1.0 at white): lower on
    bright paper than on dim. Under a low light a bump's lit wall is two to three times as bright as its paper
    (the wall faces the light, the paper takes it at a grazing angle), and where the light falls off across the
    sheet (a lamp's gradient, a hot spot) the highlights clip on the bright part and not on the dim: the lit
    side's half-maximum edge is read further out where the peak is cut lower, and the dots' centres lean
    towards the light by an amount that changes over the sheet (capture_random seed 91, a 16.5 deg light
    falling off 1.74:1: 0.045 % of scale along the light, rms 0.018 mm; with the exposure halved, nothing
    clips and it is gone). Cut at the brightest paper's clipping level, every dot's highlight reads alike.
    """
    if image is None:
        return None
    clipped = image >= 1.0 - CEILING_WHITE_TOL
    if clipped.shape != contrast.shape or not clipped.any():
        return None
    level = contrast[clipped]
    level = level[level >= CEILING_MIN]
    if len(level) < CEILING_MIN_PIXELS:
        return None
    return float(np.quantile(level, CEILING_QUANTILE))


#: a bump's rays within this angle (deg) of the direction away from the light are left out of its base circle
#: (:func:`ray_circles`' `shadow_half_angle_deg`): a low dome's cast shadow leaves its base there
SHADOW_HALF_ANGLE_DEG = 55.0
#: the widest the sector is made (:func:`shadow_sector_deg`): the rays square to the light are always kept (a
#: dome's cast shadow is never wider than its widest slice: at most its overhang beyond the base, 0.01 mm at
#: 0.9 mm high on 1.55 mm)
SHADOW_HALF_ANGLE_MAX_DEG = 80.0
#: the sheet's cast shadow reaches beyond the base on the rays just outside the sector when their median edge
#: lies this much (mm) further out than the rays square to the light: the edge points' own agreement
#: (EDGE_FLOOR_MM), which a median over the sheet's dots resolves
SHADOW_REACH_TOL_MM = EDGE_FLOOR_MM
#: dots (bumps with edges on those rays) the reach is measured on: one cell's
SHADOW_MIN_DOTS = 6
#: the sector is widened at all only where the reach at SHADOW_HALF_ANGLE_DEG is over this (mm): tall dots' (an
#: ADA sign's 1.55 mm dots 0.9 mm high under a 35 deg lamp: 0.094 mm at 300 dpi; Marburg dots 0.9 mm high at 200
#: dpi: 0.064), not embossed paper's: DSBI's real scans read at most 0.053 mm where their rays read as a shadow's
#: (math+10; five of its pages read 0.036-0.076 mm, three of them not as a shadow), and a nominal dome under a 25
#: deg light 0.021 mm, where the wider sector's lit rays read the diameters 0.1 mm small instead of large
SHADOW_TALL_MM = 0.06
#: a cast shadow's reach on its axis over its reach at the boundary, at least (:func:`shadow_reach_px`)
SHADOW_AXIS_RATIO = 2.0


def shadow_reach_px(contrast_abs: np.ndarray, centres_px: np.ndarray, radius_px: float, shadow_dir: np.ndarray,
                    half_angle_deg: float, px_per_mm: float, origin_px: tuple[int, int] = (0, 0),
                    n_rays: int = 32) -> float:
    """How far the bumps' cast shadow reaches beyond their base just outside the sector left out of their circles,
    pixels: the median over the bumps of the mean outer half-maximum radius (about `centres_px`) of their two rays
    within one ray's step outside `half_angle_deg` of `shadow_dir`, less that of their two rays square to the light;
    0 where the sheet's rays do not read as a cast shadow's (below); NaN: fewer than SHADOW_MIN_DOTS bumps with
    edges on those rays.

    A dome's cast shadow on the paper is the union of its horizontal slices, each moved away from the light by its
    height over tan(elevation); along a ray at phi from the direction away from the light it reaches beyond the
    base wherever the wall's slope s at the base is steeper than the light (cos phi > tan(e) / tan(s)), by about
    (cot(e) cos phi)^2 R / 2 for a wall vertical at its base (a cap as tall as its base radius, R its sphere's
    radius). A nominal dome (0.45 mm high on 1.45 mm, s = 64 deg) under a 35 deg scanner lamp: 0.014 mm at 55 deg,
    none at 65; a 1.55 mm ADA dot 0.9 mm high: 0.15 mm at 55 deg, 0.08 at 65 and 0.04 at 75. Square to the light
    the shadow is no wider than the dome (the rays there see the base), and the rays' reading there is the
    reference: the same blur and shading bias as on every ray, whatever the dot's size.

    Such a shadow reaches further on every ray nearer its axis: the sheet's median reading, ray by ray from the
    boundary in to the axis, never falls by more than SHADOW_REACH_TOL_MM. Where it does the rays' differences are
    the dots' own shape, not a shadow (DSBI's real scans: dots longer at 45-60 deg than along the light and across
    it by up to 0.13 mm, OPD+3), and the reach is 0.
    """
    bumps = np.nonzero(np.asarray(shadow_dir).any(axis=1))[0]
    if len(bumps) < SHADOW_MIN_DOTS:
        return float("nan")
    theta = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    step = 0.25
    rs = np.arange(0, radius_px * 1.9, step)
    sd = np.asarray(shadow_dir)[bumps]
    phi = np.degrees(np.arccos(np.clip(np.cos(theta)[None, :] * sd[:, 0:1] + np.sin(theta)[None, :] * sd[:, 1:2],
                                       -1.0, 1.0)))
    ray_step = 360.0 / n_rays
    square = np.abs(phi - 90.0) <= ray_step / 2
    profiles = sample_patches(contrast_abs, centres_px[bumps], rs[None, :] * np.cos(theta)[:, None],
                              rs[None, :] * np.sin(theta)[:, None], replicate=True, origin_px=origin_px)
    profiles[:, :, :int(np.count_nonzero(rs < radius_px * 0.25))] = 0
    r_half, _, has_edge, peak = _ray_edges(profiles, rs, step)
    seen = has_edge & (peak > 0)
    n_square = (seen & square).sum(1)
    with np.errstate(all="ignore"):
        ref = np.where(square & seen, r_half, 0.0).sum(1) / np.maximum(n_square, 1)
    # the sheet's median reading beyond the square rays', bin by bin from the boundary (outside the sector) in to the
    # axis, each bin one ray's step wide
    reach = []
    hi = half_angle_deg + ray_step
    while hi > 0:
        rays = (phi > hi - ray_step) & (phi <= hi) if hi - ray_step > 0 else phi <= hi
        n = (seen & rays).sum(1)
        full = (n == rays.sum(1)) & (n > 0) & (n_square == square.sum(1)) & (n_square > 0)
        if full.sum() < SHADOW_MIN_DOTS:
            if not reach:
                return float("nan")
            break
        with np.errstate(all="ignore"):
            per_dot = np.where(rays & seen, r_half, 0.0).sum(1) / np.maximum(n, 1) - ref
        reach.append(float(np.median(per_dot[full])))
        hi -= ray_step
    tol_px = SHADOW_REACH_TOL_MM * px_per_mm
    inward = np.diff(reach)  # (each bin nearer the axis less the one outside it)
    # and on its axis a cast shadow reaches 2.3-5 times as far as at 55 deg (a spherical cap 0.3-1.0 mm high on
    # 1.45-1.55 mm under a light at 25-60 deg): DSBI's M+5, OPD+2 and math+8 read 0.6-1.0 times
    shadow = not (inward < -tol_px).any() and len(reach) > 1 and reach[-1] >= SHADOW_AXIS_RATIO * reach[0]
    return reach[0] if shadow else 0.0


def shadow_sector_deg(fit, contrast_abs: np.ndarray, centres_px: np.ndarray, radius_px: float, shadow_dir,
                      px_per_mm: float, origin_px: tuple[int, int] = (0, 0), info: dict | None = None):
    """The sheet's bumps' base circles with the rays their cast shadow covers left out: `fit(half_angle_deg)` gives
    (centres, radii, n_inliers) fitted without the rays within that angle of the direction away from the light
    (`centres_px`, the dots' circles with SHADOW_HALF_ANGLE_DEG, are :func:`ray_circles`' on `contrast_abs`). While
    the rays just outside the sector read the edge more than SHADOW_REACH_TOL_MM further out than those square to
    the light (:func:`shadow_reach_px`: a tall dome's cast shadow, beyond its base; the first time, from
    SHADOW_HALF_ANGLE_DEG, more than SHADOW_TALL_MM), the sector is widened by one ray and the circles fitted again,
    up to SHADOW_HALF_ANGLE_MAX_DEG.

    Returns (half_angle_deg, fitted or None: the circles of the widened sector; None when it stays at
    SHADOW_HALF_ANGLE_DEG, whose circles the caller has). `info` gets ``shadow_half_angle_deg`` and, where it
    was measured, ``shadow_reach_mm`` (the reach that widened it, at SHADOW_HALF_ANGLE_DEG)."""
    half, out = SHADOW_HALF_ANGLE_DEG, None
    if shadow_dir is None:
        return half, out
    centres = centres_px
    ray_step = 360.0 / 32
    while half + ray_step <= SHADOW_HALF_ANGLE_MAX_DEG + 1e-9:
        reach = shadow_reach_px(contrast_abs, centres, radius_px, shadow_dir, half, px_per_mm, origin_px)
        if info is not None and half == SHADOW_HALF_ANGLE_DEG and np.isfinite(reach):
            info["shadow_reach_mm"] = round(reach / px_per_mm, 4)
        if not reach > (SHADOW_TALL_MM if half == SHADOW_HALF_ANGLE_DEG else SHADOW_REACH_TOL_MM) * px_per_mm:
            break
        half += ray_step
        out = fit(half)
        centres = np.where(np.isfinite(out[1])[:, None], out[0], centres)
    if info is not None:
        info["shadow_half_angle_deg"] = round(half, 2)
    return half, out


def refine_dots(contrast: np.ndarray, seeds_px: np.ndarray, response, light_unit, px_per_mm: float,
                nominal_diameter_mm: float, min_dot_mm: float, peak_px=None, centre_from_peak: bool = True,
                blur: dict | None = None, lateral: dict | None = None, image: np.ndarray | None = None,
                clipped: dict | None = None, later: dict | None = None, measure_psf: bool = True,
                ceiling: bool = True, circles: dict | None = None):
    """Full-resolution centres and base radii of the seeds; drops dots smaller than `min_dot_mm`.

    `ceiling`: the centres read below the highlights' clipping level (:func:`clip_ceiling`), for a camera view
    whose light falls off across the sheet; a scan (even light) is read as is.

    Parameters
    ----------
    contrast : numpy.ndarray
        Local contrast at full resolution.
    seeds_px : numpy.ndarray
        (N, 2) seed centres, full-resolution pixels.
    response : numpy.ndarray or None
        (N,) signed filter responses (> 0 bumps: their cast shadow, away from the light, hides the
        base edge); None for ink.
    light_unit : array_like or None
        Unit vector towards the light.
    px_per_mm : float
        Scale of `contrast`, pixels per mm.
    nominal_diameter_mm, min_dot_mm : float
        The profile's nominal dot diameter; the smallest diameter that is a dot, mm.
    peak_px : numpy.ndarray, optional
        (N, 2) the matched filter's (template) peaks: the seeds are close enough to the centre that
        two passes converge, and with `centre_from_peak` the centre is the peak moved by the sheet's
        median offset to the circles (:func:`peak_centres`).
    blur : dict, optional
        Gets what :func:`blur_bias_px` measured (the radii are corrected by it).
    lateral : dict, optional
        With a light: gets ``"width_px"``, (M,) each kept dot's :func:`lateral_width_px` about its
        centre (the size cue of :mod:`braillecheck.dots.lean`).
    image : numpy.ndarray, optional
        The rectified grey image (float, 1.0 at the sensor's white): the radii of dots whose
        highlights clip on nearly white paper are measured where their edge is seen
        (:func:`braillecheck.dots.clipped.clip_aware_radii`).
    clipped : dict, optional
        With `image`: gets ``"share"``, (M,) each kept dot's share of edge rays blinded by clipping,
        and what :func:`~braillecheck.dots.clipped.clip_aware_radii` measured.
    measure_psf : bool
        The blur's bias from the PSF measured on the dots (a camera view: defocus, motion); False: from the
        Gaussian probe (a scan, whose optics are the scanner's own; :func:`blur_bias_px`).
    later : dict, optional
        When given, the radii are not corrected here: ``later["radii"]`` gets a function of no arguments that
        does it (the blur probe, :func:`blur_bias_px`, and the clip-aware radii) and returns the kept dots'
        radii, filling `blur` and `clipped` then; the radii returned now are NaN. The centres, `keep` and
        `lateral` do not depend on them: a caller runs that function in a second thread while it fits the
        lattice to the centres (the same numbers as without `later`).
    circles : dict, optional
        Gets what :func:`shadow_sector_deg` measured when the bumps' cast shadow reaches beyond their base outside
        the SHADOW_HALF_ANGLE_DEG their circles leave out (tall domes): the sector widened, and the reach.

    Returns
    -------
    centres_px : numpy.ndarray
        (M, 2) full-resolution pixels.
    radii_px : numpy.ndarray
        (M,) base radii, pixels; NaN where the fit failed or wandered off its seed.
    keep : numpy.ndarray
        (N,) bool, the seeds kept.
    """
    radius_px = nominal_diameter_mm / 2 * px_per_mm
    # |contrast| and its blurs only on the window of the image the rays can read: every sample
    # (rays reach 1.9 radii, a fit may move a centre by a few) and the probe blur's reach of it
    # inside (the same pixel values as on the whole image; the cost follows the dots' extent)
    reach_px = 5.0 * radius_px + 4.0 * float(np.hypot(max(0.5, 0.04 * px_per_mm), PROBE_BLUR_MM * px_per_mm)) + 4
    y0, y1, x0, x1 = _window(contrast.shape, seeds_px, reach_px)
    origin = (x0, y0)
    abs_raw = np.abs(contrast[y0:y1, x0:x1])
    contrast_abs = cv2.GaussianBlur(abs_raw, (0, 0), max(0.5, 0.04 * px_per_mm))
    # a bump's cast shadow lies away from the light; a pit's shadow stays inside it
    shadow_dir = None if response is None else np.where((response > 0)[:, None], -light_unit[None, :], 0.0)
    passes = 2 if peak_px is not None else 3
    pits = None if response is None else response < 0
    signed = None
    if pits is not None and pits.any():
        signed = cv2.GaussianBlur(np.ascontiguousarray(contrast[y0:y1, x0:x1]), (0, 0), max(0.5, 0.04 * px_per_mm))
    ceiling = clip_ceiling(contrast[y0:y1, x0:x1], None if image is None else image[y0:y1, x0:x1]) if ceiling else None
    capped = None
    if ceiling is not None:  # white clips the bright side only: a shadow's contrast is not capped
        capped = cv2.GaussianBlur(np.abs(np.minimum(contrast[y0:y1, x0:x1], ceiling)), (0, 0),
                                  max(0.5, 0.04 * px_per_mm))
    fitted, radii, _ = ray_circles(contrast_abs, seeds_px, radius_px, iterations=passes, shadow_dir=shadow_dir,
                                   origin_px=origin, pits=pits, signed=signed, px_per_mm=px_per_mm, capped=capped)
    # a tall dome's cast shadow leaves its base further round than a low one's: the sector its circle leaves out
    # widened where the sheet's dots show it (:func:`shadow_sector_deg`); on a scan only (`measure_psf` False): on a
    # camera view a nominal sheet under a 22 deg light with 0.2 mm defocus read a reach of 0.065 mm, and its widened
    # circles with the PSF's deconvolution read the diameters -0.24 mm, 264 false violations (blur_diameters.py)
    sector: dict = {}
    half_deg, wider = SHADOW_HALF_ANGLE_DEG, None
    if not measure_psf:
        half_deg, wider = shadow_sector_deg(
            lambda half: ray_circles(contrast_abs, seeds_px, radius_px, iterations=passes, shadow_dir=shadow_dir,
                                     shadow_half_angle_deg=half, origin_px=origin, pits=pits, signed=signed,
                                     px_per_mm=px_per_mm, capped=capped),
            contrast_abs, fitted, radius_px, shadow_dir, px_per_mm, origin, sector)
    if wider is not None:
        fitted, radii, _ = wider
        if circles is not None:
            circles.update(sector)
    # a fit that failed, or that wandered off its seed, is not trusted: the dot keeps its seed
    # position and gets no diameter (NaN) rather than a made-up one
    moved = np.hypot(*(fitted - seeds_px).T) > 0.6 * radius_px if len(fitted) else np.zeros(0, bool)
    untrusted = ~np.isfinite(radii) | moved
    # the filter's peak sits off the dot's centre along the light axis by about the same amount
    # for every dot of a sheet: a seed that keeps its place gets the median offset of the others
    if (~untrusted).sum() >= 10:
        seed_bias = np.median(fitted[~untrusted] - seeds_px[~untrusted], axis=0)
    else:
        seed_bias = np.zeros(2)
    centres = np.where(untrusted[:, None], seeds_px + seed_bias, fitted)
    if peak_px is not None and centre_from_peak:
        centres = peak_centres(peak_px, centres, untrusted, response)
    radii = np.where(untrusted, np.nan, radii)
    keep = ~(np.isfinite(radii) & (radii * 2 / px_per_mm < min_dot_mm))  # which marks are dots: as measured

    def corrected(radii=radii):  # the radii with the blur probe's bias taken off, measured where clipping allows
        # per kind of dot (bumps and pits shade differently), measured on the sheet's own dots
        kinds = [np.ones(len(radii), bool)] if response is None else [response >= 0, response < 0]
        probe_cache: dict = {}
        for kind in kinds:
            info = blur if kind is kinds[0] else {}
            if blur is not None and len(kinds) > 1 and kind is kinds[1]:
                info = blur.setdefault("pits", {})
            radii = np.where(kind, radii - blur_bias_px(abs_raw, fitted, ~untrusted & kind, radius_px,
                                                        px_per_mm, shadow_dir, info, base=contrast_abs,
                                                        cache=probe_cache, origin_px=origin,
                                                        contrast_raw=contrast[y0:y1, x0:x1],
                                                        measure_psf=measure_psf, shadow_half_angle_deg=half_deg),
                             radii)
        if image is not None:
            from .clipped import CLIPPED_SHARE_MIN, clip_aware_radii

            radii, share = clip_aware_radii(contrast_abs, image, centres, radii, radius_px, px_per_mm, shadow_dir,
                                            kinds, info=clipped, origin_px=origin)
            if clipped is not None:
                clipped["share"] = share[keep]
                clipped["clipped_dots"] = int((share[keep] >= CLIPPED_SHARE_MIN).sum())  # of the dots kept, as counted
                clipped["edge_share"] = clipped.get("edge_share", np.zeros(len(radii)))[keep]
                clipped["blind_remeasured"] = clipped.get("blind_remeasured", np.zeros(len(radii), bool))[keep]
        return radii[keep]

    if later is not None:
        later["radii"] = corrected
        kept_radii = np.full(int(keep.sum()), np.nan)
    else:
        kept_radii = corrected()
    if lateral is not None and light_unit is not None:
        lateral["width_px"] = lateral_width_px(contrast_abs, centres[keep], radius_px, light_unit, origin_px=origin)
        # each dot's own base circle (NaN where not trusted): the peak's second opinion (dots.lean.blend_correction)
        circle = np.where(untrusted[:, None], np.nan, fitted)[keep]
        lateral["circle_px"] = circle
        if SHADOW_SIDE_CIRCLES and response is not None:
            # the blend's second candidate along the light: the circle read off the edge less its weak wall
            # (:func:`shadow_side_circles`), across the light the same
            lu = np.asarray(light_unit, float) / max(float(np.hypot(*light_unit)), 1e-12)
            start = np.where(untrusted[:, None], centres, fitted)[keep]
            other = shadow_side_circles(contrast_abs, start, radius_px, lu, origin, px_per_mm, response[keep] < 0,
                                        signed)
            along = (other - circle) @ lu
            lateral["circle_along_px"] = circle + along[:, None] * lu[None, :]  # NaN where either is not read
    return centres[keep], kept_radii, keep


def _window(shape: tuple, points_px: np.ndarray, reach_px: float) -> tuple[int, int, int, int]:
    """Rows y0:y1 and columns x0:x1 of the image of `shape` within `reach_px` of the points' bounding box."""
    if not len(points_px):
        return 0, shape[0], 0, shape[1]
    lo = np.floor(points_px.min(axis=0) - reach_px)
    hi = np.ceil(points_px.max(axis=0) + reach_px) + 1
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return 0, shape[0], 0, shape[1]
    x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
    x1, y1 = min(shape[1], int(hi[0])), min(shape[0], int(hi[1]))
    return y0, max(y0 + 1, y1), x0, max(x0 + 1, x1)


#: :func:`refine_dots` gives each dot a second circle, ``lateral["circle_along_px"]``, with the along-light
#: coordinate of :func:`shadow_side_circles` (the blend's second candidate along the light)
SHADOW_SIDE_CIRCLES = True
#: the rays within this angle (deg) of the light's direction are left out of :func:`shadow_side_circles`' fit: a
#: dome's base edge facing the light is no edge there (below)
LIT_SECTOR_HALF_DEG = 50.0


def shadow_side_circles(contrast_abs: np.ndarray, centres_px: np.ndarray, radius_px: float, light_unit,
                        origin_px: tuple[int, int], px_per_mm: float, pits: np.ndarray,
                        signed: np.ndarray | None = None) -> np.ndarray:
    """(N, 2) dots' base circles fitted to their edge less its weak wall, pixels (NaN: no fit): a bump's edge
    away from the light and across it, a pit's (`pits`; `signed` as for :func:`ray_circles`) towards it and across.

    :func:`ray_circles` leaves out a bump's shadow side, where a low light's cast shadow runs beyond the base;
    the rest of its edge faces the light, and under a steep light a dome's wall facing the light is a weak step
    over the paper: a Lambertian base edge of slope s (the nominal dome's: 64 deg) lit from an elevation e and
    azimuth psi off square to the light reads sin(s) cos(e) sin(psi) + cos(s) sin(e) against the paper's sin(e),
    at 55 deg 0.63 sin(psi) - 0.56 of contrast: from -0.56 square to the light through 0 at psi = 62 deg to +0.07
    facing it. There the half maximum of |contrast| is the highlight's fall-off, which follows the dome's
    curvature (its size and height), not its edge: the template peak and the circle both lean with the dots'
    size along the light (capture_random's steep seeds: -0.24 to -0.47 mm per mm of true diameter). These
    circles are fitted to the rays outside LIT_SECTOR_HALF_DEG of the light's direction, the shadow side's
    included (its dark wall a strong step at the base; at 50-60 deg the cast shadow ends within 0.01-0.03 mm of
    it): the edge of a dot of any size. A pit is the dome inverted: its wall towards the light is in shadow (a
    strong step at its rim), the far wall faces the light and is the weak one. Whether the sheet's light is steep
    enough for them is the lattice's to say (:func:`braillecheck.dots.lean.blend_correction` weighs them along
    the light against the peak, beside the base circles, and takes the clearer).
    """
    n = len(centres_px)
    if n == 0:
        return np.zeros((0, 2))
    lu = np.asarray(light_unit, float)
    # the strong wall's direction as ray_circles' shadow_dir (none of its rays left out): the weak wall opposite it
    strong = np.where(pits[:, None], lu[None, :], -lu[None, :])
    got, rr, _ = ray_circles(contrast_abs, centres_px, radius_px, iterations=2, shadow_dir=strong,
                             shadow_half_angle_deg=0.0, origin_px=origin_px, px_per_mm=px_per_mm,
                             pits=pits if pits.any() else None, signed=signed, lit_half_angle_deg=LIT_SECTOR_HALF_DEG)
    return np.where(np.isfinite(rr)[:, None], got, np.nan)


#: the rays of :func:`lateral_width_px`: this far (deg) either way of square to the light, on both sides
LATERAL_HALF_ANGLE_DEG = 30.0
LATERAL_RAYS_PER_SIDE = 7


def lateral_width_px(contrast_abs: np.ndarray, centres_px: np.ndarray, radius_px: float, light_unit,
                     origin_px: tuple[int, int] = (0, 0)) -> np.ndarray:
    """A dot's width across the light: twice the mean outer half-maximum radius of |contrast| along
    the rays within LATERAL_HALF_ANGLE_DEG of square to the light, both sides, pixels (NaN: no edge).

    Across the light a dot's shading is mirror-symmetric and neither its highlight nor its shadow
    lies there, so this width follows the dot's size under any light; the base circle's diameter
    (the steepest descent on every ray but the shadow's) does not under a steep light, whose lit
    side's base edge is a step of a few per cent (elevation_60: correlation with the true diameter
    0.81 against 0.46, benchmarks/README.md). `origin_px`: as for :func:`ray_circles`.
    """
    n = len(centres_px)
    if n == 0:
        return np.zeros(0)
    axis = float(np.arctan2(light_unit[1], light_unit[0]))
    off = np.radians(np.linspace(-LATERAL_HALF_ANGLE_DEG, LATERAL_HALF_ANGLE_DEG, LATERAL_RAYS_PER_SIDE))
    theta = np.concatenate([axis + np.pi / 2 + off, axis - np.pi / 2 + off])
    step = 0.25
    rs = np.arange(0, radius_px * 1.9, step)
    profiles = sample_patches(contrast_abs, centres_px, rs[None, :] * np.cos(theta)[:, None],
                              rs[None, :] * np.sin(theta)[:, None], replicate=True, origin_px=origin_px)
    profiles[:, :, :int(np.count_nonzero(rs < radius_px * 0.25))] = 0
    r_half, _, has_edge, peak = _ray_edges(profiles, rs, step)
    ok = has_edge & (peak > 0)
    with np.errstate(all="ignore"):
        return 2 * np.where(ok, r_half, 0.0).sum(1) / np.where(ok.sum(1) >= LATERAL_RAYS_PER_SIDE, ok.sum(1), np.nan)


#: the window round each dot's measured edge its pooled profile is fitted over (mm, inwards and outwards)
PSF_FIT_IN_MM = 0.45
PSF_FIT_OUT_MM = 0.4
#: the pooled profiles' sample step (pixels)
PSF_FIT_STEP_PX = 0.5
#: a direction's pooled profile is fitted where at least this share of the most dots agree on it and its
#: step just inside the edge is at least this share of the strongest direction's
PSF_FIT_MIN_SHARE = 0.3
#: the Wiener filter's noise-to-signal power (relative to the PSF's unit DC gain): how far the deconvolution
#: sharpens (tuned on capture-matrix seed 101 with the true PSF: 0.01 leaves a third of the bias, 0.001 none)
WIENER_NSR = 1e-3
#: the extra Gaussian blur (sigma, mm) the window the rays read is grown by (kept for the window's reach)
PROBE_BLUR_MM = 0.08
#: a 75-25 % edge width over this (mm) is too much blur for a diameter tolerance of 0.1 mm
MAX_EDGE_WIDTH_MM = 0.2
#: fewest dots to measure the blur's bias on (below: no correction)
BLUR_MIN_DOTS = 30


def psf_projections(sigma_px: float, defocus_px: float, motion_px: float, motion_rad: float,
                    theta: np.ndarray, h: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """The PSF's 1-D projections onto the directions `theta` (radians): a Gaussian (sigma) convolved with a
    defocus disc (radius; its projection a semicircle) and a motion streak (length, direction; its projection a
    box of length L |cos(theta - phi)|). Returns (u, K): the grid (pixels, step `h`) and (D, U) densities."""
    reach = 4 * sigma_px + defocus_px + motion_px / 2 + 1
    u = np.arange(-reach, reach + h / 2, h)
    g = np.exp(-0.5 * (u / max(sigma_px, h)) ** 2)
    if defocus_px > h:
        semi = np.sqrt(np.clip(defocus_px ** 2 - u ** 2, 0, None))
        g = np.convolve(g, semi[semi > 0], mode="same")
    g = g / (g.sum() * h)
    edges = np.concatenate([u - h / 2, [u[-1] + h / 2]])
    cum = np.concatenate([[0.0], np.cumsum(g) * h])
    w = np.abs(motion_px * np.cos(theta - motion_rad))[:, None]
    box = (np.interp(u[None, :] + w / 2, edges, cum) - np.interp(u[None, :] - w / 2, edges, cum)) / np.maximum(w, h)
    k = np.where(w > h, box, g[None, :])
    return u, k / (k.sum(axis=1, keepdims=True) * h)


#: a PSF fitted on the dots' edges is taken only where its step response is no wider (75-25 %, its median over
#: directions) than this many times the edges' own width in their widest direction off the light (a blurred
#: ramp-and-step is at least as wide as the PSF's step response; the margin holds the two widths' measuring
#: noise). Against the edges' median width (sessions 16-17) the ratio grew with the resolution, the edges'
#: median narrowing in mm and the PSF's not: a true 0.5 mm streak was refused from 16.5 px/mm (review 17:
#: +0.135 mm left on the diameters at 16.5 px/mm, +0.141 at 22.6)
PSF_EDGE_MARGIN = 1.3


def psf_step_width_px(psf: dict, n_dirs: int = 16) -> float:
    """The median over directions of the 75-25 % width of a step blurred by `psf` (:func:`fit_psf`), pixels."""
    theta = np.linspace(0, np.pi, n_dirs, endpoint=False)
    u, k = psf_projections(psf["sigma_px"], psf["defocus_px"], psf["motion_px"], psf["motion_rad"], theta)
    cum = np.cumsum(k, axis=1) * (u[1] - u[0])
    lo = np.array([np.interp(0.25, c, u) for c in cum])
    hi = np.array([np.interp(0.75, c, u) for c in cum])
    return float(np.median(hi - lo))


def _pooled_profiles(signed: np.ndarray, centres_px: np.ndarray, radii_px: np.ndarray, agree: np.ndarray,
                     px_per_mm: float, origin_px: tuple[int, int]):
    """Each ray direction's mean signed contrast about the dots' measured edges: sampled at each dot's radius
    plus x (x from -PSF_FIT_IN_MM to PSF_FIT_OUT_MM), over the dots whose ray agrees with its circle.
    Returns (x, theta, profiles (D, X) with each direction's sign made positive inside, kept directions)."""
    from .filters import sample

    n_rays = agree.shape[1]
    theta = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    x = np.arange(-PSF_FIT_IN_MM * px_per_mm, PSF_FIT_OUT_MM * px_per_mm + 1e-9, PSF_FIT_STEP_PX)
    rr = radii_px[:, None, None] + x[None, None, :]
    X = centres_px[:, 0, None, None] + rr * np.cos(theta)[None, :, None]
    Y = centres_px[:, 1, None, None] + rr * np.sin(theta)[None, :, None]
    prof = sample(signed, X, Y, replicate=True, origin_px=origin_px)
    count = agree.sum(axis=0)
    mean = (prof * agree[:, :, None]).sum(axis=0) / np.maximum(count, 1)[:, None]
    inside = mean[:, (x > -1.5) & (x < -0.5)].mean(axis=1)
    keep = (count >= PSF_FIT_MIN_SHARE * count.max()) & (np.abs(inside) >= PSF_FIT_MIN_SHARE * np.abs(inside).max())
    return x, theta, mean * np.where(inside < 0, -1.0, 1.0)[:, None], keep


#: a defocus disc's 1-D projection (a semicircle) is integrated by Gauss-Chebyshev quadrature of the second kind
#: (its weight is the semicircle) on ceil(PSF_NODES_PER_RATIO rho / sigma) + 6 nodes, at most PSF_NODES_MAX: the
#: basis then within 1e-5 of its own value on 400 nodes (rho / sigma up to 22)
PSF_NODES_PER_RATIO = 1.5
PSF_NODES_MAX = 48
#: a streak's projection shorter than this (pixels) is taken as this long (the basis then within 1e-5 of a point)
PSF_MIN_BOX_PX = 0.01


@functools.lru_cache(maxsize=64)
def _semicircle_nodes(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Chebyshev nodes of the second kind on [-1, 1] (n of them) and their weights for the unit semicircle
    density (2 / pi) sqrt(1 - x^2), with the weights times -x beside them (for the derivative by the radius):
    (x (n,), (n, 2))."""
    if n == 1:
        return np.zeros(1), np.array([[1.0, 0.0]])
    a = np.arange(1, n + 1) * np.pi / (n + 1)
    x = np.cos(a)
    w = 2.0 / (n + 1) * np.sin(a) ** 2
    return x, np.stack([w, -x * w], axis=1)


def psf_edge_basis(t: np.ndarray, sigma_px: float, defocus_px: float, box_px: np.ndarray) -> np.ndarray:
    """A dot's shading near its base edge, 1, s and s^2 inside the edge (s = the distance from it, < 0 inside)
    and 0 outside, each blurred by the PSF's 1-D projection onto a direction (:func:`psf_projections`: a
    Gaussian, a defocus disc's semicircle, a motion streak's box of length `box_px` (D,) on that direction), at the
    distances `t` (D, N) from the edge; in closed form: the Gaussian's partial moments (erfc and exp) differenced
    across the box and integrated over the semicircle by quadrature. Returns (5, D, N, 3): the basis and its
    derivatives by t, sigma, the disc's radius and the box's length (all in pixels)."""
    from scipy.special import ndtr  # (loaded with scipy.ndimage)

    sig, rho = float(sigma_px), float(defocus_px)
    n = int(min(np.ceil(PSF_NODES_PER_RATIO * rho / sig) + 6, PSF_NODES_MAX)) if rho > 1e-6 else 1
    xi, nodes = _semicircle_nodes(n)
    live = (box_px > PSF_MIN_BOX_PX)[:, None, None]
    w = np.maximum(box_px, PSF_MIN_BOX_PX)
    half = (0.5 / sig) * w[:, None, None]
    tau = (t[:, :, None] - rho * xi) * (1.0 / sig)
    z = np.stack([tau + half, tau - half])  # the box's two ends, in sigmas: (2, D, N, n)
    q = ndtr(-z)
    ph = np.exp(-0.5 * z * z) * (1.0 / np.sqrt(2 * np.pi))
    zq, zph = z * q, z * ph
    # E_k(tau) = the integral of phi_sigma(v) (tau - v)^k over v > tau (k = 0..3), phi_sigma and its derivative
    ek = np.stack([q, sig * (zq - ph), sig * sig * (z * zq + q - zph),
                   sig ** 3 * (z * z * zq + 3 * zq - z * zph - 2 * ph), ph / sig, zph / (sig * sig)])
    sums = (ek.reshape(-1, n) @ nodes).reshape(ek.shape[:-1] + (2,))  # over the semicircle: (6, 2, D, N, 2)
    winv = (1.0 / w)[:, None]
    dif = (sums[:, 0] - sums[:, 1]) * winv[..., None]  # across the box: (6, D, N, 2)
    e, er = dif[..., 0], dif[..., 1]
    avg = 0.5 * (sums[:3, 0, ..., 0] + sums[:3, 1, ..., 0])
    basis = np.stack([e[1], 0.5 * e[2], e[3] * (1.0 / 3.0)], axis=-1)
    d_t = np.stack([e[0], e[1], e[2]], axis=-1)
    d_sig = sig * np.stack([-e[4], e[0], 2 * e[1]], axis=-1)  # the heat equation: d/dsigma = sigma d2/dt2
    d_rho = np.stack([er[0], er[1], er[2]], axis=-1)
    d_box = np.where(live, (np.moveaxis(avg, 0, -1) - basis) * winv[..., None], 0.0)
    return np.stack([basis, d_t, d_sig, d_rho, d_box])


#: :func:`fit_psf`'s starts (defocus radius, motion length, mm): a streak, and a disc. With the Jacobian in closed
#: form each start goes to its own minimum; of session 16's four (also a point and a 0.33 mm disc) these two found the
#: lowest on each of the 18 tuning sheets of benchmarks/blur_diameters.py (seeds 101, 102), the others none lower
PSF_STARTS_MM = ((0.03, 0.22), (0.17, 0.03))


def _psf_residuals(p: np.ndarray, x: np.ndarray, theta: np.ndarray, profiles: np.ndarray):
    """:func:`fit_psf`'s residuals (the profiles less the model, its shading solved linearly per direction) and
    their Jacobian by the 7 parameters (variable projection, Golub and Pereyra's): ((D N,), (D N, 7))."""
    x0, dx, dy, sig, rho, length, phi = p
    c, s = np.cos(theta), np.sin(theta)
    t = x[None, :] - (x0 + dx * c + dy * s)[:, None]
    cp, sp = np.cos(theta - phi), np.sin(theta - phi)
    a, d_t, d_sig, d_rho, d_box = psf_edge_basis(t, sig, rho, np.abs(length * cp))
    d_a = np.stack([-d_t, -d_t * c[:, None, None], -d_t * s[:, None, None], d_sig, d_rho,
                    d_box * np.abs(cp)[:, None, None], d_box * (length * np.sign(cp) * sp)[:, None, None]])
    at = a.transpose(0, 2, 1)
    ginv = np.linalg.inv(at @ a + 1e-9 * np.eye(3))
    coef = ginv @ (at @ profiles[:, :, None])  # (D, 3, 1)
    r = a @ coef  # (D, N, 1)
    r -= profiles[:, :, None]
    dac = d_a @ coef  # (7, D, N, 1)
    v = at @ dac + d_a.transpose(0, 1, 3, 2) @ r
    jac = dac - a @ (ginv @ v)
    return r.ravel(), jac.reshape(len(d_a), -1).T


def fit_psf(x: np.ndarray, theta: np.ndarray, profiles: np.ndarray, pre_sigma_px: float, px_per_mm: float,
            motion_start_rad: float = 0.0) -> dict | None:
    """The image's PSF from the dots' pooled edge profiles (:func:`_pooled_profiles`), pixels.

    Each direction's profile is modelled as a dot's own shading near its base (a quadratic in the distance from
    the edge, its own per direction) stopping at the base edge (x0 + dx cos theta + dy sin theta: the circle
    measured may sit off the true one), blurred by one PSF for every direction (:func:`psf_edge_basis`: a
    Gaussian, which holds the optics, the resampling and `pre_sigma_px`, a defocus disc and a motion streak); the
    shading's coefficients are solved linearly for each trial PSF (variable projection), the PSF and the edge by
    least squares from PSF_STARTS_MM, with the Jacobian in closed form. The shading's quadratic trades with the edge
    (the edge's offset is not used), but the PSF's shape shows in the step's blurred form. Returns sigma,
    defocus, motion (pixels), motion angle (radians), or None when too few directions show a step."""
    from ..lazy_scipy import least_squares

    if len(profiles) < 4:
        return None
    last: dict = {}

    def evaluate(p):  # the residuals and the Jacobian together, once per point
        key = p.tobytes()
        if key not in last:
            last.clear()
            last[key] = _psf_residuals(p, x, theta, profiles)
        return last[key]

    mm = px_per_mm
    lo = [-3.0, -2.0, -2.0, 0.9 * pre_sigma_px, 0.0, 0.0, motion_start_rad - np.pi]
    hi = [3.0, 2.0, 2.0, 0.5 * mm, 0.6 * mm, 1.2 * mm, motion_start_rad + np.pi]
    best = None
    for rho0, len0 in PSF_STARTS_MM:
        start = [0.0, 0.0, 0.0, max(pre_sigma_px, 0.09 * mm), rho0 * mm, len0 * mm, motion_start_rad]
        res = least_squares(lambda p: evaluate(p)[0], start, jac=lambda p: evaluate(p)[1], bounds=(lo, hi),
                            x_scale=[0.3, 0.3, 0.3, 0.3, 0.5, 0.5, 0.3], ftol=1e-3, xtol=1e-3)
        if best is None or res.cost < best.cost:
            best = res
    _, _, _, sig, rho, length, phi = best.x
    return dict(sigma_px=float(sig), defocus_px=float(rho), motion_px=float(length), motion_rad=float(phi))


def psf_kernel(psf: dict, pre_sigma_px: float) -> np.ndarray:
    """The 2-D PSF of :func:`fit_psf` (less `pre_sigma_px` of its Gaussian: the blur :func:`refine_dots` adds
    itself), unit sum: a disc sampled 4 x 4 per pixel, a streak of 64 bilinear points, then the Gaussian."""
    sig = float(np.sqrt(max(psf["sigma_px"] ** 2 - pre_sigma_px ** 2, 0.0)))
    rho, length, phi = psf["defocus_px"], psf["motion_px"], psf["motion_rad"]
    half = int(np.ceil(4 * sig + rho + length / 2)) + 2
    k = 2 * half + 1
    ker = np.zeros((k, k), np.float32)
    if rho > 0.25:
        sub = (np.arange(4) + 0.5) / 4 - 0.5
        yy, xx = np.mgrid[0:k, 0:k] - half
        for oy in sub:
            for ox in sub:
                ker += ((xx + ox) ** 2 + (yy + oy) ** 2 <= rho * rho)
    else:
        ker[half, half] = 1.0
    if length > 0.25:
        streak = np.zeros_like(ker)
        for f in np.linspace(-0.5, 0.5, 64):
            px, py = half + f * length * np.cos(phi), half + f * length * np.sin(phi)
            x0, y0 = int(np.floor(px)), int(np.floor(py))
            ax, ay = px - x0, py - y0
            streak[y0, x0] += (1 - ax) * (1 - ay)
            streak[y0, x0 + 1] += ax * (1 - ay)
            streak[y0 + 1, x0] += (1 - ax) * ay
            streak[y0 + 1, x0 + 1] += ax * ay
        ker = cv2.filter2D(ker, -1, streak / streak.sum(), borderType=cv2.BORDER_CONSTANT)
    if sig > 0.05:
        ker = cv2.GaussianBlur(ker, (0, 0), sig, borderType=cv2.BORDER_CONSTANT)
    return ker / ker.sum()


def wiener_deconvolve(img: np.ndarray, kernel: np.ndarray, nsr: float = WIENER_NSR) -> np.ndarray:
    """`img` (float32) deconvolved by `kernel` (odd square, unit sum, point-symmetric as :func:`psf_kernel`'s are)
    with a Wiener filter of noise-to-signal power `nsr`; zero-padded by the kernel's size (the contrast is 0 on the
    paper and off the sheet). OpenCV's DFT in float32 (it releases the interpreter's lock); the kernel centred on
    the origin, so its spectrum is real and the filter H / (H^2 + nsr) too."""
    k = kernel.shape[0]
    h2 = k // 2
    H, W = img.shape
    fh, fw = cv2.getOptimalDFTSize(H + k), cv2.getOptimalDFTSize(W + k)
    pad = cv2.copyMakeBorder(np.ascontiguousarray(img, dtype=np.float32), 0, fh - H, 0, fw - W,
                             cv2.BORDER_CONSTANT, value=0)
    psf = np.zeros((fh, fw), np.float32)  # the kernel's centre at (0, 0), its other quadrants wrapped round
    kern = np.asarray(kernel, np.float32)
    psf[:k - h2, :k - h2] = kern[h2:, h2:]
    psf[:k - h2, fw - h2:] = kern[h2:, :h2]
    psf[fh - h2:, :k - h2] = kern[:h2, h2:]
    psf[fh - h2:, fw - h2:] = kern[:h2, :h2]
    # the spectra packed as OpenCV packs a real image's (CCS): each frequency's real part, then its imaginary part
    # beside it (along the rows in the first column, and the last when the width is even; along the columns
    # elsewhere); the kernel's imaginary parts are rounding, so each is set to its real part's value, and the image's
    # spectrum is multiplied slot by slot by the real filter
    h = cv2.dft(psf)
    pi, pj = (fh - 1) // 2, (fw - 1) // 2
    h[:, 2:2 * pj + 1:2] = h[:, 1:2 * pj:2]
    for col in (0, fw - 1) if fw % 2 == 0 else (0,):
        h[2:2 * pi + 1:2, col] = h[1:2 * pi:2, col]
    spec = cv2.dft(pad, nonzeroRows=H)
    spec *= h / (h * h + np.float32(nsr))
    out = cv2.idft(spec, flags=cv2.DFT_REAL_OUTPUT | cv2.DFT_SCALE, nonzeroRows=H)
    return np.ascontiguousarray(out[:H, :W])


def _probe_bias_px(contrast_abs_raw: np.ndarray, centres_px: np.ndarray, shadow_dir, pits, r0: np.ndarray,
                   radius_px: float, px_per_mm: float, sigma_px: float, cache: dict, origin_px,
                   shadow_half_angle_deg: float = SHADOW_HALF_ANGLE_DEG) -> float:
    """The blur's bias as c sigma^2 (a Gaussian blur of a ramp and a step moves the steepest descent c sigma^2
    outwards): c from the base circles' growth (`r0`: on the image) when the image is blurred by a further
    PROBE_BLUR_MM (median over the dots, over the probe's variance, >= 0), sigma the edges' blur (`sigma_px`)."""
    pre = max(0.5, 0.04 * px_per_mm)
    probe = PROBE_BLUR_MM * px_per_mm
    if "probe" not in cache:
        cache["probe"] = cv2.GaussianBlur(contrast_abs_raw, (0, 0), float(np.hypot(pre, probe)))
    _, r1, _ = ray_circles(cache["probe"], centres_px, radius_px, iterations=1, shadow_dir=shadow_dir,
                           origin_px=origin_px, pits=pits, px_per_mm=px_per_mm,
                           shadow_half_angle_deg=shadow_half_angle_deg)
    grow = (r1 - r0)[np.isfinite(r1 - r0)]
    if len(grow) < BLUR_MIN_DOTS:
        return 0.0
    return max(float(np.median(grow)) / (probe * probe), 0.0) * sigma_px * sigma_px


def blur_bias_px(contrast_abs_raw: np.ndarray, centres_px: np.ndarray, use: np.ndarray, radius_px: float,
                 px_per_mm: float, shadow_dir, info: dict | None = None, base: np.ndarray | None = None,
                 cache: dict | None = None, origin_px: tuple[int, int] = (0, 0),
                 contrast_raw: np.ndarray | None = None, measure_psf: bool = True,
                 shadow_half_angle_deg: float = SHADOW_HALF_ANGLE_DEG) -> float:
    """How much blur has grown the base circles' radii, measured on the sheet itself, pixels.

    Blur moves the base edge's steepest descent outwards: a dot's shading rises towards its base and steps
    down there, and a blurred ramp-and-step has its steepest descent further out, by how much depending on
    the PSF's shape as much as on its size (for a Gaussian sigma^2 times the ramp's slope over the step, for
    a defocus disc about four times that at the same variance, for a motion streak half its length along the
    ray, whatever the slope). So the PSF is measured (:func:`fit_psf`, on the dots' pooled edge profiles in the
    signed contrast `contrast_raw`), the window is deconvolved by it (:func:`wiener_deconvolve`), the base
    circles are measured again there as on the image, and the bias is the median over the dots of how much
    larger they read on the image than deconvolved. `info` (when given) gets the edges' 75-25 % width
    (median, and the widest of 8 directions more than 45 deg off the light), the blur sigma that width means
    for a Gaussian (1.349 sigma), the PSF measured and the diameter's correction in mm. `base`:
    `contrast_abs_raw` blurred as :func:`refine_dots` blurs it (sigma max(0.5, 0.04 px/mm)), if at hand;
    `cache`: a dict that keeps the PSF and the deconvolved image for the next call on the same image (the
    other kind of dot); `origin_px`: the images are the window of the frame starting there
    (:func:`ray_circles`). Without `contrast_raw` the contrast's magnitude stands in for it (a dot's shading
    near its base has one sign per direction). A call for pits keeps the Gaussian probe's c sigma^2
    (:func:`_probe_bias_px`): a pit's edge is its lit wall's outer lobe, whose pooled profile is no
    ramp-and-step, and the PSF fitted to it is not the image's; nor do the pits take the bumps' PSF, so that a
    side's diameters do not depend on whether the other side is inspected with it.

    With `measure_psf` False (a flatbed scan: its optics are the scanner's, fixed, with no defocus or motion to
    measure), and where the PSF fitted is wider than the edges themselves (its step response's 75-25 % width
    over PSF_EDGE_MARGIN times the edges' widest: a dot's shading taken for blur, as on DSBI's real scans,
    where it found 0.3 mm sigma and a 0.9 mm streak on 0.33 mm wide edges), the Gaussian probe's c sigma^2 is
    used, as for pits. `shadow_half_angle_deg`: the bumps' rays left out, as for their circles (:func:`refine_dots`).

    Returns the bias, pixels (0 with fewer than BLUR_MIN_DOTS dots or nothing measurable).
    """
    sel = np.nonzero(use)[0]
    if len(sel) < BLUR_MIN_DOTS:
        return 0.0
    pre = max(0.5, 0.04 * px_per_mm)
    sd = None if shadow_dir is None else shadow_dir[sel]
    pits = None if sd is None else ~sd.any(axis=1)  # a pit's rays all see its edge (no cast shadow beyond it)
    if base is None:
        base = cv2.GaussianBlur(contrast_abs_raw, (0, 0), pre)
    cache = {} if cache is None else cache
    _, r0, _, w0 = ray_circles(base, centres_px[sel], radius_px, iterations=1, shadow_dir=sd, widths=True,
                               origin_px=origin_px, pits=pits, px_per_mm=px_per_mm)
    # the edges' widths (the blur's size, the PSF's profiles) on every ray clear of the shadow's axis, a cast
    # shadow's sharp boundary too; the radii's growth on the rays the circles were read on (a tall dome's wider
    # shadow sector left out, :func:`shadow_sector_deg`)
    r0_sector = r0
    if shadow_half_angle_deg != SHADOW_HALF_ANGLE_DEG and sd is not None:
        _, r0_sector, _ = ray_circles(base, centres_px[sel], radius_px, iterations=1, shadow_dir=sd,
                                      origin_px=origin_px, pits=pits, px_per_mm=px_per_mm,
                                      shadow_half_angle_deg=shadow_half_angle_deg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        per_dot = np.nanmedian(w0, axis=1)
        # per direction (a ray and its opposite together, 8 directions): motion blur widens one
        half_rays = w0.shape[1] // 2
        by_dir = np.concatenate([w0[:, :half_rays], w0[:, half_rays:2 * half_rays]], 0)
        by_dir = np.nanmedian(by_dir.reshape(len(by_dir), 8, -1).transpose(1, 0, 2).reshape(8, -1), axis=1)
    dir_angle = (2 * np.arange(8) + 0.5) * (2 * np.pi / w0.shape[1])
    widest_all = float(dir_angle[np.nanargmax(by_dir)]) if np.isfinite(by_dir).any() else 0.0
    # along the light an embossed dot's shading ramps into its edge (0.16-0.22 mm wide under a 60 deg
    # light with sharp optics, against 0.11 mm across): blur is judged on the directions more than
    # 45 deg off the light's axis (a motion along the light still shows in them, at 45 deg)
    axis = np.median(sd, axis=0) if sd is not None and len(sd) else np.zeros(2)
    if np.isfinite(axis).all() and np.hypot(*axis) > 1e-6:
        off_axis = np.abs(np.cos(dir_angle - np.arctan2(axis[1], axis[0]))) < np.cos(np.radians(45.0))
        by_dir = np.where(off_axis, by_dir, np.nan)
    per_dot = per_dot[np.isfinite(per_dot)]
    if np.isfinite(r0).sum() < BLUR_MIN_DOTS or len(per_dot) < BLUR_MIN_DOTS:
        return 0.0
    width = float(np.median(per_dot))
    widest = float(np.nanmax(by_dir)) if np.isfinite(by_dir).any() else width
    sigma = width / 1.349
    def probe() -> float:  # the Gaussian probe's c sigma^2 (:func:`_probe_bias_px`)
        return _probe_bias_px(contrast_abs_raw, centres_px[sel], sd, pits, r0_sector, radius_px, px_per_mm, sigma,
                              cache, origin_px, shadow_half_angle_deg)

    # a pit's edge is the outer lobe of its lit wall, no ramp-and-step: its pooled profiles show a PSF that is not
    # there (a sharp sheet of pits under a 20 deg light: a 0.26 mm streak, the diameters 0.16 mm small), so
    # without bumps to measure the PSF on, the pits' blur is probed with a further Gaussian as before; a scan too
    use_psf = measure_psf and not (pits is not None and pits.all())
    psf = None
    if not use_psf:
        bias = probe()
    else:
        if "psf" not in cache:
            if contrast_raw is None:
                contrast_raw = contrast_abs_raw
            signed = cv2.GaussianBlur(np.ascontiguousarray(contrast_raw, dtype=np.float32), (0, 0), pre)
            good = np.isfinite(r0)
            x, theta, prof, keep = _pooled_profiles(signed, centres_px[sel][good], r0[good], np.isfinite(w0[good]),
                                                    px_per_mm, origin_px)
            psf = fit_psf(x, theta[keep], prof[keep], pre, px_per_mm, widest_all)
            if psf is not None and psf_step_width_px(psf) > PSF_EDGE_MARGIN * widest:
                cache["psf_rejected"] = psf  # wider than the edges it would have blurred: not the image's PSF
                psf = None
            cache["psf"] = psf
            if psf is not None:
                kernel = psf_kernel(psf, pre)
                # deconvolved on the dots' own box (the rays' reach, the kernel's and the blur's), the same pixels
                # of the frame whatever window the caller holds: the same numbers on a window as on the whole frame
                reach = 2.5 * radius_px + kernel.shape[0] + 4 * pre + 4
                lo = np.floor(centres_px[sel].min(axis=0) - reach).astype(int) - np.asarray(origin_px)
                hi = np.ceil(centres_px[sel].max(axis=0) + reach).astype(int) + 1 - np.asarray(origin_px)
                x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
                x1, y1 = min(contrast_raw.shape[1], int(hi[0])), min(contrast_raw.shape[0], int(hi[1]))
                box = np.ascontiguousarray(contrast_raw[y0:y1, x0:x1], dtype=np.float32)
                sharp = np.zeros(contrast_raw.shape, np.float32)
                sharp[y0:y1, x0:x1] = cv2.GaussianBlur(np.abs(wiener_deconvolve(box, kernel)), (0, 0), pre)
                cache["sharp"] = sharp
        psf = cache["psf"]
        # (no PSF: refused, or none could be fitted, too few directions measured: the probe's correction, as
        # before the PSF model; review 17: a fit that found nothing took nothing off, and said nothing)
        bias = probe() if psf is None else 0.0
        if psf is not None:
            _, r1, _ = ray_circles(cache["sharp"], centres_px[sel], radius_px, iterations=1, shadow_dir=sd,
                                   origin_px=origin_px, pits=pits, px_per_mm=px_per_mm,
                                   shadow_half_angle_deg=shadow_half_angle_deg)
            grow = (r0_sector - r1)[np.isfinite(r0_sector - r1)]
            bias = float(np.median(grow)) if len(grow) >= BLUR_MIN_DOTS else 0.0
            if bias < 0:  # blur only moves the steepest descent outwards: deconvolved circles that read larger are
                # the deconvolution's (ringing on a sharp view: held-out capture_random seed 1006 read its diameters
                # 0.17 mm larger, one a false violation): the Gaussian probe's correction instead, as where the PSF
                # was refused
                cache["psf_rejected"], cache["psf"] = psf, None
                psf = None
                bias = probe()
    if info is not None:
        info.update(edge_width_mm=round(width / px_per_mm, 4), widest_edge_mm=round(widest / px_per_mm, 4),
                    blur_sigma_mm=round(sigma / px_per_mm, 4), diameter_correction_mm=round(-2 * bias / px_per_mm, 4),
                    too_blurred=bool(widest / px_per_mm > MAX_EDGE_WIDTH_MM))
        if use_psf and "psf_rejected" in cache:
            info["psf_rejected"] = dict(_psf_mm(cache["psf_rejected"], px_per_mm),
                                        why="wider than the edges, or its deconvolution read the dots larger: "
                                            "the Gaussian probe's correction instead")
        elif use_psf and psf is None:
            info["psf_rejected"] = {"why": "no PSF could be fitted to the edges: the Gaussian probe's correction "
                                           "instead"}
        if psf is not None:
            info["psf"] = dict(_psf_mm(psf, px_per_mm),
                               motion_deg=round(float(np.degrees(psf["motion_rad"])) % 180.0, 1))
    return bias


def _psf_mm(psf: dict, px_per_mm: float) -> dict:
    """A PSF of :func:`fit_psf` in mm, for summary.json."""
    return dict(sigma_mm=round(psf["sigma_px"] / px_per_mm, 4),
                defocus_radius_mm=round(psf["defocus_px"] / px_per_mm, 4),
                motion_mm=round(psf["motion_px"] / px_per_mm, 4))


#: how the warning for soft dot edges begins (:func:`blur_warning`)
SOFT_EDGES = "the dots' edges are soft"


def blur_warning(blur: dict | None, scanner: bool = False, photo_too: bool = False) -> str | None:
    """A warning when the image is too blurred for diameters to be measured to a 0.1 mm tolerance
    (the bumps' blur, or the pits' where only pits were measured); `scanner`: advice for a scan; `photo_too`: and
    for a photo (a scale given in px/mm is a scan's or an uncalibrated photo's)."""
    if blur and not blur.get("too_blurred") and "edge_width_mm" not in blur:
        blur = blur.get("pits")
    if not blur or not blur.get("too_blurred"):
        return None
    corr = blur.get("diameter_correction_mm") or 0.0
    # under heavy blur the radii no longer grow with the probe and nothing is taken off: say so, not "-0.000"
    done = (f"even after the blur's correction ({corr:+.3f} mm)" if abs(corr) >= 0.0005 else
            "(the blur's growth of the dots could not be measured here, so nothing was taken off)")
    # (the probe measures the dots' edges: a smooth dome's, swell paper's or thermoform's, with no sharp base edge,
    # is as wide as a blurred cap's: sweep20, Gaussian domes 0.3 mm high on a sharp camera view were said blurred)
    return (f"{SOFT_EDGES} (smooth domes, or a blurred image): up to {blur['widest_edge_mm']:.2f} mm wide, 75-25 %; "
            f"over {MAX_EDGE_WIDTH_MM} mm: blur reads dot diameters large by up to about 0.1 mm {done}, and a smooth "
            "dome (swell paper, thermoform) has no sharp base edge to measure, so a dot_diameter violation may be "
            "the edges': if the dots have sharp edges, "
            + ("scan at a higher resolution (300 dpi or more) with the sheet flat on the glass" if scanner else "")
            + ("; for a photo, " if scanner and photo_too else "")
            + ("focus on the sheet, hold the camera still, and photograph it again" if photo_too or not scanner
               else ""))

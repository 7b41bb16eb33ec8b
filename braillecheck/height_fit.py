"""Dot height by fitting a rendered dot to the N images (inverse rendering).

Integrating normals (height.py) loses what no light sees: the last part of a tall dot's
rise, steeper than the lights' elevation or (for a dot taller than its base radius) a
wall the camera sees edge-on. The cast shadow still shows it: a dot of height h throws a
shadow that reaches h / tan(elevation) past its top's outline. Here each dot is a
spherical cap (base radius a, height h, centre (x, y); taller than a it is the upper
part of a sphere standing on the paper, as an embossed bead), rendered under each known
light with the ambient share (Lambert shading, attached and cast shadows, area-sampled
pixels, a Gaussian blur), over the shading and shadows of its neighbours, and (x, y, a, h)
are fitted so that the N rendered patches match the observed ones, divided by the
paper's level (scipy.optimize.least_squares, soft-L1 loss). Each light's patch is only
the part of the sheet the dot can change under it (its base and its longest shadow):
elsewhere the model does not depend on the dot, and rendering it would only cost time.

The model is a spherical cap: a dot of another shape (flat-topped, burst, a paraboloid)
is fitted by the cap that renders most like it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Sub-samples per rectified pixel side in the rendered model (area sampling).
SUBSAMPLES = 3
#: mm around the region a dot can change (its base and its longest shadow) that the fit
#: also compares: the blur's reach and the centre's uncertainty.
MARGIN_MM = 0.25


def render_caps(dx_mm, dy_mm, a_mm: float, h_mm: float, lights: np.ndarray, ambient: float, soft_mm: float = 0.0):
    """Relative radiance (flat paper = 1) of one spherical cap and its cast shadow.

    Parameters
    ----------
    dx_mm, dy_mm : arrays, sample positions relative to the dot's centre (mm).
    a_mm, h_mm : base radius and height (mm).
    lights : (K, 3) unit vectors towards the lights.
    ambient : share of flat paper's brightness a shadow keeps.
    soft_mm : width of a linear ramp across the base's rim and the cast shadow's edge
        (about one sample's spacing: the area a sample stands for, so that the rendered
        image changes smoothly with a and h, as least squares needs); 0 for hard edges.

    Returns
    -------
    (K, *dx_mm.shape) radiance, and the (*shape) bool disc of the base.
    """
    a, h = float(a_mm), max(float(h_mm), 1e-4)
    R = (a * a + h * h) / (2 * h)
    dt = dx_mm.dtype if np.issubdtype(np.asarray(dx_mm).dtype, np.floating) else np.float64
    L = np.asarray(lights, dt)
    lx, ly, lz = (L[:, i].reshape((-1,) + (1,) * dx_mm.ndim) for i in range(3))
    qz = R - h
    # (the arithmetic below is the formulas' in their order, in place where it can be: the fit
    # renders a cap some 40 times per dot and light)
    r2 = dx_mm * dx_mm
    r2 += dy_mm * dy_mm
    pl = dx_mm * lx
    pl += dy_mm * ly
    inside = r2 < a * a
    # the bounds of np.maximum / np.minimum as arrays, not scalars: numpy's loop for two arrays is about four
    # times faster than its loop for an array and a scalar (the same values)
    zero = np.zeros(r2.shape, r2.dtype)
    if soft_mm > 0:
        one = np.ones(r2.shape, r2.dtype)
        # the rim's ramp: 1 inside the base, 0 on the paper beyond it
        w_in = np.sqrt(r2)
        w_in = np.subtract(a, w_in, out=w_in)
        w_in /= soft_mm
        w_in += 0.5
        np.minimum(np.maximum(w_in, zero, out=w_in), one, out=w_in)
        box = _box(w_in > 0)
    else:
        box = _box(inside)
    # the cap's shading, over the box that holds the base and its rim only (about a fifth of a fit's window;
    # a view, no copy): the same arithmetic, sample by sample, as over the whole window
    cap = _cap_shading(r2[box], pl[(slice(None),) + box], lz, R, ambient, zero[box])
    # a paper sample is in shadow when its ray towards the light enters the sphere (centre
    # at height h - R) at a positive distance t2 = -b + sqrt(disc)
    b = np.add(pl, qz * lz, out=pl)
    bb = b * b
    c = r2 - 2 * R * h  # r2 + qz^2 - R^2, without the cancellation
    c += h * h
    disc = bb - c
    if soft_mm <= 0:
        shadow = (~inside) & (disc > 0) & (np.sqrt(np.maximum(disc, 0)) > b)
        img = np.where(shadow, ambient, 1.0)
        img[(slice(None),) + box] = np.where(inside[box], cap, img[(slice(None),) + box])
        return img, inside
    lit = np.sqrt(np.maximum(disc, zero, out=disc), out=disc) > b  # t2 > 0 (-b + x > 0 is x > b in floats)
    # the ray's closest approach to the sphere's centre against R, and the rim
    miss = (r2 + qz * qz) - bb
    shade = np.sqrt(np.maximum(miss, zero, out=miss), out=miss)
    shade = np.subtract(R, shade, out=shade)
    shade /= soft_mm
    shade += 0.5
    np.minimum(np.maximum(shade, zero, out=shade), one, out=shade)
    shade *= lit
    shade *= 1.0 - ambient
    img = np.subtract(1.0, shade, out=shade)
    # w_in cap + (1 - w_in) out: where w_in is 0 (all outside the box) that is out exactly (0 cap + 1 out), so
    # only the box is blended
    sub = img[(slice(None),) + box]
    w = w_in[box]
    blend = w * cap
    blend += (1 - w) * sub
    sub[...] = blend
    return img, inside


def _box(mask) -> tuple:
    """The slices of the smallest box (one per axis) that holds every True of `mask` (empty if none)."""
    box = []
    for ax in range(mask.ndim):
        hit = np.flatnonzero(mask.any(axis=tuple(i for i in range(mask.ndim) if i != ax)))
        box.append(slice(int(hit[0]), int(hit[-1]) + 1) if hit.size else slice(0, 0))
    return tuple(box)


def _cap_shading(r2, pl, lz, R: float, ambient: float, zero):
    """The spherical cap's Lambert shading over flat paper's: n.l with n = (dx, dy, s) / R on the sphere
    (r2 = dx^2 + dy^2, pl = dx lx + dy ly at each sample; zero: zeros of r2's shape)."""
    s = np.subtract(R * R, r2)
    np.maximum(s, np.full_like(s, 1e-12), out=s)
    np.sqrt(s, out=s)
    ndotl = s * lz
    ndotl += pl
    ndotl /= R
    np.maximum(ndotl, zero, out=ndotl)
    ndotl *= 1 - ambient
    ndotl /= lz
    return np.add(ambient, ndotl, out=ndotl)


def _compose(own, back, back_departure=None):
    """The renderer's rule where two dots' effects overlap: the larger departure from paper
    (back_departure: |back - 1|, when the caller keeps it for a background it composes often)."""
    d = np.abs(own - 1)
    return np.where(d > (np.abs(back - 1) if back_departure is None else back_departure), own, back)


class _Patch:
    """One dot's N observed patches and the model that renders them (see fit_dot_heights).

    Each light gets its own window: the part of the sheet the dot can change under that
    light, a capsule from the dot's centre along the way its shadow falls (base radius
    and the longest shadow the bounds allow this dot, plus a margin for the blur). Outside
    it the model does not depend on the dot's parameters, so leaving it out changes no
    fit and saves most of the rendering.
    """

    def __init__(self, obs, L, ambient, cen, rad, hgt, i, s, tree, valid, usable, blur_px, shadow_cot=None):
        N, H, W = obs.shape
        ss = SUBSAMPLES
        sub = (np.arange(ss) + 0.5) / ss - 0.5
        self.soft = 1.0 / (s * ss)
        cx, cy = cen[i]
        a_max = min(rad[i] + 0.25, 1.0)
        h_max = min(1.5 * hgt[i] + 0.15, 1.3)
        rho = a_max + MARGIN_MM
        cots = np.hypot(L[:, 0], L[:, 1]) / L[:, 2] if shadow_cot is None else np.asarray(shadow_cot, float)
        near = [j for j in tree.query_ball_point((cx, cy), (rho + h_max * float(cots.max()) + 1.2) * s) if j != i]
        self.parts = []
        n_used = 0
        self.ok = True
        for k in range(N):
            lxy = np.hypot(L[k, 0], L[k, 1])
            u = -L[k, :2] / lxy if lxy > 1e-9 else np.zeros(2)
            end = np.array([cx, cy]) + u * h_max * cots[k] * s  # px: the far end of the longest shadow
            x0 = int(np.floor(min(cx, end[0]) - rho * s))
            y0 = int(np.floor(min(cy, end[1]) - rho * s))
            x1 = int(np.ceil(max(cx, end[0]) + rho * s)) + 1
            y1 = int(np.ceil(max(cy, end[1]) + rho * s)) + 1
            if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
                self.ok = False
                return
            X, Y = np.meshgrid(((np.arange(x0, x1)[:, None] + sub).ravel() / s).astype(np.float32),
                               ((np.arange(y0, y1)[:, None] + sub).ravel() / s).astype(np.float32))
            back = np.ones(X.shape, np.float32)
            nb_mask = np.zeros(X.shape, bool)
            for j in near:
                dxj, dyj = X - np.float32(cen[j, 0] / s), Y - np.float32(cen[j, 1] / s)
                bj, _ = render_caps(dxj, dyj, rad[j], hgt[j], L[k:k + 1], ambient)
                back = _compose(bj[0], back)
                nb_mask |= dxj * dxj + dyj * dyj < (rad[j] + 0.1) ** 2
            h, w = y1 - y0, x1 - x0
            # the neighbours' own discs are left out: their shading is the least certain part
            m = ~nb_mask.reshape(h, ss, w, ss).any((1, 3))
            yy, xx = np.mgrid[y0:y1, x0:x1]
            m &= _segment_distance(xx, yy, (cx, cy), end) <= rho * s
            if valid is not None:
                m &= valid[y0:y1, x0:x1]
            if usable is not None:
                m &= usable[k, y0:y1, x0:x1]
            n_used += int(m.sum())
            self.parts.append((k, X, Y, (back, np.abs(back - 1)), m, obs[k, y0:y1, x0:x1][m].astype(np.float32),
                               (h, w)))
        self.ok = n_used >= 50
        self.target = np.concatenate([p[5] for p in self.parts])
        #: where each light's pixels start and end in `target` (and in `render`'s result)
        self.bounds = np.cumsum([0] + [len(p[5]) for p in self.parts])
        self.c_mm = (cx / s, cy / s)
        self.L, self.ambient, self.blur_px, self.ss = L, ambient, blur_px, ss

    def render(self, dx, dy, a, h, shifts=None):
        """The model's pixels inside each light's window (concatenated, in light order)."""
        return np.concatenate([self._render_part(part, dx, dy, a, h, shifts) for part in self.parts])

    def _render_part(self, part, dx, dy, a, h, shifts):
        """The model's pixels inside one light's window (each light's are rendered on their own)."""
        import cv2

        k, X, Y, back, m, _, (hh, ww) = part
        cx, cy = self.c_mm[0] + dx, self.c_mm[1] + dy
        if shifts is not None:
            cx, cy = cx + shifts[k, 0], cy + shifts[k, 1]
        own, _ = render_caps(X - np.float32(cx), Y - np.float32(cy), a, h, self.L[k:k + 1], self.ambient,
                             self.soft)
        img = _compose(own[0], *back)
        if self.ss > 1:
            img = cv2.resize(img, (ww, hh), interpolation=cv2.INTER_AREA)
        if self.blur_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_px, borderType=cv2.BORDER_REPLICATE)
        return img[m]

    def resid(self, th, shifts=None):
        return self.render(*th[:4], shifts=shifts) - self.target

    def resid_of_light(self, k, th, shifts):
        """resid's rows of light k alone (as a slice of resid's result) and their values."""
        rows = slice(int(self.bounds[k]), int(self.bounds[k + 1]))
        return rows, self._render_part(self.parts[k], *th[:4], shifts) - self.target[rows]


def _segment_distance(xx, yy, p, q):
    """Distance of the points (xx, yy) from the segment p-q (same units)."""
    px, py = p
    dx, dy = q[0] - px, q[1] - py
    ll = dx * dx + dy * dy
    t = np.clip(((xx - px) * dx + (yy - py) * dy) / ll, 0, 1) if ll > 0 else np.zeros(np.shape(xx))
    return np.hypot(xx - px - t * dx, yy - py - t * dy)


_LO = np.array([-0.3, -0.3, 0.4, 0.03])
_HI = np.array([0.3, 0.3, 1.0, 1.3])
#: Finite-difference step (mm) of every parameter (centre, base radius, height, shifts): a
#: fixed absolute step, well above the float32 model's rounding, well below its soft edges.
FD_STEP_MM = 1e-3


def _solve(resid, x0, lo, hi, max_nfev, resid_rows=None):
    """Robust least squares of resid (soft-L1) within bounds, with a forward-difference
    Jacobian of fixed absolute steps (scipy's relative steps vanish at a parameter of 0).
    resid_rows(x, j): None, or (rows, values) when parameter j moves only those rows of resid (an image's
    shift moves its own pixels only): the Jacobian's column j is then rendered from those rows alone, the
    others are the zero the whole resid would give (the same floats, bit for bit)."""
    from scipy.optimize import least_squares

    last = {}

    def fun(x):
        f = resid(x).astype(np.float64)
        last["x"], last["f"] = x.copy(), f
        return f

    def jac(x):
        f0 = last["f"] if "x" in last and np.array_equal(last["x"], x) else fun(x)
        J = np.empty((f0.size, x.size))
        for j in range(x.size):
            step = FD_STEP_MM if x[j] + FD_STEP_MM <= hi[j] else -FD_STEP_MM
            xj = x.copy()
            xj[j] += step
            part = None if resid_rows is None else resid_rows(xj, j)
            if part is None:
                J[:, j] = (resid(xj) - f0) / step
            else:
                rows, values = part
                J[:, j] = 0.0 / step  # (f - f) / step, signed as the step
                J[rows, j] = (values - f0[rows]) / step
        return J

    x0 = np.clip(x0, lo + 1e-6, hi - 1e-6)
    return least_squares(fun, x0, jac=jac, bounds=(lo, hi), loss="soft_l1", f_scale=0.05, x_scale=0.05,
                         max_nfev=max_nfev)


def _prepare(obs, lights, centres_px, radius_mm, height_mm):
    L = np.asarray(lights, float)
    cen = np.asarray(centres_px, float).copy()
    rad = np.clip(np.nan_to_num(np.asarray(radius_mm, float), nan=0.725), 0.4, 1.0)
    hgt = np.clip(np.nan_to_num(np.asarray(height_mm, float), nan=0.1), 0.05, 1.2)
    return L, cen, rad, hgt


def fit_dot_heights(obs: np.ndarray, lights: np.ndarray, ambient: float, centres_px: np.ndarray, px_per_mm: float,
                    radius_mm: np.ndarray, height_mm: np.ndarray, *, fit: np.ndarray | None = None,
                    valid: np.ndarray | None = None, usable: np.ndarray | None = None, blur_px: float = 0.7,
                    passes: int = 1) -> pd.DataFrame:
    """Fit a spherical cap to every selected dot's N patches.

    Parameters
    ----------
    obs : (N, H, W) images divided by the local paper level (1 on paper).
    lights : (N, 3) unit vectors towards the lights (rectified frame: x right, y down).
    ambient : ambient share.
    centres_px : (D, 2) dot centres in the rectified image (x, y; pixel centres at integers).
    px_per_mm : scale of the rectified image.
    radius_mm, height_mm : (D,) starting base radius and height (also the neighbours' model).
    fit : (D,) bool, the dots to fit (default all).
    valid : (H, W) bool, the sheet; usable : (N, H, W) bool, False where an image is clipped.
    blur_px : the Gaussian blur (sigma, rectified px) of the optics and the resampling.
    passes : how often the fit sweeps the dots (later passes see the neighbours refitted).

    Returns
    -------
    DataFrame (D rows): height_mm, radius_mm, x_px, y_px (fitted; NaN where not fitted),
    rms (residual rms, in units of the paper level) and ok (the fit converged inside its
    bounds).
    """
    from scipy.spatial import cKDTree

    s = float(px_per_mm)
    L, cen, rad, hgt = _prepare(obs, lights, centres_px, radius_mm, height_mm)
    D = len(cen)
    fit = np.ones(D, bool) if fit is None else np.asarray(fit, bool)
    tree = cKDTree(cen)
    out = pd.DataFrame({"height_mm": np.nan, "radius_mm": np.nan, "x_px": np.nan, "y_px": np.nan,
                        "rms": np.nan, "ok": False}, index=range(D))
    for _ in range(passes):
        for i in np.nonzero(fit)[0]:
            P = _Patch(obs, L, ambient, cen, rad, hgt, i, s, tree, valid, usable, blur_px)
            if not P.ok:
                continue
            r = _solve(P.resid, np.array([0.0, 0.0, rad[i], hgt[i]]), _LO, _HI, 60)
            dx, dy, a, h = r.x
            at_bound = bool(np.any(np.isclose(r.x, _LO, atol=1e-4) | np.isclose(r.x, _HI, atol=1e-4)))
            cx, cy = cen[i]
            out.loc[i] = (h, a, cx + dx * s, cy + dy * s, float(np.sqrt(np.mean(r.fun**2))),
                          bool(r.success and not at_bound))
            cen[i] = (cx + dx * s, cy + dy * s)
            rad[i], hgt[i] = a, h
    return out


def image_shifts(obs: np.ndarray, lights: np.ndarray, ambient: float, centres_px: np.ndarray, px_per_mm: float,
                 radius_mm: np.ndarray, height_mm: np.ndarray, *, n_dots: int = 12, valid: np.ndarray | None = None,
                 blur_px: float = 0.7) -> np.ndarray:
    """How far each image is off the first (a registration's residual), from the dots' shadows.

    The tallest n_dots dots are fitted with one extra shift per image (images 2..N) beside
    their own centre, radius and height; the median over the dots is the image's shift.
    Registering turned scans by their dots leaves such a shift (each scan's dot centres
    lean towards its light), and a shadow then falls where another height would put it.

    Returns
    -------
    (N, 2) shifts in mm (x, y; row 0 is zero): image k shows the sheet moved by this.
    """
    from scipy.spatial import cKDTree

    s = float(px_per_mm)
    L, cen, rad, hgt = _prepare(obs, lights, centres_px, radius_mm, height_mm)
    N = len(L)
    tree = cKDTree(cen)
    order = np.argsort(-np.nan_to_num(np.asarray(height_mm, float), nan=0.0))
    got = []
    for i in order:
        if len(got) >= n_dots:
            break
        P = _Patch(obs, L, ambient, cen, rad, hgt, i, s, tree, valid, None, blur_px)
        if not P.ok:
            continue

        def resid(th, P=P):
            sh = np.vstack([[0.0, 0.0], th[4:].reshape(N - 1, 2)])
            return P.resid(th, sh)

        def resid_rows(th, j, P=P):
            # image k's shift (parameters 4 + 2 (k - 1) and the next) moves image k's pixels only
            if j < 4:
                return None
            sh = np.vstack([[0.0, 0.0], th[4:].reshape(N - 1, 2)])
            return P.resid_of_light(1 + (j - 4) // 2, th, sh)

        lo = np.concatenate([_LO, np.full(2 * (N - 1), -0.3)])
        hi = np.concatenate([_HI, np.full(2 * (N - 1), 0.3)])
        r = _solve(resid, np.concatenate([[0.0, 0.0, rad[i], hgt[i]], np.zeros(2 * (N - 1))]), lo, hi, 80,
                   resid_rows)
        got.append(r.x[4:].reshape(N - 1, 2))
    if not got:
        return np.zeros((N, 2))
    return np.vstack([[0.0, 0.0], np.median(np.stack(got), axis=0)])


def estimate_elevation_offset(obs: np.ndarray, lights: np.ndarray, ambient: float, centres_px: np.ndarray,
                              px_per_mm: float, radius_mm: np.ndarray, height_mm: np.ndarray, *, n_dots: int = 10,
                              valid: np.ndarray | None = None, offsets_deg=tuple(range(-8, 9, 2)),
                              blur_px: float = 0.7) -> tuple[float, list]:
    """The error of the lights' elevation, measured from the tall dots themselves.

    A cap's shading depends on the elevation one way (how bright its flank facing a light
    is, against flat paper), its shadow another (its length is h / tan(elevation)): one
    (a, h) cannot match both under a wrong elevation. The n_dots tallest dots are fitted
    under the given elevations changed by each offset in turn (all lights alike); the
    summed robust cost's minimum (a parabola through the best three) is the estimate.

    Returns
    -------
    (offset_deg, [(offset_deg, cost), ...]): add offset_deg to every light's elevation.
    """
    from scipy.spatial import cKDTree

    s = float(px_per_mm)
    L0, cen, rad, hgt = _prepare(obs, lights, centres_px, radius_mm, height_mm)
    az = np.arctan2(L0[:, 1], L0[:, 0])
    el = np.arcsin(np.clip(L0[:, 2], -1, 1))
    tree = cKDTree(cen)
    order = [i for i in np.argsort(-hgt)]
    costs = []
    # every offset compares the same pixels: the windows the lowest elevation tried needs
    e_low = np.maximum(el + np.radians(min(offsets_deg)), np.radians(5.0))
    cot_low = 1.0 / np.tan(e_low)
    for off in offsets_deg:
        e = el + np.radians(off)
        L = np.column_stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.sin(e)])
        total, n = 0.0, 0
        for i in order:
            if n >= n_dots:
                break
            P = _Patch(obs, L, ambient, cen, rad, hgt, i, s, tree, valid, None, blur_px, shadow_cot=cot_low)
            if not P.ok:
                continue
            r = _solve(P.resid, np.array([0.0, 0.0, rad[i], hgt[i]]), _LO, _HI, 60)
            total += 2 * r.cost
            n += 1
        costs.append((float(off), total))
    c = np.array(costs)
    k = int(np.argmin(c[:, 1]))
    best = c[k, 0]
    if 0 < k < len(c) - 1:
        (x0, y0), (x1, y1), (_, y2) = c[k - 1], c[k], c[k + 1]
        den = (y0 - 2 * y1 + y2)
        if den > 0:
            best = x1 + 0.5 * (x1 - x0) * (y0 - y2) / den
    return float(best), costs

"""The light's sign on a sheet with one kind of dot, from a model fit of the dot's shading.

For Lambert shading seen from above, a pit lit from one side is the image of a bump lit from the
other (n.l is the same for h -> -h and l_xy -> -l_xy). What tells them apart is occlusion: a
bump's cast shadow falls on the paper beyond its base, a pit's rim shades its own floor. Both
hypotheses are rendered with synth's physics (:func:`braillecheck.synth._shade_dot`: a spherical
cap or dent, attached and cast shadows) and fitted to the sheet's median dot (the template): base
radius, height, the light's elevation, blur and position free, gain in closed form; lit from the
template's bright side for the bump, from its dark side for the pit. The score is
``ln(pit residual / bump residual)``: > 0 says bumps.

Under soft light (a scanner's extended lamp: on DSBI the dark and bright lobes are about as strong,
the template nearly point-antisymmetric) both fits go to low dots under grazing light, where the
two hypotheses give the same image, and the score stays near 0 for bumps and pits alike. Only a
score beyond :data:`SHADING_SIGN_MARGIN` decides; see benchmarks/README.md, session 9.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
from scipy.optimize import minimize

#: |score| at or above which the shading decides the sign of a one-kind sheet: DSBI's 50 templates of
#: known kind (soft scanner light) lie within -0.14..+0.19 for bumps and pits alike, rendered sheets
#: under a light 60 deg high (where both hypotheses give the same image) within -0.21..+0.07;
#: rendered backs under a point lamp 15-35 deg high -0.72..-0.92 (benchmarks/sign_shading.py;
#: benchmarks/README.md, session 9)
SHADING_SIGN_MARGIN = 0.5
#: the coarse grid (in the template's nominal dot radii, its patch is 2.2 of them each side of
#: the centre; elevations in degrees; blur sigma in pixels)
_GRID_A = (0.75, 0.95, 1.15, 1.35)
_GRID_HA = (0.25, 0.45, 0.65, 0.85)
_GRID_EL_DEG = (12.0, 20.0, 28.0, 36.0, 45.0, 55.0)
_GRID_BLUR_PX = (0.6, 1.2)
_SUBSAMPLES = 2


def shade_cap(x, y, radius, height, light, pit: bool) -> np.ndarray:
    """Relative radiance (flat paper 1, full shadow 0) of a spherical cap (bump) or dent (pit) at
    the origin, lit from the unit vector `light` (x, y, z up); any length unit."""
    from ..synth import _shade_dot

    return _shade_dot(x, y, 0.0, 0.0, radius, height, light, 0.0, pit)


def render_dot(shape: int, radius_px: float, height_px: float, elevation_deg: float, blur_px: float,
               dx_px: float, dy_px: float, light_xy, pit: bool, subsamples: int = _SUBSAMPLES) -> np.ndarray:
    """The contrast (0 on paper, -1 in full shadow) of one dot on a `shape` x `shape` patch centred
    on the patch's middle pixel plus (dx_px, dy_px), lit from the image direction `light_xy`."""
    h = shape // 2
    offs = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    c = (np.arange(-h, h + 1)[:, None] + offs[None, :]).ravel()
    xx, yy = np.meshgrid(c - dx_px, c - dy_px)
    e = math.radians(elevation_deg)
    light = (light_xy[0] * math.cos(e), light_xy[1] * math.cos(e), math.sin(e))
    v = shade_cap(xx, yy, radius_px, height_px, light, pit)
    v = v.reshape(shape, subsamples, shape, subsamples).mean(axis=(1, 3)) - 1.0
    if blur_px > 0.05:
        v = cv2.GaussianBlur(v, (0, 0), blur_px)
    return v


def bright_direction(template: np.ndarray) -> np.ndarray:
    """Unit vector (image x, y) from the template's dark lobe to its bright one (its dipole)."""
    h = template.shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    v = np.array([(template * xx).sum(), (template * yy).sum()], float)
    n = float(np.hypot(*v))
    return v / n if n > 0 else np.array([1.0, 0.0])


def _fit(template: np.ndarray, light_xy: np.ndarray, pit: bool, max_shift_px: float) -> tuple[float, np.ndarray]:
    """Relative residual |T - g M| / |T| of the best fit of one hypothesis, and its parameters
    (radius_px, height_px, elevation_deg, blur_px, dx_px, dy_px)."""
    t = template.astype(np.float64)
    t2 = float((t * t).sum())
    size = t.shape[0]
    r0 = (size // 2) / 2.2
    k = int(math.ceil(max_shift_px))
    padded = cv2.copyMakeBorder(t.astype(np.float32), k, k, k, k, cv2.BORDER_CONSTANT, value=0)
    best = (t2, None)
    for a, ha, el, bl in itertools.product(_GRID_A, _GRID_HA, _GRID_EL_DEG, _GRID_BLUR_PX):
        m = render_dot(size, a * r0, ha * a * r0, el, bl, 0.0, 0.0, light_xy, pit).astype(np.float32)
        m2 = float((m.astype(np.float64) ** 2).sum())
        if m2 < 1e-12:
            continue
        cc = cv2.matchTemplate(padded, m, cv2.TM_CCORR)  # the best shift, gain in closed form
        j = np.unravel_index(int(np.argmax(cc)), cc.shape)
        c = float(cc[j])
        if c > 0 and t2 - c * c / m2 < best[0]:
            best = (t2 - c * c / m2, np.array([a * r0, ha * a * r0, el, bl, j[1] - k, j[0] - k], float))
    if best[1] is None:
        return 1.0, np.zeros(6)

    def cost(p):
        a, h, el, bl, dx, dy = p
        if not (0.3 * r0 < a < 2.0 * r0 and 0.02 * r0 < h < 2.0 * r0 and 5 < el < 85 and 0.2 < bl < 4
                and abs(dx) <= max_shift_px and abs(dy) <= max_shift_px):
            return t2
        m = render_dot(size, a, h, el, bl, dx, dy, light_xy, pit)
        m2, c = float((m * m).sum()), float((m * t).sum())
        return t2 - (c * c / m2 if c > 0 and m2 > 0 else 0.0)

    p0 = best[1]
    simplex = np.array([p0] + [p0 + d for d in np.diag([0.1 * r0, 0.1 * r0, 4.0, 0.2, 0.5, 0.5])])
    r = minimize(cost, p0, method="Nelder-Mead", options=dict(initial_simplex=simplex, maxfev=240, xatol=1e-3,
                                                                fatol=1e-5 * t2))
    res2, p = (float(r.fun), r.x) if r.fun < best[0] else best
    return math.sqrt(max(res2, 0.0) / t2), p


_CACHE: dict = {}  # the last few templates' cues (template bytes -> cue): the summary reuses the decision's


def _shading_cue_computed(template: np.ndarray) -> dict:
    bright = bright_direction(template)
    shift = 0.35 * (template.shape[0] // 2)  # 0.77 nominal radii
    res_b, p_b = _fit(template, bright, False, shift)
    res_p, p_p = _fit(template, -bright, True, shift)
    score = math.log(max(res_p, 1e-9) / max(res_b, 1e-9))
    decided = "bumps" if score >= SHADING_SIGN_MARGIN else "pits" if score <= -SHADING_SIGN_MARGIN else None
    return {"bump_residual": round(res_b, 3), "pit_residual": round(res_p, 3), "score": round(score, 3),
            "needed": SHADING_SIGN_MARGIN, "decided": decided,
            "bump_elevation_deg": round(float(p_b[2]), 1), "pit_elevation_deg": round(float(p_p[2]), 1),
            "bump_height_over_radius": round(float(p_b[1] / max(p_b[0], 1e-9)), 2),
            "pit_height_over_radius": round(float(p_p[1] / max(p_p[0], 1e-9)), 2)}


def shading_cue(template: np.ndarray) -> dict:
    """Whether a dot template is a bump lit from its bright side or a pit lit from its dark side.

    Parameters
    ----------
    template : numpy.ndarray
        (P, P) the sheet's median dot contrast patch (:func:`~braillecheck.dots.templates.learn_templates`),
        its dot radius P // 2 / 2.2 pixels.

    Returns
    -------
    dict
        ``bump_residual``, ``pit_residual`` (relative), ``score`` (ln of their ratio, > 0 bumps),
        ``decided`` (``bumps``, ``pits`` or None under :data:`SHADING_SIGN_MARGIN`), and each fit's
        light elevation and height over radius.
    """
    t = np.ascontiguousarray(template, np.float64)
    key = t.tobytes()
    if key not in _CACHE:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = _shading_cue_computed(t)
    return dict(_CACHE[key])


def computed_shading_cue(template: np.ndarray) -> dict | None:
    """The cue of `template` if :func:`shading_cue` has computed it, else None (nothing is fitted)."""
    got = _CACHE.get(np.ascontiguousarray(template, np.float64).tobytes())
    return dict(got) if got is not None else None

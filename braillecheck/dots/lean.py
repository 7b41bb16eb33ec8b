"""A sheet's own lean of the dot centres along the light with the dots' size, measured and taken off.

Under a steep light (60 deg above the paper) the template peak, and the centre from it, leans
away from the light by about 0.3 mm per mm of a dot's width over its neighbours' (a larger dot of
the same height is flatter and matches the template shifted; benchmarks/README.md): on the matrix's
elevation_60 the error along the light correlates +0.82 with the true diameter. The lean is
measured on the sheet itself, once its lattice is known: each placed dot's position against the
one its lattice neighbours predict (a local linear map of line, cell and dot index, the dot itself
left out), along the light, regressed on its width across the light (``lateral_width_mm``, the
size cue that the shading does not bend) over its neighbours'. The slope is used only where it is
clearly there (|t| >= MIN_T: a sheet under a lower light, or with no such lean, is left as it is),
shrunk by its own standard error, and only in the direction the mechanism gives for the dots' kind:
a bump's centre leans away from the light (a negative slope along the light's direction), a pit's
towards it (the shading inverted; the matrix's interpoint pits: t +5.6 and +9.2). A clear slope of
the other sign has another cause, which this correction does not model: DSBI's real pits (seen
through the paper of double-sided scans) lean away from the light (t -5.3 to -8.2 on Massage M+2,
M+3, M+4), and taking that off made the two scans of one sheet agree less (``benchmarks/dsbi.py``'s
cross-face residual along the light, M+1/M+2: 0.054 -> 0.084 mm rms), so it is measured, reported
(``contradicts``) and left on.
"""

from __future__ import annotations

import numpy as np

#: fewest placed dots with a width for the lean to be measured
MIN_DOTS = 60
#: the slope's t value (slope over its standard error) at which the lean is taken off
MIN_T = 5.0
#: lattice neighbours a dot's predicted position is fitted to
NEIGHBOURS = 24
#: a dot's width is compared with the median of this many nearest dots'
WIDTH_NEIGHBOURS = 12


def lattice_residuals(line, cell, dot, xy_mm: np.ndarray) -> np.ndarray:
    """(N, 2) each dot's position less the one its NEIGHBOURS nearest lattice neighbours predict.

    The prediction is a linear map (per axis: a constant and one term each for line, dot row,
    cell and dot column) fitted to the neighbours by least squares, evaluated at the dot's own
    indices: it follows the pitches, a turned, tilted or curled sheet, and leaves the dot's own
    error (less a little of its neighbours').
    """
    nb, A, inverse = _neighbour_maps(line, cell, dot)
    Atb = np.einsum("nki,nkd->nid", A, xy_mm[nb])
    sol = inverse @ Atb  # neighbours on one line only: the min-norm fit
    return xy_mm - sol[:, 0, :]


#: the last labels' neighbour maps (:func:`_neighbour_maps`): the blend and the lean ask for the same dots' two to
#: three times in a row
_MAPS: dict = {}


def _neighbour_maps(line, cell, dot):
    """:func:`lattice_residuals`' maps, which depend on the labels only: each dot's NEIGHBOURS nearest lattice
    neighbours (N, K), their indices relative to the dot's (N, K, 5) and the pseudo-inverse of their normal matrix
    (N, 5, 5); the last labels' kept (the same arrays, computed once)."""
    from scipy.spatial import cKDTree

    line, cell, dot = (np.asarray(a, int) for a in (line, cell, dot))
    key = (len(line), line.tobytes(), cell.tobytes(), dot.tobytes())
    got = _MAPS.get("maps")
    if got is not None and got[0] == key:
        return got[1]
    col, row = (dot - 1) // 3, (dot - 1) % 3
    idx = np.column_stack([np.ones(len(line)), line, row, cell, col]).astype(float)
    nominal = np.column_stack([cell * 6.0 + col * 2.5, line * 10.0 + row * 2.5])  # only to find neighbours
    k = min(NEIGHBOURS + 1, len(line))
    _, nb = cKDTree(nominal).query(nominal, k)
    nb = nb[:, 1:]
    A = idx[nb] - idx[:, None, :]  # (N, K, 5): the dot's own indices at 0
    A[..., 0] = 1.0
    AtA = np.einsum("nki,nkj->nij", A, A)
    maps = (nb, A, np.linalg.pinv(AtA))
    _MAPS["maps"] = (key, maps)
    return maps


def _robust_slope(a: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Slope of y on a through the origin and its standard error, worst residuals (3 sigma) left out."""
    keep = np.ones(len(a), bool)
    b, se = 0.0, np.inf
    for _ in range(4):
        den = float((a[keep] ** 2).sum())
        if den <= 0 or keep.sum() < MIN_DOTS:
            return 0.0, np.inf
        b = float((a[keep] * y[keep]).sum() / den)
        r = y - b * a
        s = 1.4826 * float(np.median(np.abs(r[keep])))
        se = float(np.sqrt(np.mean(r[keep] ** 2) / den))
        keep = np.abs(r) <= max(3 * s, 1e-9)
    return b, se


def lean_correction(line, cell, dot, xy_mm: np.ndarray, width_mm: np.ndarray, light_unit, info: dict | None = None,
                    kind: str = "bumps"):
    """The shift (N, 2) mm that takes the sheet's lean along the light with the dots' width off
    the positions `xy_mm` (placed dots of one side; a frame whose axes are the light's, e.g. the
    plane's), or None where it is not measured, not clearly there, or of the sign the dots' `kind`
    ("bumps" or "pits") does not give. `info` gets what was measured.
    """
    if kind not in ("bumps", "pits"):
        raise ValueError(f"kind must be 'bumps' or 'pits', not {kind!r}")
    from scipy.spatial import cKDTree

    width_mm = np.asarray(width_mm, float)
    fin = np.isfinite(width_mm) & np.isfinite(xy_mm).all(1)
    if light_unit is None or fin.sum() < MIN_DOTS:
        return None
    lu = np.asarray(light_unit, float) / max(float(np.hypot(*light_unit)), 1e-12)
    line, cell, dot = (np.asarray(a, int)[fin] for a in (line, cell, dot))
    xy, w = xy_mm[fin], width_mm[fin]
    along = lattice_residuals(line, cell, dot, xy) @ lu
    k = min(WIDTH_NEIGHBOURS + 1, len(w))
    _, nb = cKDTree(xy).query(xy, k)
    rel = w - np.median(w[nb[:, 1:]], axis=1)  # over the neighbours': light that varies over the sheet
    slope, se = _robust_slope(rel, along)
    t = slope / se if np.isfinite(se) and se > 0 else 0.0
    if info is not None:
        info.update(slope_mm_per_mm=round(slope, 4), t=round(float(t), 1), dots=int(fin.sum()))
    if abs(t) < MIN_T:
        return None
    if (slope < 0) != (kind == "bumps"):  # a bump leans away from the light, a pit towards it
        if info is not None:
            info["contradicts"] = True
        return None
    used = slope * (1 - 1 / t**2)  # shrunk by its standard error
    if info is not None:
        info["applied_mm_per_mm"] = round(used, 4)
    shift = np.zeros_like(xy_mm, dtype=float)
    shift[fin] = -(used * rel)[:, None] * lu[None, :]
    return shift


#: the blend's weight is used where its t value (weight over its standard error) reaches this
BLEND_MIN_T = 4.0
#: a dot whose circle lies further than this from its peak centre (mm) is left out of the blend
BLEND_MAX_OFFSET_MM = 0.25


def blend_correction(line, cell, dot, xy_mm: np.ndarray, circle_mm: np.ndarray, light_unit,
                     info: dict | None = None, along_mm: np.ndarray | None = None):
    """The shift (N, 2) mm that moves each dot's peak centre `xy_mm` towards its own base circle's
    centre `circle_mm` by the weights the sheet's lattice gives, or None.

    The two are estimates of one centre with errors of different kinds. The template peak uses the
    whole dot and is the steadier under noise, but it leans with what makes one dot's shading
    differ from the sheet's median one (its size and height, the paper's texture under it: on
    rendered sheets without noise its error along the light is 1.5-3 times the circle's); the
    circle fit to the base edge follows the edge wherever the dot's size puts it, with the noise
    of a few edge samples. Which mix of the two is best depends on the sheet's noise and light,
    so it is measured on the sheet itself: per axis of the light's frame (along it, across it),
    the weight w in ``peak + w (circle - peak)`` that makes the dots' positions agree best with
    their lattice neighbours' prediction (:func:`lattice_residuals`, linear in the positions: a
    least-squares slope with its standard error, worst residuals left out). The smooth part of the
    offset (the sheet's peak-to-circle field, taken off already) is the neighbours' too, so only
    each dot's own disagreement weighs. A real displacement of a dot moves both estimates alike
    and is not taken off. Used where clearly there (|t| >= BLEND_MIN_T), in [0, 1] (a mix of the
    two), shrunk by its standard error; dots without a trusted circle keep their peak centre.

    `along_mm`: a second circle for the axis along the light (the same frame; NaN: none), e.g. the one read off
    the edge less its weak wall (:func:`braillecheck.dots.base_circle.shadow_side_circles`, right under a steep
    light, led astray by a low light's long shadow): its weight is measured alike and the candidate whose weight
    is the clearer (the larger t, the more of the lattice residual it takes off) is used along the light;
    ``info["along"]["circle"]`` says which ("base" or "shadow_side").
    """
    circle_mm = np.asarray(circle_mm, float)
    xy_mm = np.asarray(xy_mm, float)
    d = circle_mm - xy_mm
    use = np.isfinite(d).all(1) & np.isfinite(xy_mm).all(1) & (np.hypot(*d.T) <= BLEND_MAX_OFFSET_MM) \
        if len(d) else np.zeros(0, bool)
    if light_unit is None or use.sum() < MIN_DOTS:
        return None
    lu = np.asarray(light_unit, float) / max(float(np.hypot(*light_unit)), 1e-12)
    axes = {"along": lu, "across": np.array([-lu[1], lu[0]])}
    line0, cell0, dot0 = line, cell, dot
    line, cell, dot = (np.asarray(a, int)[use] for a in (line, cell, dot))
    r_peak = lattice_residuals(line, cell, dot, xy_mm[use])
    r_off = lattice_residuals(line, cell, dot, d[use])
    shift = np.zeros_like(xy_mm)
    applied = False
    for name, u in axes.items():
        w, t, used = _blend_weight(r_off @ u, r_peak @ u)
        got = {"weight": round(w, 3), "t": round(float(t), 1), "applied": round(used, 3)}
        mask, dd = use, d
        if name == "along" and along_mm is not None:
            d2 = np.asarray(along_mm, float) - xy_mm
            use2 = np.isfinite(d2).all(1) & np.isfinite(xy_mm).all(1) & (np.hypot(*d2.T) <= BLEND_MAX_OFFSET_MM)
            got["circle"] = "base"
            if use2.sum() >= MIN_DOTS:
                a = use2.nonzero()[0]
                la, ca, da = (np.asarray(x, int)[a] for x in (line0, cell0, dot0))
                w2, t2, used2 = _blend_weight(lattice_residuals(la, ca, da, d2[use2]) @ u,
                                              lattice_residuals(la, ca, da, xy_mm[use2]) @ u)
                if used2 > 0 and (used == 0 or t2 > t):
                    got = {"weight": round(w2, 3), "t": round(float(t2), 1), "applied": round(used2, 3),
                           "circle": "shadow_side", "base": got}
                    mask, dd, used = use2, d2, used2
                else:
                    got["shadow_side"] = {"weight": round(w2, 3), "t": round(float(t2), 1)}
        if info is not None:
            info[name] = got
        if used > 0:
            shift[mask] += used * (dd[mask] @ u)[:, None] * u[None, :]
            applied = True
    if info is not None:
        info["dots"] = int(use.sum())
    return shift if applied else None


def _blend_weight(r_off: np.ndarray, r_peak: np.ndarray) -> tuple[float, float, float]:
    """(w, its t, the weight used) of :func:`blend_correction` on one axis: the lattice residuals of the peaks
    `r_peak` against those of the circles' offsets from them `r_off`."""
    slope, se = _robust_slope(r_off, r_peak)
    w = -slope  # r(peak + w d) = r(peak) + w r(d): least squares at w = -slope of r(peak) on r(d)
    t = w / se if np.isfinite(se) and se > 0 else 0.0
    used = float(np.clip(w * (1 - 1 / t**2), 0.0, 1.0)) if abs(t) >= BLEND_MIN_T else 0.0
    return w, t, used

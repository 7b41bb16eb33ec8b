"""Weak dots on the lattice's empty sites: a worn or broken embosser pin, said instead of dropped.

The matched detector keeps a dot at ``min_strength`` (0.4) of the sheet's typical dot. A dot a worn pin
made low (0.08-0.15 mm against 0.45) casts under half the typical dot's shading and is dropped with the
paper's texture; its cell then reads as another letter, and without ``--expect`` the sheet passed with no
word of it (session 20's sweep: dot 3 of every cell at 0.12 mm, 300 of 362 dots, PASS).

Once the lattice is fitted, its empty sites are known: the sites of each placed cell that hold no dot and
the six sites of the cells between a line's first and last cell. A candidate the detector dropped under
``min_strength`` within :data:`SITE_REACH_MM` of such a site is a *weak candidate on a site*. Its
significance is its template amplitude over the amplitude's noise, measured as
:func:`braillecheck.uncertainty.centre_noise` measures the centre noise: the same least-squares estimator
(``<patch, T> / <T, T>``, T the sheet's template of that sign) applied to patches of the sheet's bare paper,
1.4826 MAD of its outputs (:func:`amplitude_sigma`). A candidate is a dot when it stands
:data:`MIN_SIGMA` noise sigmas out (it passed the detector's signature test already: a lit half and an odd
response, each over 3 sigma of their noise, or a shaded half under a steep light).

Such dots are read (the sheet inspected again with those candidates kept, :mod:`braillecheck.pipeline`),
each said with its strength against the sheet's typical dot and the relief that suggests (the shading of a
low dome grows with its height: ``strength x nominal height``, an estimate, not a height measurement: that
is ``--lights``); a ``low_dot`` measurement row (a violation) where the standard has a height minimum,
else a warning. Candidates on sites under the significance are counted in ``summary.json``
(``detection.weak_sites``) and not read.
"""

from __future__ import annotations

import numpy as np

from .lazy_pandas import pd

#: a weak candidate is on an empty site within this distance (mm) of the site's predicted centre (the sites are
#: predicted from the neighbouring dots of their line: 0.01-0.05 mm off on the capture matrix's sheets; a low
#: dot's odd-filter peak lies up to ~0.2 mm off its centre along the light)
SITE_REACH_MM = 0.4
#: the second pass keeps a weak candidate found within this distance (mm) of one the first pass read (the same
#: candidate: the detection is deterministic)
SITE_MATCH_MM = 0.15
#: a weak candidate on a site is a dot at this many sigmas of its amplitude's noise (:func:`amplitude_sigma`)
MIN_SIGMA = 6.0
#: at least this many such dots on the sheet are read (the sheet inspected again); fewer are named in a warning, not
#: read: on DSBI's real scans (recto, --light top) the single weak candidates read on 8 of 26 pages were 4 true dots
#: and 5 others by the raw match (a worn pin makes dozens), and each such page was inspected twice
MIN_DOTS = 3
#: bare-paper patches: at least this many for a noise estimate (fewer: no weak dot is read)
MIN_PATCHES = 50


def at_sites(centres_px: np.ndarray, sites_px: np.ndarray, px_per_mm: float) -> np.ndarray:
    """Which of `centres_px` (N, 2) lie within :data:`SITE_MATCH_MM` of one of `sites_px` (same pixels)."""
    from scipy.spatial import cKDTree

    sites = np.asarray(sites_px, float).reshape(-1, 2)
    if not len(sites) or not len(centres_px):
        return np.zeros(len(centres_px), bool)
    d, _ = cKDTree(sites).query(np.asarray(centres_px, float))
    return d <= SITE_MATCH_MM * px_per_mm


def empty_sites(side_dots: pd.DataFrame, profile) -> pd.DataFrame:
    """The empty sites of one side's lattice: line, cell, dot and their predicted x_rect_px, y_rect_px.

    The sites of the cells from each line's first placed cell to its last (a cell whose dots are all low
    has none placed); a site's pixel is a quadratic map from the nominal lattice fitted to the side's placed
    dots, moved by the median residual of that line's dots within 3 cells (a curl, a local tilt)."""
    a = side_dots[side_dots["line"] >= 0]
    cols = ["line", "cell", "dot", "x_rect_px", "y_rect_px"]
    if len(a) < 12:
        return pd.DataFrame(columns=cols)
    cp, lp, dp = profile.cell_pitch_mm.nominal, profile.line_pitch_mm.nominal, profile.dot_pitch_mm.nominal

    def basis(line, cell, dot):
        line, cell, dot = (np.asarray(v, np.float64) for v in (line, cell, dot))
        u = cell * cp + (dot - 1) // 3 * dp
        v = line * lp + (dot - 1) % 3 * dp
        return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], 1)

    L, C, D = (a[c].to_numpy(int) for c in ("line", "cell", "dot"))
    B = basis(L, C, D)
    if len(a) < 30:
        B = B[:, :3]
    xy = a[["x_rect_px", "y_rect_px"]].to_numpy(np.float64)
    coef, *_ = np.linalg.lstsq(B, xy, rcond=None)
    resid = xy - B @ coef
    taken = set(zip(L.tolist(), C.tolist(), D.tolist()))
    rows = []
    for line in np.unique(L):
        on = L == line
        for cell in range(int(C[on].min()), int(C[on].max()) + 1):
            for dot in range(1, 7):
                if (int(line), cell, dot) not in taken:
                    rows.append((int(line), cell, dot))
    if not rows:
        return pd.DataFrame(columns=cols)
    s = np.array(rows)
    p = basis(s[:, 0], s[:, 1], s[:, 2])[:, :coef.shape[0]] @ coef
    moved: dict = {}  # (line, cell) -> the median residual (a cell's empty sites share it)
    for i, (line, cell, _) in enumerate(rows):
        if (line, cell) not in moved:
            near = (L == line) & (np.abs(C - cell) <= 3)
            moved[line, cell] = np.median(resid[near], axis=0) if near.any() else None
        if moved[line, cell] is not None:
            p[i] += moved[line, cell]
    return pd.DataFrame({"line": s[:, 0], "cell": s[:, 1], "dot": s[:, 2], "x_rect_px": p[:, 0],
                         "y_rect_px": p[:, 1]})


def amplitude_sigma(contrast: np.ndarray, inside: np.ndarray, template: np.ndarray, avoid_px: np.ndarray,
                    reach_px: float) -> tuple[float, int]:
    """The noise (1.4826 MAD) of a template amplitude ``<patch, T> / <T, T>`` on the bare paper of `contrast`
    (the detection copy; `inside` its sheet mask), on grid patches with no point of `avoid_px` (detection-copy
    pixels: every detection and weak candidate) within `reach_px`; and the number of patches."""
    from scipy.spatial import cKDTree

    from .dots.filters import sample_patches

    h = template.shape[0] // 2
    gy, gx = np.mgrid[h:contrast.shape[0] - h:2 * h + 1, h:contrast.shape[1] - h:2 * h + 1]
    g = np.stack([gx.ravel(), gy.ravel()], 1).astype(float)
    if not len(g):
        return float("nan"), 0
    ok = np.ones(len(g), bool)
    for dx in (-h, 0, h):
        for dy in (-h, 0, h):
            ok &= inside[(g[:, 1] + dy).astype(int), (g[:, 0] + dx).astype(int)]
    g = g[ok]
    if len(g) and len(avoid_px):
        d, _ = cKDTree(avoid_px).query(g)
        g = g[d > reach_px]
    if len(g) < MIN_PATCHES:
        return float("nan"), int(len(g))
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float64)
    patches = sample_patches(contrast, g, xx, yy).reshape(len(g), -1)
    T = template.ravel().astype(np.float64)
    a = patches @ T / float(T @ T)
    return float(1.4826 * np.median(np.abs(a - np.median(a)))), int(len(g))


def look_again(dots: pd.DataFrame, kept: dict, sides, profile, px_per_mm: float, min_strength: float) -> dict:
    """The weak candidates on the empty sites of each fitted side (`sides`), as a summary dict.

    `kept`: :func:`~braillecheck.dots.detect.detect_dots`'s keep (``weak``: the candidates under
    min_strength, ``small_contrast``/``small_sheet``: the detection copy). Returns ``{"sides": {side:
    {...}}, "read": (N, 2) rectified pixels of the candidates to read as dots, "dots": [...]}``."""
    weak = kept["weak"]
    factor = float(weak.get("factor", 1.0))
    templates = weak.get("templates")
    out: dict = {"min_strength": min_strength, "min_sigma": MIN_SIGMA, "sides": {}, "read": np.zeros((0, 2)),
                 "dots": []}
    if templates is None:
        out["note"] = "no templates learned: not looked at"
        return out
    contrast, inside = kept["small_contrast"], kept["small_sheet"]
    to_small = lambda xy: (np.asarray(xy, float).reshape(-1, 2) - (factor - 1) / 2) / factor  # noqa: E731
    every = np.concatenate([dots[["x_rect_px", "y_rect_px"]].to_numpy(float), weak["xy_px"]])
    radius_px = profile.dot_diameter_mm.nominal / 2 * px_per_mm / factor
    read = []
    for side in sides:
        sign = 1 if side == "recto" else -1
        sites = empty_sites(dots[dots["side"] == side], profile)
        mine = weak["sign"] == sign
        cand_xy, cand_amp = weak["xy_px"][mine], weak["amplitude"][mine]
        info = {"empty_sites": int(len(sites)), "on_sites": 0}
        out["sides"][side] = info
        if not len(sites) or not len(cand_xy) or sign not in templates:
            continue
        from scipy.spatial import cKDTree

        d, j = cKDTree(cand_xy).query(sites[["x_rect_px", "y_rect_px"]].to_numpy(float))
        near = d <= SITE_REACH_MM * px_per_mm
        if not near.any():
            continue
        sigma, n_patches = amplitude_sigma(contrast, inside, templates[sign], to_small(every),
                                           templates[sign].shape[0] // 2 + radius_px)
        info.update(on_sites=int(near.sum()), amplitude_sigma=round(sigma, 5) if np.isfinite(sigma) else None,
                    paper_patches=n_patches)
        if not np.isfinite(sigma) or sigma <= 0:
            info["note"] = (f"the amplitude's noise not measured ({n_patches} patches of bare paper, {MIN_PATCHES} "
                            "needed)")
            continue
        s = sites[near].assign(x_weak_px=cand_xy[j[near], 0], y_weak_px=cand_xy[j[near], 1],
                               strength=cand_amp[j[near]])
        s = s.assign(sigmas=s["strength"] / sigma)
        s = s.sort_values("sigmas", ascending=False).drop_duplicates(["x_weak_px", "y_weak_px"])
        info["on_sites"] = int(len(s))
        info["sigmas_max"] = round(float(s["sigmas"].max()), 2)
        good = s[s["sigmas"] >= MIN_SIGMA]
        info["significant"] = int(len(good))
        if len(good):
            read.append(good[["x_weak_px", "y_weak_px"]].to_numpy(float))
            out["dots"] += [dict(side=side, line=int(r.line), cell=int(r.cell), dot=int(r.dot),
                                 x_rect_px=float(r.x_weak_px), y_rect_px=float(r.y_weak_px),
                                 strength=round(float(r.strength), 3), sigmas=round(float(r.sigmas), 1))
                            for r in good.itertuples()]
    if read and sum(map(len, read)) >= MIN_DOTS:
        out["read"] = np.concatenate(read)
    return out


def recovered(dots: pd.DataFrame, worn: dict, px_per_mm: float) -> pd.DataFrame:
    """Of the second pass's `dots`, the placed ones that are the weak dots `worn` read: dot_id, side, line, cell,
    dot and strength (the first pass's amplitude)."""
    from scipy.spatial import cKDTree

    w = pd.DataFrame(worn["dots"])
    cols = ["dot_id", "side", "line", "cell", "dot", "strength"]
    if not len(w):
        return pd.DataFrame(columns=cols)
    rows = []
    for side, ws in w.groupby("side"):
        d = dots[(dots["side"] == side) & (dots["line"] >= 0)]
        if not len(d):
            continue
        dist, j = cKDTree(d[["x_rect_px", "y_rect_px"]].to_numpy(float)).query(
            ws[["x_rect_px", "y_rect_px"]].to_numpy(float))
        for k, (dd, jj) in enumerate(zip(dist, j)):
            if dd <= SITE_REACH_MM * px_per_mm:
                r = d.iloc[jj]
                rows.append((int(r["dot_id"]), side, int(r["line"]), int(r["cell"]), int(r["dot"]),
                             float(ws["strength"].iloc[k])))
    return pd.DataFrame(rows, columns=cols).drop_duplicates("dot_id")


def low_dot_rows(found: pd.DataFrame, profile) -> pd.DataFrame:
    """``low_dot`` measurement rows (:data:`braillecheck.measure.COLUMNS`) for the weak dots read, where the
    profile has a height minimum: value_mm the relief their strength suggests (strength x the profile's nominal
    height), min_mm the minimum; ok False below it."""
    from .measure import COLUMNS

    tol = getattr(profile, "dot_height_mm", None)
    if tol is None or not tol.min > 0 or not len(found):
        return pd.DataFrame(columns=COLUMNS)
    rows = []
    for r in found.itertuples(index=False):
        v = float(r.strength) * tol.nominal
        rows.append(("low_dot", r.line, r.cell, r.dot, r.dot, r.dot_id, r.dot_id, v, tol.nominal, tol.min, tol.max,
                     bool(v >= tol.min)))
    return pd.DataFrame(rows, columns=COLUMNS)


def warning(found: pd.DataFrame, worn: dict, profile, side_label: bool = False) -> str:
    """What the weak dots read are, where, and what to do: one sentence per sheet."""
    n = len(found)
    nom = profile.dot_height_mm.nominal if getattr(profile, "dot_height_mm", None) is not None else None
    by_dot = found["dot"].value_counts()
    top, top_n = int(by_dot.index[0]), int(by_dot.iloc[0])
    lo, hi = float(found["strength"].min()), float(found["strength"].max())
    where = (f"dot {top} of {top_n} cell{'s' if top_n > 1 else ''}" if top_n >= 0.5 * n else
             f"{n} dots (dot {top} of {top_n} cells the most)")
    if n <= 6:
        where += " (" + ", ".join(f"line {r.line + 1} cell {r.cell + 1} dot {r.dot}" for r in found.itertuples()) + ")"
    relief = (f"; if the sheet's dots are the nominal {nom:.2f} mm, these are about {lo * nom:.2f}-{hi * nom:.2f} mm "
              "high" if nom is not None else "")
    return (f"{n} weak dot{'s' if n > 1 else ''} on the lattice's empty sites, under min_strength "
            f"{worn['min_strength']:g} but {MIN_SIGMA:g}+ noise sigmas out, read as dots: {where}, "
            f"{lo:.2f}-{hi:.2f} of the sheet's typical dot's shading{relief}: low dots (a worn or broken embosser "
            "pin?); measure their height with --lights (see detection.weak_sites)")


def unread_warning(worn: dict) -> str | None:
    """The weak candidates on sites that could not be read as dots (the second pass failed or placed none)."""
    n = len(worn["dots"])
    if not n:
        return None
    sites = ", ".join(f"line {d['line'] + 1} cell {d['cell'] + 1} dot {d['dot']}" for d in worn["dots"][:6])
    more = ", ..." if n > 6 else ""
    why = (f"fewer than {MIN_DOTS}: not read as dots" if n < MIN_DOTS else "could not be read as dots (the second "
           "pass failed or placed none)")
    return (f"{n} weak candidate{'s' if n > 1 else ''} on the lattice's empty sites ({sites}{more}), "
            f"under min_strength {worn['min_strength']:g} but {MIN_SIGMA:g}+ noise sigmas out, {why}: low "
            f"dot{'s' if n > 1 else ''} or marks; look at {'them' if n > 1 else 'it'}, or check with --expect and the "
            "job")

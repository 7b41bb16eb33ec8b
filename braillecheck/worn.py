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
    basis, coef, resid, (L, C, D) = site_map(a, profile)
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
    p += _line_median_residual(L, C, resid, s[:, 0], s[:, 1], reach_cells=3)
    return pd.DataFrame({"line": s[:, 0], "cell": s[:, 1], "dot": s[:, 2], "x_rect_px": p[:, 0],
                         "y_rect_px": p[:, 1]})


def nominal_uv(profile):
    """``uv(line, cell, dot)``: a site's place on the nominal lattice (mm; dot 1 of line 0's cell 0 at 0)."""
    cp, lp, dp = profile.cell_pitch_mm.nominal, profile.line_pitch_mm.nominal, profile.dot_pitch_mm.nominal

    def uv(line, cell, dot):
        line, cell, dot = (np.asarray(v, np.float64) for v in (line, cell, dot))
        return cell * cp + (dot - 1) // 3 * dp, line * lp + (dot - 1) % 3 * dp

    return uv


def site_map(placed: pd.DataFrame, profile):
    """The quadratic map from the nominal lattice to the rectified pixels, fitted to the `placed` dots (line >= 0;
    an affine map under 30 of them): (basis, coef, resid, (lines, cells, dots)), ``basis(line, cell, dot)[:, :len(coef)]
    @ coef`` a site's pixel, `resid` the placed dots' residuals (N, 2)."""
    uv = nominal_uv(profile)

    def basis(line, cell, dot):
        u, v = uv(line, cell, dot)
        return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], 1)

    L, C, D = (placed[c].to_numpy(int) for c in ("line", "cell", "dot"))
    B = basis(L, C, D)
    if len(placed) < 30:
        B = B[:, :3]
    xy = placed[["x_rect_px", "y_rect_px"]].to_numpy(np.float64)
    coef, *_ = np.linalg.lstsq(B, xy, rcond=None)
    return basis, coef, xy - B @ coef, (L, C, D)


def _line_median_residual(lines: np.ndarray, cells: np.ndarray, resid: np.ndarray, at_lines: np.ndarray,
                          at_cells: np.ndarray, reach_cells: int) -> np.ndarray:
    """For each (at_lines, at_cells): the median (x and y on their own, numpy.median's values) of `resid` (N, 2) over
    the dots of that line within `reach_cells` cells; 0 where there is none.

    The dots sorted by line and cell, each site's dots are one slice of them; the slices' values in a padded array
    (NaN beyond a slice's end), sorted along each row once: the middle one or the mean of the middle two, per
    unique (line, cell) (a site's dot does not matter) instead of a median over a mask of every dot per site (the
    findings' largest cost on a DSBI page: thousands of empty sites)."""
    out = np.zeros((len(at_lines), 2))
    if not len(lines) or not len(at_lines):
        return out
    order = np.lexsort((cells, lines))
    key_l, key_c, r = lines[order].astype(np.int64), cells[order].astype(np.int64), resid[order]
    span = int(max(key_c.max(), at_cells.max()) - min(key_c.min(), at_cells.min())) + 2 * reach_cells + 2
    base = int(min(key_c.min(), at_cells.min())) - reach_cells - 1
    key = key_l * span + (key_c - base)
    uniq, inverse = np.unique(np.stack([at_lines, at_cells], 1).astype(np.int64), axis=0, return_inverse=True)
    inverse = np.ravel(inverse)
    u_key = uniq[:, 0] * span + (uniq[:, 1] - base)
    lo = np.searchsorted(key, u_key - reach_cells, side="left")
    hi = np.searchsorted(key, u_key + reach_cells, side="right")
    count = hi - lo
    med = np.zeros((len(uniq), 2))
    has = count > 0
    if has.any():
        width = int(count.max())
        take = lo[has, None] + np.arange(width)[None]
        inside = take < hi[has, None]
        for k in (0, 1):
            vals = np.where(inside, r[np.minimum(take, len(r) - 1), k], np.nan)
            vals.sort(axis=1)  # (NaNs last)
            n = count[has]
            a, b = vals[np.arange(len(n)), (n - 1) // 2], vals[np.arange(len(n)), n // 2]
            med[has, k] = np.where(n % 2 == 1, a, (a + b) / 2)
    out[:] = med[inverse]
    return out


def amplitude_sigma(contrast: np.ndarray, inside: np.ndarray, template: np.ndarray, avoid_px: np.ndarray,
                    reach_px: float) -> tuple[float, int]:
    """The noise (1.4826 MAD) of a template amplitude ``<patch, T> / <T, T>`` on the bare paper of `contrast`
    (the detection copy; `inside` its sheet mask), on grid patches with no point of `avoid_px` (detection-copy
    pixels: every detection and weak candidate) within `reach_px`; and the number of patches."""
    from scipy.spatial import cKDTree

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
    # (the grid's points are whole pixels, where a bilinear sample is the pixel itself: each patch is a window of
    # the image, gathered from a strided view as float32 and taken to float64, the same values as sample_patches'
    # remap at a fraction of its cost)
    windows = np.lib.stride_tricks.sliding_window_view(np.asarray(contrast, np.float32), (2 * h + 1, 2 * h + 1))
    gi = g.astype(np.intp)
    patches = windows[gi[:, 1] - h, gi[:, 0] - h].reshape(len(g), -1).astype(np.float64)
    T = template.ravel().astype(np.float64)
    a = patches @ T / float(T @ T)
    return float(1.4826 * np.median(np.abs(a - np.median(a)))), int(len(g))


def in_bump_shadow(points_px: np.ndarray, bumps_px: np.ndarray, light_unit, shadow_mm: float | None,
                   radius_mm: float, px_per_mm: float) -> np.ndarray:
    """Per point (N, 2 rectified pixels): whether a pit of base radius `radius_mm` centred there would straddle the end
    of a bump's cast shadow: the bump's base (the same radius) swept away from the light (`light_unit`, towards it)
    out to `shadow_mm` from its centre (:func:`braillecheck.dots.low_light.measure_shadow`'s; None: no shadow beyond
    the base), the point beyond the end's centre along the light, within the base's radius of the shadow's axis, the
    pit's base touching the end's (:func:`braillecheck.dots.low_light.in_swept_base`, ``end_only``; in pixels). The
    shadow's far end is a step from dark to the paper's light along the light, as a pit's shaded near wall to its lit
    far wall is: a weak pit candidate there cannot be told from the shadow. Beside the shadow or on the bump's lit side
    a pit can (session 23's rule took the swept base in every direction: 4.9-5.5 % of a DSBI page's real pits, and
    on math+4 a true one at 10 sigma, 1.32 mm beside a bump's axis, review 23)."""
    from .dots.low_light import in_swept_base

    a = radius_mm * px_per_mm
    return in_swept_base(points_px, a, bumps_px, a, light_unit,
                         None if shadow_mm is None else shadow_mm * px_per_mm, end_only=True)


def look_again(dots: pd.DataFrame, kept: dict, sides, profile, px_per_mm: float, min_strength: float,
               light_unit=None, shadow_mm: float | None = None) -> dict:
    """The weak candidates on the empty sites of each fitted side (`sides`), as a summary dict.

    `kept`: :func:`~braillecheck.dots.detect.detect_dots`'s keep (``weak``: the candidates under
    min_strength, ``small_contrast``/``small_sheet``: the detection copy). Returns ``{"sides": {side:
    {...}}, "read": (N, 2) rectified pixels of the candidates to read as dots, "dots": [...]}``.

    On an interpoint sheet a placed bump's cast shadow ends, away from the light, in a step from dark to the paper
    that the pits' template reads as a weak pit (`light_unit`: towards the light in the rectified frame; `shadow_mm`:
    the measured shadow's reach, :func:`in_bump_shadow`): the verso's weak candidates there are not read (counted,
    ``in_bump_shadow``; those on empty sites at :data:`MIN_SIGMA` or more listed, ``in_bump_shadow_sites``, and said,
    ``in_bump_shadow_said``: a real pit there is not read either). capture_random seed 286 (curled, 28 deg): 4 such
    read as low pits 1.38-1.51 mm from a bump opposite the light, 20 false violations."""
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
        shade = np.zeros(len(cand_xy), bool)
        if side == "verso" and "recto" in sides and len(cand_xy):  # pits: none where a bump's shadow ends
            bumps = dots[(dots["side"] == "recto") & (dots["line"] >= 0)][["x_rect_px", "y_rect_px"]].to_numpy(float)
            shade = in_bump_shadow(cand_xy, bumps, light_unit, shadow_mm, profile.dot_diameter_mm.nominal / 2,
                                   px_per_mm)
            if shade.any():
                info["in_bump_shadow"] = int(shade.sum())
        if not len(sites) or not len(cand_xy) or sign not in templates:
            continue
        s_sites, s_rows = _on_sites(sites, cand_xy, ~shade, SITE_REACH_MM * px_per_mm)
        h_sites, h_rows = _on_sites(sites, cand_xy, shade, SITE_REACH_MM * px_per_mm)
        if not len(s_rows) and not len(h_rows):
            continue
        sigma, n_patches = amplitude_sigma(contrast, inside, templates[sign], to_small(every),
                                           templates[sign].shape[0] // 2 + radius_px)
        info.update(on_sites=int(len(s_rows)), amplitude_sigma=round(sigma, 5) if np.isfinite(sigma) else None,
                    paper_patches=n_patches)
        if not np.isfinite(sigma) or sigma <= 0:
            info["note"] = (f"the amplitude's noise not measured ({n_patches} patches of bare paper, {MIN_PATCHES} "
                            "needed)")
            continue
        if len(h_rows):  # said, not read: a pit there, or the shadow's end (neither read nor told from the other)
            hid = _significance(h_sites, h_rows, cand_xy, cand_amp, sigma)
            hid = hid[hid["sigmas"] >= MIN_SIGMA]
            if len(hid):
                info["in_bump_shadow_significant"] = int(len(hid))
                info["in_bump_shadow_sites"] = [dict(line=int(r.line), cell=int(r.cell), dot=int(r.dot),
                                                     sigmas=round(float(r.sigmas), 1))
                                                for r in hid.head(50).itertuples()]
                info["in_bump_shadow_said"] = (
                    f"{len(hid)} weak pit candidate{'s' if len(hid) > 1 else ''} on the verso's empty sites, "
                    f"{MIN_SIGMA:g}+ noise sigmas out, where a bump's cast shadow ends (a step from dark to the "
                    "paper along the light, as a pit's walls are): not read as dots, a pit there cannot be told from "
                    "the shadow; if the job has pits there, check with --expect, or light the sheet steeper (a "
                    "shorter shadow)")
        if not len(s_rows):
            continue
        s = _significance(s_sites, s_rows, cand_xy, cand_amp, sigma)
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


def _on_sites(sites: pd.DataFrame, cand_xy: np.ndarray, keep: np.ndarray, reach_px: float):
    """The `sites` with a candidate of `cand_xy[keep]` within `reach_px` (the nearest), and those candidates' rows."""
    from scipy.spatial import cKDTree

    if not keep.any() or not len(sites):
        return sites.iloc[:0], np.zeros(0, int)
    d, j = cKDTree(cand_xy[keep]).query(sites[["x_rect_px", "y_rect_px"]].to_numpy(float))
    near = d <= reach_px
    return sites[near], np.flatnonzero(keep)[j[near]]


def _significance(on: pd.DataFrame, rows: np.ndarray, cand_xy: np.ndarray, cand_amp: np.ndarray,
                  sigma: float) -> pd.DataFrame:
    """The sites `on` with their candidates (`rows`): x_weak_px, y_weak_px, strength and sigmas (strength over the
    amplitude's noise), the strongest first, each candidate once."""
    t = on.assign(x_weak_px=cand_xy[rows, 0], y_weak_px=cand_xy[rows, 1], strength=cand_amp[rows])
    t = t.assign(sigmas=t["strength"] / sigma)
    return t.sort_values("sigmas", ascending=False).drop_duplicates(["x_weak_px", "y_weak_px"])


def recovered(dots: pd.DataFrame, worn: dict, px_per_mm: float) -> pd.DataFrame:
    """Of the second pass's `dots`, the placed ones that are the weak dots `worn` read: dot_id, side, line, cell,
    dot, strength (the first pass's amplitude) and clipped (its highlight clips at the sensor's white on paper near
    it, ``clipped_share``, :mod:`braillecheck.dots.clipped`: its shading is cut there, its strength no relief)."""
    from scipy.spatial import cKDTree

    from .dots.clipped import CLIPPED_SHARE_MIN

    w = pd.DataFrame(worn["dots"])
    cols = ["dot_id", "side", "line", "cell", "dot", "strength", "clipped"]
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
                             float(ws["strength"].iloc[k]), bool(r.get("clipped_share", 0.0) >= CLIPPED_SHARE_MIN)))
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


def withhold_clipped(rows: pd.DataFrame, found: pd.DataFrame) -> pd.DataFrame:
    """`rows` (:func:`low_dot_rows`, decided) of the weak dots whose highlight clips (`found`'s ``clipped``): status
    ``withheld``, ok NA. On paper at the sensor's white (a lamp's hot spot, over-exposure) a dot's lit half is cut
    at white and only its shadow is left: its strength against the sheet's typical dot is no reading of its height
    (a sweep: a hot spot 0.7 x the paper's white made 40 of 362 nominal dots weak, read 0.17-0.20 mm high: FAIL)."""
    if not len(rows) or "clipped" not in found.columns or not found["clipped"].any():
        return rows
    held = rows["id_a"].isin(set(found.loc[found["clipped"].astype(bool), "dot_id"].tolist())).to_numpy()
    if not held.any():
        return rows
    m = rows.copy()
    m.loc[held, "status"] = "withheld"
    m["ok"] = m["ok"].astype("boolean")
    m.loc[held, "ok"] = pd.NA
    return m


def warning(found: pd.DataFrame, worn: dict, profile, side_label: bool = False) -> str:
    """What the weak dots read are, where, and what to do: one sentence per sheet."""
    n = len(found)
    clipped = found["clipped"].astype(bool) if "clipped" in found.columns else pd.Series(False, index=found.index)
    n_clip = int(clipped.sum())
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
    head = (f"{n} weak dot{'s' if n > 1 else ''} on the lattice's empty sites, under min_strength "
            f"{worn['min_strength']:g} but {MIN_SIGMA:g}+ noise sigmas out, read as dots: {where}, "
            f"{lo:.2f}-{hi:.2f} of the sheet's typical dot's shading")
    glare = (f"{'all' if n_clip == n else f'{n_clip} of them'} with {'their' if n_clip > 1 else 'its'} highlight"
             f"{'s' if n_clip > 1 else ''} clipped at the sensor's white (a hot spot or over-exposure: the paper "
             "there is at white, the shading cut), so that strength is no reading of their height: their low_dot "
             "rows withheld, not violations; lower the exposure or move the lamp so that its reflection leaves the "
             "sheet (a diffuser), and photograph it again, or measure their height with --lights")
    if n_clip == n:
        return f"{head}: {glare} (see detection.weak_sites)"
    rest = found[~clipped.to_numpy()]
    lo, hi = float(rest["strength"].min()), float(rest["strength"].max())
    relief = (f"; if the sheet's dots are the nominal {nom:.2f} mm, these are about {lo * nom:.2f}-{hi * nom:.2f} mm "
              "high" if nom is not None else "")
    return (f"{head}{relief}" + (" (of those not clipped)" if n_clip else "") + ": low dots (a worn or broken "
            "embosser pin?); measure their height with --lights (see detection.weak_sites)"
            + (f"; {glare}" if n_clip else ""))


def bump_shadow_warning(worn: dict, scan: bool = False) -> str | None:
    """The one warning for the verso's pit candidates where a bump's cast shadow ends (:func:`look_again`'s
    ``in_bump_shadow_said``), with where they lie and what to try, or None where none is significant (review 24: said
    in summary.json only). The sites: line, cell from 1 as people count them."""
    verso = (worn.get("sides") or {}).get("verso") or {}
    if not verso.get("in_bump_shadow_said"):
        return None
    listed = verso.get("in_bump_shadow_sites") or []
    n = int(verso.get("in_bump_shadow_significant", len(listed)))
    where = ", ".join(f"line {d['line'] + 1} cell {d['cell'] + 1} dot {d['dot']}" for d in listed[:6])
    where += ", ..." if n > len(listed[:6]) else ""
    back = "scan" if scan else "photograph"
    return (f"verso: {n} pit{'s' if n > 1 else ''} may be hidden where a recto bump's cast shadow ends ({where}): "
            f"{'a weak candidate there, ' if n == 1 else 'weak candidates there, '}{MIN_SIGMA:g}+ noise sigmas out, "
            "cannot be told from the shadow's end (a step from dark to the paper along the light, as a pit's walls "
            "are): not read as dots, a pit there is not inspected; to see them, light the sheet from another side "
            "or steeper (the shadows then fall elsewhere or shorter), or " + back + " the sheet's back and inspect "
            "that image with --side verso (its pits are bumps there, no recto bump's shadow over them); --expect "
            "checks the job's pits there (summary.json detection.weak_sites.sides.verso.in_bump_shadow_sites)")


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

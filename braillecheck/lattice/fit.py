"""Lattice fitting as a list of stages, and the last ones: the robust fit of the ideal lattice and strays."""

from __future__ import annotations

import numpy as np

from ..errors import BrailleCheckError, InspectionFailed
from ..lazy_pandas import pd
from ..lazy_scipy import least_squares
from .bend import fit_bent, line_geometry
from .blocks import add_blocks
from .columns import assign_columns, cell_pitch
from .follow import follow, site_uv
from .model import LatticeFit, LatticePrior
from .pitch import dot_pitches, neighbour_pitch_and_rotation, to_lattice_axes
from .rows import label_rows

#: a dot within this distance (mm) of its row and of its cell column counts as on the lattice
ON_LATTICE_MM = 0.3
#: radius (mm) of the patch the rigid seed lattice is fitted on (a rigid lattice holds on ~50 mm)
SEED_RADIUS_MM = 30.0


def rigid_labels(pts: np.ndarray, prior: LatticePrior):
    """Stages 1-3 on `pts` (N, 2; mm): one rigid lattice's labels for the dots on it.

    Returns a dict: idx (dots on a labelled line), line, cell, column, slot (for those),
    rotation_rad, pitches (cell, dot across, line, dot down; mm), quality (share of `pts` within
    ON_LATTICE_MM of their row and cell column), u (sheared u of those dots), uv (lattice axes).
    Raises InspectionFailed as the stages do.
    """
    pitch_mm, rotation_rad, pairs = neighbour_pitch_and_rotation(pts, prior.dot_pitch_mm)
    uv = to_lattice_axes(pts, rotation_rad)
    pitch_h, pitch_v = dot_pitches(uv, pairs, pitch_mm, prior.dot_pitch_mm)
    line, slot, row, row_v, line_pitch_mm = label_rows(uv[:, 1], pitch_v, prior)
    on_line = np.nonzero(line >= 0)[0]
    uv_on, line, slot, row = uv[on_line], line[on_line], slot[on_line], row[on_line]
    cell_pitch_mm = cell_pitch(uv_on[:, 0], line, slot, prior)
    cell, column, u, u_residual, cell_pitch_mm, _ = assign_columns(uv_on[:, 0], uv_on[:, 1], cell_pitch_mm, pitch_h)
    near = (np.abs(u_residual) < ON_LATTICE_MM) & (np.abs(uv_on[:, 1] - row_v[row]) < ON_LATTICE_MM)
    return dict(idx=on_line, line=line, cell=cell, column=column, slot=slot, rotation_rad=rotation_rad,
                pitches=(cell_pitch_mm, pitch_h, line_pitch_mm, pitch_v), quality=float(near.sum() / len(pts)),
                near=near, u=u, uv=uv_on, dot_pitch_mm=pitch_mm)


def seed_lattice(pts: np.ndarray, prior: LatticePrior, radius_mm: float = SEED_RADIUS_MM):
    """A rigid lattice on a patch of the sheet: the seed that :func:`follow` grows from.

    Patches: discs of `radius_mm` (and twice that) around the dots' median and around points of a
    coarse grid over the dots, and finally all dots; the first patch of 40 or more dots whose rigid
    lattice holds (quality >= prior.min_quality and over 2 lines) is taken, tried near the middle
    first. Returns (rigid_labels dict with idx into `pts`, the patch's share on the lattice).
    """
    from scipy.spatial import cKDTree

    tree = cKDTree(pts)
    mid = np.median(pts, 0)
    lo, hi = pts.min(0), pts.max(0)
    grid = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 5)[1:-1], np.linspace(lo[1], hi[1], 5)[1:-1]), -1)
    grid = grid.reshape(-1, 2)
    grid = grid[np.argsort(np.hypot(*(grid - mid).T))]
    failed = None
    for r in (radius_mm, 2 * radius_mm):
        for centre in [mid, *grid]:
            idx = np.array(sorted(tree.query_ball_point(centre, r)), int)
            if len(idx) < 40:
                continue
            try:
                lab = rigid_labels(pts[idx], prior)
            except InspectionFailed as exc:
                failed = failed or exc
                continue
            if lab["quality"] >= max(prior.min_quality, 0.6) and lab["line"].max() > lab["line"].min():
                keep = lab["near"]
                lab.update({k: lab[k][keep] for k in ("line", "cell", "column", "slot", "u", "uv")})
                lab["idx"] = idx[lab["idx"][keep]]
                return lab
    lab = rigid_labels(pts, prior)  # the whole sheet, as one rigid lattice (small or sparse sheets)
    if lab["quality"] < prior.min_quality:
        raise InspectionFailed(f"the {len(pts)} dots do not form a braille lattice (only {lab['quality']:.0%} of "
                               f"them on its rows and cell columns, {prior.min_quality:.0%} needed)")
    keep = lab["near"]
    lab.update({k: lab[k][keep] for k in ("line", "cell", "column", "slot", "u", "uv")})
    lab["idx"] = lab["idx"][keep]
    return lab


def fit_lattice(xy_mm: np.ndarray, prior: LatticePrior | None = None) -> tuple[pd.DataFrame, LatticeFit]:
    """Assign (line, cell, dot) to every dot: a rigid seed on a patch, followed over the sheet.

    Parameters
    ----------
    xy_mm : numpy.ndarray
        (N, 2) dot centres on the plane, mm (lines roughly along x).
    prior : LatticePrior, optional
        Search ranges and nominal pitches.

    Returns
    -------
    assignments : pandas.DataFrame
        One row per dot, in input order: line, cell (0-based), dot (1-6), all -1 for a dot not on
        the lattice; deviation_mm (distance from its site on the sheet's smoothly bent lattice,
        :mod:`.bend`; NaN for dots on no line); reason (why a dot was not placed, a key of
        :data:`.follow.REASONS`; "" for placed dots).
    fit : LatticeFit
        The rigid lattice fitted to all placed dots (pitches, rotation), the bent lattice's
        model, and per line its offset, pitch to the next line, skew and bow (mm).

    Raises
    ------
    InspectionFailed
        Too few dots, or dots that form no braille lattice anywhere.
    """
    prior = prior or LatticePrior()
    pts = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    n_all = len(pts)
    if n_all == 0:
        raise InspectionFailed("no dots found on the sheet")
    if n_all < 6:
        raise InspectionFailed(f"only {n_all} dot{'s' if n_all > 1 else ''} found: too few to fit a braille "
                               f"lattice (need 6 or more)")
    seed = seed_lattice(pts, prior)
    pitches = seed["pitches"]
    labels, placed, reason = follow(pts, {int(i): (int(a), int(b), int(c), int(d)) for i, a, b, c, d in
                                  zip(seed["idx"], seed["line"], seed["cell"], seed["column"], seed["slot"])},
                            pitches, seed["dot_pitch_mm"])
    out, lattice, seed, pitches = _finish(pts, labels, placed, reason, seed, pitches, prior)
    # blocks of text neither the waves nor the bent lattice placed (a last line below a stain,
    # a heading): each on its own rigid lattice, offset to the sheet's; then the fit once more
    ok = (out["line"] >= 0).to_numpy()
    dot = out["dot"].to_numpy()
    labels = np.column_stack([out["line"], out["cell"], (dot - 1) // 3, (dot - 1) % 3]).astype(int)
    labels[~ok] = -1
    labels, placed, reason, n_blocks = add_blocks(pts, labels, ok, out["reason"].to_numpy(), pitches,
                                                  seed["rotation_rad"], seed["dot_pitch_mm"], prior)
    if n_blocks:
        out, lattice, _, _ = _finish(pts, labels, placed, reason, seed, pitches, prior, whole_sheet=False)
    lattice.basis = (seed["rotation_rad"], tuple(pitches))  # (what refit_lattice starts from)
    return out, lattice


def refit_lattice(xy_mm: np.ndarray, assignments: pd.DataFrame, fit: LatticeFit,
                  prior: LatticePrior | None = None) -> tuple[pd.DataFrame, LatticeFit]:
    """:func:`fit_lattice` of points moved a little (the centres' lean taken off: hundredths of a mm) from those
    `assignments` and `fit` (its result) were fitted to, from their labels: the placed dots keep their line, cell
    and dot, the others their reason, and the last stages (the robust fit, the bent lattice, the strays, the
    scattered lines) run on the moved points from the same seed rotation and pitches. Following the sheet again
    (most of :func:`fit_lattice`'s cost) placed the same dots on 15 of the 17 DSBI pages it ran on, and 1 and 5
    dots of 365 and 1154 otherwise (benchmarks/README.md, "Session 20, a DSBI page"). Raises as :func:`_finish`."""
    prior = prior or LatticePrior()
    pts = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    ok = (assignments["line"] >= 0).to_numpy()
    dot = assignments["dot"].to_numpy()
    labels = np.column_stack([assignments["line"], assignments["cell"], (dot - 1) // 3, (dot - 1) % 3]).astype(int)
    labels[~ok] = -1
    rotation_rad, pitches = fit.basis
    out, lattice, _, _ = _finish(pts, labels, ok, assignments["reason"].to_numpy().copy(),
                                 {"rotation_rad": rotation_rad}, pitches, prior, whole_sheet=False)
    lattice.basis = fit.basis
    return out, lattice


def _finish(pts, labels, placed, reason, seed, pitches, prior, whole_sheet=True):
    """From placed labels to the assignment table and the fitted lattice (:func:`fit_lattice`'s
    last stages); with `whole_sheet`, the sheet's rigid lattice instead where it places more."""
    n_all = len(pts)
    on_line = np.nonzero(placed)[0]
    line, cell, column, slot = (labels[on_line, k] for k in range(4))
    # the whole sheet as one rigid lattice, as the stages 1-4 fit it: on a flat scan whose lines
    # each have their own column phase (hand-embossed pages) it places more dots than following
    # does (chosen by measurement: whichever places more dots within ON_LATTICE_MM of its rows
    # and columns)
    try:
        whole = rigid_labels(pts, prior) if len(on_line) < n_all and whole_sheet else None
    except InspectionFailed:
        whole = None
    if whole is not None and whole["near"].sum() > len(on_line) and whole["quality"] >= prior.min_quality:
        on_line = whole["idx"]
        line, cell, column, slot = whole["line"], whole["cell"], whole["column"], whole["slot"]
        pitches = whole["pitches"]
        seed = whole
        reason = np.full(n_all, "no_row", dtype=object)
        reason[on_line] = ""
    if len(on_line) < 6:
        raise InspectionFailed(f"the {n_all} dots do not form a braille lattice")
    cell = cell - cell.min()
    line = line - line.min()
    p = pts[on_line]
    rotation_rad = seed["rotation_rad"]
    uv = to_lattice_axes(p, rotation_rad)
    first = (rotation_rad, pitches[0], pitches[1], pitches[2], pitches[3])
    lattice = robust_fit(p, uv, uv[:, 0], line, cell, column, slot, first)
    bent = fit_bent(p, site_uv(line, cell, column, slot, pitches))
    deviation = bent.deviation_mm
    lattice.model = bent.name
    lattice.lines = line_geometry(lattice.to_sheet(p), line, cell, slot, lattice)
    lattice.quality = float((deviation < ON_LATTICE_MM).sum() / n_all)
    out = site_table(n_all, on_line, line, cell, column * 3 + slot + 1, deviation, lattice)
    out["reason"] = reason
    mark_strays(out, on_line, line, cell, column, slot, bent.uv, lattice, prior.stray_mm, pitches[0])
    sites = site_uv(line, cell, column, slot, pitches)
    mark_scattered_lines(out, on_line, line, sites[:, 0], bent.uv - sites, lattice)
    if lattice.cell_pitch_mm <= lattice.dot_pitch_h_mm * 1.2:
        raise BrailleCheckError("the fitted cell pitch is not larger than the dot pitch: not a braille lattice")
    return out, lattice, seed, pitches


def robust_fit(pts: np.ndarray, uv: np.ndarray, u: np.ndarray, line, cell, column, slot, first) -> LatticeFit:
    """A robust (soft-L1, 0.05 mm) least-squares fit of the whole ideal lattice to the dots.

    Parameters
    ----------
    pts, uv : numpy.ndarray
        (N, 2) dots on the plane and in the lattice axes, mm.
    u : numpy.ndarray
        (N,) u with the columns' shear taken out, mm.
    line, cell, column, slot : numpy.ndarray
        (N,) each dot's line and cell (0-based), column slot (0-1) and row slot (0-2).
    first : tuple
        First estimates: rotation (rad), cell pitch, dot pitch across, line pitch, dot pitch down (mm).

    Returns
    -------
    LatticeFit
        A pitch no pair of dots spans (one line, one cell, one column or one row) is not determined
        by the fit: it keeps its first estimate and is listed in `undetermined`.
    """
    rotation_rad, cell_mm, dot_h_mm, line_mm, dot_v_mm = first
    v0 = np.median(uv[:, 1] - line * line_mm - slot * dot_v_mm)
    u0 = np.median(u - cell * cell_mm - column * dot_h_mm)
    c, s = np.cos(rotation_rad), np.sin(rotation_rad)
    p0 = np.array([c * u0 - s * v0, s * u0 + c * v0, rotation_rad, cell_mm, dot_h_mm, line_mm, dot_v_mm])
    spans = [True, True, True, cell.max() > 0, (column > 0).any(), line.max() > 0, (slot > 0).any()]
    x = _soft_l1_newton(pts, line, cell, column, slot, p0, np.array(spans), 0.05)
    if x is None:  # (not settled: scipy's trust region from the start)
        x = least_squares(lambda p: _lattice_residuals(p, pts, line, cell, column, slot)[0], p0, loss="soft_l1",
                          f_scale=0.05, x_scale=_X_SCALE).x
    ox, oy, t, cell_mm, dot_h_mm, line_mm, dot_v_mm = np.where(spans, x, p0)
    undetermined = [k for k, ok in zip(("cell_pitch_mm", "dot_pitch_h_mm", "line_pitch_mm", "dot_pitch_v_mm"),
                                       spans[3:], strict=True) if not ok]
    return LatticeFit(np.array([ox, oy]), float(np.degrees(t)), float(dot_h_mm), float(dot_v_mm), float(cell_mm),
                      float(line_mm), int(line.max()) + 1, int(cell.max()) + 1, undetermined=undetermined)


#: the lattice parameters' scales (origin mm, rotation rad, four pitches mm) for the fit's steps and tolerance
_X_SCALE = np.array([1, 1, 0.001, 0.01, 0.01, 0.01, 0.01])


def _lattice_residuals(x, pts: np.ndarray, line, cell, column, slot):
    """The ideal lattice `x` (origin x, y, rotation, cell pitch, dot pitch across, line pitch, dot pitch down) at each
    dot less the dot (`pts`, mm): (2N,) residuals, x then y, and the lattice axes' uu, vv, cos, sin (the Jacobian's)."""
    ox, oy, t, cell_p, dot_h, line_p, dot_v = x
    uu = cell * cell_p + column * dot_h
    vv = line * line_p + slot * dot_v
    ct, st = np.cos(t), np.sin(t)
    return np.concatenate([ox + ct * uu - st * vv - pts[:, 0], oy + st * uu + ct * vv - pts[:, 1]]), uu, vv, ct, st


def _soft_l1_newton(pts: np.ndarray, line, cell, column, slot, p0: np.ndarray, free: np.ndarray, f_scale_mm: float,
                    iterations: int = 60) -> np.ndarray | None:
    """:func:`robust_fit`'s minimum (soft-L1 loss of scale `f_scale_mm` on every residual, x and y) on the 7
    parameters' normal equations (the `free` ones; the others stay at `p0`): a Newton step (the loss's curvature
    in the weights, the residuals' own left out as in Gauss-Newton) where it lowers the cost, else a reweighted
    Gauss-Newton step (the loss's slope as weights: it always descends). Where the gradient is zero is
    least_squares's minimum, without its SVD of the (2N, 7) Jacobian (OpenBLAS's threads: 17 ms a call under
    load) nor its Jacobian by differences (session 24). None when the steps do not settle below 1e-10 (mm, and
    rad / 1000)."""
    cell, column, line, slot = (np.asarray(a, float) for a in (cell, column, line, slot))
    zeros, ones = np.zeros(len(pts)), np.ones(len(pts))
    scale = _X_SCALE[free]

    def residuals(x):
        return _lattice_residuals(x, pts, line, cell, column, slot)

    def cost(r):
        return float(np.sum(np.sqrt(1 + (r / f_scale_mm) ** 2)))

    x = np.asarray(p0, float).copy()
    r, uu, vv, ct, st = residuals(x)
    c = cost(r)
    for _ in range(iterations):
        jx = np.stack([ones, zeros, -st * uu - ct * vv, ct * cell, ct * column, -st * line, -st * slot], 1)
        jy = np.stack([zeros, ones, ct * uu - st * vv, st * cell, st * column, ct * line, ct * slot], 1)
        J = np.concatenate([jx, jy])[:, free]
        z1 = 1 + (r / f_scale_mm) ** 2
        w = 1 / np.sqrt(z1)  # soft-L1's rho'(z), z = (r / f)^2: the gradient's weights
        g = J.T @ (w * r)
        for h in (w / z1, w):  # the Newton step's curvature rho'(z) + 2 z rho''(z) = (1 + z)^-1.5, then rho'(z)
            G = (J * h[:, None]).T @ J
            d = np.sqrt(np.diag(G))
            if not (d > 0).all():
                return None
            step = -np.linalg.solve(G / d[:, None] / d[None, :], g / d) / d
            if not np.isfinite(step).all():
                return None
            xn = x.copy()
            xn[free] += step
            rn, uu_n, vv_n, ct_n, st_n = residuals(xn)
            cn = cost(rn)
            if cn <= c:
                break
        x, r, uu, vv, ct, st, c = xn, rn, uu_n, vv_n, ct_n, st_n, min(c, cn)
        if (np.abs(step) <= 1e-10 * scale).all():
            return x
    return None


def site_table(n_all: int, on_line: np.ndarray, line, cell, dot, deviation_mm, lattice: LatticeFit) -> pd.DataFrame:
    """The assignments of all `n_all` dots: those `on_line` get line, cell, dot and deviation_mm."""
    cols = {"line": np.full(n_all, -1), "cell": np.full(n_all, -1), "dot": np.full(n_all, -1),
            "deviation_mm": np.full(n_all, np.nan)}
    for name, values in (("line", line), ("cell", cell), ("dot", dot), ("deviation_mm", deviation_mm)):
        cols[name][on_line] = values
    out = pd.DataFrame(cols)
    lattice.unassigned = int(n_all - len(on_line))
    return out


def mark_strays(out: pd.DataFrame, on_line, line, cell, column, slot, uv_mm, lattice: LatticeFit, stray_mm: float,
                cell_pitch_mm: float):
    """Unassign (line, cell, dot = -1) the stray detections of `out`, in place; counts them in the fit.

    A detection farther than `stray_mm` from where its own line's neighbours put its site (a stain
    or fibre the rows took in) is no braille dot of this lattice: it stays in the table,
    unassigned. Its line's neighbours, not the global fit: on real sheets lines and cells wander
    by 0.5 mm and more. Of two dots on one lattice site, the one farther from the site goes too.
    """
    local = local_deviation(line, cell, column, slot, uv_mm, cell_pitch_mm)
    far = np.nonzero(local > stray_mm)[0]
    if len(far):
        out.loc[on_line[far], ["line", "cell", "dot"]] = -1
        out.loc[on_line[far], "reason"] = "stray"
        lattice.unassigned += int(len(far))
    dup = out.duplicated(["line", "cell", "dot"], keep=False) & (out["line"] >= 0)
    if dup.any():
        worst = out[dup].sort_values("deviation_mm").duplicated(["line", "cell", "dot"], keep="first")
        bad = worst[worst].index
        out.loc[bad, ["line", "cell", "dot"]] = -1
        out.loc[bad, "reason"] = "occupied"
        lattice.unassigned += int(len(bad))


def mark_scattered_lines(out: pd.DataFrame, on_line, line, site_u_mm: np.ndarray, residual_uv_mm: np.ndarray,
                         lattice: LatticeFit, max_scatter_mm: float = 0.5):
    """Unplace (reason off_lattice) every line whose dots scatter about their own line: marks.

    A braille line, shifted, turned or bowed as it may be, is one smooth row of sites: about its own
    quadratic course (down the page) and its own column phase (along it) its dots lie within
    0.1-0.36 mm (median per line; the most on DSBI's hand-embossed SYF pages under the bent
    lattice). Marks that snapped to sites beyond the text (stains where a page is blurred or cut)
    scatter by a quarter of a dot pitch and more: a line whose median scatter exceeds
    `max_scatter_mm` is not braille.
    """
    for li in np.unique(line):
        sel = np.nonzero(line == li)[0]
        if len(sel) < 3:
            continue
        r = residual_uv_mm[sel]
        uu = r[:, 0] - np.median(r[:, 0])
        pos = site_u_mm[sel] - site_u_mm[sel].mean()
        pos = pos / max(float(np.abs(pos).max()), 1e-9)
        A = np.stack([np.ones(len(sel)), pos, pos ** 2], 1) if len(sel) >= 6 else np.ones((len(sel), 1))
        c, *_ = np.linalg.lstsq(A, r[:, 1], rcond=None)
        vv = r[:, 1] - A @ c
        if float(np.median(np.hypot(uu, vv))) > max_scatter_mm:
            out.loc[on_line[sel], ["line", "cell", "dot"]] = -1
            out.loc[on_line[sel], "reason"] = "off_lattice"
            lattice.unassigned += int(len(sel))


def local_deviation(line, cell, column, slot, uv_mm, cell_pitch_mm: float, reach_cells: int = 4) -> np.ndarray:
    """Distance (mm) of each dot from the position its own line's neighbours predict.

    The median over neighbours within `reach_cells` cells in the same column slot of
    u_j + (cell_i - cell_j) * cell pitch across, and over neighbours in the same row of v_j down.
    NaN with no such neighbours.
    """
    out = np.full(len(line), np.nan)
    order = np.argsort(line, kind="stable")
    bounds = np.flatnonzero(np.diff(line[order])) + 1
    for idx in np.split(order, bounds):
        if len(idx) < 2:
            continue
        dc = cell[idx][:, None] - cell[idx][None, :]
        near = (np.abs(dc) <= reach_cells) & ~np.eye(len(idx), dtype=bool)
        same_col = near & (column[idx][:, None] == column[idx][None, :])
        same_row = near & (slot[idx][:, None] == slot[idx][None, :])
        pu = np.where(same_col, uv_mm[idx, 0][None, :] + dc * cell_pitch_mm, np.nan)
        pv = np.where(same_row, uv_mm[idx, 1][None, :], np.nan)
        ok = same_col.any(1) & same_row.any(1)
        if not ok.any():
            continue
        mu = _row_nanmedian(pu[ok])
        mv = _row_nanmedian(pv[ok])
        out[idx[ok]] = np.hypot(uv_mm[idx[ok], 0] - mu, uv_mm[idx[ok], 1] - mv)
    return out


def _row_nanmedian(a: np.ndarray) -> np.ndarray:
    """np.nanmedian(a, axis=1) for rows with at least one value, bit for bit: the middle of each
    row's sorted values (NaN sorts last), or the mean of the two middle ones (8x faster on the
    small matrices of :func:`local_deviation`)."""
    s = np.sort(a, axis=1)
    n = (~np.isnan(a)).sum(1)
    rows = np.arange(len(a))
    lo, hi = s[rows, (n - 1) // 2], s[rows, n // 2]
    return np.where(n % 2 == 1, lo, (lo + hi) / 2)

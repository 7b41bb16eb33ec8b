"""Lattice fitting as a list of stages, and the last ones: the robust fit of the ideal lattice and strays."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from ..errors import BrailleCheckError, InspectionFailed
from .columns import assign_columns, cell_pitch
from .model import LatticeFit, LatticePrior
from .pitch import dot_pitches, neighbour_pitch_and_rotation, to_lattice_axes
from .rows import label_rows

#: a dot within this distance (mm) of its row and of its cell column counts as on the lattice
ON_LATTICE_MM = 0.3


def fit_lattice(xy_mm: np.ndarray, prior: LatticePrior | None = None) -> tuple[pd.DataFrame, LatticeFit]:
    """Assign (line, cell, dot) to every dot and fit the ideal lattice.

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
        the lattice, and deviation_mm (distance from its ideal site; NaN for dots on no line).
    fit : LatticeFit

    Raises
    ------
    InspectionFailed
        Too few dots, or dots that do not form a braille lattice.
    """
    prior = prior or LatticePrior()
    pts = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    n_all = len(pts)
    if n_all == 0:
        raise InspectionFailed("no dots found on the sheet")
    if n_all < 6:
        raise InspectionFailed(f"only {n_all} dots found: too few to fit a braille lattice (need 6 or more)")
    pitch_mm, rotation_rad, pairs = neighbour_pitch_and_rotation(pts, prior.dot_pitch_mm)
    uv = to_lattice_axes(pts, rotation_rad)
    pitch_h, pitch_v = dot_pitches(uv, pairs, pitch_mm, prior.dot_pitch_mm)
    line, slot, row, row_v, line_pitch_mm = label_rows(uv[:, 1], pitch_v, prior)
    on_line = np.nonzero(line >= 0)[0]
    pts, uv, line, slot, row = pts[on_line], uv[on_line], line[on_line], slot[on_line], row[on_line]
    cell_pitch_mm = cell_pitch(uv[:, 0], line, slot, prior)
    cell, column, u, u_residual, cell_pitch_mm, _ = assign_columns(uv[:, 0], uv[:, 1], cell_pitch_mm, pitch_h)
    quality = float(np.mean((np.abs(u_residual) < ON_LATTICE_MM) & (np.abs(uv[:, 1] - row_v[row]) < ON_LATTICE_MM)))
    if quality < prior.min_quality:
        raise InspectionFailed(f"the {n_all} dots do not form a braille lattice (only {quality:.0%} of them "
                               f"on its rows and cell columns, {prior.min_quality:.0%} needed)")
    cell = cell - cell.min()
    line = line - line.min()
    first = (rotation_rad, cell_pitch_mm, pitch_h, line_pitch_mm, pitch_v)
    lattice = robust_fit(pts, uv, u, line, cell, column, slot, first)
    lattice.quality = quality
    out = site_table(n_all, on_line, line, cell, column * 3 + slot + 1, pts, lattice)
    mark_strays(out, on_line, line, cell, column, slot, pts, lattice, prior.stray_mm)
    if lattice.cell_pitch_mm <= lattice.dot_pitch_h_mm * 1.2:
        raise BrailleCheckError("the fitted cell pitch is not larger than the dot pitch: not a braille lattice")
    return out, lattice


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

    def residuals(p):
        ox, oy, t, cell_p, dot_h, line_p, dot_v = p
        uu = cell * cell_p + column * dot_h
        vv = line * line_p + slot * dot_v
        ct, st = np.cos(t), np.sin(t)
        return np.concatenate([ox + ct * uu - st * vv - pts[:, 0], oy + st * uu + ct * vv - pts[:, 1]])

    v0 = np.median(uv[:, 1] - line * line_mm - slot * dot_v_mm)
    u0 = np.median(u - cell * cell_mm - column * dot_h_mm)
    c, s = np.cos(rotation_rad), np.sin(rotation_rad)
    p0 = np.array([c * u0 - s * v0, s * u0 + c * v0, rotation_rad, cell_mm, dot_h_mm, line_mm, dot_v_mm])
    fit = least_squares(residuals, p0, loss="soft_l1", f_scale=0.05, x_scale=[1, 1, 0.001, 0.01, 0.01, 0.01, 0.01])
    spans = [True, True, True, cell.max() > 0, (column > 0).any(), line.max() > 0, (slot > 0).any()]
    ox, oy, t, cell_mm, dot_h_mm, line_mm, dot_v_mm = np.where(spans, fit.x, p0)
    undetermined = [k for k, ok in zip(("cell_pitch_mm", "dot_pitch_h_mm", "line_pitch_mm", "dot_pitch_v_mm"),
                                       spans[3:], strict=True) if not ok]
    return LatticeFit(np.array([ox, oy]), float(np.degrees(t)), float(dot_h_mm), float(dot_v_mm), float(cell_mm),
                      float(line_mm), int(line.max()) + 1, int(cell.max()) + 1, undetermined=undetermined)


def site_table(n_all: int, on_line: np.ndarray, line, cell, dot, pts: np.ndarray, lattice: LatticeFit) -> pd.DataFrame:
    """The assignments of all `n_all` dots: those `on_line` get line, cell, dot and deviation_mm."""
    out = pd.DataFrame({"line": np.full(n_all, -1), "cell": np.full(n_all, -1), "dot": np.full(n_all, -1),
                        "deviation_mm": np.full(n_all, np.nan)})
    out.loc[on_line, "line"] = line
    out.loc[on_line, "cell"] = cell
    out.loc[on_line, "dot"] = dot
    out.loc[on_line, "deviation_mm"] = np.hypot(*(pts - lattice.ideal(line, cell, dot)).T)
    lattice.unassigned = int(n_all - len(on_line))
    return out


def mark_strays(out: pd.DataFrame, on_line, line, cell, column, slot, pts, lattice: LatticeFit, stray_mm: float):
    """Unassign (line, cell, dot = -1) the stray detections of `out`, in place; counts them in the fit.

    A detection farther than `stray_mm` from where its own line's neighbours put its site (a stain
    or fibre the rows took in) is no braille dot of this lattice: it stays in the table,
    unassigned. Its line's neighbours, not the global fit: on real sheets lines and cells wander
    by 0.5 mm and more. Of two dots on one lattice site, the one farther from the site goes too.
    """
    local = local_deviation(line, cell, column, slot, lattice.to_sheet(pts), lattice.cell_pitch_mm)
    far = np.nonzero(local > stray_mm)[0]
    if len(far):
        out.loc[on_line[far], ["line", "cell", "dot"]] = -1
        lattice.unassigned += int(len(far))
    dup = out.duplicated(["line", "cell", "dot"], keep=False) & (out["line"] >= 0)
    if dup.any():
        worst = out[dup].sort_values("deviation_mm").duplicated(["line", "cell", "dot"], keep="first")
        bad = worst[worst].index
        out.loc[bad, ["line", "cell", "dot"]] = -1
        lattice.unassigned += int(len(bad))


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
        mu = np.nanmedian(pu[ok], axis=1)
        mv = np.nanmedian(pv[ok], axis=1)
        out[idx[ok]] = np.hypot(uv_mm[idx[ok], 0] - mu, uv_mm[idx[ok], 1] - mv)
    return out

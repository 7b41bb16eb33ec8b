"""Lattice: the sheet's rotation and pitches, and line / cell / dot number for every dot.

Input: dot centres on the plane (mm). Output: the same dots with `line`, `cell`
(0-based, position along the line) and `dot` (1-6), and a fitted ideal lattice
(origin, rotation, dot / cell / line pitches) for the deviation of each dot.

Method:
1. the dot pitch is the median nearest-neighbour distance; the rotation is the
   4-fold circular mean of the directions to neighbours at about that distance;
2. dot rows are clusters of the rotated y coordinate; rows are labelled (line,
   row 0-2) by a Viterbi pass whose transitions expect the dot pitch within a line and
   the line pitch between lines (blank lines allowed);
3. the cell pitch is the mode of x distances within rows; the columns follow from
   the phase of x modulo the cell pitch (two slots, a dot pitch apart), refined by
   least squares;
4. a robust (soft-L1) least-squares fit of the whole lattice gives the ideal
   position of every dot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import BrailleCheckError, InspectionFailed


@dataclass
class LatticeFit:
    origin_mm: np.ndarray  # plane position of dot 1, cell 0, line 0
    rotation_deg: float  # direction of the lines on the plane
    dot_pitch_h_mm: float
    dot_pitch_v_mm: float
    cell_pitch_mm: float
    line_pitch_mm: float
    n_lines: int
    n_cells: int
    unassigned: int = 0
    quality: float = 0.0  # share of dots within 0.3 mm of their row and of their cell column
    undetermined: list = None  # pitches no pair of dots spans (one line, cell, column or row)

    def ideal(self, line, cell, dot) -> np.ndarray:
        """Plane positions (mm) of lattice sites."""
        col = (np.asarray(dot) - 1) // 3
        row = (np.asarray(dot) - 1) % 3
        u = np.asarray(cell) * self.cell_pitch_mm + col * self.dot_pitch_h_mm
        v = np.asarray(line) * self.line_pitch_mm + row * self.dot_pitch_v_mm
        return self.to_plane(np.stack([u, v], -1))

    def to_plane(self, uv: np.ndarray) -> np.ndarray:
        t = np.radians(self.rotation_deg)
        R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        return uv @ R.T + self.origin_mm

    def to_sheet(self, xy: np.ndarray) -> np.ndarray:
        t = np.radians(self.rotation_deg)
        R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        return (np.asarray(xy) - self.origin_mm) @ R

    def as_dict(self) -> dict:
        out = {"origin_mm": [float(v) for v in self.origin_mm], "rotation_deg": self.rotation_deg,
               "dot_pitch_h_mm": self.dot_pitch_h_mm, "dot_pitch_v_mm": self.dot_pitch_v_mm,
               "cell_pitch_mm": self.cell_pitch_mm, "line_pitch_mm": self.line_pitch_mm,
               "n_lines": self.n_lines, "n_cells": self.n_cells, "unassigned": self.unassigned,
               "quality": self.quality}
        for k in self.undetermined or ():
            out[k] = None
        return out


@dataclass
class LatticePrior:
    """Search ranges (mm). The defaults cover every standard braille profile with room."""

    dot_pitch_mm: tuple = (1.8, 3.4)
    cell_pitch_mm: tuple = (4.5, 9.5)
    line_pitch_mm: tuple = (7.0, 15.0)
    nominal_cell_pitch_mm: float = 6.0
    nominal_line_pitch_mm: float = 10.0
    #: a detection farther than this from the site its line's neighbours predict is not assigned
    #: (0.4 of a dot pitch: beyond it a dot can no longer be told to belong to its site)
    stray_mm: float = 1.0
    #: below this share of dots on the lattice's rows and cell columns, the detections are not
    #: braille (stains on a page with no dots of this side: 0.18 and 0.21 on DSBI M+2 recto and
    #: M+1 verso; the worst real page, hand-embossed and stained, is 0.66)
    min_quality: float = 0.35


def _kde_mode(values, weights, lo, hi, bandwidth=0.08, step=0.01):
    peaks = _kde_peaks(values, weights, lo, hi, 1, bandwidth, step)
    return peaks[0] if peaks else None


def _kde_peaks(values, weights, lo, hi, k=3, bandwidth=0.08, step=0.01):
    """The k highest local maxima of a Gaussian kernel density of values in [lo, hi]."""
    values = np.asarray(values)
    weights = np.asarray(weights, dtype=float)
    sel = (values >= lo - 3 * bandwidth) & (values <= hi + 3 * bandwidth)
    if not sel.any():
        return None
    grid = np.arange(lo, hi + step, step)
    v, w = values[sel], weights[sel]
    dens = np.zeros_like(grid)
    for chunk in range(0, len(v), 4000):
        dv = grid[:, None] - v[None, chunk:chunk + 4000]
        dens += (np.exp(-0.5 * (dv / bandwidth) ** 2) * w[None, chunk:chunk + 4000]).sum(1)
    inner = np.nonzero((dens[1:-1] >= dens[:-2]) & (dens[1:-1] > dens[2:]))[0] + 1
    cand = list(inner) + [0, len(grid) - 1]
    cand = sorted(set(cand), key=lambda i: -dens[i])[:k]
    return [float(grid[i]) for i in cand if dens[i] > 0]


def _density(values, weights, grid, bandwidth):
    dens = np.zeros_like(grid)
    for chunk in range(0, len(values), 4000):
        dv = grid[:, None] - values[None, chunk:chunk + 4000]
        dens += (np.exp(-0.5 * (dv / bandwidth) ** 2) * weights[None, chunk:chunk + 4000]).sum(1)
    return dens


def _comb_line_pitch(diffs, wts, dpv, rng, bandwidth=0.1, step=0.01):
    lo, hi = rng
    grid = np.arange(lo, hi + step, step)
    d = np.asarray(diffs, float)
    w = np.asarray(wts, float)
    sel = (d > lo - dpv - 0.5) & (d < hi + dpv + 0.5)
    if not sel.any():
        return None
    d, w = d[sel], w[sel]
    score = _density(d, w, grid, bandwidth) + 0.5 * (_density(d, w, grid - dpv, bandwidth) +
                                                   _density(d, w, grid + dpv, bandwidth))
    return float(grid[np.argmax(score)]) if score.max() > 0 else None


def _sharpest_rows(pts: np.ndarray, theta0: float, span_deg: float = 2.0, bin_mm: float = 0.1) -> float:
    def sharpness(t):
        v = -np.sin(t) * pts[:, 0] + np.cos(t) * pts[:, 1]
        h = np.bincount(((v - v.min()) / bin_mm).astype(int))
        h = h[:-1] + h[1:]  # bins shifted by half: less sensitive to where the edges fall
        return float((h.astype(float) ** 2).sum())

    best = theta0
    for step in (0.1, 0.02, 0.005):
        grid = best + np.radians(np.arange(-span_deg, span_deg + 1e-9, step)) if step == 0.1 else \
            best + np.radians(np.arange(-5 * step * 1.0, 5 * step + 1e-9, step) * 1.0)
        scores = [sharpness(t) for t in grid]
        best = float(grid[int(np.argmax(scores))])
    return best


def _rows(v, tol, valley: float = 0.1):
    """Row clusters of the coordinates v: split where neighbours are more than tol apart, and
    inside a cluster at a density valley below `valley` of both peaks beside it that lie more
    than tol apart: a few stray detections between two rows would otherwise chain them into one."""
    order = np.argsort(v)
    vs = v[order]
    breaks = list(np.nonzero(np.diff(vs) > tol)[0] + 1)
    bw = tol / 4
    for lo, hi in zip([0] + breaks, breaks + [len(vs)]):
        seg = vs[lo:hi]
        if len(seg) < 3 or seg[-1] - seg[0] <= 2 * tol:
            continue
        grid = np.arange(seg[0], seg[-1] + bw / 4, bw / 4)
        dens = _density(seg, np.ones(len(seg)), grid, bw)
        left = np.maximum.accumulate(dens)
        right = np.maximum.accumulate(dens[::-1])[::-1]
        idx = np.arange(len(dens))
        ia = np.maximum.accumulate(np.where(dens >= left, idx, 0))  # where the highest peak so far is
        ib = np.minimum.accumulate(np.where(dens >= right, idx, len(dens))[::-1])[::-1]
        mn = np.nonzero((dens[1:-1] <= dens[:-2]) & (dens[1:-1] < dens[2:]))[0] + 1
        for k in mn:
            if dens[k] < valley * min(left[k], right[k]) and grid[ib[k]] - grid[ia[k]] > tol:
                breaks.append(lo + int(np.searchsorted(seg, grid[k])))
    breaks = sorted(set(breaks))
    labels = np.zeros(len(v), int)
    groups = np.split(np.arange(len(v)), breaks)
    for gi, g in enumerate(groups):
        labels[order[g]] = gi
    centres = np.array([np.median(vs[g]) for g in groups])
    counts = np.array([len(g) for g in groups])
    return labels, centres, counts


def _transition(g, r1, r2, dpv, lp):
    """Cost and lines advanced for the gap g from a row in slot r1 to the next row in slot r2."""
    sd, sl = 0.18 * dpv, 0.06 * lp  # line pitch varies from line to line by well under 6 %
    best, bm = np.inf, 0
    if r2 > r1:
        best = ((g - (r2 - r1) * dpv) / sd) ** 2
    m = max(1, int(round((g - (r2 - r1) * dpv) / lp)))
    for mm in (m, m + 1):
        c = ((g - mm * lp - (r2 - r1) * dpv) / sl) ** 2 + 0.5 * (mm - 1)
        if c < best:
            best, bm = c, mm
    return best, bm


def _viterbi_rows(centres, dpv, lp, counts=None, skip_cost_per_dot: float = 2.0, lookback: int = 4):
    """Label each row cluster (line, slot 0-2) with the cheapest consistent sequence.

    A row may be skipped (left unlabelled) at a cost that grows with its number of dots, so a
    row of a few stray detections between two lines does not shift the labels of what follows.
    Returns (lines, slots, cost) with -1 for skipped rows.
    """
    n = len(centres)
    counts = np.ones(n) if counts is None else np.asarray(counts, float)
    skip = skip_cost_per_dot * counts
    before = np.concatenate([[0.0], np.cumsum(skip)])  # before[k] = cost of skipping rows < k
    cost = np.full((n, 3), np.inf)
    back = np.full((n, 3, 3), -1)  # previous row, previous slot, lines advanced
    for k in range(n):
        cost[k, :] = before[k]  # the sequence may start here
        for j in range(max(0, k - lookback), k):
            g = centres[k] - centres[j]
            between = before[k] - before[j + 1]
            for r2 in range(3):
                for r1 in range(3):
                    if not np.isfinite(cost[j, r1]):
                        continue
                    c, m = _transition(g, r1, r2, dpv, lp)
                    tot = cost[j, r1] + c + between
                    if tot < cost[k, r2]:
                        cost[k, r2] = tot
                        back[k, r2] = (j, r1, m)
    total = cost + (before[-1] - before[1:])[:, None]  # skip everything after the last labelled row
    k, sl = np.unravel_index(np.argmin(total), total.shape)
    lines = np.full(n, -1)
    slots = np.full(n, -1)
    chain = []
    while k >= 0:
        chain.append((k, sl))
        j, r1, m = back[k, sl]
        if j < 0:
            break
        chain[-1] = (k, sl, m)
        k, sl = j, r1
    line = 0
    for item in reversed(chain):
        k, sl = item[0], item[1]
        if len(item) == 3:
            line += item[2]
        lines[k], slots[k] = line, sl
    return lines, slots, float(total.min())


def fit_lattice(xy_mm: np.ndarray, prior: LatticePrior | None = None) -> tuple[pd.DataFrame, LatticeFit]:
    """Assign (line, cell, dot) to every dot. Returns (assignments, fit)."""
    from scipy.optimize import least_squares
    from scipy.spatial import cKDTree

    prior = prior or LatticePrior()
    pts = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    if n == 0:
        raise InspectionFailed("no dots found on the sheet")
    if n < 6:
        raise InspectionFailed(f"only {n} dots found: too few to fit a braille lattice (need 6 or more)")
    tree = cKDTree(pts)
    dist, idx = tree.query(pts, k=min(9, n))
    nn = dist[:, 1]
    lo, hi = prior.dot_pitch_mm
    nn_ok = nn[(nn >= lo * 0.8) & (nn <= hi * 1.2)]
    if len(nn_ok) < 3:
        raise InspectionFailed("the dots do not form a braille lattice (no neighbours at a dot pitch of "
                               f"{lo}-{hi} mm)")
    dp0 = float(np.median(nn_ok))
    # rotation: 4-fold mean of neighbour directions at about one dot pitch
    i_idx = np.repeat(np.arange(n), dist.shape[1] - 1)
    j_idx = idx[:, 1:].ravel()
    dd = dist[:, 1:].ravel()
    sel = (dd > 0.75 * dp0) & (dd < 1.3 * dp0) & (j_idx < n)
    vec = pts[j_idx[sel]] - pts[i_idx[sel]]
    ang = np.arctan2(vec[:, 1], vec[:, 0])
    theta = float(np.angle(np.exp(4j * ang).sum()) / 4)
    # Refine over long baselines: the angle at which the dots' y coordinates pile up into the
    # sharpest rows. Neighbour directions alone are short baselines (one dot pitch), biased by
    # pixel-quantised centres: on a 200 dpi scan a 0.8 deg skew is 0.3 px per dot pitch.
    theta = _sharpest_rows(pts, theta)
    c, s = np.cos(theta), np.sin(theta)
    uv = pts @ np.array([[c, -s], [s, c]])  # rotate by -theta
    du = uv[j_idx[sel], 0] - uv[i_idx[sel], 0]
    dv = uv[j_idx[sel], 1] - uv[i_idx[sel], 1]
    hsel = np.abs(dv) < 0.3 * dp0
    vsel = np.abs(du) < 0.3 * dp0
    # the mode, not the median: neighbours across the gap between cells (cell pitch - dot pitch)
    # and stray detections would pull a median
    dph = (_kde_mode(np.abs(du[hsel]), np.ones(int(hsel.sum())), lo, hi, bandwidth=0.05) if hsel.sum() >= 2 else None) or dp0
    dpv = (_kde_mode(np.abs(dv[vsel]), np.ones(int(vsel.sum())), lo, hi, bandwidth=0.05) if vsel.sum() >= 2 else None) or dp0
    # rows and lines
    row_label, row_v, row_n = _rows(uv[:, 1], 0.4 * dpv)
    diffs, wts = [], []
    for a in range(len(row_v)):
        d = row_v[a + 1:] - row_v[a]
        diffs.append(d)
        wts.append(row_n[a] * row_n[a + 1:])
    diffs = np.concatenate(diffs) if diffs else np.zeros(0)
    wts = np.concatenate(wts) if wts else np.zeros(0)
    # the line pitch: row-to-row distances pile up at Lp (same row slot: three pairs per pair of
    # lines) and at Lp - Dp and Lp + Dp (two pairs each). A comb D(L) + (D(L - Dp) + D(L + Dp)) / 2
    # over their density peaks at Lp, where the density's own maximum may sit on a side peak.
    # The gap between one line's last row and the next line's first row is wider than a dot pitch,
    # or the lines would read as one: the standards in profiles/ leave 2.0-2.3 dot pitches, DSBI's
    # hand-embossed pages 1.6. Without this floor, lines exactly 4 dot pitches apart (rows on one
    # regular grid, every 4th row empty) also fit a line pitch of 3 dot pitches (DSBI OPD+1).
    lp_range = (max(prior.line_pitch_mm[0], 3.3 * dpv), prior.line_pitch_mm[1])
    lp = _comb_line_pitch(diffs, wts, dpv, lp_range) if len(diffs) and lp_range[0] < lp_range[1] else None
    if lp is None:
        lp = prior.nominal_line_pitch_mm
    # rows of a few stray detections (stains, fibres) would break the row sequence: the labelling
    # may skip rows, at a cost per dot; a skipped row joins a labelled row within 0.4 dot pitch,
    # or stays unassigned
    line_of_row, slot_of_row, _ = _viterbi_rows(row_v, dpv, lp, counts=row_n)
    lab_idx = np.nonzero(line_of_row >= 0)[0]
    for k in np.nonzero(line_of_row < 0)[0]:
        if not len(lab_idx):
            break
        j = lab_idx[np.argmin(np.abs(row_v[lab_idx] - row_v[k]))]
        if abs(row_v[j] - row_v[k]) < 0.4 * dpv:
            line_of_row[k], slot_of_row[k] = line_of_row[j], slot_of_row[j]
    line = line_of_row[row_label]
    row = slot_of_row[row_label]
    stray = line < 0
    if stray.all():
        raise InspectionFailed("the dots do not form braille lines")
    n_all = n
    keep_idx = np.nonzero(~stray)[0]
    pts, uv, line, row, row_label = pts[keep_idx], uv[keep_idx], line[keep_idx], row[keep_idx], row_label[keep_idx]
    n = len(pts)
    # columns and cells: x distances within the same line and row
    key = line * 3 + row
    du_list = []
    for k in np.unique(key):
        xs = np.sort(uv[key == k, 0])
        if len(xs) > 1:
            d = (xs[None, :] - xs[:, None])[np.triu_indices(len(xs), 1)]
            du_list.append(d)
    du_all = np.concatenate(du_list) if du_list else np.zeros(0)
    cp = _kde_mode(du_all, np.ones_like(du_all), *prior.cell_pitch_mm) if len(du_all) else None
    if cp is None:
        cp = prior.nominal_cell_pitch_mm
    # the columns' phase, and their shear: on some scans the columns are not quite perpendicular
    # to the rows (DSBI M+3: a phase smeared over the page picked the wrong column of each cell)
    v_mid = uv[:, 1] - np.median(uv[:, 1])
    phi, shear = _column_phase(uv[:, 0], v_mid, cp, dph)
    u = uv[:, 0] - v_mid * shear
    for _ in range(3):
        r0 = np.mod(u - phi + cp / 2, cp) - cp / 2
        r1 = np.mod(u - phi - dph + cp / 2, cp) - cp / 2
        col = (np.abs(r1) < np.abs(r0)).astype(int)
        cell = np.round((u - phi - col * dph) / cp).astype(int)
        # phase and cell pitch by least squares; the dot pitch stays at its mode (a joint fit
        # can slide dots between the two column slots and drift)
        A = np.stack([np.ones(n), cell], 1)
        sol, *_ = np.linalg.lstsq(A, u - col * dph, rcond=None)
        phi, cp = float(sol[0]), float(sol[1])
    u_res = u - (phi + cell * cp + col * dph)
    v_res = uv[:, 1] - row_v[row_label]
    quality = float(np.mean((np.abs(u_res) < 0.3) & (np.abs(v_res) < 0.3)))
    if quality < prior.min_quality:
        raise InspectionFailed(f"the {n_all} dots do not form a braille lattice (only {quality:.0%} of them on its "
                               f"rows and cell columns, {prior.min_quality:.0%} needed)")
    cell = cell - cell.min()
    line = line - line.min()
    dot = col * 3 + row + 1
    # global robust fit of the ideal lattice
    def model(p):
        ox, oy, t, cpp, dh, lpp, dv_ = p
        uu = cell * cpp + col * dh
        vv = line * lpp + row * dv_
        ct, st = np.cos(t), np.sin(t)
        return np.concatenate([ox + ct * uu - st * vv - pts[:, 0], oy + st * uu + ct * vv - pts[:, 1]])

    v0 = np.median(uv[:, 1] - line * lp - row * dpv)
    u0 = np.median(u - cell * cp - col * dph)
    o = np.array([c * u0 - s * v0, s * u0 + c * v0])
    p0 = np.array([o[0], o[1], theta, cp, dph, lp, dpv])
    fit = least_squares(model, p0, loss="soft_l1", f_scale=0.05, x_scale=[1, 1, 0.001, 0.01, 0.01, 0.01, 0.01])
    # a pitch no pair of dots spans (one line, one cell, one column or one row) is not determined
    # by the fit: it keeps its first estimate for the ideal sites and is reported as unknown
    spans = [True, True, True, cell.max() > 0, (col > 0).any(), line.max() > 0, (row > 0).any()]
    ox, oy, t, cp, dph, lp, dpv = np.where(spans, fit.x, p0)
    lat = LatticeFit(np.array([ox, oy]), float(np.degrees(t)), float(dph), float(dpv), float(cp), float(lp),
                     int(line.max()) + 1, int(cell.max()) + 1, quality=quality,
                     undetermined=[k for k, ok in zip(("cell_pitch_mm", "dot_pitch_h_mm", "line_pitch_mm",
                                                      "dot_pitch_v_mm"), spans[3:]) if not ok])
    ideal = lat.ideal(line, cell, dot)
    out = pd.DataFrame({"line": np.full(n_all, -1), "cell": np.full(n_all, -1), "dot": np.full(n_all, -1),
                        "deviation_mm": np.full(n_all, np.nan)})
    out.loc[keep_idx, "line"] = line
    out.loc[keep_idx, "cell"] = cell
    out.loc[keep_idx, "dot"] = dot
    out.loc[keep_idx, "deviation_mm"] = np.hypot(*(pts - ideal).T)
    lat.unassigned = int(n_all - n)
    # a detection far from where its own line's neighbours put its site (a stain or fibre the rows
    # took in) is no braille dot of this lattice: it stays in the table, unassigned. Its line's
    # neighbours, not the global fit: on real sheets lines and cells wander by 0.5 mm and more.
    local = _local_deviation(line, cell, col, row, lat.to_sheet(pts), lat.cell_pitch_mm)
    far = np.nonzero(local > prior.stray_mm)[0]
    if len(far):
        out.loc[keep_idx[far], ["line", "cell", "dot"]] = -1
        lat.unassigned += int(len(far))
    # two dots on one lattice site: the one farther from the site is not assigned
    dup = out.duplicated(["line", "cell", "dot"], keep=False) & (out["line"] >= 0)
    if dup.any():
        worst = out[dup].sort_values("deviation_mm").duplicated(["line", "cell", "dot"], keep="first")
        bad = worst[worst].index
        out.loc[bad, ["line", "cell", "dot"]] = -1
        lat.unassigned += int(len(bad))
    if lat.cell_pitch_mm <= lat.dot_pitch_h_mm * 1.2:
        raise BrailleCheckError("the fitted cell pitch is not larger than the dot pitch: not a braille lattice")
    return out, lat


def _column_phase(u, v, cp, dph, bandwidth=0.15, max_shear_deg=1.5, step_deg=0.05, bin_mm=0.02):
    """Phase of the cells' first column (u mod cp) and the columns' shear (du/dv), as the maximum
    over both of sum_i k(u_i - v_i * shear - phase), k a pair of circular Gaussians a dot pitch
    apart. Per shear: a histogram of u mod cp, circularly correlated with k by FFT."""
    nb = max(8, int(round(cp / bin_mm)))
    b = cp / nb
    x = np.arange(nb) * b

    def circ(d):
        d = np.mod(d + cp / 2, cp) - cp / 2
        return np.exp(-0.5 * (d / bandwidth) ** 2)

    K = np.conj(np.fft.rfft(circ(x) + circ(x - dph)))
    shears = np.tan(np.radians(np.arange(-round(max_shear_deg / step_deg), round(max_shear_deg / step_deg) + 1) * step_deg))
    scores, phases = np.zeros(len(shears)), np.zeros(len(shears))
    for i, sh in enumerate(shears):
        h = np.bincount((np.mod(u - v * sh, cp) / b).astype(int) % nb, minlength=nb)
        score = np.fft.irfft(np.fft.rfft(h) * K, nb)
        k = int(np.argmax(score))
        scores[i], phases[i] = score[k], (k + 0.5) * b
    i = int(np.argmax(scores))
    zero = len(shears) // 2
    if scores[zero] >= 0.99 * scores[i]:  # shear only where it clearly sharpens the columns
        i = zero
    return float(phases[i]), float(shears[i])


def _local_deviation(line, cell, col, row, uv, cp, reach_cells: int = 4) -> np.ndarray:
    """Distance (mm) of each dot from the position its own line's neighbours within `reach_cells`
    cells predict: the median over neighbours in the same column slot of u_j + (cell_i - cell_j) cp
    across, and over neighbours in the same row of v_j down. NaN with no such neighbours."""
    out = np.full(len(line), np.nan)
    order = np.argsort(line, kind="stable")
    bounds = np.flatnonzero(np.diff(line[order])) + 1
    for idx in np.split(order, bounds):
        if len(idx) < 2:
            continue
        dc = cell[idx][:, None] - cell[idx][None, :]
        near = (np.abs(dc) <= reach_cells) & ~np.eye(len(idx), dtype=bool)
        same_col = near & (col[idx][:, None] == col[idx][None, :])
        same_row = near & (row[idx][:, None] == row[idx][None, :])
        pu = np.where(same_col, uv[idx, 0][None, :] + dc * cp, np.nan)
        pv = np.where(same_row, uv[idx, 1][None, :], np.nan)
        ok = same_col.any(1) & same_row.any(1)
        if not ok.any():
            continue
        mu = np.nanmedian(pu[ok], axis=1)
        mv = np.nanmedian(pv[ok], axis=1)
        out[idx[ok]] = np.hypot(uv[idx[ok], 0] - mu, uv[idx[ok], 1] - mv)
    return out


def _turn(xy: np.ndarray, quarter_turns: int) -> np.ndarray:
    """Turn plane points by -90 deg per quarter turn (y down: counter-clockwise on the image)."""
    a = -np.pi / 2 * quarter_turns
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.asarray(xy) @ R.T


def fit_oriented(xy_mm: np.ndarray, prior: LatticePrior | None = None, orientation: str = "auto"):
    """fit_lattice for a sheet that may lie turned by 90, 180 or 270 deg.

    A braille cell is 2 dots wide and 3 tall and lines are further apart than cells,
    so of the two axis choices the right one puts more dots on a row and on a cell
    column (LatticeFit.quality). Upside down is told from the dots themselves: in
    braille text the top row (dots 1, 4) is used more than the bottom row (dots 3, 6),
    and lines start together at the left margin and end raggedly. `orientation` may
    force 0, 90, 180 or 270.
    Returns (assignments, fit, turned_xy, rotation_deg, how).
    """
    if orientation not in ("auto", "0", "90", "180", "270"):
        raise BrailleCheckError(f"--orientation {orientation}: use auto, 0, 90, 180 or 270")
    if orientation != "auto":
        k = int(orientation) // 90
        xy = _turn(xy_mm, k)
        out, fit = fit_lattice(xy, prior)
        return out, fit, xy, 90 * k, "given"
    best, failed = None, None
    for k in (0, 1):
        xy = _turn(xy_mm, k)
        try:
            out, fit = fit_lattice(xy, prior)
        except InspectionFailed as exc:  # may still fit turned by 90 deg
            failed = failed or exc
            continue
        except BrailleCheckError:
            continue
        # how many dots sit on a row and a cell column; how closely the lattice fits; a braille
        # cell's dot pitch is the same across and down (a turned reading of a perfect lattice also
        # puts every dot on a row and column, but with unequal pitches and larger deviations)
        score = -(fit.quality - float(np.nanmedian(out["deviation_mm"])) - abs(fit.dot_pitch_h_mm - fit.dot_pitch_v_mm))
        if best is None or score < best[0]:
            best = (score, k, out, fit, xy)
    if best is None:
        if failed is not None:
            raise failed
        raise BrailleCheckError("the dots do not form a braille lattice in any orientation")
    _, k, out, fit, xy = best
    a = out[out["line"] >= 0]
    top = int(a["dot"].isin([1, 4]).sum())
    bottom = int(a["dot"].isin([3, 6]).sum())
    first = a.groupby("line")["cell"].min()
    last = a.groupby("line")["cell"].max()
    left_aligned = float(first.std() if len(first) > 1 else 0.0) <= float(last.std() if len(last) > 1 else 0.0)
    upside_down = bottom > 1.15 * top or (bottom > top and not left_aligned)
    how = (f"top row {top} dots, bottom row {bottom}; lines {'start' if left_aligned else 'end'} together")
    if upside_down:
        k += 2
        xy = _turn(xy_mm, k)
        out, fit = fit_lattice(xy, prior)
    return out, fit, xy, 90 * (k % 4), how

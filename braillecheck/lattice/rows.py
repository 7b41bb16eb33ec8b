"""Lattice stage 2: dot rows, the line pitch, and each row's line and slot (0-2) in its cell."""

from __future__ import annotations

import numpy as np

from ..errors import InspectionFailed
from .density import density


def cluster_rows(v: np.ndarray, tol: float, valley: float = 0.1):
    """Row clusters of the coordinates `v` (mm across the lines).

    Split where neighbours are more than `tol` apart, and inside a cluster at a density valley
    below `valley` of both peaks beside it that lie more than `tol` apart: a few stray detections
    between two rows would otherwise chain them into one.

    Returns
    -------
    labels : numpy.ndarray
        (N,) row index of each value, rows in increasing v.
    centres : numpy.ndarray
        Median v of each row.
    counts : numpy.ndarray
        Values in each row.
    """
    order = np.argsort(v)
    vs = v[order]
    breaks = list(np.nonzero(np.diff(vs) > tol)[0] + 1)
    bw = tol / 4
    for lo, hi in zip([0] + breaks, breaks + [len(vs)], strict=True):
        seg = vs[lo:hi]
        if len(seg) < 3 or seg[-1] - seg[0] <= 2 * tol:
            continue
        grid = np.arange(seg[0], seg[-1] + bw / 4, bw / 4)
        dens = density(seg, np.ones(len(seg)), grid, bw)
        left = np.maximum.accumulate(dens)
        right = np.maximum.accumulate(dens[::-1])[::-1]
        idx = np.arange(len(dens))
        ia = np.maximum.accumulate(np.where(dens >= left, idx, 0))  # where the highest peak so far is
        ib = np.minimum.accumulate(np.where(dens >= right, idx, len(dens))[::-1])[::-1]
        minima = np.nonzero((dens[1:-1] <= dens[:-2]) & (dens[1:-1] < dens[2:]))[0] + 1
        for k in minima:
            if dens[k] < valley * min(left[k], right[k]) and grid[ib[k]] - grid[ia[k]] > tol:
                breaks.append(lo + int(np.searchsorted(seg, grid[k])))
    breaks = sorted(set(breaks))
    # the rows are runs of the sorted values: each row's median is its middle value (or the mean of
    # the two middle ones), as np.median gives it, bit for bit
    starts = np.array([0] + breaks, int)
    counts = np.diff(np.append(starts, len(vs)))
    labels = np.zeros(len(v), int)
    labels[order] = np.repeat(np.arange(len(starts)), counts)
    lo, hi = vs[starts + (counts - 1) // 2], vs[starts + counts // 2]
    centres = np.where(counts % 2 == 1, lo, (lo + hi) / 2)
    return labels, centres, counts


#: a comb peak one dot pitch from the highest that scores at least this share of it is as likely
#: the line pitch: full rows give the side peak 4/5 of the true one (3 + (2 + 2) / 2 against
#: 2 + (3 + 1) / 2), so only lines with rows missing come this close (two-line labels whose
#: second line has no top row: 'ROOM/101' 0.99, 'ROOM/;9,' 0.89)
COMB_TIE = 0.85
#: ... and only where the rows are a two-line label's (at most this many)
TIE_MAX_ROWS = 6


def comb_line_pitch(diffs_mm, weights, dot_pitch_v_mm: float, range_mm: tuple, bandwidth: float = 0.1,
                    step: float = 0.01, nominal_mm: float | None = None):
    """The line pitch (mm) from row-to-row distances, or None.

    Row-to-row distances pile up at Lp (same row slot: three pairs per pair of lines) and at
    Lp - Dp and Lp + Dp (two pairs each). A comb D(L) + (D(L - Dp) + D(L + Dp)) / 2 over their
    weighted density peaks at Lp, where the density's own maximum may sit on a side peak.

    A few lines whose rows are not all used leave the comb undecided between Lp and Lp +- Dp
    (a two-line label whose second line has no top-row dots: its rows sit one dot pitch lower, and
    Lp + Dp scores as high as Lp). Of peaks one dot pitch apart that score within
    :data:`COMB_TIE` of the highest, the one nearest `nominal_mm` (the standard's) is taken.
    """
    lo, hi = range_mm
    grid = np.arange(lo, hi + step, step)
    d = np.asarray(diffs_mm, float)
    w = np.asarray(weights, float)
    near = (d > lo - dot_pitch_v_mm - 0.5) & (d < hi + dot_pitch_v_mm + 0.5)
    if not near.any():
        return None
    d, w = d[near], w[near]
    score = density(d, w, grid, bandwidth) + 0.5 * (density(d, w, grid - dot_pitch_v_mm, bandwidth) +
                                                    density(d, w, grid + dot_pitch_v_mm, bandwidth))
    if score.max() <= 0:
        return None
    best = int(np.argmax(score))
    if nominal_mm is None:
        return float(grid[best])
    pick = best
    for side in (-1, 1):
        near_side = np.abs(grid - (grid[best] + side * dot_pitch_v_mm)) <= 0.3 * dot_pitch_v_mm
        if not near_side.any():
            continue
        k = int(np.flatnonzero(near_side)[np.argmax(score[near_side])])
        if (score[k] >= COMB_TIE * score[best] and 0 < k < len(grid) - 1
                and abs(grid[k] - nominal_mm) < abs(grid[pick] - nominal_mm)):
            pick = k
    return float(grid[pick])


def line_pitch(row_v_mm: np.ndarray, row_counts: np.ndarray, dot_pitch_v_mm: float, prior) -> float:
    """The line pitch (mm) from the rows (:func:`comb_line_pitch`); the prior's nominal one if none fits.

    The gap between one line's last row and the next line's first row is wider than a dot pitch,
    or the lines would read as one: the search starts at 3.3 dot pitches (without this floor,
    lines exactly 4 dot pitches apart, rows on one regular grid with every 4th row empty, also fit
    a line pitch of 3 dot pitches).
    """
    diffs, weights = [], []
    for a in range(len(row_v_mm)):
        diffs.append(row_v_mm[a + 1:] - row_v_mm[a])
        weights.append(row_counts[a] * row_counts[a + 1:])
    diffs = np.concatenate(diffs) if diffs else np.zeros(0)
    weights = np.concatenate(weights) if weights else np.zeros(0)
    search_mm = (max(prior.line_pitch_mm[0], 3.3 * dot_pitch_v_mm), prior.line_pitch_mm[1])
    # (the tie to the nominal only for a label of two lines, at most six rows: on a page the comb decides, and the
    # nominal's pull made a turned page's columns read as well as its lines: tests/test_follow's orientation)
    nominal = prior.nominal_line_pitch_mm if len(row_v_mm) <= TIE_MAX_ROWS else None
    found = (comb_line_pitch(diffs, weights, dot_pitch_v_mm, search_mm, nominal_mm=nominal)
             if len(diffs) and search_mm[0] < search_mm[1] else None)
    return prior.nominal_line_pitch_mm if found is None else found


def transition(gap_mm: float, slot_from: int, slot_to: int, dot_pitch_v_mm: float, line_pitch_mm: float):
    """Cost and lines advanced for the gap from a row in `slot_from` to the next row in `slot_to`."""
    sd_mm, sl_mm = 0.18 * dot_pitch_v_mm, 0.06 * line_pitch_mm  # line pitch varies from line to line by well under 6 %
    best, best_lines = np.inf, 0
    if slot_to > slot_from:
        best = ((gap_mm - (slot_to - slot_from) * dot_pitch_v_mm) / sd_mm) ** 2
    m = max(1, int(round((gap_mm - (slot_to - slot_from) * dot_pitch_v_mm) / line_pitch_mm)))
    for lines in (m, m + 1):
        c = ((gap_mm - lines * line_pitch_mm - (slot_to - slot_from) * dot_pitch_v_mm) / sl_mm) ** 2 + 0.5 * (lines - 1)
        if c < best:
            best, best_lines = c, lines
    return best, best_lines


def _transitions(gap_mm: np.ndarray, dot_pitch_v_mm: float, line_pitch_mm: float):
    """:func:`transition` for the gaps `gap_mm` (J,) and every slot pair: cost and lines advanced,
    (J, 3, 3) indexed [gap, slot_from, slot_to]; the same operations in the same order (a square
    may differ in the last bit: x * x here, the C library's pow there)."""
    sd_mm, sl_mm = 0.18 * dot_pitch_v_mm, 0.06 * line_pitch_mm
    d = (np.arange(3)[None, :] - np.arange(3)[:, None])[None, :, :]  # slot_to - slot_from
    gap = np.asarray(gap_mm, dtype=np.float64)[:, None, None]
    rest = gap - d * dot_pitch_v_mm
    best = np.where(d > 0, (rest / sd_mm) ** 2, np.inf)
    best_lines = np.zeros(best.shape, int)
    m = np.maximum(1, np.rint(rest / line_pitch_mm)).astype(int)
    for lines in (m, m + 1):
        c = ((gap - lines * line_pitch_mm - d * dot_pitch_v_mm) / sl_mm) ** 2 + 0.5 * (lines - 1)
        better = c < best
        best = np.where(better, c, best)
        best_lines = np.where(better, lines, best_lines)
    return best, best_lines


def viterbi_rows(centres_mm, dot_pitch_v_mm: float, line_pitch_mm: float, counts=None,
                 skip_cost_per_dot: float = 2.0, lookback: int = 4):
    """Label each row cluster (line, slot 0-2) with the cheapest consistent sequence.

    A row may be skipped (left unlabelled) at a cost that grows with its number of dots, so a
    row of a few stray detections between two lines does not shift the labels of what follows.
    Returns (lines, slots, cost) with -1 for skipped rows.
    """
    n = len(centres_mm)
    counts = np.ones(n) if counts is None else np.asarray(counts, float)
    skip = skip_cost_per_dot * counts
    before = np.concatenate([[0.0], np.cumsum(skip)])  # before[k] = cost of skipping rows < k
    centres_mm = np.asarray(centres_mm, dtype=np.float64)
    cost = np.full((n, 3), np.inf)
    back = np.full((n, 3, 3), -1)  # previous row, previous slot, lines advanced
    # the transitions of every row from its `lookback` previous rows depend on the gaps alone: all at once
    # (elementwise, the same values as row by row), each row's the slice of its previous rows
    prev = np.arange(n)[:, None] - np.arange(lookback, 0, -1)[None, :]  # (n, lookback), earliest first
    c_all, m_all = _transitions((centres_mm[:, None] - centres_mm[np.maximum(prev, 0)]).ravel(), dot_pitch_v_mm,
                                line_pitch_mm)
    c_all, m_all = c_all.reshape(n, lookback, 3, 3), m_all.reshape(n, lookback, 3, 3)
    for k in range(n):
        cost[k, :] = before[k]  # the sequence may start here
        rows = np.arange(max(0, k - lookback), k)
        if not len(rows):
            continue
        # every (previous row j, its slot r1) -> (row k, slot r2) at once: transition()'s costs with
        # the same arithmetic, and of equal totals the first in (j, r1) order, as a loop would take
        c, m = c_all[k, lookback - len(rows):], m_all[k, lookback - len(rows):]
        total = (cost[rows][:, :, None] + c) + (before[k] - before[rows + 1])[:, None, None]  # (j, r1, r2)
        t = total.reshape(-1, 3)  # (j, r1) in order, per r2: the first of equal totals
        i = np.argmin(t, 0)
        best = t[i, np.arange(3)]
        better = best < cost[k]
        if better.any():
            cost[k, better] = best[better]
            r2 = np.flatnonzero(better)
            back[k, r2, 0], back[k, r2, 1], back[k, r2, 2] = rows[i[r2] // 3], i[r2] % 3, m[i[r2] // 3, i[r2] % 3, r2]
    total = cost + (before[-1] - before[1:])[:, None]  # skip everything after the last labelled row
    k, slot = np.unravel_index(np.argmin(total), total.shape)
    lines = np.full(n, -1)
    slots = np.full(n, -1)
    chain = []
    while k >= 0:
        chain.append((k, slot))
        j, r1, m = back[k, slot]
        if j < 0:
            break
        chain[-1] = (k, slot, m)
        k, slot = j, r1
    line = 0
    for item in reversed(chain):
        k, slot = item[0], item[1]
        if len(item) == 3:
            line += item[2]
        lines[k], slots[k] = line, slot
    return lines, slots, float(total.min())


def label_rows(v_mm: np.ndarray, dot_pitch_v_mm: float, prior):
    """Rows of the dots and each dot's line and slot in its cell (0-2).

    Rows are clusters of v within 0.4 dot pitch (:func:`cluster_rows`); the line pitch comes from
    them (:func:`line_pitch`); a Viterbi pass labels them (:func:`viterbi_rows`). Rows of a few
    stray detections (stains, fibres) would break the row sequence: the labelling may skip rows,
    at a cost per dot; a skipped row joins a labelled row within 0.4 dot pitch, or stays unassigned.

    Parameters
    ----------
    v_mm : numpy.ndarray
        (N,) dot coordinates across the lines, mm.
    dot_pitch_v_mm : float
        The dot pitch down a cell, mm.
    prior : LatticePrior

    Returns
    -------
    line, slot, row : numpy.ndarray
        (N,) each dot's line (-1: on no labelled row), slot 0-2, and row cluster.
    row_v_mm : numpy.ndarray
        Median v of each row cluster, mm.
    line_pitch_mm : float
    """
    row, row_v, row_n = cluster_rows(v_mm, 0.4 * dot_pitch_v_mm)
    pitch = line_pitch(row_v, row_n, dot_pitch_v_mm, prior)
    line_of_row, slot_of_row, _ = viterbi_rows(row_v, dot_pitch_v_mm, pitch, counts=row_n)
    labelled = np.nonzero(line_of_row >= 0)[0]
    for k in np.nonzero(line_of_row < 0)[0]:
        if not len(labelled):
            break
        j = labelled[np.argmin(np.abs(row_v[labelled] - row_v[k]))]
        if abs(row_v[j] - row_v[k]) < 0.4 * dot_pitch_v_mm:
            line_of_row[k], slot_of_row[k] = line_of_row[j], slot_of_row[j]
    line = line_of_row[row]
    if (line < 0).all():
        raise InspectionFailed("the dots do not form braille lines")
    return line, slot_of_row[row], row, row_v, pitch

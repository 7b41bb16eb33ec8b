"""Content check: compare the printed dots with the job sent to the embosser.

The detected lattice (line, cell, dot) is registered with the expected page: the
line and cell offset, and whether the sheet lies rotated by 180 deg, that make the
most dots agree. Every expected dot that is not printed is a `missing_dot`, every
printed dot that is not expected an `extra_dot`; a cell with either is a wrong
cell, reported with the expected and the detected character (BRF and Unicode).
When too few dots agree the sheet is reported as the wrong job instead of listing
thousands of dot errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .braille import Page, cell_to_brf, cell_to_unicode

#: where the job's dots not looked at lie (``seen.where``'s codes 0, 1, 2; ``content.outside_view``'s counts): beyond
#: the image's edge, inside the photographed paper (something over it there), beyond the paper found
WHERE = ("beyond_image", "inside_paper", "beyond_paper")
#: Below this share of agreeing dots (of the larger of the two dot counts) the sheet is the wrong job.
MIN_AGREEMENT = 0.6


@dataclass
class Registration:
    line_offset: int  # expected line = detected line + line_offset
    cell_offset: int
    rotated_180: bool
    agreement: float
    matched_dots: int


def _cells_of(dots: pd.DataFrame) -> dict:
    cells: dict = {}
    for r in dots[dots["line"] >= 0].itertuples(index=False):
        key = (int(r.line), int(r.cell))
        cells[key] = cells.get(key, 0) | (1 << (int(r.dot) - 1))
    return cells


def _flip(cells: dict) -> dict:
    """Relabel a lattice seen upside down: line and cell order reverse, dot k becomes 7 - k."""
    if not cells:
        return {}
    L = max(k[0] for k in cells)
    C = max(k[1] for k in cells)
    out = {}
    for (line_no, c), v in cells.items():
        w = 0
        for k in range(6):
            if v >> k & 1:
                w |= 1 << (5 - k)
        out[(L - line_no, C - c)] = w
    return out


def _occupancy(cells: dict, shape) -> np.ndarray:
    a = np.zeros(shape + (6,), np.float32)
    for (line_no, c), v in cells.items():
        for k in range(6):
            if v >> k & 1:
                a[line_no, c, k] = 1
    return a


def register(detected: dict, expected: Page) -> Registration:
    """Best line/cell offset and orientation: maximises the number of agreeing dots."""
    from .lazy_scipy import settled

    settled()  # (scipy.signal imports scipy's modules in its own order: not beside the preload's imports)
    from scipy.signal import fftconvolve

    exp = {(line_no, c): v for line_no, line in enumerate(expected) for c, v in enumerate(line) if v}
    n_exp = sum(bin(v).count("1") for v in exp.values())
    n_det = sum(bin(v).count("1") for v in detected.values())
    best = Registration(0, 0, False, 0.0, 0)
    if not exp or not detected:
        return best
    E = _occupancy(exp, (max(k[0] for k in exp) + 1, max(k[1] for k in exp) + 1))
    for flipped in (False, True):
        det = _flip(detected) if flipped else detected
        D = _occupancy(det, (max(k[0] for k in det) + 1, max(k[1] for k in det) + 1))
        # correlation over (line, cell) offsets, summed over the six dot channels
        corr = sum(fftconvolve(E[..., k], D[::-1, ::-1, k], mode="full") for k in range(6))
        i, j = np.unravel_index(np.argmax(corr), corr.shape)
        matched = int(round(corr[i, j]))
        if matched > best.matched_dots:
            # full-mode index (i, j) means expected (l + i - (Ld - 1)) for detected l
            best = Registration(int(i - (D.shape[0] - 1)), int(j - (D.shape[1] - 1)), flipped,
                                matched / max(n_exp, n_det), matched)
    return best


def compare(dots: pd.DataFrame, expected: Page, seen=None) -> tuple[pd.DataFrame, dict]:
    """Content violations (rows in the measurements' columns) and a summary dict.

    `seen`, if given: ``seen(line, cell, dot)`` (arrays, the sheet's own frame as in dots.csv) says which lattice
    sites were looked at (within the image and on the sheet found). A job's dot at a site not looked at is not
    missing but not checked (a sheet cut by the frame: the job's cells beyond the view's edge); it is counted in
    ``outside_view``, and the agreement is of the job's dots that were looked at. Where `seen` has a ``where``
    (the same arguments: each site's :data:`WHERE` code), ``outside_view`` counts them by where they lie.
    """
    detected = _cells_of(dots)
    reg = register(detected, expected)
    L = max(k[0] for k in detected) if detected else 0
    C = max(k[1] for k in detected) if detected else 0
    unseen: set = set()  # the job's dots (expected line, cell, dot) at sites not looked at
    places = None  # how many of them lie beyond the image's edge, inside the paper's outline, beyond the paper
    if seen is not None and detected:
        job = [(el, ec, k + 1) for el, line in enumerate(expected) for ec, v in enumerate(line)
               for k in range(6) if v >> k & 1]
        if job:
            el, ec, ed = (np.array(a) for a in zip(*job))
            sl, sc, sd = el - reg.line_offset, ec - reg.cell_offset, ed
            if reg.rotated_180:
                sl, sc, sd = L - sl, C - sc, 7 - sd
            looked = np.asarray(seen(sl, sc, sd), bool)
            det = _flip(detected) if reg.rotated_180 else detected
            # (a dot found is looked at, wherever its site: near the view's edge one may be found or not)
            found = [det.get((el - reg.line_offset, ec - reg.cell_offset), 0) >> (ed - 1) & 1 for el, ec, ed in job]
            unseen_i = [i for i in np.nonzero(~looked)[0] if not found[i]]
            unseen = {job[i] for i in unseen_i}
            if unseen_i and hasattr(seen, "where"):  # where those sites lie: the image's edge, the paper, beyond
                places = np.bincount(np.asarray(seen.where(sl[unseen_i], sc[unseen_i], sd[unseen_i])), minlength=3)
            n_exp = len(job) - len(unseen)
            n_det = sum(bin(v).count("1") for v in detected.values())
            if unseen and max(n_exp, n_det):
                reg.agreement = reg.matched_dots / max(n_exp, n_det)
    info = {"line_offset": reg.line_offset, "cell_offset": reg.cell_offset, "rotated_180": reg.rotated_180,
            "agreement": round(reg.agreement, 4), "matched_dots": reg.matched_dots}
    if unseen:
        cells = sorted({(el, ec) for el, ec, _ in unseen})
        info["outside_view"] = {"dots": len(unseen), "cells": len(cells),
                                "lines": sorted({el + 1 for el, _ in cells})}  # the job's lines, from 1
        if places is not None:
            info["outside_view"].update({k: int(v) for k, v in zip(WHERE, places)})
    cols = ["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm", "nominal_mm", "min_mm", "max_mm",
            "ok"]
    if reg.agreement < MIN_AGREEMENT:
        info.update(match=False, wrong_cells=None, cells=[])
        row = ["wrong_job", -1, -1, 0, 0, -1, -1, np.nan, np.nan, np.nan, np.nan, False]
        return pd.DataFrame([row], columns=cols), info
    det = _flip(detected) if reg.rotated_180 else detected
    ids = {}
    flipped_dots = dots[dots["line"] >= 0]
    for r in flipped_dots.itertuples(index=False):
        line_no, c, d = int(r.line), int(r.cell), int(r.dot)
        if reg.rotated_180:
            line_no, c, d = L - line_no, C - c, 7 - d
        ids[(line_no, c, d)] = int(r.dot_id)
    exp = {(line_no, c): v for line_no, line in enumerate(expected) for c, v in enumerate(line) if v}
    rows, wrong = [], []
    keys = set(exp) | {(line_no + reg.line_offset, c + reg.cell_offset) for (line_no, c) in det}
    for el, ec in sorted(keys):
        want = exp.get((el, ec), 0)
        got = det.get((el - reg.line_offset, ec - reg.cell_offset), 0)
        if want == got:
            continue
        # the sheet's own (detected) frame, as in dots.csv
        sl, sc = el - reg.line_offset, ec - reg.cell_offset
        missing = [k + 1 for k in range(6)
                   if (want >> k & 1) and not (got >> k & 1) and (el, ec, k + 1) not in unseen]
        extra = [k + 1 for k in range(6) if (got >> k & 1) and not (want >> k & 1)]
        if not missing and not extra:  # the cell's differences all at sites not looked at
            continue
        sheet_dot = (lambda d: 7 - d) if reg.rotated_180 else (lambda d: d)
        if reg.rotated_180:
            sl, sc = L - sl, C - sc
        for d in missing:
            rows.append(["missing_dot", sl, sc, sheet_dot(d), sheet_dot(d), -1, -1] + [np.nan] * 4 + [False])
        for d in extra:
            i = ids.get((el - reg.line_offset, ec - reg.cell_offset, d), -1)
            rows.append(["extra_dot", sl, sc, sheet_dot(d), sheet_dot(d), i, i] + [np.nan] * 4 + [False])
        wrong.append({"line": sl, "cell": sc, "expected_line": el, "expected_cell": ec,
                      "expected_brf": cell_to_brf(want), "expected_unicode": cell_to_unicode(want),
                      "detected_brf": cell_to_brf(got), "detected_unicode": cell_to_unicode(got),
                      "missing_dots": missing, "extra_dots": extra})
    info.update(match=True, wrong_cells=len(wrong), cells=wrong)
    return pd.DataFrame(rows, columns=cols), info

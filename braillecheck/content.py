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
#: the image's edge, inside the photographed paper (something over it there), beyond the paper found, on the lattice
#: sites the light left unread (:func:`braillecheck.unread.unread_sites`: a glare, paper at black), on those a dark
#: area hides (:func:`braillecheck.unread.hidden_sites`)
WHERE = ("beyond_image", "inside_paper", "beyond_paper", "unread", "hidden")
#: Below this share of agreeing dots (of the larger of the two dot counts) the sheet is the wrong job.
MIN_AGREEMENT = 0.6


#: what to do about cells that read as the job's mirrored (the warning's and the finding's words)
MIRRORED_ADVICE = ("the image is mirrored (a scan through film or glass, a mirrored export: flip it back and inspect "
                   "it again), or it shows the sheet's back side (inspect it with --side verso)")


def lines_out_of_step(info: dict) -> list[str]:
    """The lines out of step with the job (`info`'s ``missing_lines``, ``extra_lines``: :func:`compare`'s), in words:
    "the job's line 3 is not on the sheet", "the sheet's line 2 is the job's line 2 embossed twice"."""
    said = [f"the job's line {e['expected_line'] + 1} is not on the sheet" for e in info.get("missing_lines") or []]
    said += [f"the sheet's line {e['line'] + 1} is " + (f"the job's line {e['duplicate_of'] + 1} embossed twice"
                                                        if e.get("duplicate_of") is not None else "not in the job")
             for e in info.get("extra_lines") or []]
    return said


#: A line moved from the page's registration (a job line left out or embossed twice before it) is aligned to a job
#: line only when this share of their dots agree; a line in between with no line of the other (a line left out, or
#: one more) costs this many dots, so the alignment moves only where that explains more dots than it costs.
GAP_DOTS = 6


@dataclass
class Registration:
    line_offset: int  # expected line = detected line + line_offset
    cell_offset: int
    rotated_180: bool
    agreement: float
    matched_dots: int
    mirrored: bool = False  # the cells read mirrored (a mirrored image, or a sheet's back side)

    @property
    def orientation(self) -> int:
        """0 as read, 1 turned 180 deg, 2 mirrored left-right, 3 mirrored top-bottom (2 turned 180 deg)."""
        return int(self.rotated_180) + 2 * int(self.mirrored)


def _cells_of(dots: pd.DataFrame) -> dict:
    cells: dict = {}
    for r in dots[dots["line"] >= 0].itertuples(index=False):
        key = (int(r.line), int(r.cell))
        cells[key] = cells.get(key, 0) | (1 << (int(r.dot) - 1))
    return cells


def _site(o: int, line, cell, dot, L: int, C: int):
    """A site (line, cell, dot) in the orientation `o` (:attr:`Registration.orientation`) of a lattice whose last
    line and cell are L and C: turned 180 deg lines and cells reverse and dot k becomes 7 - k; mirrored left-right
    cells reverse and the dot columns swap (1-4, 2-5, 3-6). Each is its own inverse. Ints or arrays."""
    col, row = (dot - 1) // 3, (dot - 1) % 3
    if o & 2:  # mirrored left-right: the cells' order and the dot columns
        cell, col = C - cell, 1 - col
    if o & 1:  # turned 180 deg (after the mirror: mirrored top-bottom)
        line, cell, col, row = L - line, C - cell, 1 - col, 2 - row
    return line, cell, col * 3 + row + 1


def _orient(cells: dict, o: int) -> dict:
    """Relabel a lattice's cells into the orientation `o` (:func:`_site`)."""
    if not cells or not o:
        return dict(cells)
    L = max(k[0] for k in cells)
    C = max(k[1] for k in cells)
    bit = [_site(o, 0, 0, k + 1, 0, 0)[2] - 1 for k in range(6)]
    out = {}
    for (line_no, c), v in cells.items():
        w = 0
        for k in range(6):
            if v >> k & 1:
                w |= 1 << bit[k]
        out[_site(o, line_no, c, 1, L, C)[:2]] = w
    return out


def _occupancy(cells: dict, shape) -> np.ndarray:
    a = np.zeros(shape + (6,), np.float32)
    for (line_no, c), v in cells.items():
        for k in range(6):
            if v >> k & 1:
                a[line_no, c, k] = 1
    return a


def register(detected: dict, expected: Page) -> Registration:
    """Best line/cell offset and orientation: maximises the number of agreeing dots. The orientations tried: as
    read, turned 180 deg, and both mirrored (a mirrored image, a sheet's back side); on a tie the earlier."""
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
    for o in range(4):
        det = _orient(detected, o)
        D = _occupancy(det, (max(k[0] for k in det) + 1, max(k[1] for k in det) + 1))
        # correlation over (line, cell) offsets, summed over the six dot channels
        corr = sum(fftconvolve(E[..., k], D[::-1, ::-1, k], mode="full") for k in range(6))
        i, j = np.unravel_index(np.argmax(corr), corr.shape)
        matched = int(round(corr[i, j]))
        if matched > best.matched_dots:
            # full-mode index (i, j) means expected (l + i - (Ld - 1)) for detected l
            best = Registration(int(i - (D.shape[0] - 1)), int(j - (D.shape[1] - 1)), bool(o & 1),
                                matched / max(n_exp, n_det), matched, bool(o & 2))
    return best


def align_lines(det: dict, expected: Page, reg: Registration) -> list:
    """The sheet's lines (`det`, in the registration's orientation) aligned with the job's, in order: a monotone
    alignment (dynamic programming over the dots each pair of lines agree in, at the page's cell offset) that
    allows a job line with no sheet line (left out) and a sheet line with no job line (one more, or a line embossed
    twice). Pairs at the page's line offset are always allowed; a pair moved from it only where its lines agree
    (:data:`MIN_AGREEMENT` of their dots); each line left unpaired between paired ones costs :data:`GAP_DOTS`.

    Returns ``(job line, sheet line)`` pairs in order: both ints where the lines are compared dot by dot (before
    the first and after the last pair the page's ends, at the nearest pair's offset, either may lie beyond its
    page), ``(job line, None)`` a job line left out, ``(None, sheet line)`` a sheet line more."""
    n_exp_lines = len(expected)
    n_det_lines = max(k[0] for k in det) + 1 if det else 0
    off, coff = reg.line_offset, reg.cell_offset

    def at_page_offset():  # every line at the page's offset, the job's beyond the sheet's lines too
        return [(i + off, i) for i in range(n_det_lines)] + [(j, j - off) for j in range(n_exp_lines)
                                                              if not 0 <= j - off < n_det_lines]

    if not n_exp_lines or not n_det_lines:
        return at_page_offset()
    lo = min(0, coff)
    width = max(max((len(line) for line in expected), default=0), max(k[1] for k in det) + 1 + coff) - lo
    E = _occupancy({(j, c - lo): v for j, line in enumerate(expected) for c, v in enumerate(line)},
                   (n_exp_lines, width)).reshape(n_exp_lines, -1)
    D = _occupancy({(i, c + coff - lo): v for (i, c), v in det.items()}, (n_det_lines, width)).reshape(n_det_lines, -1)
    M = D @ E.T  # dots agreeing: sheet line i, job line j
    nD, nE = D.sum(1), E.sum(1)
    ii, jj = np.indices(M.shape)
    allowed = (jj == ii + off) | (M >= MIN_AGREEMENT * np.maximum(nD[:, None], nE[None, :]))
    S = np.zeros((n_det_lines + 1, n_exp_lines + 1))
    step = np.zeros(S.shape, np.int8)  # 0 start, 1 pair, 2 sheet line unpaired, 3 job line unpaired
    for i in range(1, n_det_lines + 1):
        for j in range(1, n_exp_lines + 1):
            cand = (S[i - 1, j - 1] + M[i - 1, j - 1] if allowed[i - 1, j - 1] else -np.inf,
                    S[i - 1, j] - GAP_DOTS, S[i, j - 1] - GAP_DOTS)
            k = int(np.argmax(cand))  # (a tie: the pair)
            S[i, j], step[i, j] = cand[k], k + 1
    # the ends are free: the best cell of the last row or column, the lines after it unpaired
    ends = [(n_det_lines, j) for j in range(n_exp_lines + 1)] + [(i, n_exp_lines) for i in range(n_det_lines)]
    i, j = max(ends, key=lambda e: (S[e], e == (n_det_lines, n_exp_lines)))
    pairs = []
    while i > 0 and j > 0 and step[i, j]:
        if step[i, j] == 1:
            pairs.append((j - 1, i - 1))
            i, j = i - 1, j - 1
        elif step[i, j] == 2:
            pairs.append((None, i - 1))
            i -= 1
        else:
            pairs.append((j - 1, None))
            j -= 1
    pairs.reverse()
    paired = [p for p in pairs if p[0] is not None and p[1] is not None]
    if not paired:  # nothing agrees anywhere: the page's offset throughout
        return at_page_offset()
    first, last = paired[0], paired[-1]
    # the page's ends beyond the first and last pair: at that pair's offset, dot by dot as before
    head = sorted({(j, j - (first[0] - first[1])) for j in range(first[0])}
                  | {(i + first[0] - first[1], i) for i in range(first[1])})
    tail = sorted({(j, j - (last[0] - last[1])) for j in range(last[0] + 1, n_exp_lines)}
                  | {(i + last[0] - last[1], i) for i in range(last[1] + 1, n_det_lines)})
    inner = pairs[pairs.index(first):pairs.index(last) + 1]
    out, gap_j, gap_i = list(head), [], []
    for p in inner + [None]:
        if p is not None and p[0] is None:
            gap_i.append(p[1])
        elif p is not None and p[1] is None:
            gap_j.append(p[0])
        else:  # a pair (or the end): the lines unpaired before it, as many of each side paired in order (a
            # changed line), the rest left out or more
            n = min(len(gap_j), len(gap_i))
            out += list(zip(gap_j[:n], gap_i[:n])) + [(j, None) for j in gap_j[n:]] + [(None, i) for i in gap_i[n:]]
            gap_j, gap_i = [], []
            if p is not None:
                out.append(p)
    return out + tail


def compare(dots: pd.DataFrame, expected: Page, seen=None) -> tuple[pd.DataFrame, dict]:
    """Content violations (rows in the measurements' columns) and a summary dict.

    `seen`, if given: ``seen(line, cell, dot)`` (arrays, the sheet's own frame as in dots.csv) says which lattice
    sites were looked at (within the image and on the sheet found). A job's dot at a site not looked at is not
    missing but not checked (a sheet cut by the frame: the job's cells beyond the view's edge); it is counted in
    ``outside_view``, and the agreement is of the job's dots that were looked at. Where `seen` has a ``where``
    (the same arguments: each site's :data:`WHERE` code), ``outside_view`` counts them by where they lie.

    The sheet's lines are aligned with the job's one by one (:func:`align_lines`): a job line left out is one
    ``missing_line`` row (its ``line`` the job's line, as the sheet has none), a line more one ``extra_line`` row
    (the sheet's line), and the lines after them compare as the job's. Cells read mirrored (a mirrored image, a
    sheet's back side) are compared un-mirrored, and said by one ``mirrored`` row.
    """
    detected = _cells_of(dots)
    reg = register(detected, expected)
    o = reg.orientation
    L = max(k[0] for k in detected) if detected else 0
    C = max(k[1] for k in detected) if detected else 0
    det = _orient(detected, o)
    coff = reg.cell_offset
    pairs = align_lines(det, expected, reg) if detected else []
    sheet_line = {j: i for j, i in pairs if j is not None and i is not None}  # job line -> sheet line (oriented)
    job_line = {i: j for j, i in pairs if j is not None and i is not None}
    n_det = sum(bin(v).count("1") for v in detected.values())
    job = [(el, ec, k + 1) for el, line in enumerate(expected) for ec, v in enumerate(line)
           for k in range(6) if v >> k & 1]
    unseen: set = set()  # the job's dots (expected line, cell, dot) at sites not looked at
    places = None  # how many of them lie beyond the image's edge, inside the paper's outline, beyond the paper
    beyond = {el for el, _, _ in job if el in sheet_line and not 0 <= sheet_line[el] <= L}  # past the sheet's lines
    if seen is not None and detected:
        on = [t for t in job if t[0] in sheet_line]  # (a job line left out between sheet lines has no site)
        if on:
            el, ec, ed = (np.array(a) for a in zip(*on))
            sl = np.array([sheet_line[e] for e in el.tolist()])
            sl, sc, sd = _site(o, sl, ec - coff, ed, L, C)
            looked = np.asarray(seen(sl, sc, sd), bool)
            # a job line past the sheet's first or last line none of whose sites were looked at lies beyond the view
            beyond = {e for e in beyond if looked[el == e].any()}
            # (a dot found is looked at, wherever its site: near the view's edge one may be found or not)
            found = [det.get((sheet_line[e], c - coff), 0) >> (d - 1) & 1 for e, c, d in on]
            unseen_i = [i for i in np.nonzero(~looked)[0] if not found[i] and on[i][0] not in beyond]
            unseen = {on[i] for i in unseen_i}
            if unseen_i and hasattr(seen, "where"):  # where those sites lie: the image's edge, the paper, beyond
                places = np.bincount(np.asarray(seen.where(sl[unseen_i], sc[unseen_i], sd[unseen_i])),
                                     minlength=len(WHERE))
    # a job line past the sheet's first or last line, where the sheet was looked at: left out (the job's last
    # line when one before it was embossed twice, or the lines after the embosser stopped)
    pairs = [(j, None if j in beyond else i) for j, i in pairs]
    for e in beyond:
        del sheet_line[e]
    matched = sum(1 for el, ec, d in job if el in sheet_line and det.get((sheet_line[el], ec - coff), 0) >> (d - 1) & 1)
    reg.matched_dots = matched
    n_exp = len(job) - len(unseen)
    reg.agreement = matched / max(n_exp, n_det, 1)
    info = {"line_offset": reg.line_offset, "cell_offset": reg.cell_offset, "rotated_180": reg.rotated_180,
            "mirrored": reg.mirrored, "agreement": round(reg.agreement, 4), "matched_dots": reg.matched_dots}
    if unseen:
        cells = sorted({(el, ec) for el, ec, _ in unseen})
        info["outside_view"] = {"dots": len(unseen), "cells": len(cells),
                                "lines": sorted({int(el) for el, _ in cells})}  # the job's lines, from 0
        if places is not None:
            info["outside_view"].update({k: int(v) for k, v in zip(WHERE, places) if k in WHERE[:3] or v})
    cols = ["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm", "nominal_mm", "min_mm", "max_mm",
            "ok"]
    if reg.agreement < MIN_AGREEMENT:
        info.update(match=False, wrong_cells=None, cells=[])
        row = ["wrong_job", -1, -1, 0, 0, -1, -1, np.nan, np.nan, np.nan, np.nan, False]
        return pd.DataFrame([row], columns=cols), info
    ids = {}
    for r in dots[dots["line"] >= 0].itertuples(index=False):
        ids[_site(o, int(r.line), int(r.cell), int(r.dot), L, C)] = int(r.dot_id)
    exp = {(line_no, c): v for line_no, line in enumerate(expected) for c, v in enumerate(line) if v}
    det_cells: dict = {}
    for (line_no, c) in det:
        det_cells.setdefault(line_no, []).append(c + coff)
    exp_cells: dict = {}
    for (line_no, c) in exp:
        exp_cells.setdefault(line_no, []).append(c)
    rows, wrong, left_out, more = [], [], [], []
    nil = [np.nan] * 4 + [False]
    if reg.mirrored:
        rows.append(["mirrored", -1, -1, 0, 0, -1, -1] + nil)
    before = None  # the sheet's line before, in the job's order
    for el, il in pairs:
        if il is None:  # a job line left out: the sheet's next lines are the job's next
            if exp_cells.get(el):
                left_out.append({"expected_line": el,
                                 "after_line": None if before is None else int(_site(o, before, 0, 1, L, C)[0])})
                rows.append(["missing_line", el, -1, 0, 0, -1, -1] + nil)
            continue
        before = il
        sl_sheet = int(_site(o, il, 0, 1, L, C)[0])
        if el is None:  # a sheet line more than the job: the same as a job line beside it (embossed twice), or not
            if not det_cells.get(il):
                continue
            twice = None
            for j in (job_line.get(il - 1), job_line.get(il + 1)):
                if j is not None and 0 <= j < len(expected):
                    got = {(il, c): v for (line_no, c), v in det.items() if line_no == il}
                    m = sum(bin(v & expected[j][c + coff]).count("1") for (_, c), v in got.items()
                            if 0 <= c + coff < len(expected[j]))
                    n = max(sum(bin(v).count("1") for v in got.values()),
                            sum(bin(v).count("1") for v in expected[j]))
                    if n and m >= MIN_AGREEMENT * n:
                        twice = j
                        break
            more.append({"line": sl_sheet, "duplicate_of": twice})
            rows.append(["extra_line", sl_sheet, -1, 0, 0, -1, -1] + nil)
            continue
        for ec in sorted(set(exp_cells.get(el, [])) | set(det_cells.get(il, []))):
            want = exp.get((el, ec), 0)
            got = det.get((il, ec - coff), 0)
            if want == got:
                continue
            # the sheet's own (detected) frame, as in dots.csv
            sl, sc, _ = _site(o, il, ec - coff, 1, L, C)
            sl, sc = int(sl), int(sc)
            missing = [k + 1 for k in range(6)
                       if (want >> k & 1) and not (got >> k & 1) and (el, ec, k + 1) not in unseen]
            extra = [k + 1 for k in range(6) if (got >> k & 1) and not (want >> k & 1)]
            if not missing and not extra:  # the cell's differences all at sites not looked at
                continue
            for d in missing:
                sd = int(_site(o, 0, 0, d, 0, 0)[2])
                rows.append(["missing_dot", sl, sc, sd, sd, -1, -1] + nil)
            for d in extra:
                sd = int(_site(o, 0, 0, d, 0, 0)[2])
                i = ids.get((il, ec - coff, d), -1)
                rows.append(["extra_dot", sl, sc, sd, sd, i, i] + nil)
            wrong.append({"line": sl, "cell": sc, "expected_line": el, "expected_cell": ec,
                          "expected_brf": cell_to_brf(want), "expected_unicode": cell_to_unicode(want),
                          "detected_brf": cell_to_brf(got), "detected_unicode": cell_to_unicode(got),
                          "missing_dots": missing, "extra_dots": extra})
    if left_out:
        info["missing_lines"] = left_out
    if more:
        info["extra_lines"] = more
    info.update(match=True, wrong_cells=len(wrong), cells=wrong)
    return pd.DataFrame(rows, columns=cols), info

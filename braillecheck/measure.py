"""Measurements: dot, cell and line pitches, dot diameters and position deviations (mm).

Every pitch is a centre-to-centre Euclidean distance on the plane between two
detected dots (not lattice sites):

* dot_horizontal: dots 1-4, 2-5, 3-6 of one cell;
* dot_vertical: dots 1-2, 2-3, 4-5, 5-6 of one cell;
* cell: the same dot number in adjacent cells (cell, cell + 1) of one line;
* line: the same dot number and cell in adjacent lines (line, line + 1);
* dot_diameter and position (distance from the fitted ideal lattice site): per dot.
"""

from __future__ import annotations

import numpy as np

from .lazy_pandas import pd

COLUMNS = ["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm", "nominal_mm", "min_mm", "max_mm", "ok"]
KINDS = ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position")
#: the content check's violation kinds (braillecheck.content, --expect): dot by dot (counted in every summary), and
#: those counted only with --expect
CONTENT_KINDS = ("missing_dot", "extra_dot", "wrong_job")
CONTENT_LINE_KINDS = ("missing_line", "extra_line", "mirrored")

_H_PAIRS = [(1, 4), (2, 5), (3, 6)]
_V_PAIRS = [(1, 2), (2, 3), (4, 5), (5, 6)]


def measure(dots: pd.DataFrame) -> pd.DataFrame:
    """Raw measurements from assigned dots (columns dot_id, line, cell, dot, plane_x_mm and
    plane_y_mm or, where present, surface_x_mm and surface_y_mm (the dots on a curled sheet's
    unrolled paper: pitches are measured along it), diameter_mm, deviation_mm). Tolerance
    columns are filled by check.apply_profile."""
    d = dots[dots["line"] >= 0]
    cx, cy = ("surface_x_mm", "surface_y_mm") if "surface_x_mm" in d.columns else ("plane_x_mm", "plane_y_mm")
    if not len(d):
        return _empty()
    # as arrays, not row by row (a table of 362 dots took 16 ms; session 24): each (line, cell, dot) one integer
    # code, the last dot of a code kept (as a dict of them would), its partners looked up by their codes
    line, cell, dot, ids = (d[c].to_numpy().astype(np.int64) for c in ("line", "cell", "dot", "dot_id"))
    x, y = d[cx].to_numpy(), d[cy].to_numpy()
    c0 = int(cell.min())
    n_cells = int(cell.max()) - c0 + 2  # (cell + 1 stays within a line's codes)
    code = (line * n_cells + cell - c0) * 8 + dot
    order = np.argsort(code, kind="stable")
    last = np.r_[code[order][1:] != code[order][:-1], True]
    keys, at = code[order][last], order[last]
    parts = []
    for kind, pairs, dl, dc in (("dot_horizontal", _H_PAIRS, 0, 0), ("dot_vertical", _V_PAIRS, 0, 0),
                                ("cell", [(k, k) for k in range(1, 7)], 0, 1),
                                ("line", [(k, k) for k in range(1, 7)], 1, 0)):
        for a, b in pairs:
            ia = at[dot[at] == a]
            want = ((line[ia] + dl) * n_cells + cell[ia] - c0 + dc) * 8 + b
            j = np.minimum(np.searchsorted(keys, want), len(keys) - 1)
            hit = keys[j] == want
            ia, ib = ia[hit], at[j[hit]]
            parts.append((kind, line[ia], cell[ia], np.full(len(ia), a), np.full(len(ia), b), ids[ia], ids[ib],
                          np.hypot(x[ib] - x[ia], y[ib] - y[ia]).astype(np.float64)))
    diameter = d["diameter_mm"].to_numpy(float)
    seen = np.flatnonzero(np.isfinite(diameter))  # NaN: the base edge could not be measured
    parts.append(("dot_diameter", line[seen], cell[seen], dot[seen], dot[seen], ids[seen], ids[seen], diameter[seen]))
    parts.append(("position", line, cell, dot, dot, ids, ids, d["deviation_mm"].to_numpy(float)))
    cols = [np.concatenate([p[k] for p in parts]) for k in range(1, 8)]
    rank = np.concatenate([np.full(len(p[1]), KINDS.index(p[0])) for p in parts])
    s = np.lexsort((cols[3], cols[2], cols[1], cols[0], rank))  # (stable)
    kinds = np.array(KINDS, dtype=object)[rank[s]]
    names = ["line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm"]
    return pd.DataFrame({"kind": kinds} | {c: v[s] for c, v in zip(names, cols, strict=True)})


def _empty() -> pd.DataFrame:
    """measure's table of no dots (the columns' types as before: value_mm of no type)."""
    out = pd.DataFrame([], columns=["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm"])
    for c in ("line", "cell", "dot_a", "dot_b", "id_a", "id_b"):
        out[c] = out[c].astype(int)
    return out

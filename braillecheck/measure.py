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
    key = {(int(li), int(ce), int(do)): (int(i), x, y)
           for li, ce, do, i, x, y in zip(d["line"], d["cell"], d["dot"], d["dot_id"], d[cx], d[cy])}
    rows = []

    def add(kind, line, cell, a, b, ka, kb):
        ia, xa, ya = ka
        ib, xb, yb = kb
        rows.append((kind, line, cell, a, b, ia, ib, float(np.hypot(xb - xa, yb - ya))))

    for (line, cell, dot), ka in sorted(key.items()):
        for a, b in _H_PAIRS:
            if dot == a and (line, cell, b) in key:
                add("dot_horizontal", line, cell, a, b, ka, key[(line, cell, b)])
        for a, b in _V_PAIRS:
            if dot == a and (line, cell, b) in key:
                add("dot_vertical", line, cell, a, b, ka, key[(line, cell, b)])
        if (line, cell + 1, dot) in key:
            add("cell", line, cell, dot, dot, ka, key[(line, cell + 1, dot)])
        if (line + 1, cell, dot) in key:
            add("line", line, cell, dot, dot, ka, key[(line + 1, cell, dot)])
    pairs = pd.DataFrame(rows, columns=["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm"])
    per_dot = []
    for r in d.itertuples(index=False):
        if np.isfinite(r.diameter_mm):  # NaN: the base edge could not be measured
            per_dot.append(("dot_diameter", int(r.line), int(r.cell), int(r.dot), int(r.dot), int(r.dot_id),
                            int(r.dot_id), float(r.diameter_mm)))
        per_dot.append(("position", int(r.line), int(r.cell), int(r.dot), int(r.dot), int(r.dot_id),
                        int(r.dot_id), float(r.deviation_mm)))
    per = pd.DataFrame(per_dot, columns=pairs.columns)
    out = pd.concat([pairs, per], ignore_index=True) if len(per) else pairs
    order = {k: i for i, k in enumerate(KINDS)}
    out["_k"] = out["kind"].map(order)
    out = out.sort_values(["_k", "line", "cell", "dot_a", "dot_b"], kind="stable").drop(columns="_k")
    for c in ("line", "cell", "dot_a", "dot_b", "id_a", "id_b"):
        out[c] = out[c].astype(int)
    return out.reset_index(drop=True)

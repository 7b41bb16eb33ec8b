"""The lattice's least squares without scipy's trust region or numpy's SVD (session 24, #17): the same answers."""

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from braillecheck.lattice.bend import _weighted_lstsq
from braillecheck.lattice.fit import robust_fit
from braillecheck.measure import measure


def _lattice(rng, n_lines=6, n_cells=20, outliers=10):
    line, cell, column, slot = (a.ravel() for a in np.meshgrid(np.arange(n_lines), np.arange(n_cells), [0, 1],
                                                               [0, 1, 2], indexing="ij"))
    t = np.radians(0.7)
    uu, vv = cell * 6.1 + column * 2.45, line * 10.2 + slot * 2.55
    pts = np.column_stack([3 + np.cos(t) * uu - np.sin(t) * vv, 5 + np.sin(t) * uu + np.cos(t) * vv])
    pts += rng.normal(0, 0.03, pts.shape)
    pts[rng.choice(len(pts), outliers, replace=False)] += rng.normal(0, 1.0, (outliers, 2))  # displaced dots
    return pts, line, cell, column, slot


def test_robust_fit_is_scipys_soft_l1_minimum():
    rng = np.random.default_rng(7)
    pts, line, cell, column, slot = _lattice(rng)
    first = (0.0, 6.0, 2.5, 10.0, 2.5)
    uv = pts.copy()
    fit = robust_fit(pts, uv, uv[:, 0], line, cell, column, slot, first)

    def residuals(p):
        ox, oy, t, cp, dh, lp, dv = p
        uu, vv = cell * cp + column * dh, line * lp + slot * dv
        return np.concatenate([ox + np.cos(t) * uu - np.sin(t) * vv - pts[:, 0],
                               oy + np.sin(t) * uu + np.cos(t) * vv - pts[:, 1]])

    ref = least_squares(residuals, [pts[0, 0], pts[0, 1], 0, 6, 2.5, 10, 2.5], loss="soft_l1", f_scale=0.05,
                        x_scale=[1, 1, 0.001, 0.01, 0.01, 0.01, 0.01], ftol=1e-14, xtol=1e-14, gtol=1e-14).x
    got = [*fit.origin_mm, np.radians(fit.rotation_deg), fit.cell_pitch_mm, fit.dot_pitch_h_mm, fit.line_pitch_mm,
           fit.dot_pitch_v_mm]
    assert np.allclose(got, ref, rtol=0, atol=1e-8)
    assert abs(fit.cell_pitch_mm - 6.1) < 0.01 and abs(fit.line_pitch_mm - 10.2) < 0.01  # the truth, not the start


def test_robust_fit_one_line_keeps_the_undetermined_pitch():
    rng = np.random.default_rng(3)
    pts, line, cell, column, slot = _lattice(rng, n_lines=1, outliers=2)
    fit = robust_fit(pts, pts, pts[:, 0], line, cell, column, slot, (0.0, 6.0, 2.5, 10.0, 2.5))
    assert fit.undetermined == ["line_pitch_mm"] and fit.line_pitch_mm == 10.0
    assert abs(fit.cell_pitch_mm - 6.1) < 0.01


def test_weighted_lstsq_is_lstsq():
    rng = np.random.default_rng(1)
    A, b, w = rng.normal(size=(800, 10)), rng.normal(size=(800, 2)), rng.random(800)
    ref = np.linalg.lstsq(A * np.sqrt(w)[:, None], b * np.sqrt(w)[:, None], rcond=None)[0]
    assert np.allclose(_weighted_lstsq(A, b, w), ref, rtol=0, atol=1e-12)
    A[:, 3] = A[:, 2]  # rank deficient: lstsq's least-norm answer, not a singular solve
    ref = np.linalg.lstsq(A * np.sqrt(w)[:, None], b * np.sqrt(w)[:, None], rcond=None)[0]
    assert np.allclose(_weighted_lstsq(A, b, w), ref, rtol=0, atol=1e-9)


def _measure_rows(dots):
    """measure's table as session 23 built it, row by row (the reference)."""
    d = dots[dots["line"] >= 0]
    key = {(int(li), int(ce), int(do)): (int(i), x, y)
           for li, ce, do, i, x, y in zip(d["line"], d["cell"], d["dot"], d["dot_id"], d["plane_x_mm"],
                                          d["plane_y_mm"])}
    rows = []
    for (li, ce, do), (ia, xa, ya) in sorted(key.items()):
        for kind, a, b, dl, dc in [("dot_horizontal", a, a + 3, 0, 0) for a in (1, 2, 3)] + \
                [("dot_vertical", a, b, 0, 0) for a, b in ((1, 2), (2, 3), (4, 5), (5, 6))] + \
                [("cell", do, do, 0, 1), ("line", do, do, 1, 0)]:
            if do == a and (li + dl, ce + dc, b) in key:
                ib, xb, yb = key[(li + dl, ce + dc, b)]
                rows.append((kind, li, ce, a, b, ia, ib, float(np.hypot(xb - xa, yb - ya))))
    for r in d.itertuples(index=False):
        if np.isfinite(r.diameter_mm):
            rows.append(("dot_diameter", r.line, r.cell, r.dot, r.dot, r.dot_id, r.dot_id, r.diameter_mm))
        rows.append(("position", r.line, r.cell, r.dot, r.dot, r.dot_id, r.dot_id, r.deviation_mm))
    order = {k: i for i, k in enumerate(("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter",
                                         "position"))}
    return sorted(rows, key=lambda r: (order[r[0]], r[1], r[2], r[3], r[4]))


def test_measure_pairs_every_neighbour_as_row_by_row():
    rng = np.random.default_rng(5)
    n = 300
    dots = pd.DataFrame({"dot_id": np.arange(n), "line": rng.integers(0, 4, n), "cell": rng.integers(0, 10, n),
                         "dot": rng.integers(1, 7, n), "plane_x_mm": rng.normal(size=n),
                         "plane_y_mm": rng.normal(size=n), "diameter_mm": np.where(rng.random(n) < 0.2, np.nan, 1.4),
                         "deviation_mm": rng.random(n)})
    dots = dots.drop_duplicates(["line", "cell", "dot"]).reset_index(drop=True)
    dots.loc[::7, "line"] = -1  # off the lattice: not measured
    got = measure(dots)
    want = _measure_rows(dots)
    assert len(got) == len(want)
    assert [tuple(r) for r in got.itertuples(index=False)] == want

"""follow.snap_sites (the sites of many lattice points at once) against known sites and a point-by-point reading."""

import numpy as np

from braillecheck.lattice.follow import snap_site, snap_sites

PITCHES = (6.0, 2.5, 10.4, 2.5)  # cell, dot across, line, dot down (mm)
TOL, NEW_TOL = 0.45 * 2.5, 0.5 * 2.5


def _one_by_one(u, v, line_v, pitches, tol, new_line_tol):
    """The rule read point by point: nearest column; a row of a placed line within tol (first of
    equals in line_v's order, then slot), else a row of a new line 1-6 line pitches from the
    nearest placed line, within new_line_tol."""
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    cs = [(round((u - c * dot_h_mm) / cell_mm), c) for c in (0, 1)]
    ru = [u - (k * cell_mm + c * dot_h_mm) for k, c in cs]
    ci = int(np.argmin(np.abs(ru)))
    best = (np.inf, None, None, None)
    for li, lv in line_v.items():
        if abs(v - lv) < line_mm:
            for sl in (0, 1, 2):
                r = abs(v - lv - sl * dot_v_mm)
                if r < best[0]:
                    best = (r, li, sl, None)
    if best[0] > tol:
        best = (np.inf, None, None, None)
        lines = sorted(line_v)
        k = int(np.argmin([abs(line_v[x] - v) for x in lines]))
        for m in (-6, -5, -4, -3, -2, -1, 1, 2, 3, 4, 5, 6):
            li = lines[k] + m
            if li in line_v:
                continue
            for sl in (0, 1, 2):
                r = abs(v - (line_v[lines[k]] + m * line_mm) - sl * dot_v_mm)
                if r <= new_line_tol and r < best[0]:
                    best = (r, li, sl, v - sl * dot_v_mm)
    if best[1] is None or abs(ru[ci]) > tol:
        return None
    return best[1], cs[ci][0], cs[ci][1], best[2], float(np.hypot(abs(ru[ci]), best[0])), best[3]


def test_points_near_their_sites_snap_to_them_and_start_the_lines_they_are_on():
    rng = np.random.default_rng(4)
    cell_mm, dot_h_mm, line_mm, dot_v_mm = PITCHES
    line_v = {-1: -10.1, 0: 0.0, 1: 10.6, 3: 31.0}  # uneven line distances; line 2 not placed yet
    n = 400
    line = rng.choice([-1, 0, 1, 3], n)
    cell, column, slot = rng.integers(-3, 20, n), rng.integers(0, 2, n), rng.integers(0, 3, n)
    noise = rng.uniform(-0.4, 0.4, (n, 2))
    uv = np.stack([cell * cell_mm + column * dot_h_mm,
                   np.array([line_v[k] for k in line]) + slot * dot_v_mm], 1) + noise
    li, ce, co, sl, r, new_v = snap_sites(uv, line_v, PITCHES, TOL, NEW_TOL)
    assert (li == line).all() and (ce == cell).all() and (co == column).all() and (sl == slot).all()
    assert np.allclose(r, np.hypot(*noise.T)) and np.isnan(new_v).all()
    # two line pitches below line 3 (lines 4 and 5 not placed): a new line, where the dot puts it
    got = snap_sites(np.array([[12.0 + 0.1, 31.0 + 2 * line_mm + dot_v_mm + 0.2]]), line_v, PITCHES, TOL, NEW_TOL)
    assert [int(a[0]) for a in got[:4]] == [5, 2, 0, 1] and np.isclose(got[5][0], 31.0 + 2 * line_mm + 0.2)
    # halfway between two cells' columns, or between line 0's last row and line 1: no site
    off = snap_sites(np.array([[4.25, 0.0], [6.0, 7.8]]), line_v, PITCHES, TOL, NEW_TOL)
    assert np.isinf(off[4]).all() and (off[0] == -1).all()


def test_many_points_at_once_read_as_one_by_one_ties_included():
    rng = np.random.default_rng(0)
    cell_mm, dot_h_mm, line_mm, dot_v_mm = PITCHES
    for trial in range(200):
        keys = rng.choice(np.arange(-8, 20), rng.integers(1, 7), replace=False)
        line_v = {int(k): float(k * line_mm + (0 if trial % 4 == 0 else rng.normal(0, 0.4))) for k in keys}
        n = 40
        u, v = rng.uniform(-30, 150, n), rng.uniform(-100, 230, n)
        # exact ties: on sites, midway between columns, rows and lines
        u[:10] = rng.integers(-5, 20, 10) * cell_mm + rng.choice([0, dot_h_mm, dot_h_mm / 2, cell_mm / 2], 10)
        v[10:25] = (np.array(list(line_v.values()))[rng.integers(0, len(keys), 15)]
                    + rng.choice([0, dot_v_mm, dot_v_mm / 2, 1.5 * dot_v_mm, line_mm, 2 * line_mm], 15))
        got = snap_sites(np.stack([u, v], 1), line_v, PITCHES, TOL, NEW_TOL)
        for i in range(n):
            want = _one_by_one(u[i], v[i], line_v, PITCHES, TOL, NEW_TOL)
            if want is None:
                assert np.isinf(got[4][i])
                continue
            assert tuple(int(a[i]) for a in got[:4]) == want[:4] and got[4][i] == want[4]
            assert (np.isnan(got[5][i]) and want[5] is None) or got[5][i] == want[5]
            assert snap_site(u[i], v[i], line_v, PITCHES, TOL, NEW_TOL, with_new=True) == want



def test_placed_dots_neighbours_are_the_kd_trees_to_the_bit():
    """follow.PlacedDots.query (every dot's distance for a few points) gives cKDTree.query's distances bit for bit
    and its neighbours in its order where their distances differ, past the last dot too (inf, len); local_affine
    with it is local_affine with the tree, on jittered dots and on an exact grid asked at points between its dots
    (equal distances: the tree's order, asked again); _nearest_mm is the root of the least sum of squares."""
    from scipy.spatial import cKDTree

    from braillecheck.lattice import follow as fo

    rng = np.random.default_rng(7)
    grid = np.stack(np.meshgrid(np.arange(40) * 2.5, np.arange(30) * 2.5), -1).reshape(-1, 2)
    jittered = grid + rng.normal(0, 0.05, grid.shape)
    for pts, q in ((jittered, jittered[rng.choice(len(grid), 12)] + rng.normal(0, 0.7, (12, 2))),
                   (grid[:80], grid[rng.choice(80, 12)] + [1.25, 0.0])):
        dots = fo.PlacedDots(pts)
        for k in (1, 5, 25, len(pts) + 3):
            d, i = dots.query(q, k)
            d_ref, i_ref = (a.reshape(12, k) for a in cKDTree(pts).query(q, k=k))
            assert np.array_equal(d, d_ref)
            # (the k nearest are one set where the k + 1 nearest's distances all differ)
            with np.errstate(invalid="ignore"):  # (inf - inf past the last dot)
                distinct = (np.diff(cKDTree(pts).query(q, k=k + 1)[0], axis=1) > 0).all(1)
            assert np.array_equal(i[distinct], i_ref[distinct])
            assert (i[:, len(pts):] == len(pts)).all()
        with_dots = fo.local_affine(q, pts, pts * 0.5, dots, with_reach=True)
        with_tree = fo.local_affine(q, pts, pts * 0.5, cKDTree(pts), with_reach=True)
        assert with_dots[1].all() and all(np.array_equal(a, b) for a, b in zip(with_dots, with_tree))
        others = pts[:20]
        ref = np.sqrt(((q[:, None, :] - others[None, :, :]) ** 2).sum(2)).min(1)
        assert np.array_equal(fo._nearest_mm(q, others), ref)
    assert np.isinf(with_dots[2]).all()  # (on the grid every point's neighbours tie: no reach kept)

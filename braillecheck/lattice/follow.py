"""Lattice stage 5: follow the lines and cells over the whole sheet, as they curve.

A rigid lattice holds on a patch of a sheet (a 40-60 mm disc), not over a curled or angled page,
whose lines bow, turn and change their pitch from top to bottom. So the rigid fit (stages 1-4)
is only the seed, on a patch; from there every dot is placed by its already placed neighbours:

* a dot near the placed ones is mapped to lattice coordinates (U along the lines, V down the
  page, mm of the seed's ideal lattice) by an affine map fitted to its nearest placed neighbours
  (a moving least-squares fit: it follows bows, turns and pitch changes that are smooth over a
  few cells and lines), and takes the nearest lattice site there, when it lies within
  `SNAP` dot pitches of it;
* this repeats outwards in waves, nearest dots first, until no further dot can be placed;
* two dots on one site: the nearer keeps it.

Each dot not placed gets a reason (:data:`REASONS`).
"""

from __future__ import annotations

import numpy as np

from ..lazy_scipy import cKDTree

#: a dot is placed when the site its neighbours predict is within this share of a dot pitch (along
#: and across the lines; sites are a dot pitch apart: 0.5 would be ambiguous); mark_strays then
#: unplaces a dot farther than stray_mm from where its own line puts it
SNAP = 0.45
#: beyond the waves' reach, a dot is placed by the page's homography within this share of a dot pitch
GLOBAL_SNAP = 0.2
#: neighbours of the local affine map
K_NEIGHBOURS = 24
#: wave radii (in dot pitches): candidates are the unplaced dots this close to a placed one
WAVES = (1.7, 2.8, 5.0, 8.0, 12.0)
#: :class:`PlacedDots` finds neighbours by every placed dot's distance while the points asked about times the
#: placed dots are at most this many (a wave's few fresh dots: no KD-tree of the placed dots built for them)
BRUTE_PAIRS = 100_000

REASONS = {
    "isolated": "no placed braille dot within 12 dot pitches (a mark away from the text)",
    "off_lattice": "more than {snap:.0%} of a dot pitch from the site its neighbours predict",
    "occupied": "a second dot on a site another dot is nearer to",
    "stray": "more than {stray} mm from the site its own line's neighbours predict",
    "not_braille": "the sheet's dots form no braille lattice here",
    "no_row": "on no braille row of the sheet's rigid lattice",
}


def site_uv(line, cell, column, slot, pitches) -> np.ndarray:
    """Lattice coordinates (N, 2; mm of the ideal lattice) of sites."""
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    return np.stack([np.asarray(cell) * cell_mm + np.asarray(column) * dot_h_mm,
                     np.asarray(line) * line_mm + np.asarray(slot) * dot_v_mm], 1)


class PlacedDots:
    """The placed dots' positions (K, 2; mm) with :meth:`query`, cKDTree's k nearest neighbours: by every dot's
    distance for a few points (:data:`BRUTE_PAIRS`), by a KD-tree built on first need otherwise (:attr:`tree`).

    The distances are the tree's to the bit (``sqrt(dx * dx + dy * dy)``, as cKDTree sums the squares of a 2-D
    point's differences), and so are the neighbours wherever their distances differ; of neighbours at equal
    distances the tree may return another order or, at the k-th, another one of them (:func:`local_affine`
    asks :attr:`tree` again where distances tie, as it did)."""

    def __init__(self, xy: np.ndarray):
        self.xy = xy
        self._tree = None

    @property
    def tree(self):
        """scipy's cKDTree of the dots (built once, on first use)."""
        if self._tree is None:
            self._tree = cKDTree(self.xy)
        return self._tree

    def query(self, xy: np.ndarray, k: int):
        """(distances (M, k), indices (M, k)) of the `k` nearest dots to each of the points `xy` (M, 2), nearest
        first; past the last dot inf and len(self.xy), as cKDTree.query with k > 1."""
        n = len(self.xy)
        if len(xy) * n > BRUTE_PAIRS or n == 0:
            dist, idx = self.tree.query(xy, k=k)
            return dist.reshape(len(xy), k), idx.reshape(len(xy), k)
        dx = xy[:, None, 0] - self.xy[None, :, 0]
        dy = xy[:, None, 1] - self.xy[None, :, 1]
        d2 = dx * dx
        d2 += dy * dy
        kk = min(k, n)
        idx = np.argpartition(d2, kk - 1, axis=1)[:, :kk] if kk < n else np.broadcast_to(np.arange(n), d2.shape)
        rows = np.arange(len(xy))[:, None]  # (fancy indexing: take_along_axis's own overhead was a quarter of this)
        part = d2[rows, idx]
        order = np.argsort(part, axis=1, kind="stable")
        idx = idx[rows, order]
        dist = np.sqrt(part[rows, order])
        if kk < k:
            dist = np.concatenate([dist, np.full((len(xy), k - kk), np.inf)], 1)
            idx = np.concatenate([idx, np.full((len(xy), k - kk), n)], 1)
        return dist, idx


#: the local affine fit's ridge on its normal equations
_RIDGE = 1e-9 * np.eye(3)


def _tree_of(tree):
    """The KD-tree itself of a :class:`PlacedDots` (or of a cKDTree: itself)."""
    return tree.tree if isinstance(tree, PlacedDots) else tree


def local_affine(xy: np.ndarray, placed_xy: np.ndarray, placed_uv: np.ndarray, tree,
                 k: int = K_NEIGHBOURS, min_spread_mm: float = 1.0, with_reach: bool = False):
    """Lattice coordinates of the points `xy` (M, 2) from an affine map fitted to their `k` nearest
    placed neighbours. Returns (uv (M, 2), ok (M,)): not ok where the neighbours lie on one line
    (their spread across it under `min_spread_mm`), which leaves the map undetermined; with
    `with_reach` also reach (M,) mm: a point's uv stays what it is while no other placed dot comes
    this close to it (its farthest neighbour in the fit; -inf where not known: not ok, a tie
    in the neighbours' distances, or fewer placed dots than the neighbours it needed). `tree`: a cKDTree of
    `placed_xy` or their :class:`PlacedDots`."""
    m = len(xy)
    uv = np.full((m, 2), np.nan)
    ok = np.zeros(m, bool)
    reach = np.full(m, -np.inf)
    todo = np.arange(m)
    kk = min(k, len(placed_xy))
    level = 0
    while len(todo) and kk <= len(placed_xy):
        if with_reach:
            # one neighbour more: the fit's neighbours are the same later only if they and the
            # next one are at distinct distances (a tie may come back in another order)
            dist, idx = tree.query(xy[todo], k=kk + 1)
            distinct = (dist[:, 1:] > dist[:, :-1]).all(1)  # (np.diff's > 0, inf past the last dot as well)
            far_mm = dist[:, kk - 1]
            idx = np.ascontiguousarray(idx[:, :kk])
            if not distinct.all():  # (the tree's own order of equally near neighbours, as before)
                _, again = _tree_of(tree).query(xy[todo[~distinct]], k=kk)
                idx[~distinct] = again.reshape(-1, kk)
        else:
            _, idx = _tree_of(tree).query(xy[todo], k=kk)
            idx = idx.reshape(len(todo), kk)
        P = placed_xy[idx] - xy[todo, None, :]  # centred on the point: its uv is the intercept
        Q = placed_uv[idx]
        X = np.concatenate([np.ones((len(todo), kk, 1)), P], 2)
        Pc = P - P.sum(1, keepdims=True) / kk  # (the mean, as np.mean computes it: without its own overhead)
        cov = np.einsum("nki,nkj->nij", Pc, Pc) / kk
        # the smaller eigenvalue of each 2 x 2 covariance in closed form; LAPACK's (eigvalsh) where
        # the closed form's rounding could put it on the other side of the bound
        a, b, c = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
        bound = min_spread_mm ** 2 / 4
        spread = (a + c) / 2 - np.sqrt(((a - c) / 2) ** 2 + b * b)
        good = spread > bound
        unsure = np.abs(spread - bound) <= 1e-7 * (np.abs(a) + np.abs(c) + bound)
        if unsure.any():
            good[unsure] = np.linalg.eigvalsh(cov[unsure])[:, 0] > bound
        XtX = np.einsum("nki,nkj->nij", X, X) + _RIDGE
        XtQ = np.einsum("nki,nkj->nij", X, Q)
        sol = np.linalg.solve(XtX, XtQ) if good.all() else np.linalg.solve(XtX[good], XtQ[good])
        uv[todo[good]] = sol[:, 0, :]
        ok[todo[good]] = True
        if with_reach and kk == k * 2 ** level:  # (not cut to the placed count: the same later)
            reach[todo[good]] = np.where(distinct[good], far_mm[good], -np.inf)
        todo = todo[~good]
        if kk == len(placed_xy):
            break
        kk = min(len(placed_xy), kk * 2)
        level += 1
    return (uv, ok, reach) if with_reach else (uv, ok)


def snap_sites(uv: np.ndarray, line_v: dict, pitches, tol: float, new_line_tol: float):
    """The sites of lattice coordinates `uv` (M, 2; mm), all against the same placed lines.

    Down the page a dot takes a row (slot) of a line already placed when it lies within `tol` of
    it; else it may start a line no dot is on yet, a whole number (1-6) of line pitches from the
    nearest placed line, within `new_line_tol` (the lines' distances vary: the new line keeps its
    own position). Along the line, the nearest of the cell's two columns. Of equally near
    choices the first wins (lines in `line_v`'s order, then slots 0-2).

    Parameters
    ----------
    uv : numpy.ndarray
        (M, 2) lattice coordinates (U along the lines, V down the page), mm.
    line_v : dict
        Placed line -> its position down the page (V, mm); not empty.
    pitches : tuple
        (cell, dot across, line, dot down) pitches, mm.
    tol, new_line_tol : float
        Snap tolerances (mm) to a placed line's rows and along the line; to a new line's rows.

    Returns
    -------
    line, cell, column, slot : numpy.ndarray
        (M,) int; -1 where no site is within reach.
    residual : numpy.ndarray
        (M,) distance to the site (mm); inf where there is none.
    new_v : numpy.ndarray
        (M,) the new line's position (V, mm) where the site starts a line; NaN elsewhere.
    """
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    uv = np.asarray(uv, float).reshape(-1, 2)
    m = len(uv)
    u, v = uv[:, 0], uv[:, 1]
    rows = np.arange(m)
    # along the line: the nearer of the cell's two columns (column 0 on a tie)
    k0 = np.round((u - 0 * dot_h_mm) / cell_mm)
    k1 = np.round((u - 1 * dot_h_mm) / cell_mm)
    ru0 = u - (k0 * cell_mm + 0 * dot_h_mm)
    ru1 = u - (k1 * cell_mm + 1 * dot_h_mm)
    column = (np.abs(ru1) < np.abs(ru0)).astype(int)
    cell = np.where(column == 1, k1, k0)
    res_u = np.where(column == 1, np.abs(ru1), np.abs(ru0))
    slots = np.arange(3)
    slot_v = slots * dot_v_mm
    # down: a row of a placed line within a line pitch
    keys = np.fromiter(line_v.keys(), int, len(line_v))
    offs = np.fromiter(line_v.values(), float, len(line_v))
    dv = v[:, None] - offs[None, :]
    r = np.abs(dv[:, :, None] - slot_v[None, None, :])
    r[np.abs(dv) >= line_mm] = np.inf
    r = r.reshape(m, -1)
    j = np.argmin(r, 1) if r.shape[1] else np.zeros(m, int)
    best_r = r[rows, j] if r.shape[1] else np.full(m, np.inf)
    found = np.isfinite(best_r)
    line = keys[j // 3] if len(keys) else np.full(m, -1)
    slot = j % 3
    new_v = np.full(m, np.nan)
    # else a new line, a whole number of line pitches from the nearest placed line
    far = np.nonzero(best_r > tol)[0]
    if len(far):
        best_r[far] = np.inf
        found[far] = False
        order = np.argsort(keys, kind="stable")
        lines, soffs = keys[order], offs[order]
        vf = v[far]
        near = np.argmin(np.abs(soffs[None, :] - vf[:, None]), 1)
        steps = np.array([-6, -5, -4, -3, -2, -1, 1, 2, 3, 4, 5, 6])
        li = lines[near][:, None] + steps[None, :]
        base = soffs[near][:, None] + steps[None, :] * line_mm
        r2 = np.abs((vf[:, None] - base)[:, :, None] - slot_v[None, None, :])
        taken = (li[:, :, None] == keys[None, None, :]).any(2)  # np.isin(li, keys), without its overhead
        r2[~((r2 <= new_line_tol) & ~taken[:, :, None])] = np.inf
        r2 = r2.reshape(len(far), -1)
        j2 = np.argmin(r2, 1)
        r2b = r2[np.arange(len(far)), j2]
        hit = np.isfinite(r2b)
        fh = far[hit]
        best_r[fh] = r2b[hit]
        found[fh] = True
        line[fh] = li[np.arange(len(far)), j2 // 3][hit]
        slot[fh] = j2[hit] % 3
        new_v[fh] = vf[hit] - slot[fh] * dot_v_mm
    none = ~found | (res_u > tol)
    residual = np.where(none, np.inf, np.hypot(res_u, best_r))
    new_v[none] = np.nan
    minus = np.int64(-1)
    return (np.where(none, minus, line).astype(int), np.where(none, minus, cell).astype(int),
            np.where(none, minus, column), np.where(none, minus, slot), residual, new_v)


def snap_site(u: float, v: float, line_v: dict, pitches, tol: float, new_line_tol: float, with_new=False):
    """The site of lattice coordinates (u, v): (line, cell, column, slot, residual mm[, new line's v]).

    One point of :func:`snap_sites`; residual inf and -1 indices: no site; new line's v None
    where the site is on a placed line.
    """
    li, ce, co, sl, r, nv = (a[0] for a in snap_sites(np.array([[u, v]], float), line_v, pitches, tol,
                                                       new_line_tol))
    out = (int(li), int(ce), int(co), int(sl), float(r), None if np.isnan(nv) else float(nv))
    return out if with_new else out[:5]


def page_homography(xy: np.ndarray, placed_xy: np.ndarray, placed_uv: np.ndarray):
    """Lattice coordinates of `xy` from one homography fitted (RANSAC, 0.5 mm) to all placed dots."""
    import cv2

    if len(placed_xy) < 8:
        return np.full((len(xy), 2), np.nan), np.zeros(len(xy), bool)
    H, _ = cv2.findHomography(placed_xy, placed_uv, cv2.RANSAC, 0.5)
    if H is None:
        return np.full((len(xy), 2), np.nan), np.zeros(len(xy), bool)
    p = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    return p[:, :2] / p[:, 2:3], np.abs(p[:, 2]) > 1e-12


def follow(xy_mm: np.ndarray, seed: dict, pitches, dot_pitch_mm: float, snap_share: float = SNAP):
    """Place every dot it can reach from the seed's placed dots.

    Parameters
    ----------
    xy_mm : numpy.ndarray
        (N, 2) all dots on the plane, mm.
    seed : dict
        Index -> (line, cell, column, slot) of the seed's placed dots.
    pitches : tuple
        (cell, dot across, line, dot down) pitches of the seed's lattice, mm.
    dot_pitch_mm : float
        The dot pitch (mm): the unit of the wave radii and of the snap tolerance.

    Returns
    -------
    labels : numpy.ndarray
        (N, 4) int line, cell, column, slot (relative to the seed's: may be negative).
    placed : numpy.ndarray
        (N,) bool.
    reason : numpy.ndarray
        (N,) object: a key of :data:`REASONS` for a dot not placed, "" for a placed one.
    """
    n = len(xy_mm)
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    labels = np.full((n, 4), -1)
    is_placed = np.zeros(n, bool)
    for i, lab in seed.items():
        labels[i] = lab
        is_placed[i] = True
    reason = np.full(n, "", dtype=object)
    tol = snap_share * dot_pitch_mm
    occupied = {tuple(int(x) for x in labels[i]): i for i in seed}
    # each line's own position down the page (V, mm): the distance to the next line may vary
    line_v = {int(li): float(li * line_mm) for li in np.unique(labels[is_placed, 0])}
    tried_at = np.full(n, -1)  # placed count when a dot was last tried without success
    tried_global = np.full(n, -1)
    # most tries are retries of the same free dots, so what a try finds is kept for the next one:
    # each free dot's distance to the nearest placed dot; its local map, while no newly placed dot
    # comes within its reach (the same neighbours give the same map); the site that map gives,
    # while no line is added (lines_added counts them)
    near_mm = np.full(n, np.inf)
    kept_uv = np.full((n, 2), np.nan)
    kept_reach = np.full(n, -np.inf)  # -inf: no map kept
    kept_site = [np.zeros(n, int), np.zeros(n, int), np.zeros(n, int), np.zeros(n, int), np.zeros(n), np.zeros(n)]
    kept_site_at = np.full(n, -1)  # lines_added when the kept site was found; -1: none
    lines_added = 0
    placed_uv = np.full((n, 2), np.nan)  # lattice coordinates of the placed dots (their lines do not move)
    placed_uv[is_placed] = _lattice_uv(labels[is_placed], line_v, pitches)
    new_since = np.nonzero(is_placed)[0].tolist()  # placed since the kept state was brought up to date
    wave = 0
    tree, tree_of = None, -1  # the placed dots (PlacedDots), and how many were placed when it was made
    while wave < len(WAVES):
        placed = np.nonzero(is_placed)[0]
        free = np.nonzero(~is_placed)[0]
        if not len(free) or len(placed) < 4:
            break
        if new_since:
            # a distance beyond the last wave's radius and every kept map's reach decides nothing
            # (the waves compare it with their radii, the kept maps with their reach): inf there
            cap_mm = max(WAVES[-1] * dot_pitch_mm, float(kept_reach[free].max())) * (1 + 1e-6)
            # so only the free dots in the new dots' box widened by the cap are measured (the rest are farther, in
            # x or y, than the cap: they keep what they have; the box is 1e-6 wider than the cap against rounding)
            new_xy = xy_mm[new_since]
            lo, hi = new_xy.min(0) - cap_mm * (1 + 1e-6), new_xy.max(0) + cap_mm * (1 + 1e-6)
            fx = xy_mm[free]
            sub = free[(fx[:, 0] >= lo[0]) & (fx[:, 0] <= hi[0]) & (fx[:, 1] >= lo[1]) & (fx[:, 1] <= hi[1])]
            dn = _nearest_mm(xy_mm[sub], new_xy, cap_mm)
            near_mm[sub] = np.minimum(near_mm[sub], dn)
            kept_reach[sub[dn <= kept_reach[sub] * (1 + 1e-9)]] = -np.inf
            new_since = []
        if tree_of != len(placed):  # the placed dots' tree, built again only once more are placed
            tree, tree_of = None, len(placed)
        radius_mm = WAVES[wave] * dot_pitch_mm
        close = near_mm[free] <= radius_mm
        edge = np.abs(near_mm[free] - radius_mm) <= 1e-9 * radius_mm  # within rounding: as the tree measures it
        if edge.any():
            tree = PlacedDots(xy_mm[placed]) if tree is None else tree
            close[edge] = tree.query(xy_mm[free[edge]], 1)[0][:, 0] <= radius_mm
        cand = free[close & (tried_at[free] != len(placed))]
        puv = placed_uv[placed]
        far = False
        if not len(cand):
            wave += 1
            if wave < len(WAVES):
                continue
            # beyond every wave's reach (a heading or a block of text apart from the rest): the
            # whole page's homography predicts the site; from a dot placed there, the waves go on
            cand = free[tried_global[free] != len(placed)]
            tried_global[cand] = len(placed)
            uv, ok = page_homography(xy_mm[cand], xy_mm[placed], puv)
            wave = len(WAVES) - 1
            far = True
            if not ok.any():
                break
        else:
            kept = kept_reach[cand] > -np.inf
            fresh = cand[~kept]
            uv = kept_uv[cand]
            ok = kept.copy()
            if len(fresh):
                tree = PlacedDots(xy_mm[placed]) if tree is None else tree
                uv_f, ok_f, reach_f = local_affine(xy_mm[fresh], tree.xy, puv, tree, with_reach=True)
                uv[~kept], ok[~kept] = uv_f, ok_f
                kept_uv[fresh], kept_reach[fresh], kept_site_at[fresh] = uv_f, reach_f, -1
        tried_at[cand] = len(placed)
        kept = None if far else kept[ok]
        cand, uv = cand[ok], uv[ok]
        if not len(cand):
            continue
        if far:
            site = snap_sites(uv, line_v, pitches, tol, 0.5 * dot_v_mm)
        else:
            todo = ~(kept & (kept_site_at[cand] == lines_added))
            if todo.any():
                for a, b in zip(kept_site, snap_sites(uv[todo], line_v, pitches, tol, 0.5 * dot_v_mm)):
                    a[cand[todo]] = b
                kept_site_at[cand[todo]] = lines_added
            site = [a[cand] for a in kept_site]
        res = site[4]
        fits = np.isfinite(res)
        if far:
            # far from the placed dots a stain snaps to some site as easily as a dot: there a dot
            # is taken only close to its site and with a neighbour a dot pitch away that is, too
            fits &= res <= GLOBAL_SNAP * dot_pitch_mm
            if fits.any():
                ft = cKDTree(xy_mm[cand[fits]])
                pairs = ft.query_ball_point(xy_mm[cand[fits]], 1.3 * dot_pitch_mm)
                fits[np.nonzero(fits)[0][[len(q) < 2 for q in pairs]]] = False
        added = 0
        order = np.argsort(np.where(fits, res, np.inf))  # nearest first: the better of two takes a site
        reason[cand[~fits]] = "off_lattice"
        order = order[:int(fits.sum())]
        # sites are taken one by one: a line started by this wave's first dot holds for the rest, so
        # the sites of the dots after it are found again (against the lines as they are then)
        now = [a.tolist() for a in site]
        stale = False
        for pos, j in enumerate(order.tolist()):
            if stale:
                rest = order[pos:]
                for a, b in zip(now, snap_sites(uv[rest], line_v, pitches, tol, 0.5 * dot_v_mm)):
                    for jj, x in zip(rest.tolist(), b.tolist()):
                        a[jj] = x
                stale = False
            li, ce, co, sl, r, new_v = (a[j] for a in now)
            if not np.isfinite(r) or (far and r > GLOBAL_SNAP * dot_pitch_mm):
                reason[cand[j]] = "off_lattice"
                continue
            key = (li, ce, co, sl)
            if key in occupied:
                reason[cand[j]] = "occupied"
                continue
            if not np.isnan(new_v):
                line_v[li] = new_v
                lines_added += 1
                stale = True
            c = int(cand[j])
            occupied[key] = c
            labels[c] = key
            is_placed[c] = True
            reason[c] = ""
            kept_reach[c] = -np.inf
            new_since.append(c)
            added += 1
        if added:
            placed_uv[new_since] = _lattice_uv(labels[new_since], line_v, pitches)
            wave = 0
    reason[~is_placed & (reason == "")] = "isolated"
    return labels, is_placed, reason


def _lattice_uv(labels: np.ndarray, line_v: dict, pitches) -> np.ndarray:
    """Lattice coordinates (K, 2; mm) of placed dots: `labels` (K, 4) line, cell, column, slot; each
    line at its own position `line_v` down the page."""
    cell_mm, dot_h_mm, _, dot_v_mm = pitches
    items = sorted(line_v.items())
    keys = np.array([k for k, _ in items])
    vs = np.array([v for _, v in items])
    return np.stack([labels[:, 1] * cell_mm + labels[:, 2] * dot_h_mm,
                     vs[np.searchsorted(keys, labels[:, 0])] + labels[:, 3] * dot_v_mm], 1)


def _nearest_mm(xy: np.ndarray, others: np.ndarray, cap_mm: float = np.inf) -> np.ndarray:
    """Distance (mm) of each of the points `xy` (M, 2) to the nearest of `others` (K, 2); with many
    `others`, inf where that is over `cap_mm` (the tree's search stops there; the distances within
    it are the same)."""
    if len(others) > 32:
        return cKDTree(others).query(xy, k=1, distance_upper_bound=cap_mm)[0]
    # (the root of the least sum of squares: the least root, sqrt being monotonic and correctly rounded)
    dx = xy[:, None, 0] - others[None, :, 0]
    dy = xy[:, None, 1] - others[None, :, 1]
    d2 = dx * dx
    d2 += dy * dy
    return np.sqrt(d2.min(1))

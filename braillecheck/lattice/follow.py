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
from scipy.spatial import cKDTree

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


def snap(uv: np.ndarray, pitches):
    """Nearest site of lattice coordinates `uv` (N, 2): (line, cell, column, slot, residual (N, 2) mm)."""
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    u, v = uv[:, 0], uv[:, 1]
    cu = np.stack([np.round((u - c * dot_h_mm) / cell_mm) for c in (0, 1)], 1)
    ru = u[:, None] - (cu * cell_mm + np.array([0, 1]) * dot_h_mm)
    column = np.argmin(np.abs(ru), 1)
    lv = np.stack([np.round((v - s * dot_v_mm) / line_mm) for s in (0, 1, 2)], 1)
    rv = v[:, None] - (lv * line_mm + np.array([0, 1, 2]) * dot_v_mm)
    slot = np.argmin(np.abs(rv), 1)
    k = np.arange(len(u))
    return (lv[k, slot].astype(int), cu[k, column].astype(int), column, slot,
            np.stack([ru[k, column], rv[k, slot]], 1))


def local_affine(xy: np.ndarray, placed_xy: np.ndarray, placed_uv: np.ndarray, tree: cKDTree,
                 k: int = K_NEIGHBOURS, min_spread_mm: float = 1.0):
    """Lattice coordinates of the points `xy` (M, 2) from an affine map fitted to their `k` nearest
    placed neighbours. Returns (uv (M, 2), ok (M,)): not ok where the neighbours lie on one line
    (their spread across it under `min_spread_mm`), which leaves the map undetermined."""
    m = len(xy)
    uv = np.full((m, 2), np.nan)
    ok = np.zeros(m, bool)
    todo = np.arange(m)
    kk = min(k, len(placed_xy))
    while len(todo) and kk <= len(placed_xy):
        _, idx = tree.query(xy[todo], k=kk)
        idx = idx.reshape(len(todo), kk)
        P = placed_xy[idx] - xy[todo, None, :]  # centred on the point: its uv is the intercept
        Q = placed_uv[idx]
        X = np.concatenate([np.ones((len(todo), kk, 1)), P], 2)
        cov = np.einsum("nki,nkj->nij", P - P.mean(1, keepdims=True), P - P.mean(1, keepdims=True)) / kk
        spread = np.linalg.eigvalsh(cov)[:, 0]
        good = spread > min_spread_mm ** 2 / 4
        XtX = np.einsum("nki,nkj->nij", X, X) + 1e-9 * np.eye(3)
        XtQ = np.einsum("nki,nkj->nij", X, Q)
        sol = np.linalg.solve(XtX[good], XtQ[good])
        uv[todo[good]] = sol[:, 0, :]
        ok[todo[good]] = True
        todo = todo[~good]
        if kk == len(placed_xy):
            break
        kk = min(len(placed_xy), kk * 2)
    return uv, ok


def snap_site(u: float, v: float, line_v: dict, pitches, tol: float, new_line_tol: float, with_new=False):
    """The site of lattice coordinates (u, v): (line, cell, column, slot, residual mm[, new line's v]).

    Down the page a dot takes a row (slot) of a line already placed when it lies within `tol` of
    it; else it may start a line no dot is on yet, a whole number of line pitches from the
    nearest placed line, within `new_line_tol` (the lines' distances vary: the new line keeps its
    own position). Along the line, the nearest of the cell's two columns. Residual inf: no site.
    """
    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    cs = [(round((u - c * dot_h_mm) / cell_mm), c) for c in (0, 1)]
    ru = [u - (k * cell_mm + c * dot_h_mm) for k, c in cs]
    ci = int(np.argmin(np.abs(ru)))
    cell, column, res_u = int(cs[ci][0]), cs[ci][1], abs(ru[ci])
    best = (np.inf, None, None, None)
    for li, lv in line_v.items():
        if abs(v - lv) < line_mm:
            for sl in (0, 1, 2):
                r = abs(v - lv - sl * dot_v_mm)
                if r < best[0]:
                    best = (r, li, sl, None)
    if best[0] > tol:
        best = (np.inf, None, None, None)
        lines = np.array(sorted(line_v))
        offs = np.array([line_v[k] for k in lines])
        k = int(np.argmin(np.abs(offs - v)))
        for m in (-6, -5, -4, -3, -2, -1, 1, 2, 3, 4, 5, 6):
            li = int(lines[k] + m)
            if li in line_v:
                continue
            base = offs[k] + m * line_mm
            for sl in (0, 1, 2):
                r = abs(v - base - sl * dot_v_mm)
                if r <= new_line_tol and r < best[0]:
                    best = (r, li, sl, v - sl * dot_v_mm)
    if best[1] is None or res_u > tol:
        out = (-1, -1, -1, -1, np.inf, None)
    else:
        out = (best[1], cell, column, best[2], float(np.hypot(res_u, best[0])), best[3])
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
    occupied = {tuple(labels[i]): i for i in seed}
    # each line's own position down the page (V, mm): the distance to the next line may vary
    line_v = {int(li): float(li * line_mm) for li in np.unique(labels[is_placed, 0])}
    tried_at = np.full(n, -1)  # placed count when a dot was last tried without success
    tried_global = np.full(n, -1)
    wave = 0
    while wave < len(WAVES):
        placed = np.nonzero(is_placed)[0]
        free = np.nonzero(~is_placed)[0]
        if not len(free) or len(placed) < 4:
            break
        tree = cKDTree(xy_mm[placed])
        d, _ = tree.query(xy_mm[free], k=1)
        cand = free[(d <= WAVES[wave] * dot_pitch_mm) & (tried_at[free] != len(placed))]
        lab = labels[placed]
        puv = np.stack([lab[:, 1] * cell_mm + lab[:, 2] * dot_h_mm,
                        np.array([line_v[int(li)] for li in lab[:, 0]]) + lab[:, 3] * dot_v_mm], 1)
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
            uv, ok = local_affine(xy_mm[cand], xy_mm[placed], puv, tree)
        tried_at[cand] = len(placed)
        cand, uv = cand[ok], uv[ok]
        if not len(cand):
            continue
        site = [snap_site(u, v, line_v, pitches, tol, 0.5 * dot_v_mm) for u, v in uv]
        res = np.array([sv[4] for sv in site])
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
        for j in np.argsort(np.where(fits, res, np.inf)):  # nearest first: the better of two takes a site
            if not fits[j]:
                reason[cand[j]] = "off_lattice"
                continue
            # sites are taken one by one: a line started by this wave's first dot holds for the rest
            li, ce, co, sl, r, new_v = snap_site(uv[j, 0], uv[j, 1], line_v, pitches, tol, 0.5 * dot_v_mm, True)
            if not np.isfinite(r) or (far and r > GLOBAL_SNAP * dot_pitch_mm):
                reason[cand[j]] = "off_lattice"
                continue
            key = (li, ce, co, sl)
            if key in occupied:
                reason[cand[j]] = "occupied"
                continue
            if new_v is not None:
                line_v[li] = new_v
            occupied[key] = cand[j]
            labels[cand[j]] = key
            is_placed[cand[j]] = True
            reason[cand[j]] = ""
            added += 1
        if added:
            wave = 0
    reason[~is_placed & (reason == "")] = "isolated"
    return labels, is_placed, reason

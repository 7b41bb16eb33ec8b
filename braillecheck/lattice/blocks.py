"""Lattice stage 5b: blocks of text the waves of :mod:`.follow` do not reach.

Following grows from placed dots to their neighbours; a block of text far from the rest (a
heading, a last line below a stain, a page number) is only reached by the page's homography,
whose extrapolation over tens of mm is off by more than a dot's snap tolerance (DSBI pages: the
line pitch varies from 9.9 to 11.4 mm down one page, and adds up over blank lines). So each such
block gets its own rigid lattice (:func:`.fit.rigid_labels`, stages 1-3 on the block's dots):
its rows, cells and dot numbers are its own; only its line and cell offsets against the sheet
come from the homography, rounded to whole line and cell pitches. A block is taken when its
lattice holds (quality >= 0.6), its pitches and rotation are the sheet's, and none of its sites
is already taken. Where the waves reached a block's edge (from a stray mark, and placed a row of
it a row off), the block is read with the placed dots at its edge too, and taken so when that
places at least as many dots.
"""

from __future__ import annotations

import numpy as np

from ..errors import InspectionFailed
from ..lazy_scipy import cKDTree, connected_components, coo_matrix
from .follow import page_homography, site_uv

#: a block needs this many dots, and a lattice holding this share of them
MIN_BLOCK_DOTS = 20
MIN_BLOCK_QUALITY = 0.6
#: a line of a block's lattice needs this many dots (fewer: marks beside the text)
MIN_LINE_DOTS = 3
#: dots within this many dot pitches of each other are one block (words and lines of one text)
BLOCK_REACH = 4.0
#: a block's lattice is the sheet's when its pitches are within this share of the sheet's and its
#: rotation within this angle
PITCH_SHARE = 0.1
ROTATION_DEG = 5.0
MAX_BLOCKS = 6


def blocks(pts: np.ndarray, placed: np.ndarray, reach_mm: float) -> list[np.ndarray]:
    """The unplaced dots' blocks (index arrays into `pts`), largest first, of MIN_BLOCK_DOTS or more."""
    free = np.nonzero(~placed)[0]
    if len(free) < MIN_BLOCK_DOTS:
        return []
    pairs = cKDTree(pts[free]).query_pairs(reach_mm, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(free),) * 2) if len(pairs) else \
        coo_matrix((len(free), len(free)))
    _, comp = connected_components(g, directed=False)
    sizes = np.bincount(comp)
    return [free[comp == c] for c in np.argsort(-sizes) if sizes[c] >= MIN_BLOCK_DOTS]


def add_blocks(pts: np.ndarray, labels: np.ndarray, placed: np.ndarray, reason: np.ndarray, pitches,
               rotation_rad: float, dot_pitch_mm: float, prior):
    """Place the blocks of text following did not reach (module doc).

    Parameters
    ----------
    pts : numpy.ndarray
        (N, 2) all dots, mm.
    labels, placed, reason : numpy.ndarray
        :func:`.follow.follow`'s output (updated copies are returned).
    pitches : tuple
        (cell, dot across, line, dot down) mm: the sheet's seed lattice, which `labels` refer to.
    rotation_rad : float
        The seed lattice's rotation.
    dot_pitch_mm : float
        The dot pitch, mm.
    prior : LatticePrior

    Returns
    -------
    labels, placed, reason : numpy.ndarray
    n_blocks : int
        How many blocks were added.
    """
    labels, placed, reason = labels.copy(), placed.copy(), reason.copy()
    added = 0
    tried: set = set()
    for _ in range(MAX_BLOCKS):
        todo = [b for b in blocks(pts, placed, BLOCK_REACH * dot_pitch_mm) if tuple(b[:3]) not in tried]
        if not todo or placed.sum() < 8:
            break
        block = todo[0]
        tried.add(tuple(block[:3]))
        got = _block_sites(pts, block, labels, placed, pitches, rotation_rad, prior)
        # the waves may have reached the block's edge from a stray mark and placed a few of its dots
        # a row off (DSBI M+1: 12 of a last line's 36, across a 60 mm gap): the block is also read
        # with the placed dots at its edge, which its own lattice places anew, and so taken when
        # that places at least as many dots as the block alone and the edge's old places together
        edge = _placed_at_edge(pts, block, placed, BLOCK_REACH * dot_pitch_mm)
        if 0 < len(edge) <= len(block):
            union = _block_sites(pts, np.concatenate([block, edge]), labels, placed, pitches, rotation_rad, prior,
                                 replace=edge)
            if union is not None and len(union[0]) >= len(edge) + (len(got[0]) if got is not None else 0):
                got = union
                placed[edge] = False
                labels[edge] = -1
                reason[edge] = "off_lattice"
        if got is None:
            continue
        idx, sites = got
        labels[idx] = sites
        placed[idx] = True
        reason[idx] = ""
        added += 1
    return labels, placed, reason, added


def _placed_at_edge(pts: np.ndarray, block: np.ndarray, placed: np.ndarray, reach_mm: float) -> np.ndarray:
    """Placed dots within `reach_mm` of a block's dots (index array into `pts`)."""
    on = np.nonzero(placed)[0]
    if not len(on):
        return on
    d, _ = cKDTree(pts[block]).query(pts[on], distance_upper_bound=reach_mm)
    return on[np.isfinite(d)]


def _block_sites(pts, block, labels, placed, pitches, rotation_rad, prior, replace=None):
    """A block's dots on its own rigid lattice, offset to the sheet's (module doc), or None.

    Returns (idx, sites): the dots the block's lattice holds and their (line, cell, column, slot)
    in the sheet's lattice. None when the lattice does not hold, is not the sheet's, or takes a
    site of a placed dot (other than those in `replace`, which the block may place anew).
    """
    from .fit import rigid_labels

    cell_mm, dot_h_mm, line_mm, dot_v_mm = pitches
    try:
        lab = rigid_labels(pts[block], prior)
    except InspectionFailed:
        return None
    # a line of the block's lattice with fewer than MIN_LINE_DOTS dots is a mark beside the text
    # (DSBI M+1: one 3.6 mm below a last line, which made the line two, 9.2 mm apart): no line
    near = lab["near"].copy()
    lines, counts = np.unique(lab["line"][near], return_counts=True)
    near &= np.isin(lab["line"], lines[counts >= MIN_LINE_DOTS])
    if near.sum() < MIN_BLOCK_DOTS:
        return None
    turn = abs((np.degrees(lab["rotation_rad"] - rotation_rad) + 90) % 180 - 90)
    # a block of one line has no line pitch of its own
    k = (0, 1, 2, 3) if np.ptp(lab["line"][near]) > 0 else (0, 1, 3)
    same = all(abs(lab["pitches"][i] / pitches[i] - 1) <= PITCH_SHARE for i in k)
    if lab["quality"] < MIN_BLOCK_QUALITY or turn > ROTATION_DEG or not same:
        return None
    idx = block[lab["idx"][near]]
    line, cell, column, slot = (lab[k][near] for k in ("line", "cell", "column", "slot"))
    # the block's sites in the sheet's lattice: the homography's prediction, to whole lines and cells
    keep = placed.copy()
    if replace is not None:
        keep[replace] = False
    on = np.nonzero(keep)[0]
    if len(on) < 8:
        return None
    puv = site_uv(labels[on, 0], labels[on, 1], labels[on, 2], labels[on, 3], pitches)
    pred, ok = page_homography(pts[idx], pts[on], puv)
    if ok.sum() < MIN_BLOCK_DOTS:
        return None
    own = site_uv(line, cell, column, slot, pitches)
    d = np.median((pred - own)[ok], 0)
    dl, dc = int(np.round(d[1] / line_mm)), int(np.round(d[0] / cell_mm))
    keys = list(zip(line + dl, cell + dc, column, slot))
    taken = {tuple(k) for k in labels[on]}
    if any(tuple(int(x) for x in k) in taken for k in keys):
        return None
    return idx, np.column_stack([line + dl, cell + dc, column, slot])

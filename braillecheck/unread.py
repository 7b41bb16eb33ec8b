"""Lattice sites that could not be read: a clipped glare or paper too dark for a dot to show.

Once the lattice is fitted, every site of the braille's extent is known: each side's lines from its first to its last
and, on each, its cells from the side's first to its last, the six sites of each cell. A dot shows by its shading,
its lit facet brighter and its shaded facet darker than the paper. Where the paper is at the sensor's white (a lamp's
reflection, over-exposure) both can be cut at white: under a hot spot of 1.2 x the paper's white the dots in its
middle leave nothing in the image, neither highlight nor shadow (a sweep: 39 % of the dots lost and the sheet PASSed).
At the sensor's black (paper far too dark) nothing shows either. An empty site is then *not read* where the image
cannot show a dot there, its disc (a nominal dot's base and :data:`DISC_MARGIN_MM` round it) at least
:data:`ON_WHITE_SHARE` at the sensor's white (:data:`~braillecheck.dots.clipped.CLIP_WHITE_TOL`), and

* a shadow in it (its darkest pixel :data:`SHADOW_SIGMAS` noise sigmas under white, :func:`white_noise`, no
  detection's disc touching it) that was not read as a dot: its highlight cut at white, too little left for the
  detector; or
* nothing in it, and no dot read vouches for it: a dot read on clipped paper vouches for the sites within the distance
  over which the glare, rising :data:`GLARE_SLOPE_FACTOR` times as steeply as at the clipped area's rim
  (:func:`glare_slope`), would lift its shadow's darkest pixel to white; any dot within :data:`VOUCH_MM` (a hot spot
  of 0.7 x white: every dot read, the paper clipped round them, no site unread). On a scan (even light) a dot read on
  clipped paper vouches for every site.

The same at the sensor's black (:data:`DISC_SHARE` of the disc at :data:`BLACK_LEVEL`). The sites of the weak
candidates :mod:`braillecheck.worn` could not read are not read either. A sheet with such
sites is *incomplete*: its verdict is not PASS (``summary.json`` ``verdict: "incomplete"``, ``pass`` false,
``incomplete``: the sites, their share, the region in mm, the cause measured and what to try).
"""

from __future__ import annotations

import functools

import numpy as np

from .lazy_pandas import pd

#: a site's disc: the nominal dot's base and this much round it (mm: its shadow and highlight reach past the base)
DISC_MARGIN_MM = 0.3
#: a site cannot show a dot where at least this share of its disc is at the sensor's black
DISC_SHARE = 0.95
#: the sensor's black: a pixel of the rectified image (1.0 white) at or under this level is clipped dark
BLACK_LEVEL = 1.5 / 255
#: a dot read this close (mm) to a site shows that a dot would be seen there (the glare's strength changes over
#: tens of mm: the rendered hot spot's sigma is 12 % of the frame's diagonal, 27 mm): the next dot of its cell or of
#: the neighbouring cell along the line (the dot pitch 2.5 mm, the gap between cells 3.5 mm)
VOUCH_MM = 4.0
#: the braille's box (the placed dots' and this much round it, mm) is looked at for paper at white or black first
BOX_MARGIN_MM = 15.0
#: the paper's level: a median over this window (mm; wider than a cell's dots)
LEVEL_WINDOW_MM = 6.0
#: the glare may rise inside its clipped area up to this many times as steeply as at its rim: a Gaussian hot spot
#: clipped at a share q of its peak is steepest at its sigma, e^-0.5 / (q sqrt(2 ln 1/q)) times its rim's slope
#: (q 0.42: 1.1, 0.25: 1.5, 0.15: 2.0)
GLARE_SLOPE_FACTOR = 2.0
#: a site lies on paper at white where at least this share of its disc is at it
ON_WHITE_SHARE = 0.5
#: a site's disc on paper at white shows a shadow where a pixel is darker than white by this many times the noise
#: there (:func:`white_noise`; the rendered hot spots' empty sites' darkest pixels: 0.956-0.985 of white, the noise
#: about 0.011; the dots not read there 0.69-0.97)
SHADOW_SIGMAS = 5.0
#: a dot read with at least this share of its disc at the sensor's white was seen on clipped paper
SEEN_ON_WHITE = 0.3
#: the paper's level (share of the sensor's white) is measured this far round the unread sites (mm)
RIM_MM = 3.0


def _sites(side_dots: pd.DataFrame, profile):
    """Every site of the side's braille extent (lines first to last, cells the side's first to last) as a table
    (line, cell, dot, taken, x_rect_px, y_rect_px, u_mm, v_mm: the nominal lattice's frame, dot 1 of line 0's cell 0
    at 0), the pixels predicted from the placed dots by a quadratic map from the nominal lattice, moved by the median
    residual of the line's dots within 3 cells (:func:`braillecheck.worn.empty_sites`' map); None under 12 dots."""
    from .worn import _line_median_residual, nominal_uv, site_map

    a = side_dots[side_dots["line"] >= 0]
    if len(a) < 12:
        return None
    uv = nominal_uv(profile)
    basis, coef, resid, (L, C, D) = site_map(a, profile)
    ll, cc, dd = np.meshgrid(np.arange(L.min(), L.max() + 1), np.arange(C.min(), C.max() + 1), np.arange(1, 7),
                             indexing="ij")
    s = np.stack([ll.ravel(), cc.ravel(), dd.ravel()], 1)
    p = basis(s[:, 0], s[:, 1], s[:, 2])[:, :coef.shape[0]] @ coef
    p += _line_median_residual(L, C, resid, s[:, 0], s[:, 1], reach_cells=3)
    span = int(C.max() - C.min() + 1)
    taken = np.isin(((s[:, 0] - L.min()) * span + s[:, 1] - C.min()) * 8 + s[:, 2],
                    ((L - L.min()) * span + C - C.min()) * 8 + D)
    u, v = uv(s[:, 0], s[:, 1], s[:, 2])
    return pd.DataFrame({"line": s[:, 0], "cell": s[:, 1], "dot": s[:, 2], "taken": taken,
                         "x_rect_px": p[:, 0], "y_rect_px": p[:, 1], "u_mm": u, "v_mm": v})


def _disc_shares(rect: np.ndarray, xy_px: np.ndarray, radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The share of each disc (centres `xy_px`, `radius_px`) of `rect` at the sensor's white and at its black (a disc
    beyond the image counts as neither)."""
    from .dots.clipped import CLIP_WHITE_TOL

    r = int(np.ceil(radius_px))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    inside = xx * xx + yy * yy <= radius_px * radius_px
    ox, oy = xx[inside], yy[inside]
    h, w = rect.shape[:2]
    white, black = np.zeros(len(xy_px)), np.zeros(len(xy_px))
    c = np.rint(np.asarray(xy_px, float)).astype(np.int64)
    ok = (c[:, 0] - r >= 0) & (c[:, 0] + r < w) & (c[:, 1] - r >= 0) & (c[:, 1] + r < h)
    if ok.any():
        vals = rect[c[ok, 1, None] + oy[None], c[ok, 0, None] + ox[None]]
        white[ok] = (vals >= 1 - CLIP_WHITE_TOL).mean(axis=1)
        black[ok] = (vals <= BLACK_LEVEL).mean(axis=1)
    return white, black


def unread_sites(dots: pd.DataFrame, sides, profile, rect: np.ndarray, sheet: np.ndarray | None, px_per_mm: float,
                 weak_unread: list | None = None, even_light: bool = False,
                 detections_px: np.ndarray | None = None) -> dict | None:
    """The sites of the fitted `sides` that could not be read (see the module), as ``summary.json``'s
    ``incomplete``; None where every site could. `dots`: the placed dots (x_rect_px, y_rect_px, side, line, cell,
    dot); `rect`: the rectified image (1.0 the sensor's white); `sheet`: the sheet found (the paper's level is
    measured on it); `weak_unread`: :mod:`braillecheck.worn`'s weak candidates not read (dicts with side, line,
    cell, dot); `even_light` (a scan: the scanner's lamp lights the page evenly): a dot read anywhere on paper at the
    sensor's white shows that one is seen on it everywhere (no glare: the paper is merely clipped);
    `detections_px`: every detection (both sides, placed or not): a shadow in a site's disc within a dot's reach of
    one is that detection's (an interpoint sheet's other side)."""
    from scipy.spatial import cKDTree

    from .dots.clipped import CLIP_WHITE_TOL

    placed = dots[dots["line"] >= 0]
    if not len(placed):
        return None
    m = int(np.ceil(BOX_MARGIN_MM * px_per_mm))
    xy = placed[["x_rect_px", "y_rect_px"]].to_numpy(float)
    (x0, y0), (x1, y1) = (np.clip(np.rint(f(xy, axis=0)).astype(int) + sgn * m, 0, [rect.shape[1], rect.shape[0]])
                          for f, sgn in ((np.min, -1), (np.max, 1)))
    box = rect[y0:y1, x0:x1]
    if not weak_unread and (not box.size or (BLACK_LEVEL < float(box.min()) and float(box.max()) < 1 - CLIP_WHITE_TOL)):
        return None  # (nothing at the sensor's white or black round the braille: every site can show a dot)
    radius_px = (profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm
    out: dict = {"sides": {}}
    n_all = n_unread = 0
    slope = noise = None
    unread_px = []
    for side in sides:
        sd = dots[(dots["side"] == side) & (dots["line"] >= 0)]
        sites = _sites(sd, profile)
        if sites is None:
            continue
        n_all += len(sites)
        empty = sites[~sites["taken"].to_numpy()].reset_index(drop=True)
        white, black = _disc_shares(rect, empty[["x_rect_px", "y_rect_px"]].to_numpy(), radius_px)
        # on paper at white: a shadow (a pixel darker than the noise there makes) with no dot read is a dot's shadow,
        # its highlight cut at white, too little for the detector; none is a site that shows nothing
        on_white = white >= ON_WHITE_SHARE
        dark = np.zeros(len(empty), bool)
        if on_white.any():
            if noise is None:
                noise = white_noise(rect, sheet, px_per_mm)
            dark[on_white] = _disc_min(rect, empty.loc[on_white, ["x_rect_px", "y_rect_px"]].to_numpy(),
                                       radius_px) < 1 - SHADOW_SIGMAS * noise
        if detections_px is not None and len(detections_px) and dark.any():
            d, _ = cKDTree(np.asarray(detections_px, float)).query(empty[["x_rect_px", "y_rect_px"]].to_numpy())
            dark &= d > 2 * radius_px  # (its disc and the site's apart: its shading, blurred, stays in its own)
        # (on a scan the paper at white is no glare over a dot's highlight, only a bright scan: a disc's darkest pixel
        # under the noise there is the paper's texture, its noise read low on the unclipped rest (review 23: a scan
        # whose paper sits at 250 of 255, every dot read, was said incomplete at 242 of 882 sites); a dot the
        # detector missed there is a weak candidate, counted below)
        shaded = on_white & dark & (not even_light)
        blind = (on_white & ~dark) | (black >= DISC_SHARE)
        seen_xy = sd[["x_rect_px", "y_rect_px"]].to_numpy(float)
        seen_white = _disc_shares(rect, seen_xy, radius_px)[0] if blind.any() else None
        if blind.any() and even_light and (seen_white >= SEEN_ON_WHITE).any():
            blind[:] = False
        if blind.any():
            # each dot read on paper at white vouches for the sites within its headroom's reach: the distance over
            # which the glare, rising at most GLARE_SLOPE_FACTOR times as steeply as at the clipped area's rim,
            # would lift its shadow to white (any dot: within VOUCH_MM)
            if slope is None:
                slope = glare_slope(rect, sheet, px_per_mm)
            reach_mm = np.full(len(sd), VOUCH_MM)
            seen_on = seen_white >= SEEN_ON_WHITE
            if seen_on.any():
                head = 1.0 - _disc_min(rect, seen_xy[seen_on], radius_px)
                reach_mm[seen_on] = np.maximum(VOUCH_MM, head / (GLARE_SLOPE_FACTOR * slope) if slope > 0
                                                else np.inf)
            idx = np.flatnonzero(blind)
            exy = empty.loc[blind, ["x_rect_px", "y_rect_px"]].to_numpy(float)
            for k0 in range(0, len(idx), 256):  # (the distances a block of sites at a time)
                d = np.hypot(exy[k0:k0 + 256, None, 0] - seen_xy[None, :, 0],
                             exy[k0:k0 + 256, None, 1] - seen_xy[None, :, 1]) / px_per_mm
                blind[idx[k0:k0 + 256][(d <= reach_mm[None]).any(axis=1)]] = False
        weak = {(int(w["line"]), int(w["cell"]), int(w["dot"])) for w in (weak_unread or []) if w["side"] == side}
        unread_weak = np.array([(int(r.line), int(r.cell), int(r.dot)) in weak
                                for r in empty[["line", "cell", "dot"]].itertuples(index=False)], bool) \
            if weak else np.zeros(len(empty), bool)
        unread = blind | unread_weak | shaded
        if not unread.any():
            continue
        u = empty[unread]
        n_unread += len(u)
        unread_px.append(u[["x_rect_px", "y_rect_px"]].to_numpy(float))
        white_n = int((blind & on_white).sum())
        black_n = int((black[unread] >= DISC_SHARE).sum())
        out["sides"][side] = {
            "sites": int(len(sites)), "unread_sites": int(len(u)), "at_white": white_n, "at_black": black_n,
            "weak_unread": int(unread_weak.sum()), "shadow_unread": int((shaded & ~unread_weak).sum()),
            "lines": sorted({int(v) for v in u["line"]}),  # (0-based, as dots.csv and content: review 24)
            # (0-based, as dots.csv; every site here, for --expect's count: summary.json lists LISTED_SITES of them,
            # :func:`listed`)
            "unread": u[["line", "cell", "dot"]].to_numpy(int).tolist(),
            "cells": [int(u["cell"].min()), int(u["cell"].max())],
            # the region in the sheet frame (dots.csv's x_mm, y_mm: the nominal lattice's, dot 1 of the first cell
            # of the first line at 0)
            "region_mm": [round(float(v), 1) for v in (
                u["u_mm"].min() - sites["u_mm"].min(), u["v_mm"].min() - sites["v_mm"].min(),
                u["u_mm"].max() - sites["u_mm"].min(), u["v_mm"].max() - sites["v_mm"].min())],
        }
    if not n_unread:
        return None
    xy = np.concatenate(unread_px)
    out.update(sites=int(n_all), unread_sites=int(n_unread), share_pct=round(100 * n_unread / max(n_all, 1), 1),
               causes=["light"])  # (the paper at white or black, weak candidates; "edge": with_edge)
    out.update(_light(rect, sheet, xy, px_per_mm))
    return out


def _disc_min(rect: np.ndarray, xy_px: np.ndarray, radius_px: float) -> np.ndarray:
    """The darkest pixel of each disc (1.0 for a disc beyond the image): a dot's shadow's level."""
    r = int(np.ceil(radius_px))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    inside = xx * xx + yy * yy <= radius_px * radius_px
    ox, oy = xx[inside], yy[inside]
    h, w = rect.shape[:2]
    out = np.ones(len(xy_px))
    c = np.rint(np.asarray(xy_px, float)).astype(np.int64)
    ok = (c[:, 0] - r >= 0) & (c[:, 0] + r < w) & (c[:, 1] - r >= 0) & (c[:, 1] + r < h)
    if ok.any():
        out[ok] = rect[c[ok, 1, None] + oy[None], c[ok, 0, None] + ox[None]].min(axis=1)
    return out


def paper_level(rect: np.ndarray, px_per_mm: float) -> tuple[np.ndarray, float]:
    """The paper's level (share of the sensor's white) at ~2 px/mm: a :data:`LEVEL_WINDOW_MM` median (the dots'
    shading out), and that grid's px/mm."""
    import cv2

    h, w = rect.shape[:2]
    f = max(1, int(round(px_per_mm / 2)))
    small = cv2.resize(np.asarray(rect, np.float32), (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA)
    k = max(3, int(round(LEVEL_WINDOW_MM * px_per_mm / f)) | 1)
    level = cv2.medianBlur(np.clip(small * 255, 0, 255).astype(np.uint8), k).astype(np.float32) / 255
    return level, px_per_mm * small.shape[1] / w


def white_noise(rect: np.ndarray, sheet: np.ndarray | None, px_per_mm: float) -> float:
    """The image's noise on paper just under the sensor's white (level 0.9 to white, :func:`paper_level`): 1.4826
    MAD of the pixels less their level, the dots' shading in the level's median out (0.01 where there is none)."""
    import cv2

    from .dots.clipped import CLIP_WHITE_TOL

    level, _ = paper_level(rect, px_per_mm)
    full = cv2.resize(level, (rect.shape[1], rect.shape[0]), interpolation=cv2.INTER_LINEAR)
    near = (full >= 0.9) & (full < 1 - CLIP_WHITE_TOL) & (np.asarray(rect) < 1 - CLIP_WHITE_TOL)
    if sheet is not None:
        near &= sheet
    if np.count_nonzero(near) < 1000:
        return 0.01
    r = np.asarray(rect)[near] - full[near]
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def glare_slope(rect: np.ndarray, sheet: np.ndarray | None, px_per_mm: float) -> float:
    """How steeply the light rises into the clipped area (share of the sensor's white per mm): the 95th percentile
    of the paper level's gradient on the sheet's unclipped paper within :data:`RIM_MM` + a level window of paper at
    white (the sheet's edge :data:`LEVEL_WINDOW_MM` away); 0.0 where there is no such rim (the paper clipped
    evenly, or not at all)."""
    import cv2

    from .dots.clipped import CLIP_WHITE_TOL

    level, ppm = paper_level(rect, px_per_mm)
    white = level >= 1 - CLIP_WHITE_TOL
    if not white.any():
        return 0.0
    inner = np.ones(level.shape, bool)
    if sheet is not None:
        m = cv2.resize(sheet.astype(np.uint8), (level.shape[1], level.shape[0]), interpolation=cv2.INTER_NEAREST)
        k = 2 * int(round(LEVEL_WINDOW_MM * ppm)) + 1
        inner = cv2.erode(m, np.ones((k, k), np.uint8)) > 0
    k = 2 * int(round((RIM_MM + LEVEL_WINDOW_MM) * ppm)) + 1
    rim = (cv2.dilate(white.view(np.uint8), np.ones((k, k), np.uint8)) > 0) & ~white & inner
    if np.count_nonzero(rim) < 10:
        return 0.0
    smooth = cv2.GaussianBlur(level, (0, 0), 1.0)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3) / 8 * ppm
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3) / 8 * ppm
    return float(np.percentile(np.hypot(gx, gy)[rim], 95))


def _light(rect: np.ndarray, sheet: np.ndarray | None, xy_px: np.ndarray, px_per_mm: float) -> dict:
    """The cause measured round the unread sites `xy_px`: the share of the paper there at the sensor's white (and
    black), and the light's fall-off over the sheet (its paper's 5th, 50th and 95th percentile levels as shares of
    the sensor's white, on a 2 mm median of the sheet: the dots' shading out)."""
    import cv2

    from .dots.clipped import CLIP_WHITE_TOL

    h, w = rect.shape[:2]
    reach = int(np.ceil(RIM_MM * px_per_mm))
    near = np.zeros((h, w), np.uint8)
    for x, y in np.rint(xy_px).astype(int):
        cv2.circle(near, (int(x), int(y)), reach, 1, -1)
    on = near.astype(bool) if sheet is None else near.astype(bool) & sheet
    vals = rect[on]
    res = {"clipped_white_pct": round(100 * float((vals >= 1 - CLIP_WHITE_TOL).mean()), 1) if vals.size else None,
           "clipped_black_pct": round(100 * float((vals <= BLACK_LEVEL).mean()), 1) if vals.size else None}
    level, _ = paper_level(rect, px_per_mm)
    if sheet is not None:
        m = cv2.resize(sheet.astype(np.uint8), (level.shape[1], level.shape[0]), interpolation=cv2.INTER_NEAREST) > 0
        level = level[m] if m.any() else level.ravel()
    p5, p50, p95 = (float(v) for v in np.percentile(level, [5, 50, 95]))
    res["paper_level_pct"] = {"p5": round(100 * p5, 1), "median": round(100 * p50, 1), "p95": round(100 * p95, 1)}
    sheet_px = int(np.count_nonzero(sheet)) if sheet is not None else h * w
    if sheet is not None and sheet_px:
        res["sheet_at_white_pct"] = round(100 * float(np.count_nonzero(rect[sheet] >= 1 - CLIP_WHITE_TOL)) / sheet_px,
                                          1)
    return res


def with_edge(inc: dict | None, edge_cut: dict | None) -> dict | None:
    """`inc` (:func:`unread_sites`, or None) with the braille seen cut at the image's edge added (`edge_cut`,
    ``detection.edge_cut``: :func:`~braillecheck.pipeline.runs_to_edge` per side): a line's cut cells or dots seen
    at the edge, a line beyond the first or last read, whole dots within a scan's margin not read. They are not
    inspected as a glare's sites are not, so the sheet is incomplete (``causes``: ``light`` for the sites of
    :func:`unread_sites`, ``edge`` for these; ``edge``: per side, the lines, the image's edges, the region in the
    sheet frame, the margin's dots). A line that only ends near a side (``may_continue``: its text may end there) is
    no cause: it is warned of."""
    from .pipeline import edge_cut_certain

    edge = {}
    for side, c in (edge_cut or {}).items():
        if edge_cut_certain(c):
            m = c.get("margin") or {}
            edge[side] = {"lines": c["lines"], "before": c["before"], "after": c["after"], "sites": c["sites"],
                          "edges": sorted(set(c.get("edges", [])) | set(m.get("edges", []))),
                          "region_mm": c.get("region_mm"), "margin_dots": int(m.get("dots", 0)),
                          "margin_lines": m.get("lines", [])}
    return _with_cause(inc, "edge", edge) if edge else inc


def _with_cause(inc: dict | None, cause: str, detail: dict) -> dict:
    """`inc` (an incomplete record, or None: a new one without unread sites) with `cause` among its causes (once)
    and its `detail` under that key."""
    out = inc if inc else {"sides": {}, "unread_sites": 0, "causes": []}
    if cause not in out["causes"]:
        out["causes"] = out["causes"] + [cause]
    out[cause] = detail
    return out


def message(inc: dict, both: bool = False) -> str:
    """The one warning of an incomplete sheet: how many sites, where, why (measured) and what to try."""
    def span(a, b, unit=""):  # (review 23, 9: "cells 10-10", "x 54-54 mm")
        return f"{a}{unit}" if a == b else f"{a}-{b}{unit}"

    parts = []
    for side, s in inc["sides"].items():
        lines = [v + 1 for v in s["lines"]]  # (summary.json's from 0, the message's from 1)
        x0, y0, x1, y1 = s["region_mm"]
        c0, c1 = (v + 1 for v in s["cells"])
        # (lines and cells before the first read counted apart: new user 25, "cells -2-11")
        parts.append(f"{(side + ' ') if both else ''}{_lines_said(lines)}, "
                     f"{_cells_word(c0, c1)} (x {span(f'{x0:.0f}', f'{x1:.0f}', ' mm')}, "
                     f"y {span(f'{y0:.0f}', f'{y1:.0f}', ' mm')})")
    white = sum(s["at_white"] for s in inc["sides"].values())
    black = sum(s["at_black"] for s in inc["sides"].values())
    weak = sum(s["weak_unread"] for s in inc["sides"].values())
    lv = inc.get("paper_level_pct") or {}
    why, todo = [], []
    if white:
        why.append(f"{white} where the paper is at the sensor's white ({inc.get('clipped_white_pct') or 0:.0f} % of "
                   f"the paper round them clipped, {inc.get('sheet_at_white_pct') or 0:.0f} % of the sheet; the "
                   "paper's "
                   f"level falls from {lv.get('p95', 0):.0f} % of white to {lv.get('p5', 0):.0f} % over the sheet, "
                   "median " f"{lv.get('median', 0):.0f} %: a lamp's hot spot or over-exposure): a dot's highlight and "
                   "shadow are both cut at white there")
        todo.append("move the lamp so its reflection leaves the sheet, or light it through a diffuser, or lower the "
                    "exposure")
    if black:
        why.append(f"{black} where the paper is at the sensor's black ({inc.get('clipped_black_pct') or 0:.0f} % of "
                   "the paper round them): too dark for a dot's shading")
        todo.append("light the sheet evenly or raise the exposure")
    shadow = sum(s.get("shadow_unread", 0) for s in inc["sides"].values())
    if shadow:
        why.append(f"{shadow} on paper at white where a dot's shadow may show but no dot was read (its highlight cut "
                   "at white)")
        if not white:
            todo.append("move the lamp so its reflection leaves the sheet, or light it through a diffuser, or lower "
                        "the exposure")
    ms = inc.get("min_strength")
    if weak and ms is not None:  # (candidates a raised min_strength dropped: the option's cause, not the light's)
        from .options import DotOptions

        why.append(f"{weak} with a candidate that min_strength={ms:g} dropped, as strong as the default reads as a dot")
        todo.append(f"inspect it again with a lower --min-strength (the default is {DotOptions.min_strength:g})")
    elif weak:
        why.append(f"{weak} with a weak candidate that could not be read as a dot")
        todo.append("look at them, or check the sheet with --expect and the job")
    n = inc["unread_sites"]
    again = "" if inc.get("causes") == ["min_strength"] else ", and photograph it again"
    return (f"incomplete: {n} lattice site{'s' if n != 1 else ''} in {inc['share_pct']:.1f} % of the braille not "
            "inspected "
            f"({'; '.join(parts)}): {'; '.join(why)}; a dot there, or a defect, cannot be seen, so the sheet is not "
            f"passed (verdict 'incomplete'; its violations, if any, stand): {'; '.join(todo)}{again} (see "
            "summary.json incomplete)")


def with_outside_view(inc: dict | None, outside_view: dict) -> dict:
    """`inc` (or None) with the job's dots that were not inspected added (``content.outside_view`` of --expect: beyond
    the image's edge, on paper the sheet finder left out, beyond the paper found): the sheet is incomplete for them
    (``causes``: ``outside_view``), as for braille seen cut at the edge without --expect (:func:`with_edge`)."""
    return _with_cause(inc, "outside_view", {k: outside_view[k] for k in (
        "dots", "cells", "lines", "beyond_image", "inside_paper", "beyond_paper", "unread", "hidden")
        if k in outside_view})


#: a dark area: the paper's level (:func:`paper_level`) under this share of its level at the dots read (a hand, a
#: ruler, a shadow, a dark mat or a scanner lid's band over the sheet; a dot's shading falls with the light on it)
DARK_SHARE = 0.5
#: summary.json says under which level a dot's shading, the dots read's (their discs' brightest less darkest pixel,
#: median) scaled by the light left, would stand less than this many times the noise there (1.4826 MAD of the image
#: less its level): ``shading_lost_under_pct``. The dark area is not cut to it: a shadow of 10 % of the light, well
#: over it on the synthetic scenes, hid every dot from the detector all the same
HIDDEN_SIGMAS = 8.0
#: the noise's floor (share of white): the 8-bit image's quantisation (1/255's rms, 0.29 of a level)
NOISE_FLOOR = 0.3 / 255
#: a placed dot this close to the dark area (mm, on the paper level's grid) is cut at its border (its disc reaches it)
TOUCH_MM = 2.0
#: a dot shows, not read, at the dark area's border where a site's disc's brightest pixel stands over the paper's
#: level by this share of the dots read's highlight (a cut dot; a dark area's border only darkens)
BORDER_DOT_SHARE = 0.4
#: ... of the pixels this far (px of the rectified image) or farther from any in the dark: the interpolation's
#: ringing at a black border (a cubic's, a Lanczos': two pixels) is no dot
BORDER_PX = 2
#: ... a site farther from it than its disc's reach counts within TOUCH_MM where the paper there is under this share
#: of the dots read's level: the dark area's half-shadow (a soft shadow's edge), not the paper beside a hard band
PENUMBRA_SHARE = 0.9
#: ... at this many of the placed cells' sites near its border at least (:func:`hidden_sites`)
BORDER_DOTS_MIN = 2
#: a line before the text's first (after its last) not said hidden with this share of its sites or more under a dark
#: band (a row of its cells): said as a band the braille may run into (:func:`band_note_message`; review 27, H1)
UNDER_BAND_SHARE = 0.3
#: ... and this share of the sites the border cuts (:func:`hidden_sites`' reaches: a line's row along it) at least:
#: braille fills 30-50 % of a line's sites, a row of it along the border a quarter or more; the paper's texture at the
#: threshold beside a hard black band is a few in a hundred (DSBI OPD+1 under a lid's band 6 mm above its first row:
#: 2 of the 133 sites of the line before the first, 180 sites said hidden; session 27); 3 %, twice that: in a soft
#: border's half-shadow a line's dots show dimmer, and at 10 % a band at 10 % of the light with a 3 mm soft border over
#: whole lines went unsaid (hidden_area.py seed 101: 225 dots under it, PASS; late in session 27, set on that seed)
CUT_SITES_SHARE = 0.03
#: the line before the text's first (after its last) is no line of it under a dark band where this share of its sites
#: or more lie on the paper clear of the band (a row of its cells: 1/3), no dot read there, no dot cut by the band's
#: border: the band lies in the page's margin (DSBI M+1 under a black band 4 mm wide 6 mm above its first row: 84
#: sites hidden, 'the paper beyond it'; session 27)
BLANK_ROW_SHARE = 0.3
#: a line (or cell) of the lattice runs into the dark area where at least this share of its next cell's sites lie in it
SITES_IN_DARK = 0.5
#: a line ending this many cells or fewer before the dark area, another's braille going on into it, runs into it too
MAX_GAP_CELLS = 3
#: the lattice is followed into the dark area over at most this many cells (lines) past the text's last
MAX_RUN = 60


def dark_area(rect: np.ndarray, valid: np.ndarray | None, dots: pd.DataFrame, profile, px_per_mm: float):
    """Where no dot could be read (see :func:`hidden_sites`): (the mask on :func:`paper_level`'s grid, that grid's
    px/mm, the paper's level at the image's pixels, what was measured: the dots' level, their shading, the noise in
    the dark, the level under which it is dark), or None where there is no such area."""
    import cv2

    placed = dots[dots["line"] >= 0]
    if len(placed) < 12:
        return None
    level, ppm = paper_level(rect, px_per_mm)
    f = ppm / px_per_mm
    xy = placed[["x_rect_px", "y_rect_px"]].to_numpy(float)
    gi = np.clip(np.rint(xy * f).astype(int), 0, [level.shape[1] - 1, level.shape[0] - 1])
    ref = float(np.median(level[gi[:, 1], gi[:, 0]]))
    if ref <= 0:
        return None
    dark0 = level < DARK_SHARE * ref
    if valid is not None:
        v = cv2.resize(valid.astype(np.uint8), (level.shape[1], level.shape[0]), interpolation=cv2.INTER_NEAREST) > 0
        dark0 &= cv2.erode(v.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # (no data: the image's edge, not dark)
    if not dark0.any():
        return None
    dark0 = _without_read_parts(dark0, gi, ppm)
    if not dark0.any():
        return None
    radius_px = (profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm
    shading = float(np.median(_disc_max(rect, xy, radius_px) - _disc_min(rect, xy, radius_px)))
    full = cv2.resize(level, (rect.shape[1], rect.shape[0]), interpolation=cv2.INTER_LINEAR)
    dk = cv2.resize(dark0.astype(np.uint8), (rect.shape[1], rect.shape[0]), interpolation=cv2.INTER_NEAREST) > 0
    r = (np.asarray(rect, np.float32) - full)[dk]
    r = r[:: max(1, r.size // 200_000)]
    noise = max(float(1.4826 * np.median(np.abs(r - np.median(r)))), NOISE_FLOOR)
    # (the dots' shading scaled by the light left there, against the noise there: under this level a dot would
    # not stand out; a shadow above it that still hides dots from the detector is dark all the same: the lattice's
    # lines are followed into what the detector read nothing in)
    under = min(DARK_SHARE, HIDDEN_SIGMAS * noise / max(shading, 1e-6)) * ref
    dark = dark0
    return dark, ppm, full, {"dots_level_pct": round(100 * ref, 1), "dot_shading_pct": round(100 * shading, 1),
                       "noise_pct": round(100 * noise, 2), "dark_under_pct": round(100 * DARK_SHARE * ref, 1),
                       "shading_lost_under_pct": round(100 * under, 1),
                       "dark_level_pct": round(100 * float(np.median(level[dark0])), 1)}


#: a dark area's part is read, not hidden, where the dots placed in it (farther than TOUCH_MM inside) are at least
#: this share of what the paper's density of placed dots within the text would put there (new user 25: a quarter of
#: the bundled photo at 40 % of the light, all 362 dots read, was said to hide 72 sites)
READ_DENSITY_SHARE = 0.5


def _without_read_parts(dark: np.ndarray, gi: np.ndarray, ppm: float) -> np.ndarray:
    """`dark` (the paper level's grid) less its connected parts in which the detector read the braille: their dots
    placed deep inside at :data:`READ_DENSITY_SHARE` of the density of the dots placed on the paper, within the
    placed dots' hull (`gi`: their grid cells). A shadow the dots are read through hides nothing."""
    import cv2

    n, lab = cv2.connectedComponents(dark.astype(np.uint8), connectivity=8)
    depth_mm = cv2.distanceTransform(dark.astype(np.uint8), cv2.DIST_L2, 3) / ppm
    deep = depth_mm[gi[:, 1], gi[:, 0]] > TOUCH_MM
    if n < 2 or not deep.any():
        return dark
    hull = np.zeros(dark.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(gi.astype(np.int32)), 1)
    hull = hull > 0
    on_paper = ~dark[gi[:, 1], gi[:, 0]]
    paper_mm2 = np.count_nonzero(hull & ~dark) / ppm ** 2
    if paper_mm2 <= 0 or not on_paper.any():
        return dark
    density = on_paper.sum() / paper_mm2  # (placed dots per mm^2 of the text's paper)
    out = dark.copy()
    for k, n_deep in zip(*np.unique(lab[gi[deep, 1], gi[deep, 0]], return_counts=True)):
        area_mm2 = np.count_nonzero((lab == k) & (depth_mm > TOUCH_MM) & hull) / ppm ** 2
        if n_deep >= 3 and n_deep >= READ_DENSITY_SHARE * density * area_mm2:
            out[lab == k] = False
    return out


def _disc_max(rect: np.ndarray, xy_px: np.ndarray, radius_px: float) -> np.ndarray:
    """The brightest pixel of each disc (0.0 for a disc beyond the image): a dot's highlight."""
    return 1.0 - _disc_min(1.0 - np.asarray(rect, np.float32), xy_px, radius_px)


def _window_on_paper(rect: np.ndarray, xy_px: np.ndarray, radius_px: float, paper: np.ndarray):
    """The pixels of each disc's window (two radii round its centre) that `paper` holds, NaN elsewhere: (the discs
    whose window lies in the image, their values (one row a disc), the disc's and the ring's (one to two radii out)
    masks of a row); the rows None where no window lies in the image."""
    r = int(np.ceil(2 * radius_px))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    d2 = (xx * xx + yy * yy).ravel()
    disc, ring = d2 <= radius_px * radius_px, (d2 > radius_px * radius_px) & (d2 <= 4 * radius_px * radius_px)
    h, w = rect.shape[:2]
    c = np.rint(np.asarray(xy_px, float).reshape(-1, 2)).astype(np.int64)
    ok = (c[:, 0] - r >= 0) & (c[:, 0] + r < w) & (c[:, 1] - r >= 0) & (c[:, 1] + r < h)
    if not ok.any():
        return ok, None, disc, ring
    iy, ix = c[ok, 1, None] + yy.ravel()[None], c[ok, 0, None] + xx.ravel()[None]
    # (the window's pixels cast, not the whole image: each call copied the rectified frame to float32)
    return ok, np.where(paper[iy, ix], np.asarray(rect)[iy, ix].astype(np.float32), np.nan), disc, ring


def _over_paper_round(rect: np.ndarray, xy_px: np.ndarray, radius_px: float, paper: np.ndarray) -> np.ndarray:
    """Each disc's brightest pixel over the paper round it: the median of its ring (one to two radii out), both of
    the pixels `paper` holds (the paper, not the dark area nor its border's pixels: a site straddling a dark border,
    its centre in the dark, has its disc's paper part over the dark level at its centre, though no dot is there; the
    rectified image's interpolation rings at a black border, its first paper row 10 % over the paper; new user 26:
    a lid's band 6.4 mm above the first row, 114 sites 'cut at its border'). 0.0 for a disc beyond the image or
    without such paper."""
    out = np.zeros(len(xy_px))
    ok, v, disc, ring = _window_on_paper(rect, xy_px, radius_px, paper)
    if v is not None:
        a = np.where(disc[None], v, np.nan)
        b = np.where(ring[None], v, np.nan)
        has = np.isfinite(a).any(1) & (np.isfinite(b).sum(1) >= 3)
        val = np.zeros(len(a))
        if has.any():
            val[has] = np.nanmax(a[has], axis=1) - np.nanmedian(b[has], axis=1)
        out[ok] = val
    return out


def _ring_level(rect: np.ndarray, xy_px: np.ndarray, radius_px: float, paper: np.ndarray) -> np.ndarray:
    """The paper's own level round each disc: the median of its ring's pixels (one to two radii out) that `paper`
    holds (over the dark area's level, off its border's ringing); 0.0 without such paper or beyond the image. Unlike
    :func:`paper_level`'s 6-mm median, it is not pulled down beside a hard black band (a scan's lid, a ruler): the
    paper there is at its full level, where a soft shadow's half-shadow is darker."""
    out = np.zeros(len(xy_px))
    ok, v, _, ring = _window_on_paper(rect, xy_px, radius_px, paper)
    if v is not None:
        v = v[:, ring]
        has = np.isfinite(v).sum(1) >= 3
        val = np.zeros(len(v))
        if has.any():
            val[has] = np.nanmedian(v[has], axis=1)
        out[ok] = val
    return out


def hidden_sites(dots: pd.DataFrame, sides, profile, rect: np.ndarray, valid: np.ndarray | None, px_per_mm: float,
                 unread: dict | None = None, notes: list | None = None) -> dict | None:
    """The lattice's sites hidden by a dark area over the sheet (``incomplete.hidden``), or None.

    The dark area (:func:`dark_area`): the paper's level under :data:`DARK_SHARE` of the dots read's; the image's
    pixels without data are the image's edge, not dark. Where the detector read dots in it, the lattice runs on
    through it and nothing is hidden. Each line of the lattice (a site's pixel from the
    side's placed dots by an affine map) is followed from its last read cell (and from its first) into it, cell by
    cell while :data:`SITES_IN_DARK` of a cell's sites lie in it (and the lines past the first and the last likewise):
    those sites could hold dots nobody could see. They are *hidden* where the braille goes on there: dots read at the
    dark area's border (within :data:`TOUCH_MM`: cut by it), other lines' cells read past where this one runs into
    it, the lattice's empty sites inside the text in it, or the paper again beyond it. A dark table beside a sheet
    with margins holds no site of the next cell: it is none of this."""
    from .pipeline import site_model

    found = dark_area(rect, valid, dots, profile, px_per_mm)
    if found is None:
        return None
    import cv2

    dark, ppm, full_level, measured = found
    dark = _without_read_shade(dark, rect, valid, dots, px_per_mm, measured["dots_level_pct"] / 100)
    if not dark.any():
        return None
    radius_px = (profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm

    def _highlight(img, xy_px, r_px, local=False):
        """Each disc's brightest pixel over the paper's level at its centre (a dot's highlight; a dark area's
        border only darkens); `local`: and over the paper round it (:func:`_over_paper_round`), the less of the two
        (an empty site whose disc reaches from the dark onto the paper shows no dot)."""
        c = np.clip(np.rint(np.asarray(xy_px, float)).astype(int), 0, [img.shape[1] - 1, img.shape[0] - 1])
        out = _disc_max(img, xy_px, r_px) - full_level[c[:, 1], c[:, 0]]
        if local:
            big = out >= BORDER_DOT_SHARE * highlight
            if big.any():
                out[big] = np.minimum(out[big], _over_paper_round(img, np.asarray(xy_px, float)[big], r_px,
                                                                  paper_px()))
        return out

    placed_xy = dots.loc[dots["line"] >= 0, ["x_rect_px", "y_rect_px"]].to_numpy(float)
    highlight = float(np.median(_highlight(rect, placed_xy, radius_px)))
    floor = measured["dots_level_pct"] / 100 * DARK_SHARE  # (the dark area's level: paper over it)
    reach_mm = profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM + OUTLINE_MM  # (a disc cut by the dark's border)
    ref_level = measured["dots_level_pct"] / 100

    @functools.cache
    def paper_px():
        """The rectified image's pixels on paper, over `floor`, BORDER_PX or more from any under it (a black
        border's interpolation's ringing out); made once, where asked for."""
        k = 2 * BORDER_PX + 1
        return cv2.erode((np.asarray(rect, np.float32) >= floor).astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    measured["dot_highlight_pct"] = round(100 * highlight, 1)

    gh, gw = dark.shape
    near_px = cv2.distanceTransform((~dark).astype(np.uint8), cv2.DIST_L2, 3)  # (on the level grid)
    light = np.ones(dark.shape, bool) if valid is None else cv2.resize(
        valid.astype(np.uint8), (gw, gh), interpolation=cv2.INTER_NEAREST) > 0
    paper = light & ~dark
    labels = cv2.connectedComponents(cv2.dilate(dark.astype(np.uint8), np.ones((5, 5), np.uint8)), connectivity=8)[1]
    dot_of = np.arange(1, 7)
    sides_out = {}

    def one_side(side):  # (a side's lattice followed into the dark area: its sites hidden, or None)
        sd = dots[(dots["side"] == side) & (dots["line"] >= 0)]
        model = site_model(sd, profile, linear=True)
        if model is None:
            return None
        nominal, coef = model
        blocked = {tuple(s) for s in ((unread or {}).get("sides", {}).get(side, {}).get("unread", []))}

        def grid(line, cell, dot):
            xy = nominal(line, cell, dot)[:, :coef.shape[0]] @ coef * (ppm / px_per_mm)
            g = np.rint(xy).astype(int)
            inside = (g[:, 0] >= 0) & (g[:, 0] < gw) & (g[:, 1] >= 0) & (g[:, 1] < gh)
            return g, inside

        def state(line, cells, first=False):
            """Per cell of `line`: 1 in the dark, 2 on paper, 0 neither (beyond the image, no data); `first`: the
            first cell is in the dark where any of its sites is."""
            cells = np.asarray(cells, int)
            ll, cc, dd = (np.repeat(line, 6 * len(cells)), np.repeat(cells, 6), np.tile(dot_of, len(cells)))
            g, inside = grid(ll, cc, dd)
            d = np.zeros(len(g), bool)
            p = np.zeros(len(g), bool)
            d[inside] = dark[g[inside, 1], g[inside, 0]]
            p[inside] = paper[g[inside, 1], g[inside, 0]]
            d, p = d.reshape(-1, 6).mean(1), p.reshape(-1, 6).mean(1)
            st = np.where(d >= SITES_IN_DARK, 1, np.where(p >= SITES_IN_DARK, 2, 0))
            if (first and len(st) > 1 and st[1] == 1
                    and (near_px[g[:6][inside[:6], 1], g[:6][inside[:6], 0]] <= TOUCH_MM * ppm).any()):
                st[0] = 1  # (the cell the dark's border cuts through, a site within TOUCH_MM of it and the next cell
                # in the dark: its sites too; a border along the line, the next cell on paper, is none)
            return st

        L, C = sd["line"].to_numpy(int), sd["cell"].to_numpy(int)
        xy = sd[["x_rect_px", "y_rect_px"]].to_numpy(float) * (ppm / px_per_mm)
        g = np.clip(np.rint(xy).astype(int), 0, [gw - 1, gh - 1])
        hidden: set = set()
        evidence: set = set()
        proven: set = set()
        pending: list = []

        def labels_of(sites):
            a_ = np.asarray(sites, int)
            g_, in_ = grid(a_[:, 0], a_[:, 1], a_[:, 2])
            return set(labels[g_[in_, 1], g_[in_, 0]].tolist()) - {0}

        taken = set(zip(L.tolist(), C.tolist(), sd["dot"].to_numpy(int).tolist()))
        shown = BORDER_DOT_SHARE * highlight  # (a dot shows: its highlight this share of the dots read's)
        c_lo, c_hi = int(C.min()), int(C.max())
        ends = {int(line): (int(C[L == line].min()), int(C[L == line].max())) for line in np.unique(L)}

        def reaches(xy_px, near_):
            """Whether each site (`xy_px`, `near_` its distance to the dark area on the level grid) is cut by the dark
            area's border: its disc, with the detector's margin, reaches it, or it lies within TOUCH_MM of it in its
            half-shadow, the paper round it (:func:`_ring_level`) under PENUMBRA_SHARE of the dots read's level. Beside
            a hard black band the level grid's 6-mm median is pulled down, the paper is not (new user 26: a lid's band
            6 mm above a DSBI page's first row, 180-552 sites 'cut at its border', the paper's texture 1.75 mm from
            it taken for dots)."""
            out = near_ <= reach_mm * ppm
            soft = ~out & (near_ <= TOUCH_MM * ppm)
            if soft.any():
                out[soft] = _ring_level(rect, np.asarray(xy_px, float)[soft], radius_px,
                                        paper_px()) < PENUMBRA_SHARE * ref_level
            return out

        # (the dots read that the dark area's border cuts)
        touching = reaches(sd[["x_rect_px", "y_rect_px"]].to_numpy(float), near_px[g[:, 1], g[:, 0]])

        def shows(lines, cells, need=1, share=0.0):
            """Whether a dot shows, not read, on `need` sites of these cells (each line's) or more, and `share` of
            those whose disc reaches the dark area (:func:`reaches`): its disc's highlight, over the paper round it,
            :data:`BORDER_DOT_SHARE` of the dots read's."""
            ll, cc = np.repeat(np.asarray(lines, int), 6), np.repeat(np.asarray(cells, int), 6)
            dd = np.tile(dot_of, len(np.atleast_1d(lines)))
            xy_px = nominal(ll, cc, dd)[:, :coef.shape[0]] @ coef
            free = ~np.array([(a_, b_, c_) in taken for a_, b_, c_ in zip(ll.tolist(), cc.tolist(), dd.tolist())])
            g_, in_ = grid(ll, cc, dd)  # (only a site whose disc reaches the dark is cut by it, or one within
            # TOUCH_MM of it in its half-shadow: the paper's texture 1.3-2.3 mm below a lid's band, on paper at its
            # full level, is no dot cut; new user 26, scan_lid50: 114 sites hidden)
            free[in_] &= reaches(xy_px[in_], near_px[g_[in_, 1], g_[in_, 0]])
            free[~in_] = False
            n_free = int(free.sum())
            return bool(n_free and (_highlight(rect, xy_px[free], radius_px, local=True) >= shown).sum()
                        >= max(need, share * n_free))

        def seen_blank(line, cells):
            """Whether :data:`BLANK_ROW_SHARE` of the sites of `line`'s `cells` or more lie on the paper with their
            discs clear of the dark area (a dot there would have been read: none was, the line beyond the text)."""
            ll, cc = np.repeat(np.full(len(cells), line), 6), np.repeat(np.asarray(cells, int), 6)
            g_, in_ = grid(ll, cc, np.tile(dot_of, len(cells)))
            seen = np.zeros(len(g_), bool)
            seen[in_] = paper[g_[in_, 1], g_[in_, 0]] & (near_px[g_[in_, 1], g_[in_, 0]] > reach_mm * ppm)
            return bool(seen.mean() >= BLANK_ROW_SHARE)

        def follow(line, start, step, read_beyond, cut):
            cells = start + step * np.arange(MAX_RUN)
            st = state(line, cells, first=True)
            run = int(np.argmax(st != 1)) if (st != 1).any() else MAX_RUN
            if not run:  # (a line ending a word or two before it, read empty on paper: its run, if another's
                # shows the braille going on into the same dark area)
                skip = int(np.argmax(st != 2)) if (st != 2).any() else MAX_RUN
                if 0 < skip <= MAX_GAP_CELLS and st[skip] == 1:
                    rest = st[skip:]
                    run = int(np.argmax(rest != 1)) if (rest != 1).any() else len(rest)
                    pending.append((step, int(cells[skip]),
                                    [(line, int(c), d) for c in cells[skip:skip + run] for d in dot_of]))
                return
            why = []
            if cut or shows([line], [start]):
                why.append("dots cut at its border")
            if read_beyond:
                why.append("other lines go on past it")
            if run < MAX_RUN and st[run] == 2:
                why.append("the paper beyond it")
            sites = [(line, int(c), d) for c in cells[:run] for d in dot_of]
            # (and the line's end cell's own sites whose disc reaches the dark, the cell its border cuts through: its
            # dots on the paper read up to it since session 27 in a camera view, the rest of the cell was left out,
            # 'beyond the paper found')
            g_end, in_end = grid(np.full(6, line), np.full(6, start - step), dot_of)
            in_end[in_end] = near_px[g_end[in_end, 1], g_end[in_end, 0]] <= reach_mm * ppm
            sites += [(line, int(start - step), int(d)) for d in dot_of[in_end]]
            if why:
                evidence.update(why)
                hidden.update(sites)
                proven.update((step, lab, int(start)) for lab in labels_of(sites))
            else:  # (hidden too where another line runs into the same dark area with the braille seen going on)
                pending.append((step, int(start), sites))

        # the placed cells' sites on the paper whose disc reaches the dark area's border (within TOUCH_MM of it), no dot
        # read there, where a dot shows: cut by its border, or too near it for the detector's support (review 25: a
        # lid's band 0.8 mm above the first row, its 16 dots unread, PASS)
        pc = np.unique(np.stack([L, C], 1), axis=0)
        bl, bc, bd = np.repeat(pc[:, 0], 6), np.repeat(pc[:, 1], 6), np.tile(dot_of, len(pc))
        bg, b_in = grid(bl, bc, bd)
        at_border = np.zeros(len(bl), bool)
        at_border[b_in] = (near_px[bg[b_in, 1], bg[b_in, 0]] <= TOUCH_MM * ppm) & ~dark[bg[b_in, 1], bg[b_in, 0]]
        at_border &= ~np.array([s_ in taken for s_ in zip(bl.tolist(), bc.tolist(), bd.tolist())], bool)
        if at_border.any():
            b_xy = nominal(bl[at_border], bc[at_border], bd[at_border])[:, :coef.shape[0]] @ coef
            show = _highlight(rect, b_xy, radius_px) >= shown
            if show.sum() >= max(BORDER_DOTS_MIN, CUT_SITES_SHARE * len(show)):
                evidence.add("dots cut at its border")
                hidden.update(zip(bl[at_border][show].tolist(), bc[at_border][show].tolist(),
                                  bd[at_border][show].tolist()))
        for line in range(int(L.min()), int(L.max()) + 1):
            if line not in ends:  # an empty line inside the text: its sites across the side's cells
                st = state(line, np.arange(c_lo, c_hi + 1))
                if (st == 1).any():
                    evidence.add("empty sites inside the text")
                    hidden.update((line, int(c), d) for c, s in zip(range(c_lo, c_hi + 1), st) if s == 1
                                  for d in dot_of)
                continue
            a, b = ends[line]
            on = L == line
            follow(line, b + 1, 1, c_hi > b, bool(touching[on & (C == b)].any()))
            follow(line, a - 1, -1, c_lo < a, bool(touching[on & (C == a)].any()))
            inner = np.arange(a + 1, b)  # the line's empty cells between read ones in the dark
            read = set(C[on].tolist())
            inner = np.array([c for c in inner if c not in read], int)
            if len(inner):
                st = state(line, inner)
                if (st == 1).any():
                    evidence.add("empty sites inside the text")
                    hidden.update((line, int(c), d) for c in inner[st == 1] for d in dot_of)
        for start, step, edge_line in ((int(L.max()) + 1, 1, int(L.max())), (int(L.min()) - 1, -1, int(L.min()))):
            span = np.arange(c_lo, c_hi + 1)
            # (a line's span of sites: BORDER_DOTS_MIN of them, as at the border of the placed cells; one site of
            # 180 at the threshold is the paper's texture: new user 26, a DSBI page under a black lid's band)
            cut = bool(touching[L == edge_line].any()) or shows(np.full(len(span), start), span, BORDER_DOTS_MIN,
                                                                CUT_SITES_SHARE)
            # (the line the dark's border cuts through, the next one in the dark: its cells with a site within
            # TOUCH_MM of it too)
            ll, cc = np.repeat(np.full(len(span), start), 6), np.repeat(span, 6)
            g0, in0 = grid(ll, cc, np.tile(dot_of, len(span)))
            near0 = np.zeros(len(g0), bool)
            near0[in0] = near_px[g0[in0, 1], g0[in0, 0]] <= TOUCH_MM * ppm
            near0 = near0.reshape(-1, 6).any(1)
            partial = (near0.any() and (state(start, span) == 1).mean() < SITES_IN_DARK
                       and (state(start + step, span) == 1).mean() >= SITES_IN_DARK)
            run = 1 if partial else 0
            while run < MAX_RUN:
                st = state(start + step * run, span)
                if (st == 1).mean() < SITES_IN_DARK:
                    break
                run += 1
            after = state(start + step * run, span) if run < MAX_RUN else np.zeros(1)
            why = (["dots cut at its border"] if cut else []) + (
                ["the paper beyond it"] if run and (after == 2).mean() >= SITES_IN_DARK else [])
            if why and not cut and seen_blank(start, span):  # (the next line's rows on the paper, clear of the dark,
                # hold no dot: no line of the text lies there, the band is in the page's margin)
                why = []
            if not (run and why) and notes is not None:
                # (the band's border within the next line's predicted rows, or the line wholly under it: its rows
                # seen blank on the paper are no proof of a margin, a line of a-j holds no dot 3 or 6; review 27,
                # H1: 27-29 dots under a band 1.0-1.25 mm below such a line's row 2, PASS and nothing said)
                ll, cc = np.repeat(np.full(len(span), start), 6), np.repeat(span, 6)
                gn, inn = grid(ll, cc, np.tile(dot_of, len(span)))
                in_dark = np.zeros(len(gn), bool)
                in_dark[inn] = dark[gn[inn, 1], gn[inn, 0]]
                if in_dark.mean() >= UNDER_BAND_SHARE:
                    notes.append({"side": side, "line": int(start), "before": step < 0,
                                  "rows_under_pct": round(100 * float(in_dark.mean()), 0),
                                  "cells": [c_lo, c_hi]})
            if run and why:
                evidence.update(why)
                for k in range(run):
                    st = state(start + step * k, span)
                    if k == 0 and partial:
                        st = np.where(near0, 1, st)
                    hidden.update((start + step * k, c, d) for c, s in zip(range(c_lo, c_hi + 1), st) if s == 1
                                  for d in dot_of)
        for step, start, sites in pending:  # (the same dark area, entered in the same direction, near where a line
            # with its braille seen going on entered it)
            if any(p_step == step and lab in labels_of(sites) and abs(p_start - start) <= MAX_GAP_CELLS
                   for p_step, lab, p_start in proven):
                hidden.update(sites)
        hidden -= blocked
        hidden -= taken
        if not hidden:
            return None
        rim = near_px[g[:, 1], g[:, 0]] <= (profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM + OUTLINE_MM) * ppm
        h = np.array(sorted(hidden), int)
        from .worn import nominal_uv

        uv = nominal_uv(profile)
        u, v = uv(h[:, 0], h[:, 1], h[:, 2])
        u0, v0 = uv(int(L.min()), c_lo, 1)
        return {
            "sites": int(len(h)), "lines": sorted({int(x) for x in h[:, 0]}),  # (0-based, as dots.csv; lines
            # before the first read are negative)
            "cells": [int(h[:, 1].min()), int(h[:, 1].max())],
            "region_mm": [round(float(x), 1) for x in (u.min() - u0, v.min() - v0, u.max() - u0, v.max() - v0)],
            "hidden": h.tolist(),  # (0-based, as dots.csv; every site, summary.json's at most LISTED_SITES: listed)
            "evidence": sorted(evidence),
            "rim_dot_ids": _ids(sd[rim])}  # (the dots read it cuts: withheld)

    for side in sides:
        got = one_side(side)
        if got:
            sides_out[side] = got
    if not sides_out:
        return None
    return {"sides": sides_out, "sites": int(sum(s["sites"] for s in sides_out.values())), **measured}


def with_hidden(inc: dict | None, hidden: dict | None) -> dict | None:
    """`inc` with the sites a dark area hides (:func:`hidden_sites`) added: cause ``hidden``, counted among the
    unread sites."""
    if not hidden:
        return inc
    out = _with_cause(inc, "hidden", hidden)
    out["unread_sites"] = int(out.get("unread_sites", 0)) + hidden["sites"]
    return out


#: summary.json lists at most this many sites of each side's ``unread`` and ``hidden`` (a sheet wholly under a dark
#: area holds thousands); the counts and regions are of all of them, and so is --expect's count of the job's dots
#: there (review 25: a 2000-site cap sent 644 of 1648 hidden job dots to "the sheet is smaller than the job's page")
LISTED_SITES = {"unread": 500, "hidden": 2000}


def listed(inc: dict | None) -> dict | None:
    """`inc` as summary.json keeps it: each side's site lists cut to :data:`LISTED_SITES` (a copy; `inc` unchanged)."""
    if not inc:
        return inc
    import copy

    out = copy.copy(inc)
    if "sides" in out:
        out["sides"] = {k: {**v, "unread": v["unread"][:LISTED_SITES["unread"]]} if "unread" in v else v
                        for k, v in out["sides"].items()}
    if (out.get("hidden") or {}).get("sides"):
        out["hidden"] = {**out["hidden"], "sides": {
            k: {**v, "hidden": v["hidden"][:LISTED_SITES["hidden"]]} for k, v in out["hidden"]["sides"].items()}}
    return out


def _cells_word(c0: int, c1: int) -> str:
    """Cells `c0`-`c1` as people count them (from 1); those before the first cell read (0 or less) counted apart
    (review 25: "cells -4-0")."""
    if c0 >= 1:
        return f"cell{'s' if c0 != c1 else ''} {c0}{'' if c0 == c1 else f'-{c1}'}"
    before = min(c1, 0) - c0 + 1
    said = f"{before} cell{'s' if before > 1 else ''} before cell 1"
    return said if c1 < 1 else f"cell{'s' if c1 > 1 else ''} 1{'' if c1 == 1 else f'-{c1}'} and {said}"


def _lines_said(lines) -> str:
    """Lines as people count them (from 1); those before the first line read (0 or less: the lattice's own numbering)
    counted apart, as :func:`_cells_word` does cells."""
    from .pipeline import _lines_word

    before = [n for n in lines if n < 1]
    where = _lines_word([n for n in lines if n >= 1]) if len(before) < len(lines) else ""
    if before:
        where = (f"{where} and " if where else "") + f"{len(before)} line{'s' if len(before) > 1 else ''} before line 1"
    return where


def _where_parts(sides: dict, both: bool) -> str:
    """Each side's hidden sites as the warnings say them: lines and cells from 1 (those before the first read counted
    apart), and their region in the sheet frame."""
    parts = []
    for side, s in sides.items():
        x0, y0, x1, y1 = s["region_mm"]
        c0, c1 = (v + 1 for v in s["cells"])  # (summary.json's from 0, the message's from 1)
        parts.append(f"{(side + ' ') if both else ''}{_lines_said([v + 1 for v in s['lines']])}, "
                     f"{_cells_word(c0, c1)} (x {x0:.0f} to {x1:.0f} mm, y {y0:.0f} to {y1:.0f} mm)")
    return "; ".join(parts)


def _also(rim_dots: int, black: int) -> tuple[str, str]:
    """The clauses a hidden area's warning adds: the `black` light's unread sites at the sensor's black within it
    (counted in incomplete.unread) after its sites, the `rim_dots` dots read that it cuts (withheld) after its
    verdict."""
    return ((f", and {black} more in it at the sensor's black (incomplete.unread)" if black else ""),
            (f"; the {rim_dots} dot{'s' if rim_dots != 1 else ''} read at its rim, cut by it, not measured: status "
             "withheld" if rim_dots else ""))


def hidden_message(hidden: dict, both: bool = False, scan: bool = False, rim_dots: int = 0, black: int = 0) -> str:
    """The warning of the sites a dark area hides: where, what was measured, what to try (`scan`: a scan's words;
    `rim_dots`, `black`: :func:`_also`)."""
    ev = sorted({e for s in hidden["sides"].values() for e in s["evidence"]})
    n = hidden["sites"]
    more, rim = _also(rim_dots, black)
    return (f"incomplete: {n} lattice site{'s' if n != 1 else ''} hidden by a dark area over the sheet "
            f"({_where_parts(hidden['sides'], both)}){more}: the braille runs into it ({', '.join(ev)}), and there the "
            f"image is at {hidden['dark_level_pct']:.0f} % of white (the dots read lie on paper at "
            f"{hidden['dots_level_pct']:.0f} %) and no dot was read in it: too dark, or not paper; a dot there, or a "
            f"defect, cannot be seen, so the sheet is not passed (verdict 'incomplete'; its violations, if any, "
            f"stand{rim}): light the whole sheet, take away what lies over it or casts the shadow (a hand, a ruler, "
            "the camera's or a lamp's shadow, a lid or mat over the page), and "
            f"{'scan' if scan else 'photograph'} it again (see summary.json incomplete.hidden)")


def band_note_message(notes: list, both: bool = False, scan: bool = False) -> str:
    """The warning of a dark band over the predicted rows of the line before the first read (after the last) that is
    not said hidden (:func:`hidden_sites`' `notes`): its rows seen on the paper blank, the rest under the band; the
    sheet is passed on what was read, what to try said."""
    n = notes[0]
    where = ("before the first line read" if n["before"] else "after the last line read")
    sides = sorted({x["side"] for x in notes})
    side = f" ({', '.join(sides)})" if both else ""
    todo = ("open the lid fully or move what lies over the page (a ruler, a mat) and scan" if scan else
            "take away what lies over the page or casts the shadow and photograph")
    return (f"a dark band over the sheet covers {n['rows_under_pct']:.0f} % of the sites of the line {where}{side} "
            f"(cells {n['cells'][0] + 1}-{n['cells'][1] + 1}): the braille may run into it: no dot was read on the "
            "paper beside its border, which a page's margin shows but so does a line of dots 1, 2, 4, 5 only (a-j) "
            f"with its rows 1-2 under the band, so dots under it cannot be ruled out; the verdict is of the lines "
            f"read: {todo} it again to be sure (see summary.json incomplete.hidden: none said)")


#: a dot read whose disc (:data:`DISC_MARGIN_MM` round a nominal dot) comes this near (mm) an object's outline or a
#: dark area that hides sites is cut by it: neither its size nor its place is measured (status ``withheld``; new
#: user 26: three dots 117-120 px from a 115 px coin's centre read as small_dot violations, verdict fail); the
#: outline's own blur (the sheet finder's patch, the paper level's grid)
OUTLINE_MM = 0.5
#: an object lying on the text (:func:`covered_sites`): a detection this far (mm) inside its outline is a dot read
#: through it (a stain, not an object; its rim's edge makes strays: pipeline's COVER_RIM_MM)
COVER_CORE_MM = 1.5


def clipped_at(rect: np.ndarray, xy_px: np.ndarray, profile, px_per_mm: float) -> np.ndarray:
    """Per site (`xy_px`, rectified pixels): whether the image cannot show a dot there: its disc (a nominal dot and
    :data:`DISC_MARGIN_MM` round it) :data:`ON_WHITE_SHARE` at the sensor's white or :data:`DISC_SHARE` at its black.
    A job's dot not found there is not seen to be missing (new user 25: under a 1.2 x hot spot 8 printed dots, each
    one's patch 93-100 % at 255, were 'missing_dot' rows of --expect)."""
    radius_px = (profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm
    white, black = _disc_shares(rect, np.asarray(xy_px, float).reshape(-1, 2), radius_px)
    return (white >= ON_WHITE_SHARE) | (black >= DISC_SHARE)


def _corner_reach(u: pd.DataFrame, L: np.ndarray, C: np.ndarray, centre_in: np.ndarray) -> list:
    """Why the object's unread sites `u` (line, cell) are the text's where it lies over the text's corner or side:
    the text read beside it reaches under it both ways, a line through it read before or after it and a cell through
    it read on lines above or below it (the lattice's extent, its lines' lengths and the lines beside it, runs on
    under it), and the centre of one of those sites lies inside its outline (`centre_in`; an object beside the
    text, its outline within a disc of the text's last sites, hides none). [] otherwise. `L`, `C`: the side's dots
    read (line, cell). (New user 27: a hand over the text's bottom-right corner, 33 of 362 dots under it, PASS.)"""
    if not centre_in.any():
        return []
    # (along: on a line through it, the text read up to it, within a cell of its sites: an object on a short line's
    # blank tail, cells past the line's last word, lies on the text's end, not its corner; late review 27 M1)
    along = any(len(c) and (c.min() < g["cell"].min() or c.max() > g["cell"].max())
                and np.abs(c[:, None] - g["cell"].to_numpy()[None, :]).min() <= 1
                for line, g in u.groupby("line") for c in [C[L == line]])
    across = any(len(ln) and (ln.min() < g["line"].min() or ln.max() > g["line"].max())
                 for cell, g in u.groupby("cell") for ln in [L[C == cell]])
    return ["the text read beside it reaching under it (its lines' length, the lines beside it)"] \
        if along and across else []


def covered_sites(dots: pd.DataFrame, sides, profile, covered: list | None, px_per_mm: float,
                  unread: dict | None = None) -> dict | None:
    """The lattice's sites hidden by an object lying on the text (a label, a coin, a clip: ``incomplete.hidden``'s
    form, its ``covered`` the objects), or None.

    `covered`: the sheet finder's patches inside the paper whose level differs from the paper's
    (:attr:`~braillecheck.dots.sheet.Sheet.covered`, by :data:`~braillecheck.dots.sheet.COVER_LOG` or more, brighter
    or darker: its outline on the rectified grid). A patch hides the braille where

    * no detection lies :data:`COVER_CORE_MM` or more inside its outline (a stain the dots show through holds them),
    * lattice sites of the side's extent lie in it or within a site's disc of it (a nominal dot and
      :data:`DISC_MARGIN_MM` round it: the dot covered in part), not read, and
    * the text goes on round it: on a line through it dots are read on both sides of it (cells before and after),
      or in a cell through it on lines above and below it.

    * or, over the text's corner or side, the text read beside it reaches under it (:func:`_corner_reach`).

    Those sites (the side's lattice, :func:`_sites`, less the light's unread ones in `unread`) are hidden: a dot
    there, or a defect, cannot be seen. Blank cells and lines of clean paper are no patch: nothing is said there.
    Each object's ``outline_px`` is for :func:`object_outlines` to pop (its rim is no shadow's edge)."""
    import cv2

    if not covered:
        return None
    placed = dots[dots["line"] >= 0]
    if len(placed) < 12:
        return None
    all_xy = dots[["x_rect_px", "y_rect_px"]].to_numpy(float)
    rim = max(1, int(round(COVER_CORE_MM * px_per_mm)))
    disc = int(np.ceil((profile.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm))
    edge = int(np.ceil(OUTLINE_MM * px_per_mm))  # (the outline's own blur: its edge's pixels either side)
    site_tables = {side: _sites(dots[(dots["side"] == side) & (dots["line"] >= 0)], profile) for side in sides}
    per_side: dict = {}
    objects = []
    for patch in covered:
        outline = np.asarray(patch["outline_px"], np.int32)
        x0, y0 = outline.min(0) - 1 - disc
        x1, y1 = outline.max(0) + 2 + disc
        shape = (int(y1 - y0), int(x1 - x0))
        inside = cv2.fillPoly(np.zeros(shape, np.uint8), [outline - [x0, y0]], 1)
        core = cv2.erode(inside, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rim + 1,) * 2))
        reach = cv2.dilate(inside, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * disc + 1,) * 2),
                           borderType=cv2.BORDER_CONSTANT, borderValue=0)  # (a site whose disc it covers in part)
        reach_rim = cv2.dilate(inside, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * (disc + edge) + 1,) * 2),
                               borderType=cv2.BORDER_CONSTANT, borderValue=0)  # (a dot read whose disc it cuts)

        def within(xy, mask, x0=x0, y0=y0, shape=shape):
            ij = np.rint(np.asarray(xy, float) - [x0, y0]).astype(np.int64)
            ok = (ij[:, 0] >= 0) & (ij[:, 0] < shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < shape[0])
            out = np.zeros(len(ij), bool)
            out[ok] = mask[ij[ok, 1], ij[ok, 0]] > 0
            return out

        if within(all_xy, core).any():  # (dots read through it: a stain, or a print's patch)
            continue
        n_obj = 0
        rim_of = within(placed[["x_rect_px", "y_rect_px"]].to_numpy(float), reach_rim)
        for side, sites in site_tables.items():
            if sites is None:
                continue
            sd = placed[placed["side"] == side]
            under = within(sites[["x_rect_px", "y_rect_px"]].to_numpy(), reach) & ~sites["taken"].to_numpy()
            if not under.any():
                continue
            blocked = {tuple(s) for s in ((unread or {}).get("sides", {}).get(side, {}).get("unread", []))}
            u = sites[under]
            L, C = sd["line"].to_numpy(int), sd["cell"].to_numpy(int)
            why = []
            for line, g in u.groupby("line"):  # the text read before and after it along a line through it
                c = C[L == line]
                if len(c) and c.min() < g["cell"].min() and c.max() > g["cell"].max():
                    why.append("lines read on both sides of it")
                    break
            for cell, g in u.groupby("cell"):  # and above and below it in a cell through it
                ln = L[C == cell]
                if len(ln) and ln.min() < g["line"].min() and ln.max() > g["line"].max():
                    why.append("lines read above and below it")
                    break
            if not why:  # (an object over the text's corner or side: session 27, new user 27 HIGH 1)
                why = _corner_reach(u, L, C, within(u[["x_rect_px", "y_rect_px"]].to_numpy(), inside))
            if not why:
                continue
            hid = [(int(a), int(b), int(c)) for a, b, c in u[["line", "cell", "dot"]].to_numpy(int)
                   if (int(a), int(b), int(c)) not in blocked]
            if not hid:
                continue
            got = per_side.setdefault(side, {"hidden": set(), "evidence": set(), "extent": sites})
            got["hidden"].update(hid)
            got["evidence"].update(why)
            got.setdefault("rim", set()).update(_ids(placed[rim_of & (placed["side"] == side).to_numpy()]))
            n_obj += len(hid)
        if n_obj:
            step = float(patch["step_log"])
            objects.append({"area_mm2": float(patch["area_mm2"]), "sites": n_obj, "outline_px": outline,
                            "level_pct": round(100 * float(np.exp(step)), 1),  # (its level, of the paper's)
                            "kind": "brighter" if step > 0 else "darker"})
    if not per_side:
        return None
    from .worn import nominal_uv

    uv = nominal_uv(profile)
    sides_out = {}
    for side, got in per_side.items():
        h = np.array(sorted(got["hidden"]), int)
        ext = got["extent"]
        u, v = uv(h[:, 0], h[:, 1], h[:, 2])
        u0, v0 = uv(int(ext["line"].min()), int(ext["cell"].min()), 1)
        sides_out[side] = {
            "sites": int(len(h)), "lines": sorted({int(x) for x in h[:, 0]}),  # (0-based, as dots.csv)
            "cells": [int(h[:, 1].min()), int(h[:, 1].max())],
            "region_mm": [round(float(x), 1) for x in (u.min() - u0, v.min() - v0, u.max() - u0, v.max() - v0)],
            "hidden": h.tolist(),
            "evidence": sorted(got["evidence"] | {"no dot read in it", "its level unlike the paper's"}),
            "rim_dot_ids": sorted(got.get("rim", ()))}
    return {"sides": sides_out, "sites": int(sum(s["sites"] for s in sides_out.values())), "covered": objects}


def with_covered(hidden: dict | None, covered: dict | None) -> dict | None:
    """`hidden` (:func:`hidden_sites`, or None) with the sites an object on the text hides (:func:`covered_sites`)
    added, per side (a site once), its ``covered`` kept: ``incomplete.hidden`` for both (cause ``hidden``)."""
    if not covered:
        return hidden
    if not hidden:
        return covered
    out = {**hidden, "sides": dict(hidden["sides"]), "covered": covered["covered"]}
    for side, c in covered["sides"].items():
        s = out["sides"].get(side)
        if s is None:
            out["sides"][side] = c
            continue
        h = sorted({tuple(x) for x in s["hidden"]} | {tuple(x) for x in c["hidden"]})
        out["sides"][side] = {
            "sites": len(h), "lines": sorted({x[0] for x in h}),
            "cells": [min(x[1] for x in h), max(x[1] for x in h)],
            "region_mm": [min(s["region_mm"][0], c["region_mm"][0]), min(s["region_mm"][1], c["region_mm"][1]),
                          max(s["region_mm"][2], c["region_mm"][2]), max(s["region_mm"][3], c["region_mm"][3])],
            "hidden": [list(x) for x in h], "evidence": sorted(set(s["evidence"]) | set(c["evidence"])),
            "rim_dot_ids": sorted(set(s.get("rim_dot_ids", ())) | set(c.get("rim_dot_ids", ())))}
    out["sites"] = int(sum(s["sites"] for s in out["sides"].values()))
    return out


def covered_message(covered: dict, both: bool = False, scan: bool = False, rim_dots: int = 0,
                    black: int = 0) -> str:
    """The warning of the sites an object on the text hides (:func:`covered_sites`): where, what was measured, what
    to try (`rim_dots`, `black`: :func:`_also`)."""
    objs = "; ".join(f"{o['area_mm2']:.0f} mm^2 at {o['level_pct']:.0f} % of the paper's level" for o in
                     covered["covered"])
    ev = sorted({e for s in covered["sides"].values() for e in s["evidence"]})
    n = covered["sites"]
    more, rim = _also(rim_dots, black)
    return (f"incomplete: {n} lattice site{'s' if n != 1 else ''} hidden by something lying on the sheet "
            f"({_where_parts(covered['sides'], both)}){more}: the braille runs under it ({', '.join(ev)}; {objs}); a "
            "dot there, or a defect, cannot be seen, so the sheet is not passed (verdict 'incomplete'; its "
            f"violations, if any, stand{rim}): take away what lies on it (a label, a coin, a clip, a finger) and "
            f"{'scan' if scan else 'photograph'} it again (see summary.json incomplete.hidden)")


def _ids(dots: pd.DataFrame) -> list:
    """The dots' ``dot_id`` (their index where there is none)."""
    return sorted(int(i) for i in (dots["dot_id"] if "dot_id" in dots.columns else dots.index))


def rim_dots(*found: dict | None) -> set:
    """The dots read that an object on the text or a dark area hiding sites cuts (``rim_dot_ids`` of
    :func:`hidden_sites` / :func:`covered_sites`, popped from them: their disc within :data:`OUTLINE_MM` of its
    outline)."""
    ids: set = set()
    for f in found:
        for s in (f or {}).get("sides", {}).values():
            ids.update(s.pop("rim_dot_ids", ()))
    return ids


def object_outlines(covered: dict | None) -> list:
    """The outlines (rectified pixels) of the objects :func:`covered_sites` found hiding sites, popped from its
    ``covered`` (not written to summary.json): :func:`shadow_edge_sites` leaves their rims to them."""
    return [o.pop("outline_px") for o in (covered or {}).get("covered", []) if "outline_px" in o]


def withhold_at_rim(measurements: pd.DataFrame, ids: set) -> tuple[pd.DataFrame, int]:
    """Every measurement row with one of the dots `ids` (:func:`rim_dots`: its diameter, its pitches, its place)
    not a violation: status ``withheld`` (ok NA): part of the dot is not seen, what is seen of it is no measure of
    the embosser. Returns (measurements, rows withheld)."""
    if not ids or not len(measurements):
        return measurements, 0
    held = measurements["id_a"].isin(ids).to_numpy()
    if "id_b" in measurements.columns:
        held = held | measurements["id_b"].isin(ids).to_numpy()
    from .check import withheld

    return withheld(measurements, held & ~measurements["status"].isin(["not_measured"]).to_numpy())


# -- session 27: a shadow's hard edge across the text ------------------------------------------------------------------
#: the light steps where the paper's level (:func:`paper_level`) changes by more than this ratio across
#: :data:`EDGE_SPAN_MM` (a hand's, a phone's shadow: 30-70 % of the light left under it, its edge sharp): a smooth
#: fall-off (vignetting, the lamp's) changes it by under 1 % over a millimetre, a 3 mm half-shadow by 10-25 %
EDGE_RATIO = 0.7
#: ... measured across this distance (mm; the level's grid is 0.5 mm, and a hard edge spreads over two of its pixels:
#: the rectification's interpolation, the grid's area average)
EDGE_SPAN_MM = 2.0
#: ... and is hard: at least this share of the step (in log) across EDGE_WIDE_MM is seen across EDGE_SPAN_MM
#: (a hard edge: 0.95-1; the bundled photo's edge blurred by a 1.5 mm sigma: 0.73, a 3 mm half-shadow's ramp: 0.5;
#: the paper's level follows those, and the dots on them read as elsewhere)
EDGE_HARD_SHARE = 0.85
#: ... the wider span (mm)
EDGE_WIDE_MM = 4.0
#: ... and runs this far at least (mm: a shadow's edge crosses the text; a speck of the paper's level is no edge)
EDGE_MIN_LENGTH_MM = 3.0
#: ... reaching over the pixels round it whose level changes across EDGE_SPAN_MM by more than this ratio
EDGE_REACH_RATIO = 0.9
#: ... a step to under this share of the light is a dark area's border (:func:`hidden_sites`), not a shadow the
#: dots are read through
EDGE_LIGHT_LEFT = 0.2
#: a site whose base disc (the nominal dot's, and this much round it, mm) reaches the step's pixels (those within
#: half EDGE_SPAN_MM of it, EDGE_REACH_RATIO: so a dot within about its radius and a millimetre of the edge): its
#: dot's shading is lit on one side and shaded on the other, its base edge and centre no measure of the embosser (new
#: user 26: a 45 % shadow's edge through a dot column, 4 diameters 0.1-0.2 mm off, a dot_vertical 0.1 mm; a draw at
#: 64 %, a dot 1.2 mm from the edge read 2.0 mm across)
EDGE_CROSS_MM = 0.0


def light_steps(rect: np.ndarray, valid: np.ndarray | None, px_per_mm: float):
    """Where the light steps (see :data:`EDGE_RATIO`): (a mask on :func:`paper_level`'s grid of the pixels within
    half :data:`EDGE_SPAN_MM` of a step, that grid's px/mm, the light left on the step's dark side as a share of its
    lit side at each of them), or None where there is none."""
    import cv2

    level, ppm = paper_level(rect, px_per_mm)
    ok = level > 2 / 255
    if valid is not None:  # (the image's edge and the paper's are no step of the light)
        ok &= cv2.resize(valid.astype(np.float32), (level.shape[1], level.shape[0]),
                         interpolation=cv2.INTER_AREA) > 0.99
    log = np.log(np.maximum(level, 1 / 255))

    def across(span_mm):  # the level's least ratio across span_mm along x or y (1 where it is not seen whole)
        s = max(1, int(round(span_mm / 2 * ppm)))
        ratio = np.ones(level.shape, np.float32)
        for axis in (0, 1):
            a, b = np.roll(log, s, axis), np.roll(log, -s, axis)
            both = ok & np.roll(ok, s, axis) & np.roll(ok, -s, axis)
            inner = np.zeros(level.shape, bool)
            sl = [slice(None), slice(None)]
            sl[axis] = slice(s, level.shape[axis] - s)
            inner[tuple(sl)] = True  # (np.roll wraps round: not across the image's border)
            ratio = np.where(both & inner, np.minimum(ratio, np.exp(-np.abs(a - b))), ratio)
        return ratio

    ratio, wide = across(EDGE_SPAN_MM), across(EDGE_WIDE_MM)
    # a hard edge: most of the step within EDGE_SPAN_MM (a half-shadow's ramp, which the paper's level follows, is
    # spread over the wider span)
    step = (ratio < EDGE_RATIO) & (ratio >= EDGE_LIGHT_LEFT) & (np.log(ratio) <= EDGE_HARD_SHARE * np.log(wide))
    if not step.any():
        return None
    n, lab, stats, _ = cv2.connectedComponentsWithStats(step.view(np.uint8), connectivity=8)
    long_ = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) >= EDGE_MIN_LENGTH_MM * ppm
    long_[0] = False
    step = long_[lab]
    if not step.any():
        return None
    # the step's reach: the pixels round it whose span still sees part of it (a step just over EDGE_RATIO is seen
    # whole by a few pixels only; a dot beside them is on it all the same)
    n, lab = cv2.connectedComponents((ratio < EDGE_REACH_RATIO).view(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[np.unique(lab[step])] = True
    keep[0] = False
    step = keep[lab]
    return step, ppm, ratio


#: a dark area's part lies in a shadow the dots are read through where this share of it or more does
#: (:func:`_without_read_shade`)
IN_SHADE_SHARE = 0.9


def _without_read_shade(dark: np.ndarray, rect: np.ndarray, valid: np.ndarray | None, dots: pd.DataFrame,
                        px_per_mm: float, ref: float) -> np.ndarray:
    """`dark` (:func:`dark_area`'s mask) less its parts in a shadow the dots are read through: the paper under
    EDGE_RATIO of `ref` (the dots read's level) and over EDGE_LIGHT_LEFT of it, bordered by a step of the light
    (:func:`light_steps`), the detector's dots placed in it (:func:`_without_read_parts`); the part's own level over
    EDGE_LIGHT_LEFT of `ref`. Its empty sites past the lines' ends are no braille hidden (review 27, M2: a hard shadow's
    edge at 50 % of the light, every dot read, its level round the dark share, 156 sites 'hidden' past the lines'
    ends in cells 20-25; at 45 % and 60 % none)."""
    import cv2

    steps = light_steps(rect, valid, px_per_mm)
    if steps is None:
        return dark
    step = steps[0]
    level, ppm = paper_level(rect, px_per_mm)
    if step.shape != dark.shape or level.shape != dark.shape:
        return dark
    shade = (level < EDGE_RATIO * ref) & (level >= EDGE_LIGHT_LEFT * ref)
    n, lab = cv2.connectedComponents(shade.astype(np.uint8), connectivity=8)
    by_step = np.zeros(n, bool)
    by_step[np.unique(lab[cv2.dilate(step.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0])] = True
    by_step[0] = False
    shade = by_step[lab]
    if not shade.any():
        return dark
    placed = dots[dots["line"] >= 0]
    gi = np.clip(np.rint(placed[["x_rect_px", "y_rect_px"]].to_numpy(float) * (ppm / px_per_mm)).astype(int), 0,
                 [level.shape[1] - 1, level.shape[0] - 1])
    read = shade & ~_without_read_parts(shade, gi, ppm)
    if not read.any():
        return dark
    n, lab = cv2.connectedComponents(dark.astype(np.uint8), connectivity=8)
    out = dark.copy()
    for k in range(1, n):
        part = lab == k
        if read[part].mean() >= IN_SHADE_SHARE and np.median(level[part]) >= EDGE_LIGHT_LEFT * ref:
            out[part] = False
    return out


def shadow_edge_sites(dots: pd.DataFrame, sides, profile, rect: np.ndarray, valid: np.ndarray | None,
                      px_per_mm: float, inc: dict | None = None, objects: list | None = None) -> dict | None:
    """The lattice's sites a shadow's hard edge crosses (:func:`light_steps`; their disc within
    :data:`EDGE_CROSS_MM` of the step): a dot read there is not measured (its id in ``rim_dot_ids``, as
    :func:`rim_dots` takes them: withheld), an empty one is not read (a dot there may be lost in the step's
    contrast), and neither is inspected: the sheet is incomplete, cause ``shadow_edge`` (:func:`with_shadow_edge`).
    Sites `inc` already counts (unread, hidden) are left to it, and so is the rim of an object on the text
    (`objects`: :func:`object_outlines`; its level's step within :data:`EDGE_WIDE_MM` of its outline is its edge,
    not a shadow's: new user 27, a grey coin's rim said both an object's and a shadow's edge). Per side: the sites
    (0-based line, cell, dot),
    how many of them hold a dot read, the lines, cells, region (mm); and the light left under the shadow (share of
    the lit side's). None where no site is crossed."""
    from scipy.ndimage import distance_transform_edt

    placed = dots[dots["line"] >= 0]
    if len(placed) < 12:
        return None
    steps = light_steps(rect, valid, px_per_mm)
    if steps is None:
        return None
    step, ppm, ratio = steps
    if objects:  # (an object's rim is its own edge: said with it, cause 'hidden')
        import cv2

        own = np.zeros(step.shape, np.uint8)
        cv2.fillPoly(own, [np.rint(np.asarray(o, float) * ppm / px_per_mm).astype(np.int32) for o in objects], 1)
        r = max(1, int(np.ceil(EDGE_WIDE_MM * ppm)))
        own = cv2.dilate(own, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
        step = step & (own == 0)
        if not step.any():
            return None
    dist_mm = distance_transform_edt(~step) / ppm
    reach_mm = profile.dot_diameter_mm.nominal / 2 + EDGE_CROSS_MM
    taken_already = set()
    for key, lst in (("sides", "unread"), ("hidden", "hidden")):
        src = inc if key == "sides" else (inc or {}).get("hidden")
        for side, s in ((src or {}).get("sides") or {}).items():
            taken_already.update((side, *map(int, t)) for t in s.get(lst, []))
    out, n, left = {"sides": {}}, 0, []
    h, w = step.shape
    for side in sides:
        sd = dots[dots["side"] == side] if "side" in dots.columns else dots
        sites = _sites(sd, profile)
        if sites is None:
            continue
        gx = np.clip(np.rint(sites["x_rect_px"].to_numpy(float) * ppm / px_per_mm).astype(int), 0, w - 1)
        gy = np.clip(np.rint(sites["y_rect_px"].to_numpy(float) * ppm / px_per_mm).astype(int), 0, h - 1)
        crossed = dist_mm[gy, gx] <= reach_mm
        if not crossed.any():
            continue
        keys = sites[["line", "cell", "dot"]].to_numpy(int)
        crossed &= np.array([(side, *map(int, k)) not in taken_already for k in keys], bool)
        if not crossed.any():
            continue
        c = sites[crossed]
        on = {tuple(k) for k in c[["line", "cell", "dot"]].to_numpy(int).tolist()}
        rd = sd[sd["line"] >= 0]
        ids = _ids(rd[[tuple(k) in on for k in rd[["line", "cell", "dot"]].to_numpy(int).tolist()]])
        u0, v0 = sites["u_mm"].min(), sites["v_mm"].min()
        left.append(float(np.median(ratio[step])))
        out["sides"][side] = {
            "sites": int(len(c)), "read": int(c["taken"].sum()), "empty": int((~c["taken"]).sum()),
            "lines": sorted({int(v) for v in c["line"]}), "cells": [int(c["cell"].min()), int(c["cell"].max())],
            "unread": c[["line", "cell", "dot"]].to_numpy(int).tolist(),
            "region_mm": [round(float(x), 1) for x in (c["u_mm"].min() - u0, c["v_mm"].min() - v0,
                                                       c["u_mm"].max() - u0, c["v_mm"].max() - v0)],
            "rim_dot_ids": ids}
        n += len(c)
    if not n:
        return None
    out.update(sites=int(n), light_left_pct=round(100 * min(left), 0) if left else None,
               ratio_under=EDGE_RATIO, span_mm=EDGE_SPAN_MM)
    return out


def with_shadow_edge(inc: dict | None, edge: dict | None) -> dict | None:
    """`inc` with the sites a shadow's edge crosses (:func:`shadow_edge_sites`) added: cause ``shadow_edge``,
    its empty ones counted among the unread sites; its sites holding a dot read are no unread site: the dot was read
    and is withheld (counts.shadow_edge_withheld; its id popped first: :func:`rim_dots`. Review 27, L1: 31 unread for
    15 empty sites)."""
    if not edge:
        return inc
    out = _with_cause(inc, "shadow_edge", edge)
    empty = sum(int(s.get("empty", 0)) for s in edge.get("sides", {}).values())
    out["unread_sites"] = int(out.get("unread_sites", 0)) + empty
    return out


def shadow_edge_message(edge: dict, both: bool = False, scan: bool = False) -> str:
    """The one warning of a shadow's edge across the text: the sites, where, the light measured, what to try."""
    read = sum(s["read"] for s in edge["sides"].values())
    empty = sum(s["empty"] for s in edge["sides"].values())
    n = edge["sites"]
    left = edge.get("light_left_pct")
    what = (f"{read} dot{'s' if read != 1 else ''} read there not measured (withheld)" if read else "")
    if empty:
        what += ("; " if what else "") + f"{empty} empty site{'s' if empty != 1 else ''} not read"
    todo = ("take away what casts it (the lid not closed, a hand) and scan it again" if scan else
            "light the sheet evenly: move what casts it (a hand, a phone, the camera's stand) out of the light, "
            "and photograph it again")
    step = f"; the light steps to {left:.0f} % across it" if left is not None else ""
    return (f"incomplete: {n} lattice site{'s' if n != 1 else ''} crossed by a shadow's edge "
            f"({_where_parts(edge['sides'], both)}{step}): {what}: a dot the edge crosses is lit on one side "
            "and shaded on the other, its size and place no measure of the embosser, so the sheet is not passed "
            f"(verdict 'incomplete'; its violations, if any, stand): {todo} (see summary.json incomplete.shadow_edge)")

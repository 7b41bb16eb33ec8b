"""Stage 1a of dot detection: where the sheet of paper is in the rectified view.

The paper is found as the smooth, sheet-shaped region of the view bounded by a brightness step, wherever it lies and
however much of the view it fills, under uneven light (a gradient, vignetting, a hot spot):

1. the view is shrunk to about 1 px/mm and its log brightness median-filtered over
   :data:`SMOOTH_MM` (dots, text and fibres vanish; the paper's edge stays a step);
2. the paper's edge is where that log brightness changes faster than :data:`EDGE_PER_MM` per mm
   (uneven light changes it by well under a tenth of that: a 2:1 gradient across a 110 mm sheet
   is 0.006 per mm, and the table's texture is smoothed away);
   (with hysteresis in a camera view: weaker stretches joined to a strong one, :data:`WEAK_EDGE_SHARE`, but not
   a ramp of the light, :data:`RAMP_MM`: a window's 4:1 fall-off changes it by 0.021 per mm at its dim end);
3. the regions between the edges are labelled; of those of at least :data:`MIN_PLAIN_SHEET_MM2` (or
   :data:`MIN_SHEET_MM2`, a label of a few cells, where sheet-shaped and with dots on it), the
   sheet is chosen by its shape first (convex: :data:`SHEET_SOLIDITY`), then by its detail (the
   dots: :data:`MIN_DETAIL_SHARE`), and only then by brightness: of the remaining regions within
   :data:`PAPER_LOG_SPREAD` of the brightest, the largest, discounted by its darkness
   (:data:`BRIGHTNESS_SCALE_LOG`: a dark table is larger than the sheet but darker); a table
   lighter than the paper is not taken for it, nor a shadow or a weight across the sheet's edge
   for the sheet (a region with detail brighter by PAPER_LOG_SPREAD wins) (:func:`_choose_sheet`;
   uneven light does not split the paper: it has no edge); a region in a hole of paper of its own kind (a
   stain, its tide ring) gives way to the paper around it (:func:`_encloses`),
   grown over the edge band where the median brightness is the sheet's, closed over
   :data:`CLOSE_MM` (edges that cross the sheet, like a crease or a stain's rim, are bridged),
   holes filled (under even light, the sheet's brightness band also leaves out its rim, not a crease's line
   across it: :data:`CREASE_MM`);
4. how sheet-shaped it is (its area against its convex hull's) is reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..lazy_scipy import binary_fill_holes, distance_transform_edt

#: median window that removes dots and text from the brightness before the edges are sought, mm
SMOOTH_MM = 5.0
#: the paper's edge: the log brightness changes faster than this per mm (after smoothing)
EDGE_PER_MM = 0.035
#: an edge runs on where the change is at least this share of EDGE_PER_MM (hysteresis)
WEAK_EDGE_SHARE = 0.5
#: a light's fall-off is a ramp, not a step: in a camera view a pixel whose log brightness changes under EDGE_PER_MM per
#: mm (a weak edge's, which the hysteresis joins to a strong one) and no faster than RAMP_STEP_RATIO times its mean
#: change over RAMP_MM either side along the change is no edge (:func:`_ramp`; a shadow's or a glare's edge across the
#: sheet is steeper than EDGE_PER_MM at its core and stays one: the paper beyond it is joined or said). A window's light
#: falling off linearly 4:1 across the sheet changes the log brightness 3 times as fast at its dim end as at its bright
#: end (0.021 per mm on a 140 mm sheet, over the hysteresis' 0.0175): there it joined the paper's edge and the dim
#: quarter of the sheet was not searched (a sweep: 44 of 362 dots lost, PASS). A ramp's ratio is 1 (1.0-1.5 measured on
#: that fall-off), a kink from a clipped glare's plateau to its slope 2; a step smoothed as here (5 mm median, 1 mm
#: Gaussian) about 8 (4 and more measured on the paper's edges)
RAMP_MM = 10.0
RAMP_STEP_RATIO = 2.5
#: where no sheet is found and this share of the view is edge, this share of it gentle (under twice EDGE_PER_MM), the
#: view's brightness undulates (a cockled sheet's shading) and it is said (:func:`_undulating_clause`)
UNDULATING_SHARE = 0.5
#: a braille cell's share of the paper, mm^2: its pitch along the line (about 6 mm) by the line pitch (about 10 mm)
CELL_AREA_MM2 = 60.0
#: a sheet-shaped region (:data:`SHEET_SOLIDITY`) with dots on it (at least :data:`MIN_DETAIL_SHARE` of detail, away
#: from its edge) is a candidate sheet from this size, mm^2, measured
#: between its edge bands (the smoothing takes about 5 mm off each side): a label of a few cells (5, 300 mm^2; a
#: pharma label 50 x 30 mm leaves about 700 of its 1500). Smaller regions between edges are pieces of a table's
#: texture or of a mark
MIN_SHEET_MM2 = 5 * CELL_AREA_MM2
#: any other region is a candidate sheet from this size, mm^2 (a tenth of an A6 card: a checkerboard's squares and
#: the pieces of a photo of a scene are not sheets)
MIN_PLAIN_SHEET_MM2 = 1500.0
#: a region is paper when it is at least this bright against the brightest candidate (log ratio)
PAPER_LOG_SPREAD = 0.45
#: a sheet-shaped region fills at least this share of its convex hull
SHEET_SOLIDITY = 0.92
#: a pixel is detail where its log brightness differs from the 5-mm median by more than this
DETAIL_LOG = 0.08
#: a region carries detail (dots, grain) when at least this share of its pixels are detail
MIN_DETAIL_SHARE = 0.005
#: a region's area counts e times less for every this much (log) it is darker than the brightest
BRIGHTNESS_SCALE_LOG = 0.15
#: a brighter region with detail replaces a darker choice as the sheet (a shadow's or a weight's bite out of
#: the lit paper) only where its share of detail pixels is at most this many times the choice's: the same
#: paper in and out of a shadow (1.3x measured), not a grained desk (5x at a 10 % grain); fewer is no veto
#: (the dots' density decides it: the shadow may fall on the densest braille)
DETAIL_LIKE_PAPER = 2.5
#: ... and where its detail stands out as far as the choice's: the 90th percentile of its detail pixels' log
#: difference from the 5-mm median is at least this share of the choice's. The same paper in and out of a
#: shadow has the same log contrast of its dots (0.83-0.99 measured, the shadow tests); a desk's grain that
#: only just crosses DETAIL_LOG has a quarter to a third of the dots' (0.26-0.37, grains of 2-5 mm, 5-9 %)
DETAIL_CONTRAST_LIKE = 0.5
#: the same paper beyond a shadow's or a glare's edge across the sheet (a hand, a phone, a copy stand, a
#: lamp's reflection) is joined to the sheet where it is at most this much (log) darker than it: a shadow
#: that leaves under e^-1 = 37 % of the light leaves the dots too faint to read; the tables the scenes render
#: are over 1 darker or carry another detail (:func:`_same_paper`)
SHADOW_LOG = 1.0
#: ... together with the pixels between them in no large region, at most this share of their hull (a shadow's
#: band 25 mm wide across a 100 mm page, with its edge bands)
LOOSE_SHARE = 0.35
#: ... with at most this share of their hull taken by another large region (a table's gap between two sheets)
OTHER_IN_HULL = 0.01
#: ... and what lies between them no darker than the darker part by more than this (log)
VALLEY_LOG = 0.1
#: regions down to this size are joined as parts of the sheet (a shadow's band 25 mm wide, less its edge bands)
MIN_JOIN_MM2 = 300.0
#: the edge band joins the sheet where its median brightness is within this (log) of the sheet's
#: nearby (either way: a brighter strip beside a scanned page, the lid, is not paper of this sheet)
EDGE_BAND_LOG = 0.08
#: under even light the sheet is also within this relative band around its median brightness ...
EVEN_BAND = 0.2
#: ... where the band keeps at least this share of it
EVEN_BAND_KEEPS = 0.95
#: edges inside the sheet (a crease, a stain's rim) are bridged by a closing over this, mm
CLOSE_MM = 4.0
#: a crease or a fold across a scanned page is a line of shading this wide at most (its lit and its dark flank), mm
CREASE_MM = 3.0
#: a hole in the paper found that its fill took in, this large (mm^2: two cells' area, a fingertip 15 mm across is
#: 180; a blank cell's worth is common in braille text) and this far from the paper's brightness (log), is kept as
#: something lying over the sheet (:attr:`Sheet.covered`): a coin, a clip, a label, a thick stain
COVER_MIN_MM2 = 80.0
COVER_LOG = 0.15
#: next to the image data's border, a pixel of the sheet is within this (log) of the sheet's brightness nearby
BORDER_PAPER_LOG = 0.4
#: in a colour camera view the paper's edge is also a step of its colour: the log ratios red / green and
#: blue / green, smoothed as the brightness is, count this many times in the edge's strength (a light's
#: fall-off, a shadow and the dots' shading change the brightness, not these ratios; cream, pink or ivory
#: paper on a white desk differs from it by 0.1-0.17 in them against 0.02-0.09 in the log brightness)
CHROMA_WEIGHT = 2.0
#: the colour ratios are quantised for the median between these percentiles of the view's (noise in the dark
#: and clipped pixels does not widen the range)
CHROMA_PERCENTILES = (0.5, 99.5)
#: the safety net: the paper-bright ring this wide outside the sheet found (beyond :data:`RUN_ON_GAP_PX` of its edge,
#: within :data:`PAPER_LOG_SPREAD` of its brightness) is compared with its rim as wide inside it, mm
RUN_ON_MM = 20.0
#: ... the work pixels next to the sheet's edge left out of the ring (the paper's own edge, its thin shadow)
RUN_ON_GAP_PX = 2
#: ... the braille runs on past the sheet's edge where the ring carries detail (:data:`MIN_DETAIL_SHARE`) at least
#: this share as dense as the rim's, no more than :data:`DETAIL_LIKE_PAPER` times as dense, standing out as far
#: (:data:`DETAIL_CONTRAST_LIKE`), over at least RUN_ON_CELLS braille cells' area
RUN_ON_SHARE = 0.3
RUN_ON_CELLS = 4
#: another region of the view is a second sheet (or a book's facing page) with braille on it, not inspected, where it is
#: sheet-shaped (:data:`SHEET_SOLIDITY`), at least this large, mm^2 (an A7 card's half; a label of a few cells beside a
#: page is not told from a mark), as bright as the paper (:data:`PAPER_LOG_SPREAD`) and carries the paper's detail
#: (its dots: :func:`_second_sheets`)
SECOND_SHEET_MM2 = 1500.0
#: a camera view's sheet region that covers this share of it has no paper edge found in it: the finder is unsure
#: (the paper fills the view, or its edge is too faint to see), and says so
WHOLE_VIEW_SHARE = 0.98


@dataclass
class Sheet:
    """The sheet found in a view.

    mask : boolean mask of the view's shape (the sheet, shrunk by the margin)
    found : whether a sheet-shaped bright region was found (else `mask` is the whole valid view)
    share : the sheet's share of the valid view (before the margin)
    solidity : its area over its convex hull's (1 for a whole rectangle)
    paper_level : the paper's median brightness (0-1) on the sheet
    background_level : the median brightness outside it (nan when the sheet fills the view)
    why : a sentence for the summary when no sheet was found, else ''
    scan : every pixel of the view carries data (a scanner's page, which may fill it)
    colour : the paper's colour was used beside its brightness (a colour camera view)
    warning : a sentence for stderr and the summary when the finder is unsure (no paper edge found in a camera
        view: the whole view was searched), with what to do; else ''
    cut : a sentence for stderr and the summary when the braille runs on past the sheet found, into paper-bright
        area around it that was not searched (a mark, a crease or a shadow across the paper taken for its edge), with
        what to try; else ''
    covered : the patches wholly inside the paper that differ from it (:func:`_covered`: something lying on the
        sheet, or a thick stain), each {area_mm2, step_log, outline_px}; the pipeline warns of those within the
        braille's extent that hold no detection
    parts : the regions the sheet was joined from (> 1: the same paper beyond a shadow's or a glare's edge across it)
    beside : a sentence for stderr and the summary when a region beside the sheet would make one sheet with it but
        its detail is fainter than the paper's (perhaps a shadow of the lamp itself across the sheet), else ''
    second : a sentence for stderr and the summary when another sheet (a facing page) with the paper's detail lies in
        the view apart from the sheet, not inspected (:func:`_second_sheets`), else ''
    second_mm2 : those sheets' area, mm^2 (between their edge bands)
    """

    mask: np.ndarray
    found: bool
    share: float
    solidity: float
    paper_level: float
    background_level: float
    why: str = ""
    scan: bool = False
    colour: bool = False
    warning: str = ""
    parts: int = 1
    beside: str = ""
    cut: str = ""
    covered: list = field(default_factory=list)
    second: str = ""
    second_mm2: float = 0.0

    def info(self) -> dict:
        return {"found": self.found, "share": round(self.share, 4), "solidity": round(self.solidity, 3),
                "paper_level": round(self.paper_level, 3),
                "background_level": None if np.isnan(self.background_level) else round(self.background_level, 3),
                **({"why": self.why} if self.why else {}), **({"scan": True} if self.scan else {}),
                **({"colour": True} if self.colour else {}), **({"warning": self.warning} if self.warning else {}),
                **({"parts": self.parts} if self.parts > 1 else {}), **({"beside": self.beside} if self.beside else {}),
                **({"cut": self.cut} if self.cut else {}),
                **({"second": self.second, "second_mm2": round(self.second_mm2)} if self.second else {})}


def _choose_sheet(big: list[int], labels: np.ndarray, stats: np.ndarray, smooth: np.ndarray, log: np.ndarray,
                  median: np.ndarray, loose: np.ndarray | None = None, beside: list | None = None,
                  mid: list | None = None, join: bool = True, even: bool = False, small=()) -> list[int]:
    """The labels of the sheet among the large edge-free regions `big` (see the module's step 3): the region
    chosen first, then those of the same paper beyond a shadow's or a glare's edge across it.

    A region is sheet-shaped when it fills at least :data:`SHEET_SOLIDITY` of its convex hull (a
    page, also cut by the frame or curled, is convex; the table around it, or beside it in an L or
    a U, is not). It carries detail when at least :data:`MIN_DETAIL_SHARE` of its pixels stand out
    of the 5-mm median by :data:`DETAIL_LOG` (the dots' highlights and shadows; a plain table,
    white or dark, has none; wood grain and a cutting mat's lines have). Of the sheet-shaped
    regions that carry detail (else of the sheet-shaped ones, else of all), the sheet is the
    largest, its area discounted by its darkness against the brightest of them
    (:data:`BRIGHTNESS_SCALE_LOG`), within :data:`PAPER_LOG_SPREAD` of it: brightness decides only
    between regions that shape and detail do not tell apart (a dark or textured table beside the
    sheet), so that a table lighter than the paper is not taken for it. A region with detail brighter
    than that choice by more than PAPER_LOG_SPREAD wins over it (the lit paper with a shadow's or a
    weight's bite out of its edge, no longer convex, against the convex shadow).

    The same paper beyond a shadow's or a glare's edge (:func:`_same_paper`, no darker than :data:`SHADOW_LOG`)
    is joined where the parts and the `loose` pixels between them (data in no large region: the edge band, a
    shadow band too narrow to be a region) are sheet-shaped together. A region that would be sheet-shaped with the
    sheet, no darker than that, with detail but fainter and sparser than the paper's, is added to `beside` (its label
    and its log brightness less the sheet's): perhaps the paper in the shadow of the lamp itself (its dots' shading
    fainter); the finder cannot tell, and says so (:attr:`Sheet.beside`).
    """
    level, solid, detail, contrast = {}, {}, {}, {}
    parts = list(big) + list(mid or [])  # (the mid-size regions, parts only: never the sheet's first choice)
    for i in parts:
        level[i], solid[i], detail[i], contrast[i] = _region_traits(i, labels, stats, smooth, log, median)

    def largest_of(pool):
        brightest = max(level[i] for i in pool)
        pool = [i for i in pool if level[i] >= brightest - PAPER_LOG_SPREAD]
        return max(pool, key=lambda i: stats[i, cv2.CC_STAT_AREA]
                   * np.exp((level[i] - brightest) / BRIGHTNESS_SCALE_LOG))

    pool = [i for i in big if solid[i] >= SHEET_SOLIDITY] or big
    pool = [i for i in pool if detail[i] >= MIN_DETAIL_SHARE] or pool
    choice = largest_of(pool)
    # a region darker by more than PAPER_LOG_SPREAD than one that carries detail is not the paper but a
    # shadow across the sheet's edge, or a weight on it: that bite leaves the lit paper not convex, and
    # the convex shadow would be taken (a review: 54 of 271 dots, PASS, no word)
    lit = [i for i in big if detail[i] >= MIN_DETAIL_SHARE and level[i] > level[choice] + PAPER_LOG_SPREAD
           and _bitten_by(i, choice, labels, stats, detail, contrast)]
    choice = largest_of(lit) if lit else choice
    # a mark inside the paper (a stain, its tide ring, a patch darker or lighter) is a region of its own in a hole
    # of the paper around it, which is then a ring, not convex, and lost to the convex mark (a sweep: a 50 mm stain
    # 25-35 % darker on a scan, 17 % of the dots read, PASS): the paper around a mark, of the mark's paper, is the
    # sheet (the mark its hole, filled below)
    for _ in range(len(big)):
        around = [j for j in big if j != choice and abs(level[j] - level[choice]) <= SHADOW_LOG
                  and _same_paper(j, choice, detail, contrast) and _encloses(j, choice, labels, stats)]
        if not around:
            break
        choice = max(around, key=lambda j: int(stats[j, cv2.CC_STAT_AREA]))
    # a region admitted only by the small-label minimum (`small`: under MIN_PLAIN_SHEET_MM2) that is a bite out of
    # a brighter plain-sized region of the same paper is a mark at the paper's edge, not a label: the paper it
    # bites is the sheet (a review: a stain 25-30 % darker touching the sheet's edge was taken for the sheet,
    # 26 of 362 dots read, PASS; a stain wholly inside is a hole, above, and a darker bite by PAPER_LOG_SPREAD
    # or more a shadow's, before)
    if choice in small:
        bites = [j for j in big if j not in small and level[choice] < level[j] <= level[choice] + SHADOW_LOG
                 and detail[j] >= MIN_DETAIL_SHARE and _bitten_by(j, choice, labels, stats, detail, contrast)]
        choice = max(bites, key=lambda j: int(stats[j, cv2.CC_STAT_AREA])) if bites else choice
    # the rest of the same paper beyond a shadow's or a glare's edge across it (the edge splits the paper in
    # two or three; a sweep: half the dots of the nominal sheet under a hand's shadow or a glare line left
    # out, PASS): a region with the paper's detail, no darker than SHADOW_LOG, that is sheet-shaped with it
    joined, doubtful = [choice], []
    grown = join
    while grown:  # (until nothing joins: a lit part beyond a wide shadow band joins once the band has)
        grown = False
        for i in sorted(parts, key=lambda i: -int(stats[i, cv2.CC_STAT_AREA])):
            if (i in joined or i in doubtful or detail[i] < MIN_DETAIL_SHARE or solid[i] < SHEET_SOLIDITY - 0.05
                    or not level[choice] - SHADOW_LOG <= level[i] <= level[choice] + PAPER_LOG_SPREAD
                    or (even and abs(level[i] - level[choice]) > EDGE_BAND_LOG)
                    or not _joinable(joined + [i], labels, stats, loose, parts, smooth, level)):
                continue
            if _same_paper(i, choice, detail, contrast):
                joined.append(i)
                grown = True
            else:
                doubtful.append(i)
    # (a region of fainter detail that would be sheet-shaped with the sheet: the paper in the shadow of the lamp
    # itself, its dots' shading fainter and fewer of its pixels standing out; said, not searched. A grained desk
    # beside a sheet the frame cuts has more detail than the paper: 5x on the finder's benchmark desks, not said)
    doubtful = [i for i in doubtful if detail[i] <= detail[choice]
                and _joinable(joined + [i], labels, stats, loose, parts, smooth, level)]
    if beside is not None:
        beside.extend((i, level[i] - level[choice]) for i in doubtful)
    return joined


def _region_traits(i: int, labels: np.ndarray, stats: np.ndarray, smooth: np.ndarray, log: np.ndarray,
                   median: np.ndarray) -> tuple[float, float, float, float]:
    """Region `i`'s median (smoothed log) brightness, solidity, share of detail pixels (standing out of the 5-mm
    median by :data:`DETAIL_LOG`) and the 90th percentile of their difference (0 without any)."""
    x, y, bw, bh = (int(v) for v in stats[i, :4])
    own = labels[y:y + bh, x:x + bw] == i
    level = float(np.median(smooth[y:y + bh, x:x + bw][own]))
    contours, _ = cv2.findContours(own.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.convexHull(np.concatenate(contours)) if contours else None
    # (the region's pixels against its hull's polygon, whose corners are pixel centres: half a
    # pixel along its perimeter is added back)
    hull_px = cv2.contourArea(hull) + cv2.arcLength(hull, True) / 2 + 1 if hull is not None else 1.0
    solid = float(stats[i, cv2.CC_STAT_AREA]) / hull_px
    diff = np.abs(log[y:y + bh, x:x + bw] - median[y:y + bh, x:x + bw])[own]
    stands = diff[diff > DETAIL_LOG]
    return (level, solid, float(stands.size) / max(diff.size, 1),
            float(np.percentile(stands, 90)) if stands.size else 0.0)


def _second_sheets(big: list[int], chosen: list[int], region: np.ndarray, labels: np.ndarray, stats: np.ndarray,
                   smooth: np.ndarray, log: np.ndarray, median: np.ndarray, work_px_per_mm: float,
                   skip=()) -> list[int]:
    """The large regions apart from the sheet found (`region`, the work grid's) that are another sheet, or a book's
    facing page, with braille on it: sheet-shaped (:data:`SHEET_SOLIDITY`), at least :data:`SECOND_SHEET_MM2`, no
    darker than the sheet by :data:`PAPER_LOG_SPREAD` (nor brighter: a lid or a lamp is not paper), with the
    paper's detail (at least :data:`MIN_DETAIL_SHARE`, no more than :data:`DETAIL_LIKE_PAPER` times the sheet's:
    not a grained desk; standing out as far, :data:`DETAIL_CONTRAST_LIKE`; fewer dots are allowed: a page with a
    few lines). `skip`: regions said otherwise (beside the sheet, perhaps in a shadow)."""
    rest = [i for i in big if i not in chosen and i not in skip
            and stats[i, cv2.CC_STAT_AREA] >= SECOND_SHEET_MM2 * work_px_per_mm ** 2]
    if not rest:
        return []
    traits = {i: _region_traits(i, labels, stats, smooth, log, median) for i in rest + list(chosen)}
    ref = max(chosen, key=lambda i: int(stats[i, cv2.CC_STAT_AREA]))
    level, _, detail, contrast = traits[ref]
    out = []
    for i in rest:
        lv, so, de, co = traits[i]
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        own = labels[y:y + bh, x:x + bw] == i
        if (so >= SHEET_SOLIDITY and abs(lv - level) <= PAPER_LOG_SPREAD and MIN_DETAIL_SHARE <= de
                and de <= DETAIL_LIKE_PAPER * detail and co >= DETAIL_CONTRAST_LIKE * contrast
                and np.count_nonzero(region[y:y + bh, x:x + bw][own]) < 0.5 * own.sum()):
            out.append(i)
    return out


def _solidity(i: int, labels: np.ndarray, stats: np.ndarray) -> float:
    """Region `i`'s pixels over its convex hull's (half a pixel along the hull's perimeter added back: its corners
    are pixel centres)."""
    x, y, bw, bh = (int(v) for v in stats[i, :4])
    own = labels[y:y + bh, x:x + bw] == i
    contours, _ = cv2.findContours(own.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return 0.0
    hull = cv2.convexHull(np.concatenate(contours))
    return float(stats[i, cv2.CC_STAT_AREA]) / (cv2.contourArea(hull) + cv2.arcLength(hull, True) / 2 + 1)


def _detail_share(i: int, labels: np.ndarray, stats: np.ndarray, log: np.ndarray, median: np.ndarray,
                  inset_px: int) -> float:
    """The share of region `i`'s pixels farther than `inset_px` inside it that stand out of the 5-mm median by
    :data:`DETAIL_LOG` (its dots; not its corners, which the median rounds off: a checkerboard's squares)."""
    x, y, bw, bh = (int(v) for v in stats[i, :4])
    own = cv2.erode((labels[y:y + bh, x:x + bw] == i).astype(np.uint8), np.ones((2 * inset_px + 1,) * 2, np.uint8),
                    borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    return float(np.count_nonzero(np.abs(log[y:y + bh, x:x + bw] - median[y:y + bh, x:x + bw])[own] > DETAIL_LOG)
                 ) / max(int(own.sum()), 1)


def _encloses(j: int, i: int, labels: np.ndarray, stats: np.ndarray) -> bool:
    """Whether region `i` lies in a hole of region `j` (at least :data:`SHEET_SOLIDITY` of its pixels in `j` with
    its holes filled), and `j` so filled is sheet-shaped (:data:`SHEET_SOLIDITY` less 0.05, as a part)."""
    x, y, bw, bh = (int(v) for v in stats[j, :4])
    xi, yi, bwi, bhi = (int(v) for v in stats[i, :4])
    if xi < x or yi < y or xi + bwi > x + bw or yi + bhi > y + bh:
        return False
    filled = binary_fill_holes(labels[y:y + bh, x:x + bw] == j)
    if np.count_nonzero(filled & (labels[y:y + bh, x:x + bw] == i)) < SHEET_SOLIDITY * stats[i, cv2.CC_STAT_AREA]:
        return False
    contours, _ = cv2.findContours(filled.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.convexHull(np.concatenate(contours))
    hull_px = cv2.contourArea(hull) + cv2.arcLength(hull, True) / 2 + 1
    return float(np.count_nonzero(filled)) / hull_px >= SHEET_SOLIDITY - 0.05


def _same_paper(i: int, sheet: int, detail: dict, contrast: dict) -> bool:
    """Whether region `i` carries the detail of the paper of region `sheet` seen in another light: dots (at least
    :data:`MIN_DETAIL_SHARE`), no more than :data:`DETAIL_LIKE_PAPER` times as often, standing out as far
    (:data:`DETAIL_CONTRAST_LIKE`; in log brightness a shadow scales the dots' contrast away). A plain table has
    no detail; a grained desk's grain stands out several times as often or less far (see :func:`_bitten_by`)."""
    return (detail[i] >= MIN_DETAIL_SHARE and detail[sheet] >= MIN_DETAIL_SHARE
            and detail[i] <= DETAIL_LIKE_PAPER * detail[sheet] and detail[sheet] <= DETAIL_LIKE_PAPER * detail[i]
            and contrast[i] >= DETAIL_CONTRAST_LIKE * contrast[sheet]
            and contrast[sheet] >= DETAIL_CONTRAST_LIKE * contrast[i])


def _joinable(ids: list, labels: np.ndarray, stats: np.ndarray, loose: np.ndarray, regions: list,
              smooth: np.ndarray, level: dict) -> bool:
    """Whether the regions `ids` are one sheet split by a shadow's or a glare's edge: sheet-shaped together with the
    `loose` pixels between them (:func:`_union_solidity`), no other region in their hull (at most
    :data:`OTHER_IN_HULL` of it: a table's gap between two sheets side by side is the table's), and what lies
    between them no darker than the darker part (a shadow's penumbra or a glare, where a gap of table between two
    sheets is a valley darker than both; a review: two sheets 3-20 mm apart on a dark table were joined, 724 dots
    and 230 violations). A shadow's band across the sheet is a region of its own (:data:`MIN_JOIN_MM2`), joined
    across its penumbras like any other part."""
    if _union_solidity(ids, labels, stats, loose) < SHEET_SOLIDITY - 0.05:
        return False
    union = binary_fill_holes(np.isin(labels, ids))  # (a stain's rim inside a part is no gap between the parts)
    hull = cv2.convexHull(cv2.findNonZero(union.astype(np.uint8)))
    inside = cv2.fillConvexPoly(np.zeros(labels.shape, np.uint8), hull, 1) > 0
    hull_px = max(int(inside.sum()), 1)
    others = inside & ~union & np.isin(labels, [i for i in regions if i not in ids])
    if others.sum() > OTHER_IN_HULL * hull_px:
        return False
    between = inside & ~union & loose
    return not between.any() or float(np.median(smooth[between])) >= min(level[i] for i in ids) - VALLEY_LOG


def _union_solidity(ids: list, labels: np.ndarray, stats: np.ndarray, loose: np.ndarray | None = None) -> float:
    """The regions `ids` together: their pixels' share of their convex hull (the edge bands between them belong to
    none: a band of a few pixels is let off by the callers); with `loose`, its pixels in the hull count as theirs
    where they are at most :data:`LOOSE_SHARE` of it (a shadow's band between the paper's lit parts, not a
    table's gap between two sheets, which belongs to the table's region)."""
    x0 = int(min(stats[i, 0] for i in ids))
    y0 = int(min(stats[i, 1] for i in ids))
    x1 = int(max(stats[i, 0] + stats[i, 2] for i in ids))
    y1 = int(max(stats[i, 1] + stats[i, 3] for i in ids))
    both = np.isin(labels[y0:y1, x0:x1], ids).astype(np.uint8)
    contours, _ = cv2.findContours(both, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return 0.0
    hull = cv2.convexHull(np.concatenate(contours))
    hull_px = cv2.contourArea(hull) + cv2.arcLength(hull, True) / 2 + 1
    own = float(both.sum())
    if loose is not None:
        inside = cv2.fillConvexPoly(np.zeros(both.shape, np.uint8), hull, 1) > 0
        between = float(np.count_nonzero(inside & ~both.astype(bool) & loose[y0:y1, x0:x1]))
        if between <= LOOSE_SHARE * hull_px:
            own += between
    return own / hull_px


def _bitten_by(lit: int, choice: int, labels: np.ndarray, stats: np.ndarray, detail: dict, contrast: dict) -> bool:
    """Whether the darker `choice` is a bite out of the brighter region `lit`'s sheet (a shadow or a weight).

    Two conditions. Together they are sheet-shaped (the union fills :data:`SHEET_SOLIDITY` of its hull: the
    bite fills the notch). And `lit` carries no more detail than paper does where the shadow falls: in log
    brightness a shadow scales the dots' contrast away, so the same paper in and out of it has about the same
    detail (a weight has none), standing out as far (:data:`DETAIL_CONTRAST_LIKE`). A lighter grained desk
    around a sheet is sheet-shaped with it too when both fill the view, but its grain stands out of the 5-mm
    median several times as often as the dots do (a review: a grey sheet on a grained white desk, 1103 grain
    detections taken for dots), or, a fainter grain, less far (session 16's review: a 6 % grain, IoU 0).
    """
    # (only more detail vetoes: a shadow over the densest braille leaves the lit paper with fewer dots, and
    # so a smaller share of detail, than the shadow; a review: 3.5x less, the shadow taken for the sheet)
    if detail[choice] >= MIN_DETAIL_SHARE and (detail[lit] > DETAIL_LIKE_PAPER * detail[choice]
                                               or contrast[lit] < DETAIL_CONTRAST_LIKE * contrast[choice]):
        return False
    # (the edge band between the two regions belongs to neither: a band of a few pixels is let off)
    return _union_solidity([lit, choice], labels, stats) >= SHEET_SOLIDITY - 0.05


def _undulating_clause(edge: np.ndarray, grad: np.ndarray, inside: np.ndarray) -> str:
    """Where no sheet was found because the edges cover the view but are gentle (the brightness changes everywhere,
    at under twice :data:`EDGE_PER_MM` per mm on most of them: shading, not a paper's step), a clause saying so (a
    cockled, wavy sheet under a low light reads so: its facets' shading); else ''."""
    share = float(edge[inside].mean()) if inside.any() else 0.0
    if share < UNDULATING_SHARE:
        return ""
    gentle = float((grad[edge & inside] < 2 * EDGE_PER_MM).mean())
    if gentle < UNDULATING_SHARE:
        return ""
    return (f"; the brightness changes gently but everywhere ({share * 100:.0f} % of the view reads as edges, "
            f"{gentle * 100:.0f} % of them under {2 * EDGE_PER_MM:g} per mm, no paper's step): shading over a "
            f"wavy surface, as of a cockled sheet under a low light? flatten the sheet (under a glass plate), or "
            f"light it from higher up or more diffusely")


def _hysteresis(grad: np.ndarray, strong_per_mm: float) -> np.ndarray:
    """Edge pixels: over `strong_per_mm`, and over :data:`WEAK_EDGE_SHARE` of it where joined to such (8-connected
    runs), thickened by a pixel."""
    weak = (grad > strong_per_mm * WEAK_EDGE_SHARE).astype(np.uint8)
    n_w, lab_w = cv2.connectedComponents(weak, connectivity=8)
    strong = np.zeros(n_w, bool)
    strong[lab_w[grad > strong_per_mm]] = True
    strong[0] = False
    return cv2.dilate(strong[lab_w].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def _ramp(smooth: np.ndarray, gx: np.ndarray, gy: np.ndarray, grad: np.ndarray, px_per_mm: float) -> np.ndarray:
    """The pixels of `smooth` (log brightness, `px_per_mm`) on a ramp of the light, not a step (:data:`RAMP_MM`):
    `grad` (its change per mm, `gx`, `gy` its components) under EDGE_PER_MM and under RAMP_STEP_RATIO times the
    mean change between the points RAMP_MM either side along (gx, gy)."""
    gentle = grad < EDGE_PER_MM
    if not gentle.any():
        return gentle
    d = RAMP_MM * px_per_mm
    ux = (gx / np.maximum(grad, 1e-9)).astype(np.float32) * d
    uy = (gy / np.maximum(grad, 1e-9)).astype(np.float32) * d
    yy, xx = np.mgrid[0:smooth.shape[0], 0:smooth.shape[1]].astype(np.float32)
    ahead = cv2.remap(smooth, xx + ux, yy + uy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    behind = cv2.remap(smooth, xx - ux, yy - uy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return gentle & (grad < RAMP_STEP_RATIO * np.abs(ahead - behind) / (2 * RAMP_MM))


def _smoothed_chroma(colour: np.ndarray, size: tuple, nearest, k: int) -> np.ndarray:
    """The log colour ratios red / green and blue / green (2, h, w) of `colour` (BGR, any scale) on the
    finder's grid of `size` (w, h), pixels without data filled from `nearest`, median-filtered over `k` px
    (on an 8-bit copy between :data:`CHROMA_PERCENTILES`, as the brightness is)."""
    c = np.asarray(colour, np.float32)
    if c.shape[1::-1] != tuple(size):
        c = cv2.resize(c, size, interpolation=cv2.INTER_AREA)
    top = float(c.max()) if c.size else 1.0
    c = np.log(np.maximum(c, top / 255.0))
    ratios = np.stack([c[..., 2] - c[..., 1], c[..., 0] - c[..., 1]])[:, nearest[0], nearest[1]]
    out = np.empty_like(ratios)
    q = np.empty(ratios.shape[1:] + (3,), np.uint8)
    span = []
    for i in range(2):
        lo, hi = np.percentile(ratios[i], CHROMA_PERCENTILES)
        hi = max(float(hi), float(lo) + 1e-3)
        q[..., i] = np.clip((ratios[i] - lo) / (hi - lo) * 255, 0, 255).astype(np.uint8)
        span.append((float(lo), hi))
    q[..., 2] = q[..., 1]
    med = cv2.medianBlur(q, k)
    for i, (lo, hi) in enumerate(span):
        out[i] = med[..., i].astype(np.float32) / 255 * (hi - lo) + lo
    return out


def _runs_on(region: np.ndarray, valid: np.ndarray, log: np.ndarray, median: np.ndarray,
             work_px_per_mm: float) -> str:
    """The safety net (:attr:`Sheet.cut`): whether the dots run on past the sheet found's edge into paper-bright area
    (:data:`RUN_ON_MM`, :data:`RUN_ON_SHARE`): the sheet found is then part of the paper, the rest not searched."""
    r = max(1, int(round(RUN_ON_MM * work_px_per_mm)))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)
    gap = cv2.dilate(region.astype(np.uint8), np.ones((2 * RUN_ON_GAP_PX + 1,) * 2, np.uint8)) > 0
    level = float(np.median(median[region]))
    # (not next to the view's border, within SMOOTH_MM: a scan's bed, where the page's edge, the lid strip and a dark
    # rim lie, with rows of false dots: DSBI M+5's rim was said)
    b = int(round(SMOOTH_MM * work_px_per_mm))
    inner = cv2.erode(valid.astype(np.uint8), np.ones((2 * b + 1,) * 2, np.uint8), borderType=cv2.BORDER_CONSTANT,
                      borderValue=0) > 0
    ring = ((cv2.dilate(region.astype(np.uint8), disc) > 0) & ~gap & inner
            & (np.abs(median - level) <= PAPER_LOG_SPREAD))
    rim = region & ~(cv2.erode(region.astype(np.uint8), disc, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)
    diff = np.abs(log - median)
    out_d, in_d = diff[ring], diff[rim]
    stands_out, stands_in = out_d[out_d > DETAIL_LOG], in_d[in_d > DETAIL_LOG]
    if not stands_out.size or not stands_in.size:
        return ""
    dens_out, dens_in = stands_out.size / out_d.size, stands_in.size / in_d.size
    cells_px = RUN_ON_CELLS * CELL_AREA_MM2 * work_px_per_mm ** 2
    if (dens_out < MIN_DETAIL_SHARE or dens_out < RUN_ON_SHARE * dens_in or dens_out > DETAIL_LIKE_PAPER * dens_in
            or out_d.size < cells_px
            or np.percentile(stands_out, 90) < DETAIL_CONTRAST_LIKE * np.percentile(stands_in, 90)):
        return ""
    ring_mm2 = out_d.size / work_px_per_mm ** 2
    return (f"the braille runs on past the sheet found: the paper-bright area beside it ({ring_mm2:.0f} mm^2 within "
            f"{RUN_ON_MM:.0f} mm of its edge) carries dots {dens_out / dens_in:.0%} as dense as its rim, and was not "
            f"searched (a stain, a crease, a fold or a shadow across the paper taken for its edge?): flatten the "
            f"sheet and light it evenly, or photograph or scan it on a background much darker than the paper")


def _unsure(region: np.ndarray, log: np.ndarray, median: np.ndarray, colour: bool) -> str:
    """The warning of a camera view whose sheet region fills it (no paper edge found), with the share of the view
    the braille's detail pixels span (their 2-98th percentile box; the paper's shadowed edge adds to it). Whether
    the paper fills the view or lies on a desk of its brightness, the finder cannot tell: it says so."""
    ys, xs = np.nonzero(region & (np.abs(log - median) > DETAIL_LOG))
    if len(xs) >= 20:
        (x0, x1), (y0, y1) = np.percentile(xs, (2, 98)), np.percentile(ys, (2, 98))
        braille = (x1 - x0 + 1) * (y1 - y0 + 1) / region.size
    else:
        braille = 0.0
    how = ("a background that differs from the paper in brightness" if colour else
           "a background that differs from the paper in brightness or colour, and give the colour photo")
    return (f"the sheet finder is unsure: no edge of the paper was found, so the whole view was searched as the "
            f"sheet (the braille's detail spans {100 * braille:.0f} % of it): right if the paper fills the view; "
            f"if not, photograph it on {how} (e.g. a dark table)")


#: the sheet finder's margin along a scan's border, kept from the search (its dark rim, the lid's shadow), mm
SCAN_MARGIN_MM = 2.5


def find_sheet(img: np.ndarray, valid: np.ndarray, px_per_mm: float, margin_mm: float = SCAN_MARGIN_MM,
               colour: np.ndarray | None = None) -> Sheet:
    """Find the sheet of paper in a rectified view.

    Parameters
    ----------
    img : numpy.ndarray
        Rectified grey image, float in [0, 1].
    valid : numpy.ndarray
        Boolean mask of the pixels that carry image data.
    px_per_mm : float
        Scale of `img`, pixels per mm.
    margin_mm : float
        The sheet region is eroded by this much, mm (the image border counts as the sheet's edge).
    colour : numpy.ndarray, optional
        The view in colour (BGR, H, W, 3, any scale) on the rectified grid, or that grid reduced by an integer
        factor (:meth:`~braillecheck.rectify.Rectifier.rectify_reduced`); used in a camera view only (not
        on a scan): the paper's edge is then also a step of its colour (:data:`CHROMA_WEIGHT`).

    Returns
    -------
    Sheet
        The mask (`valid` and on the sheet) and how the sheet was found.
    """
    h, w = img.shape
    factor = max(1, int(round(px_per_mm)))  # work at ~1 px/mm
    work_px_per_mm = px_per_mm / factor
    sw, sh = max(1, w // factor), max(1, h // factor)
    scan = bool(valid.all())  # a scan: the image is the grid, every pixel carries data
    if scan:  # (the same copies without the masked copy of the page and the mask's: every pixel is kept)
        small = cv2.resize(np.asarray(img, np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
        small_valid = np.ones((sh, sw), bool)
    else:
        small = cv2.resize(np.where(valid, img, 0).astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
        small_valid = cv2.resize(valid.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA) > 0.99
    if not small_valid.any():
        return Sheet(valid, False, 0.0, 0.0, float("nan"), float("nan"), "the image carries no data")
    log = np.log(np.maximum(small, 1.0 / 255)).astype(np.float32)
    fill = float(np.median(log[small_valid]))
    # pixels without data take their nearest data pixel's brightness: the smoothing below makes no
    # step at the data's border (a sheet cut off by the frame runs on into it)
    nearest = distance_transform_edt(~small_valid, return_distances=False, return_indices=True)
    log = log[nearest[0], nearest[1]].astype(np.float32)
    k = max(3, int(round(SMOOTH_MM * work_px_per_mm)) | 1)
    # medianBlur takes float32 only for 3 and 5: larger windows on an 8-bit copy of the log
    lo, hi = float(log.min()), float(log.max())
    if k <= 5:
        smooth = cv2.medianBlur(log, k)
    else:
        q = np.clip((log - lo) / max(hi - lo, 1e-6) * 255, 0, 255).astype(np.uint8)
        smooth = cv2.medianBlur(q, k).astype(np.float32) / 255 * (hi - lo) + lo
    median = smooth  # keeps the paper's edge a step
    sigma = max(0.7, 1.0 * work_px_per_mm)
    smooth = cv2.GaussianBlur(smooth, (0, 0), sigma)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3) / 8 * work_px_per_mm
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3) / 8 * work_px_per_mm
    grad = np.hypot(gx, gy)
    chroma = None
    if colour is not None and not scan:
        chroma = _smoothed_chroma(colour, (sw, sh), nearest, k)
        for c in chroma:
            cs = cv2.GaussianBlur(c, (0, 0), sigma)
            cx = cv2.Sobel(cs, cv2.CV_32F, 1, 0, ksize=3) / 8 * work_px_per_mm
            cy = cv2.Sobel(cs, cv2.CV_32F, 0, 1, ksize=3) / 8 * work_px_per_mm
            grad = np.sqrt(grad * grad + CHROMA_WEIGHT ** 2 * (cx * cx + cy * cy))
    if scan:
        # a scan (every pixel carries data) is lit evenly and its page's edge is a full step: there the
        # weak stretches below would join the lid's and the bed's gentle shading to it and take a
        # strip of the page 5-11 mm from the border (19 of DSBI's 26 pages)
        edge = grad > EDGE_PER_MM
    else:
        # hysteresis: the weaker stretches of an edge (the paper's shadowed side, a light table under a
        # hot spot) are edge where they join a strong one; the edges are thickened by a pixel over
        # what gaps remain (the band they take from the sheet is grown back below)
        edge = _hysteresis(np.where(_ramp(smooth, gx, gy, grad, work_px_per_mm), 0, grad), EDGE_PER_MM)
    # the image data's own border is an edge too (a rectified camera view is not a rectangle)
    inside = cv2.erode(small_valid.astype(np.uint8), np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE) > 0
    free = inside & ~edge
    n, labels, stats, _ = cv2.connectedComponentsWithStats(free.astype(np.uint8), connectivity=4)
    min_px = MIN_SHEET_MM2 * work_px_per_mm ** 2
    plain_px = MIN_PLAIN_SHEET_MM2 * work_px_per_mm ** 2
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= plain_px
           or (stats[i, cv2.CC_STAT_AREA] >= min_px and _solidity(i, labels, stats) >= SHEET_SOLIDITY
               and _detail_share(i, labels, stats, log, median, k // 2) >= MIN_DETAIL_SHARE)]
    valid_px = int(small_valid.sum())
    if not big:
        why = (f"no smooth bright region of at least {MIN_PLAIN_SHEET_MM2:.0f} mm^2 in the view (or "
               f"{MIN_SHEET_MM2:.0f} mm^2 with dots on it)")
        if not scan:
            why += _undulating_clause(edge, grad, inside)
        return Sheet(valid, False, 0.0, 0.0, float(np.exp(fill)), float("nan"), why)
    # (a scan is lit evenly: no shadow or glare crosses its page, and its lid strip's and rim's pieces are no parts
    # of it; DSBI: three pages' rim pieces were said as beside the sheet, one joined)
    mid = [] if scan else [i for i in range(1, n) if MIN_JOIN_MM2 * work_px_per_mm ** 2 <= stats[i, cv2.CC_STAT_AREA]
                           and i not in big]
    loose = small_valid & ~np.isin(labels, big + mid)
    beside: list = []
    # (a scan is lit evenly: a part of its paper beyond an edge inside it, a crease or a fold, is as bright as the
    # sheet, where the lid strip and the bed's rim are not: joined only within EDGE_BAND_LOG of it; a sweep: a
    # crease along a line of text on a 300 dpi scan left half the dots out, PASS)
    chosen = _choose_sheet(big, labels, stats, smooth, log, median, loose, None if scan else beside, mid,
                           even=scan, small={i for i in big if stats[i, cv2.CC_STAT_AREA] < plain_px})
    region = labels == chosen[0] if len(chosen) == 1 else np.isin(labels, chosen)
    if len(chosen) > 1:  # the paper's parts and what lies between them in their hull (the shadow's or glare's
        # edge band, a glare line's narrow strip), not another large region (the table in a notch)
        hull = cv2.convexHull(cv2.findNonZero(region.astype(np.uint8)))
        within = cv2.fillConvexPoly(np.zeros(region.shape, np.uint8), hull, 1) > 0
        others = np.isin(labels, [i for i in big + mid if i not in chosen])
        region |= within & ~others & small_valid
    # pixels on the edge band next to the region at its brightness are paper too (the band is
    # up to a smoothing window wide)
    grow = int(round(SMOOTH_MM * work_px_per_mm)) + 1
    near = cv2.dilate(region.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow + 1,) * 2)) > 0
    win = (2 * grow + 1,) * 2
    weight = cv2.blur(region.astype(np.float32), win)
    local = cv2.blur(np.where(region, median, 0).astype(np.float32), win) / np.maximum(weight, 1e-6)
    like = np.abs(median - local) <= EDGE_BAND_LOG
    colour_like = None
    if chroma is not None:  # (and of the sheet's colour: an ivory sheet on a white desk is of its brightness)
        colour_like = np.ones_like(like)
        for c in chroma:
            local_c = cv2.blur(np.where(region, c, 0).astype(np.float32), win) / np.maximum(weight, 1e-6)
            colour_like &= np.abs(c - local_c) * CHROMA_WEIGHT <= EDGE_BAND_LOG
        like &= colour_like
    region |= near & small_valid & like
    c = max(1, int(round(CLOSE_MM * work_px_per_mm)))
    region = cv2.morphologyEx(region.astype(np.uint8), cv2.MORPH_CLOSE,
                              cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * c + 1,) * 2)) > 0
    before_fill = region
    region = binary_fill_holes(region) & small_valid
    covered = _covered(region & ~before_fill, median, before_fill, work_px_per_mm, (w / sw, h / sh))
    # under even light (a scan) the sheet's own brightness band leaves out its darker rim, where the
    # page's edge and the lid make rows of false dots; under uneven light the band would cut paper,
    # so it is used only where it keeps nearly all of the sheet, and not where the paper was joined across a
    # shadow's or a glare's edge (uneven light: a glare line's strip is brighter by more than the band)
    level_lin = float(np.exp(np.median(median[region]))) if region.any() else 0.0
    band = region & (np.abs(np.exp(log) / max(level_lin, 1e-6) - 1.0) < EVEN_BAND)
    if len(chosen) == 1 and band.sum() >= EVEN_BAND_KEEPS * region.sum():
        n_b, lab_b, st_b, _ = cv2.connectedComponentsWithStats(band.astype(np.uint8), connectivity=8)
        if n_b > 1:
            keep = lab_b == 1 + int(np.argmax(st_b[1:, cv2.CC_STAT_AREA]))
            # the page beyond a line inside it that the band leaves out (a crease's or a fold's shading, its lit
            # and its dark flank) is of the page: a part of the band as large as a sheet within CREASE_MM of it is
            # joined, and so is the line (what the band leaves out, mostly farther than SMOOTH_MM inside the sheet, not
            # a rim along its edge, and no wider than CREASE_MM on average along its length, not a patch). A sweep: a
            # crease along a line of text on a 300 dpi scan left half the dots out, PASS; in a camera view the line
            # and the margin round it, a band 7 mm wide, were not searched
            r = max(1, int(round(CREASE_MM * work_px_per_mm)))
            disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)
            rest = {b for b in range(1, n_b) if st_b[b, cv2.CC_STAT_AREA] >= min_px} - {int(lab_b[keep][0])}
            while rest:
                near_keep = cv2.dilate(keep.astype(np.uint8), disc) > 0
                touch = {int(b) for b in np.unique(lab_b[near_keep]) if b in rest}
                if not touch:
                    break
                keep |= np.isin(lab_b, list(touch))
                rest -= touch
            n_o, lab_o, st_o, _ = cv2.connectedComponentsWithStats((region & ~keep).astype(np.uint8), connectivity=8)
            g = int(round(SMOOTH_MM * work_px_per_mm))
            inner = cv2.erode(region.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * g + 1,) * 2),
                              borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
            deep = np.bincount(lab_o[inner], minlength=n_o)
            thin = st_o[:, cv2.CC_STAT_AREA] <= r * np.maximum(st_o[:, cv2.CC_STAT_WIDTH], st_o[:, cv2.CC_STAT_HEIGHT])
            lines = np.flatnonzero((deep >= 0.5 * st_o[:, cv2.CC_STAT_AREA]) & thin)
            region = binary_fill_holes(keep | np.isin(lab_o, lines[lines > 0]))
    area = int(region.sum())
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull_area = sum(cv2.contourArea(cv2.convexHull(ct)) for ct in contours) if contours else 0.0
    solidity = float(min(1.0, area / hull_area)) if hull_area > 0 else 0.0
    outside = small_valid & ~region
    background = float(np.exp(np.median(log[outside]))) if outside.sum() > 0.02 * valid_px else float("nan")
    paper_level = float(np.exp(np.median(log[region])))
    m = max(1, int(round(margin_mm * work_px_per_mm)))
    # the margin keeps detections off the paper's own edge (its shadow, a lid, a torn edge). Where
    # the sheet runs past the image data's border there is no such edge, only the end of the data:
    # the region is carried over the strip the edge test leaves next to that border, the border
    # does not erode it, and at full resolution only the pixels without data are left out (the
    # detector's filters keep their dots' support inside the data). The paper's own edge, where
    # it meets the data's border, still erodes what was carried.
    # Next to that border the smoothing cannot see a strip of table narrower than its window: there
    # a pixel is paper only when its brightness is the sheet's nearby (within BORDER_PAPER_LOG; a dark
    # table is over 1 darker), taken over the SMOOTH_MM median (the data's border filled from its nearest
    # pixel, so a strip of table along it, however narrow, is the median's majority there): under a light
    # as low as 15 deg a dot and its shadow are a dark blob 1.5 by 3 mm, 0.53 darker at this scale, that a
    # 3 x 3 median kept and the margin then cut a 5-mm hole round (capture_random seed 692: 5 dots lost 1-3
    # mm from the frame's edge)
    strip_px = int(np.ceil(SMOOTH_MM / 2 * work_px_per_mm)) + 1
    box = np.ones((2 * strip_px + 1,) * 2, np.uint8)
    border_strip = small_valid & ~cv2.erode(small_valid.astype(np.uint8), box, borderType=cv2.BORDER_CONSTANT,
                                            borderValue=0).astype(bool)
    paper_like = np.abs(median - local) <= BORDER_PAPER_LOG
    if colour_like is not None:
        paper_like &= colour_like
    carried = (region & ~border_strip) | (border_strip & paper_like & (cv2.dilate(region.astype(np.uint8), box) > 0))
    if scan:
        # a scan (the image is the grid, every pixel carries data): its border is the scanner's
        # bed, where the page's own edge, the lid strip and a dark rim lie; it keeps the margin
        # (carried up to it, DSBI M+1's rim took the light's axis: coherence 0.12, no dots)
        carried = region
    shrunk = cv2.erode((carried | ~small_valid).astype(np.uint8),
                       cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * m + 1,) * 2),
                       borderType=cv2.BORDER_CONSTANT, borderValue=0 if scan else 1) > 0
    full = cv2.resize(shrunk.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
    if scan:  # a dark band from the scan's border (a lid's band, a ruler, the bed beyond the page): the paper read up
        # to it, at full resolution (review 25: a lid's band 0.8-1.5 mm above the first row, 19 of 362 dots unread)
        full = _up_to_dark_bands(img, full, region, paper_level, px_per_mm, m * factor)
    else:
        full = _up_to_dark_bands(img, full, region, paper_level, px_per_mm, m * factor, valid=valid,
                                 table_level=background)
    dark_patches = [c for c in covered if c["step_log"] <= np.log(SCAN_DARK_SHARE)]
    if dark_patches:  # a dark patch lying inside the paper (a black blob, a hand's end, a phone): left out, the paper
        # read up to it (review 25: a 40 mm black blob in the middle was searched as paper and taken for print, 1 dot
        # found, refused as under no raking light)
        full = _without_dark_patches(img, full, dark_patches, paper_level, px_per_mm)
    share = area / max(valid_px, 1)
    warning = _unsure(region, log, median, chroma is not None) if not scan and share >= WHOLE_VIEW_SHARE else ""
    beside_why = ""
    if beside:
        area_mm2 = sum(int(stats[i, cv2.CC_STAT_AREA]) for i, _ in beside) / work_px_per_mm ** 2
        step = min(d for _, d in beside)
        kind, cover, advice = (("darker", "in a shadow across the sheet",
                                "light the sheet evenly (no hand, phone or stand between the lamp and the sheet)")
                               if step < 0 else
                               ("brighter", "under a glare", "move the lamp so that its reflection misses the sheet"))
        beside_why = (f"part of the view beside the sheet ({area_mm2:.0f} mm^2, {100 * abs(np.exp(step) - 1):.0f} % "
                      f"{kind}) would make one sheet with it but its detail is fainter than the paper's: if it is "
                      f"paper {cover}, its dots were not searched; {advice}")
    parts = len(chosen)
    cut = "" if beside_why else _runs_on(region, small_valid, log, median, work_px_per_mm)
    second = _second_sheets(big, chosen, region, labels, stats, smooth, log, median, work_px_per_mm,
                            skip={i for i, _ in beside})
    second_mm2 = sum(int(stats[i, cv2.CC_STAT_AREA]) for i in second) / work_px_per_mm ** 2
    second_why = (f"{'a second sheet or page' if len(second) == 1 else f'{len(second)} more sheets or pages'} with "
                  f"braille ({second_mm2:.0f} mm^2 of paper with dots on it) {'lies' if len(second) == 1 else 'lie'} "
                  "in the view apart from the sheet inspected: not inspected; photograph or scan one sheet at a "
                  "time, or crop the image to one") if second else ""
    return Sheet(full if scan else valid & full, True, share, solidity, paper_level, background,
                 scan=scan, colour=chroma is not None, warning=warning, parts=parts, beside=beside_why, cut=cut,
                 covered=covered, second=second_why, second_mm2=second_mm2)


#: a scan's dark band (:func:`_up_to_dark_bands`): pixels under this share of the paper's level ...
SCAN_DARK_SHARE = 0.5
#: ... in a part at least this thick (mm: over a dot's shadow, a printed stroke, a scan's shaded rim of a column or two)
SCAN_DARK_BAND_MM = 2.0
#: ... this long at least (mm: a lid's band along the page, a ruler across it; not a scan's dark corner: none of DSBI's
#: 26 pages has such a band, its corners' and rims' dark parts 2-29 mm long and at most 1.4 mm thick) ...
SCAN_DARK_LONG_MM = 20.0
#: ... the paper taken in next to it is at least this share of the paper's level (over a dot's size, 1.5 mm)
BAND_PAPER_SHARE = 0.8
#: ... in a camera view: darker than the table round the sheet (the median outside it) by this factor at least
TABLE_FACTOR = 2.0
#: ... in a camera view (its light uneven, a dark area's border soft: a half-shadow 1-3 mm wide; the paper taken only
#: next to the sheet's region) ...
CAMERA_BAND_PAPER_SHARE = 0.6
#: ... reaching the image's border: the paper is searched up to this near it (mm; the band's border is a clean step, a
#: dot whose disc is on the paper is read whole, 0.75 mm from it)
SCAN_DARK_MARGIN_MM = 0.3


def _up_to_dark_bands(img: np.ndarray, mask: np.ndarray, region: np.ndarray, paper_level: float, px_per_mm: float,
                      margin_px: int, valid: np.ndarray | None = None,
                      table_level: float = float("nan")) -> np.ndarray:
    """A scan's sheet mask (`mask`, full resolution) searched up to a dark band reaching the image's border (a lid's
    band, a ruler across the page, the black bed beyond it): the band's pixels (under :data:`SCAN_DARK_SHARE` of the
    paper's level, in parts :data:`SCAN_DARK_BAND_MM` thick) and :data:`SCAN_DARK_MARGIN_MM` round them left out;
    the paper within the sheet's margin (`margin_px`, the sheet finder's erosion on the full grid) of such a band,
    next to the sheet's `region` (work grid), and no nearer the image's own border than that margin, taken in. The
    sheet finder's work grid (1 px/mm) and margin (2.5 mm) otherwise left the first row of dots out (and a band
    thinner than its smoothing window in). Without such a band `mask` is returned as it is.

    With `valid` (a camera view: the pixels that carry data) the band is a dark part reaching the data's border (a lid,
    a hand's or a book's dark edge across the view, the dark table round the sheet: the paper's own edge over a dark
    table is searched up to as well), its pixels without data
    left out of it, and the paper is taken up to :data:`SMOOTH_MM` beyond the margin (the region stops farther from
    the band where dots lie by it)."""
    h, w = img.shape
    band = _dark_parts(img, paper_level, px_per_mm, valid)
    if valid is not None:  # (a camera view: the sheet's region is paper however dark, a shadow the sheet finder joined)
        band &= ~(cv2.resize(region.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0)
        if np.isfinite(table_level) and table_level > 0:  # (the table round the sheet, at its own level, is no band:
            # the paper's own edge keeps the margin; an object over the view is darker than the table by TABLE_FACTOR)
            band &= (np.asarray(img) < table_level / TABLE_FACTOR).astype(np.uint8)
    if not band.any():
        return mask
    n, labels, stats, _ = cv2.connectedComponentsWithStats(band, connectivity=8)
    x0, y0 = stats[1:, cv2.CC_STAT_LEFT], stats[1:, cv2.CC_STAT_TOP]
    x1, y1 = x0 + stats[1:, cv2.CC_STAT_WIDTH], y0 + stats[1:, cv2.CC_STAT_HEIGHT]
    long_px = SCAN_DARK_LONG_MM * px_per_mm
    reach = (x0 == 0) | (y0 == 0) | (x1 == w) | (y1 == h)
    if valid is not None:  # (a camera view: the border of its data, a pixel or two in from the frame's)
        rim = cv2.dilate((~valid).astype(np.uint8), np.ones((5, 5), np.uint8), borderType=cv2.BORDER_CONSTANT,
                         borderValue=1) > 0
        reach |= np.bincount(labels[rim].ravel(), minlength=n)[1:] > 0
    at_border = np.flatnonzero(reach & (np.maximum(x1 - x0, y1 - y0) >= long_px)) + 1
    if not len(at_border):
        return mask
    band = np.isin(labels, at_border).astype(np.uint8)
    # (each pixel's distance to the band, px)
    to_band = cv2.distanceTransform(1 - band, cv2.DIST_L2, 3)
    off = int(round(SCAN_DARK_MARGIN_MM * px_per_mm))
    inner = np.zeros((h, w), bool)
    inner[margin_px:h - margin_px, margin_px:w - margin_px] = True
    # (the region's work pixels and two more round them: it stops a work pixel or two short of the band's border)
    near_region = cv2.resize(cv2.dilate(region.astype(np.uint8), np.ones((5, 5), np.uint8)), (w, h),
                             interpolation=cv2.INTER_NEAREST) > 0
    # (paper: as bright as the paper over a dot's size, a dot's shadow with its highlight; not a grained desk's
    # lighter streaks beside a photo's sheet taken as a scan)
    k = max(3, int(round(1.5 * px_per_mm)) | 1)
    off_band = (1 - band).astype(np.float32)  # (the band's own pixels left out of the mean)
    mean = cv2.blur(np.asarray(img, np.float32) * off_band, (k, k)) / np.maximum(cv2.blur(off_band, (k, k)), 1e-6)
    paper = mean >= (BAND_PAPER_SHARE if valid is None else CAMERA_BAND_PAPER_SHARE) * paper_level
    # (a camera view's sheet region stops farther from the band where dots lie by it, its edge band up to a smoothing
    # window wide: a sweep, a black area left of the text 2 mm off its first column, 1-3 dots a line unread there)
    reach_px = margin_px + (2.0 if valid is None else SMOOTH_MM) * px_per_mm
    taken = near_region & inner & paper & (to_band > off) & (to_band <= reach_px)
    return (mask | taken) & (to_band > off)


def _dark_parts(img: np.ndarray, paper_level: float, px_per_mm: float, valid: np.ndarray | None = None) -> np.ndarray:
    """The image's pixels under :data:`SCAN_DARK_SHARE` of the paper's level in parts :data:`SCAN_DARK_BAND_MM` thick
    (not a dot's shadow, a printed stroke, a scan's rim), uint8."""
    dark = np.asarray(img) < SCAN_DARK_SHARE * paper_level
    dark = (dark if valid is None else dark & valid).astype(np.uint8)
    k = max(3, int(round(SCAN_DARK_BAND_MM * px_per_mm)))
    # (as thick within the image: not a scan's rim, DSBI math+2's 1.4 mm)
    return cv2.morphologyEx(dark, cv2.MORPH_OPEN, np.ones((k, k), np.uint8), borderType=cv2.BORDER_CONSTANT,
                            borderValue=0)


def _without_dark_patches(img: np.ndarray, mask: np.ndarray, patches: list, paper_level: float,
                          px_per_mm: float) -> np.ndarray:
    """`mask` without the dark patches (:attr:`Sheet.covered`'s, under :data:`SCAN_DARK_SHARE` of the paper) that the
    fill of the sheet's holes took in: their dark parts (:func:`_dark_parts`, within 2 mm of each outline) and
    :data:`SCAN_DARK_MARGIN_MM` round them."""
    h, w = img.shape
    near = np.zeros((h, w), np.uint8)
    for c in patches:
        cv2.fillPoly(near, [np.asarray(c["outline_px"], np.int32).reshape(-1, 1, 2)], 1)
    r = max(1, int(round(2.0 * px_per_mm)))
    near = cv2.dilate(near, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    patch = _dark_parts(img, paper_level, px_per_mm) & near
    if not patch.any():
        return mask
    to_patch = cv2.distanceTransform(1 - patch, cv2.DIST_L2, 3)
    return mask & (to_patch > int(round(SCAN_DARK_MARGIN_MM * px_per_mm)))


def _covered(holes: np.ndarray, median: np.ndarray, paper: np.ndarray, work_px_per_mm: float,
             scale: tuple) -> list:
    """The patches inside the sheet that the sheet finder took in only by filling its holes (:attr:`Sheet.covered`):
    each of at least :data:`COVER_MIN_MM2` whose median brightness differs from the paper's by :data:`COVER_LOG` or
    more (a coin, a clip, a label, a thick stain lying wholly inside the paper), as its outline on the full grid
    (`scale`: the full grid's pixels per work pixel, x and y), its area (mm^2) and its step (log brightness against
    the paper's median)."""
    if not holes.any():
        return []
    n, labels, stats, _ = cv2.connectedComponentsWithStats(holes.astype(np.uint8), connectivity=8)
    level = float(np.median(median[paper])) if paper.any() else 0.0
    out = []
    for i in range(1, n):
        area_mm2 = stats[i, cv2.CC_STAT_AREA] / work_px_per_mm ** 2
        if area_mm2 < COVER_MIN_MM2:
            continue
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        part = labels[y:y + bh, x:x + bw] == i
        step = float(np.median(median[y:y + bh, x:x + bw][part])) - level
        if abs(step) < COVER_LOG:
            continue
        contours, _ = cv2.findContours(part.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        outline = max(contours, key=len).reshape(-1, 2).astype(np.float64) + [x + 0.5, y + 0.5]
        out.append({"area_mm2": round(area_mm2, 1), "step_log": round(step, 3),
                    "outline_px": np.rint(outline * scale - 0.5).astype(int).tolist()})
    return out

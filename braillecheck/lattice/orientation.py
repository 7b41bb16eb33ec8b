"""How the sheet lies: turned by 0, 90, 180 or 270 deg, told from the dots."""

from __future__ import annotations

import numpy as np

from ..errors import BrailleCheckError, InspectionFailed
from ..geometry import rotation_2d
from ..options import Orientation
from .fit import fit_lattice, refit_lattice, rigid_labels
from .model import LatticePrior

#: the turned (90 deg) reading must score this much better than the sheet as it lies
TURN_MARGIN = 0.05
#: the bottom row holding this many times the top row's dots turns a sheet on its own
BOTTOM_ALONE = 1.5
#: where the lines start and end equally raggedly (their first and last cells' spreads within ALIGN_MARGIN_CELLS:
#: a short page of full lines), the margins do not vote, and the rows turn the sheet at this ratio (between the
#: 1.15 both cues need and BOTTOM_ALONE; the bundled English sheet turned: 1.43, read upside down and passed; the
#: upright DSBI pages' bottom rows hold at most 1.16 times the top's)
BOTTOM_UNDECIDED = 1.3
ALIGN_MARGIN_CELLS = 0.5
#: the turned reading is not fitted in full when, on the dots within PATCH_RADIUS_MM of the
#: sheet's median dot, one rigid lattice puts at least this much smaller a share of them on its
#: rows and cell columns turned than as the sheet lies (on the 26 DSBI pages the full fits'
#: scores differ by 0.85 or more; the patches by 0.19-0.77: benchmarks/README.md, session 10)
TURN_SKIP_MARGIN = 0.3
PATCH_RADIUS_MM = 60.0
#: the lowest (best) score a reading can have (:func:`fit_oriented`: -quality + the median deviation
#: + the difference of the dot pitches across and down, a quality being a share of the dots)
MIN_SCORE = -1.0


def quarter_turn(xy_mm: np.ndarray, quarter_turns: int) -> np.ndarray:
    """Plane points turned by -90 deg per quarter turn (y down: counter-clockwise on the image)."""
    return np.asarray(xy_mm) @ rotation_2d(-np.pi / 2 * quarter_turns).T


def fit_oriented(xy_mm: np.ndarray, prior: LatticePrior | None = None, orientation: Orientation | str = "auto"):
    """:func:`fit_lattice` for a sheet that may lie turned by 90, 180 or 270 deg.

    A braille cell is 2 dots wide and 3 tall and lines are further apart than cells, so of the two
    axis choices the right one puts more dots on a row and on a cell column (LatticeFit.quality).
    Upside down is told from the dots themselves (:func:`upside_down`).

    Parameters
    ----------
    xy_mm : numpy.ndarray
        (N, 2) dot centres on the plane, mm.
    prior : LatticePrior, optional
    orientation : Orientation or str
        ``auto``, or a forced ``0``, ``90``, ``180`` or ``270``.

    Returns
    -------
    assignments : pandas.DataFrame
        As :func:`fit_lattice`, for the turned points.
    fit : LatticeFit
    turned_xy_mm : numpy.ndarray
        The points as the lattice was fitted to them.
    rotation_deg : int
        The turn applied: 0, 90, 180 or 270.
    how : str
        Why, for the summary.
    """
    orientation = Orientation.parse(orientation)
    if not orientation.is_auto:
        k = orientation.quarter_turns
        xy = quarter_turn(xy_mm, k)
        out, fit = fit_lattice(xy, prior)
        return out, fit, xy, 90 * k, "given"
    best, failed = None, None
    for k in (0, 1):
        # a score is at least -1 (quality <= 1, deviations and the pitches' difference >= 0): a sheet
        # as it lies that scores -1 + TURN_MARGIN or less cannot be beaten by TURN_MARGIN turned
        if k == 1 and best is not None and (best[0] - TURN_MARGIN <= MIN_SCORE or turned_cannot_win(xy_mm, prior)):
            break
        xy = quarter_turn(xy_mm, k)
        try:
            out, fit = fit_lattice(xy, prior)
        except InspectionFailed as exc:  # may still fit turned by 90 deg
            failed = failed or exc
            continue
        except BrailleCheckError:
            continue
        # how many dots sit on a row and a cell column; how closely the lattice fits; a braille
        # cell's dot pitch is the same across and down (a turned reading of a perfect lattice also
        # puts every dot on a row and column, but with unequal pitches and larger deviations)
        score = -(fit.quality - float(np.nanmedian(out["deviation_mm"])) - abs(fit.dot_pitch_h_mm - fit.dot_pitch_v_mm))
        # the sheet as it lies is kept unless the turned reading is clearly better (TURN_MARGIN)
        if best is None or score < best[0] - TURN_MARGIN:
            best = (score, k, out, fit, xy)
    if best is None:
        if failed is not None:
            raise failed
        raise BrailleCheckError("the dots do not form a braille lattice in any orientation")
    _, k, out, fit, xy = best
    flip, how = upside_down(out)
    if flip:
        k += 2
        xy = quarter_turn(xy_mm, k)
        out, fit = fit_lattice(xy, prior)
    return out, fit, xy, 90 * (k % 4), how


def refit_oriented(xy_mm: np.ndarray, before: tuple, prior: LatticePrior | None = None,
                   orientation: Orientation | str = "auto"):
    """:func:`fit_oriented` of points moved a little from those `before` was fitted to (its assignments, fit,
    turned points, rotation and how, as it returned them): the same turn, the lattice from the labels
    (:func:`~.fit.refit_lattice`); :func:`fit_oriented` itself where that fails or `before`'s fit has no basis."""
    assignments, fit, _, rotation_deg, how = before
    if getattr(fit, "basis", None) is not None:
        xy = quarter_turn(xy_mm, rotation_deg // 90)
        try:
            out, refit = refit_lattice(xy, assignments, fit, prior)
            return out, refit, xy, rotation_deg, how
        except BrailleCheckError:  # (InspectionFailed too: the whole fit, as before)
            pass
    return fit_oriented(xy_mm, prior, orientation)


def patch_quality(xy_mm: np.ndarray, prior: LatticePrior | None, quarter_turns: int) -> float:
    """The share of the dots within :data:`PATCH_RADIUS_MM` of the median dot (all dots, if under
    40 there) that one rigid lattice (:func:`~.fit.rigid_labels`) puts on its rows and cell
    columns, the points turned by `quarter_turns`; 0 where no lattice is found."""
    from scipy.spatial import cKDTree

    pts = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    idx = np.array(sorted(cKDTree(pts).query_ball_point(np.median(pts, 0), PATCH_RADIUS_MM)), int)
    if len(idx) < 40:
        idx = np.arange(len(pts))
    try:
        return float(rigid_labels(quarter_turn(pts[idx], quarter_turns), prior or LatticePrior())["quality"])
    except BrailleCheckError:
        return 0.0


def turned_cannot_win(xy_mm: np.ndarray, prior: LatticePrior | None) -> bool:
    """Whether the turned (90 deg) reading is so much worse on a central patch of the sheet
    (:data:`TURN_SKIP_MARGIN`, :func:`patch_quality`) that its full fit is not tried: it is about
    half the cost of :func:`fit_oriented`, and on braille read as it lies the turned reading puts
    the 2 x 3 cells' dots on rows and columns far worse."""
    if len(xy_mm) < 6:
        return False
    turned = patch_quality(xy_mm, prior, 1)
    # (a share is at most 1: over 1 - margin turned, the sheet as it lies cannot read that much better)
    return turned <= 1 - TURN_SKIP_MARGIN and patch_quality(xy_mm, prior, 0) - turned >= TURN_SKIP_MARGIN


def upside_down(assignments) -> tuple[bool, str]:
    """Whether a sheet's assigned dots read upside down, and why.

    In braille text the top row (dots 1, 4) is used more than the bottom row (dots 3, 6), and lines
    start together at the left margin and end raggedly. A sheet is turned only when both cues say
    so (bottom row used 15 % more than the top, and lines ending together), or the rows alone by
    far (BOTTOM_ALONE): on the upright DSBI pages (Chinese braille) the top row holds 0.86-2.1
    times the bottom row's dots, and the margins of a page of short lines or centred headings
    can start raggedly. Where the lines start and end as raggedly (:data:`ALIGN_MARGIN_CELLS`), the rows decide
    at :data:`BOTTOM_UNDECIDED`.
    """
    a = assignments[assignments["line"] >= 0]
    top = int(a["dot"].isin([1, 4]).sum())
    bottom = int(a["dot"].isin([3, 6]).sum())
    first = a.groupby("line")["cell"].min()
    last = a.groupby("line")["cell"].max()
    spread_first = float(first.std() if len(first) > 1 else 0.0)
    spread_last = float(last.std() if len(last) > 1 else 0.0)
    left_aligned = spread_first <= spread_last
    undecided = abs(spread_first - spread_last) < ALIGN_MARGIN_CELLS
    flip = (bottom > BOTTOM_ALONE * top or (bottom > 1.15 * top and not left_aligned)
            or (bottom > BOTTOM_UNDECIDED * top and undecided))
    margins = "start and end as raggedly" if undecided else f"{'start' if left_aligned else 'end'} together"
    return flip, f"top row {top} dots, bottom row {bottom}; lines {margins}"

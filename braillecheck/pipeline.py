"""The inspection pipeline as a Python API: image -> rectified -> dots -> lattice ->
measurements -> violations. Returns pandas DataFrames; nothing is written here."""

from __future__ import annotations

import collections
import copy
import dataclasses
import functools
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .background import Background
from .camera import CameraModel, load_camera
from .check import apply_profile
from .check import violations as select_violations
from .dots import DotOptions, detect_dots
from .dots.base_circle import SHADOW_HALF_ANGLE_DEG, blur_warning
from .dots.diagnose import SCALE_FAR_OFF
from .dots.sign import cells_sign_note, face_evidence, light_name, two_face_evidence
from .errors import BrailleCheckError, InspectionFailed, no_plane_error
from .fileio import gray_of_array, read_gray, refuse_bilevel
from .lattice import LatticePrior, fit_oriented
from .lattice.cockle import cockle_message
from .lattice.curl import curl_message, unroll_side
from .lattice.orientation import refit_oriented
from .lazy_pandas import pd
from .measure import CONTENT_KINDS, CONTENT_LINE_KINDS, KINDS, measure
from .options import DotSettings, Orientation, Side, bad_value, parse_scale
from .rectify import Rectifier
from .sanity import scale_check
from .standards import Profile, load_profile
from .uncertainty import add_uncertainty, centre_noise

DOT_COLUMNS = ["dot_id", "line", "cell", "dot", "x_mm", "y_mm", "x_px", "y_px", "diameter_mm", "deviation_mm", "reason"]


#: the fewest pixels across a nominal dot at which dots are looked for (a given scale under it is refused)
MIN_DOT_PX = 3.0
#: an image at a given scale must be at least this many nominal dot diameters across
MIN_IMAGE_DOTS = 4
#: weak candidates on empty lattice sites that the second pass did not read are warned from this many (fewer are
#: said in summary.json's detection.weak_sites only)
MIN_WEAK_WARNED = 3
#: with min_strength raised and the weak-site pass skipped for print: said when the significant weak candidates on
#: the lattice's empty sites are this share of the dots read or more (the nominal camera scene at min_strength 0.99:
#: 152 such candidates, 205 dots read; review 23)
DROPPED_SHARE = 0.1

#: a view is looked at for the calibration's checkerboard (:meth:`Inspector._not_the_board`) when at least this
#: many long straight lines of contrast were taken out of its detections (a board's squares make a dozen or more)
BOARD_CHECK_MIN_LINES = 4
#: a camera photo is rectified at its own scale at the plane, but at most at this many pixels across
#: a nominal dot (16.55 px/mm for a 1.45 mm dot): a finer grid costs in proportion to its pixels and
#: measured no better (12 MP views at 22.4 px/mm, six scenes: recall and precision 100 % either way,
#: positions' rms 0.0062-0.0068 mm at the photo's scale, 0.0061-0.0066 at this one; the diameters'
#: rms error 0.0070-0.0094 against 0.0076-0.0084 mm, each dot's scatter larger (sd 0.005 -> 0.006 mm)
#: and the mean bias smaller; benchmarks/README.md, session 12)
MAX_DOT_PX = 24.0


#: the likely cause of a lattice failure with few scattered dots, by the side inspected
PITS_ONLY_HINT = ("if the sheet shows pits only (a one-sided sheet seen from its back), try side='verso'; check also "
                  "light= (where the light comes from)")
#: a failed sheet, its scale given as a number, whose detections (this many at least) lie typically outside this
#: share of every standard's dot pitches apart (:meth:`Inspector._scale_doubt`): the scale is doubted in the refusal
SCALE_DOUBT_MIN_DOTS = 12
SCALE_DOUBT_IN = (0.95, 1.1)
#: ... or that the sheet reads as braille at a scale this share or more off the one given
SCALE_DOUBT_RATIO = 0.15
#: a refused sheet's scale search (:meth:`Inspector._scale_doubt`) is screened first on the image reduced to this share
#: of its width and height (a quarter of the pixels); the full-size search, whose scale the refusal words, runs only
#: where the screen reads the sheet as braille at a scale :data:`SCALE_SCREEN_RATIO` or more off the one given (M+2,
#: refused at its own 200 dpi: the full search read the page 9 times at other scales, 4 s, to say nothing)
SCALE_SCREEN_SHARE = 0.5
SCALE_SCREEN_RATIO = 0.10
#: ... and the question its refusal then asks (:func:`_doubts_scale` looks for it)
SCALE_DOUBTED = "is the scale right?"
#: a sheet whose detections are of the other kind but for this share (pits where bumps were asked for) is told so
ONE_KIND_SHARE = 0.05
#: a side whose detections are left off its lattice (not measured, not checked) beyond this share is warned (the
#: capture matrix's 48 scenes leave 0 %, DSBI's pages 0-2.4 % but a stained one's 20 %; an 8-dot sheet's fourth row
#: 12.6 %; benchmarks/README.md, session 19) ...
OFF_LATTICE_SHARE = 0.05
#: ... and beyond this many detections
OFF_LATTICE_MIN = 5
#: off-lattice detections this share of which lie in a fourth dot row under their line's cells are read as 8-dot
#: braille's dots 7 and 8
FOURTH_ROW_SHARE = 0.6
BUMPS_ONLY_HINT = ("if the sheet shows bumps only (a one-sided sheet seen from its front), try side='recto'; check "
                   "also light= (where the light comes from)")


@dataclass
class InspectionResult:
    """One inspected sheet.

    Attributes
    ----------
    sheet : str
        The sheet's name (the image's stem).
    dots : pandas.DataFrame
        One row per dot: dot_id, line, cell, dot (line -1: not on the lattice), x_mm, y_mm (sheet
        frame, mm), x_px, y_px (input image pixels), diameter_mm, deviation_mm (and side with
        ``side="both"``); the columns of dots.csv.
    measurements : pandas.DataFrame
        Every pitch, diameter and position measured (mm), with its nominal value, limits and ok.
    violations : pandas.DataFrame
        The rows of `measurements` that fail.
    summary : dict
        What summary.json holds: counts, pass, lattice fit, pitch statistics, detection notes.
    rectified, rectifier, all_dots, dot_plane
        The rectified image and its mapping, every detection and the inspected dots on the plane
        (mm), for overlays.
    dot_surface
        The inspected dots on the paper's surface (mm, the plane's frame): on a sheet found curled
        (:mod:`braillecheck.lattice.curl`) the unrolled paper, where they are measured; else `dot_plane`.
    """

    sheet: str
    dots: pd.DataFrame
    measurements: pd.DataFrame
    violations: pd.DataFrame
    summary: dict
    rectified: np.ndarray = field(repr=False, default=None)
    rectifier: Rectifier = field(repr=False, default=None)
    all_dots: pd.DataFrame = field(repr=False, default=None)  # every detection, plane mm, both sides
    dot_plane: pd.DataFrame = field(repr=False, default=None)  # plane mm of the inspected dots, by dot_id
    findings: pd.DataFrame = field(repr=False, default=None)  # violations grouped by cause (findings.py)
    dot_surface: pd.DataFrame = field(repr=False, default=None)  # the same on the unrolled paper (a curled sheet)

    @property
    def passed(self) -> bool:
        """True when the sheet passed: no violation and every lattice site read (an ``incomplete`` sheet, part of its
        braille not inspected: a glare's sites, braille cut at the image's edge, is False with no violation:
        ``summary["verdict"]`` tells the three apart)."""
        return bool(self.summary["pass"])


def sheet_colour(rectifier: Rectifier, bgr: np.ndarray | None) -> np.ndarray | None:
    """A colour camera view's colour for the sheet finder (:func:`~braillecheck.dots.sheet.find_sheet`): the
    BGR image on the rectified grid reduced to the finder's ~1 px/mm (a cheap remap of a reduced copy, not
    of the full frame); None for a grey image and for a view without a camera (a scan's grid)."""
    if bgr is None or rectifier.camera is None or np.asarray(bgr).ndim != 3:
        return None
    return rectifier.rectify_reduced(bgr, max(1, int(round(rectifier.px_per_mm))))


def brightness_spread(img: np.ndarray, valid: np.ndarray | None = None) -> float:
    """The spread of an image's brightness (0.5-99.5 % percentiles, 0-1 scale) over `valid` (a subsample)."""
    if valid is not None and valid.any():
        sample = img[valid][:: max(1, int(valid.sum()) // 200_000)]
    else:
        sample = np.asarray(img).ravel()[:: max(1, img.size // 200_000)]
    lo, hi = np.percentile(sample, [0.5, 99.5]) if sample.size else (0.0, 0.0)
    return round(float(hi - lo), 4)


def white_share(img: np.ndarray, valid: np.ndarray | None = None) -> float:
    """The share of an image's pixels (over `valid`, a subsample) at the sensor's white (1.0, within
    :data:`~braillecheck.dots.clipped.CLIP_WHITE_TOL`)."""
    from .dots.clipped import CLIP_WHITE_TOL

    if valid is not None and valid.any():
        sample = img[valid][:: max(1, int(valid.sum()) // 200_000)]
    else:
        sample = np.asarray(img).ravel()[:: max(1, img.size // 200_000)]
    return round(float(np.mean(sample >= 1.0 - CLIP_WHITE_TOL)), 4) if sample.size else 0.0


def _blank_refusal(img: np.ndarray, scan: bool, valid: np.ndarray | None = None) -> str:
    """The cause of a uniform image's refusal ('' when it is not uniform): its whole brightness range (max - min,
    0-1 scale, over `valid`: the rectified pixels with data) under :data:`~braillecheck.dots.diagnose.BLANK_SPREAD`,
    so no dot's highlight or shadow is in it; an image mostly at the sensor's white is said over-exposed. Checked
    before any search: a camera view's rectification leaves float rounding (1e-7) over a uniform frame, which the
    detector's tests, relative to the image's own noise, read as 500-1000 'dots' (5-7 s of CPU on a 2 MP view, then
    refused as no lattice with no word of a blank image)."""
    import cv2

    from .dots.diagnose import BLANK_SPREAD, OVEREXPOSED_SHARE, explain_failure

    if valid is not None and not valid.any():
        return ""
    mask = None if valid is None or valid.all() else valid.astype(np.uint8)
    lo, hi = cv2.minMaxLoc(np.asarray(img, np.float32), mask)[:2]
    if not hi - lo < BLANK_SPREAD:
        return ""
    white = white_share(img, valid)
    info = ({"white_share": white, "sheet": {"scan": scan}} if white >= OVEREXPOSED_SHARE
            else {"brightness_spread": round(float(hi - lo), 4)})
    return explain_failure(info, None, (1.0, 1.0))


def _blank_note(img) -> str:
    """'; the image is blank: ...' for a blank image, else ''."""
    from .dots.diagnose import explain_failure

    if img is None:
        return ""
    why = explain_failure({"brightness_spread": brightness_spread(np.asarray(img))}, None, (1.0, 1.0))
    return f"; {why}" if why.startswith("the image is blank") else ""


#: detections at --px-per-mm auto's best trial scale from which a view with no lattice is told of a tilted photo
AUTO_MANY_DOTS = 24


def _auto_why(best, dot_pitch_mm: tuple) -> str:
    """'; ' and the likely cause (:func:`~braillecheck.dots.diagnose.explain_failure`) of a view in which
    --px-per-mm auto found no lattice at any scale, from the detection at the scale that agreed best with its own
    spacing (`best`: px_per_mm, the detections, their notes; None: no trial scale had dots), or ''. (A new user's
    blank image was told only that its detections form no lattice; at a scale given, the cause is named.) The scale
    is what was searched: a spacing far from braille's is no cause here."""
    from .dots.diagnose import explain_failure

    if best is None:
        return ""
    s, found, info = best
    xy_mm = found[["x_rect_px", "y_rect_px"]].to_numpy() / s if len(found) else None
    why = explain_failure(info, xy_mm, dot_pitch_mm)
    if why and not why.startswith(SCALE_FAR_OFF):
        return f"; {why}"
    if len(found) >= AUTO_MANY_DOTS:  # dots enough, no lattice: a sweep's views 30-50 deg off straight above
        # (read from 15-25 deg) were told no cause
        return (f"; {len(found)} dots were found: if the photo was taken at an angle, its foreshortening may hide "
                "the lattice from --px-per-mm auto (the nominal sheet read 15-25 deg off straight above, not always "
                "beyond): photograph the sheet from straight above, or calibrate the camera (braillecheck calibrate, "
                "then --calibration) so that the view is rectified")
    return ""


#: a scan's resolution (dpi) below which the advice for unresolved diameters is to scan at 300 dpi
ADVISED_SCAN_DPI = 300.0


def _diameter_advice(measurements, scan_px_per_mm: float | None, photo_too: bool = False) -> str:
    """'; ' and what to do for a verdict on diameters within U of their tolerance: a finer scan (one finer than
    the scan's own resolution: a new user's 300 dpi scan was told to scan at 300 dpi or more), a sharper photo;
    and where the standard's diameter band is no wider than twice the diameters' median U (a sign standard's
    1.50-1.60 mm against U 0.07 mm), that the band itself is narrower than the method can decide on."""
    d = measurements[measurements["kind"] == "dot_diameter"]
    band = (d["max_mm"] - d["min_mm"]).to_numpy(dtype=float)
    U = d["uncertainty_mm"].to_numpy(dtype=float)
    narrow = ""
    if len(d) and np.isfinite(band).any() and np.isfinite(U).any():
        band_mm, u_mm = float(np.nanmedian(band)), float(np.nanmedian(U))
        if band_mm <= 2 * u_mm:
            narrow = (f" (the standard's diameter band is {band_mm:.2f} mm wide, not much more than the diameters' "
                      f"uncertainty, U {u_mm:.3f} mm median: a verdict on every dot needs a finer measurement than "
                      "this capture gives)")
    if scan_px_per_mm is not None:
        dpi = scan_px_per_mm * 25.4
        what = (f"scan the sheet at a higher resolution ({ADVISED_SCAN_DPI:.0f} dpi or more)"
                if dpi < ADVISED_SCAN_DPI - 10 else
                f"scan the sheet at a higher resolution than its {dpi:.0f} dpi (e.g. {2 * dpi:.0f} dpi)")
        if photo_too:  # a scale given in px/mm is a scan's or an uncalibrated photo's (review 19: a phone photo at
            # 5 px/mm was told only to scan)
            what += "; for a photo, photograph it sharper and at more px/mm, or calibrate the camera"
    else:
        what = ("photograph the sheet sharper and at a higher resolution (more px/mm), with the light between 25 and "
                "45 deg high")
    return f"; for a verdict {what}{narrow}"


def _diameters_not_measured(dots: pd.DataFrame, info: dict, both: bool) -> tuple[int, str] | None:
    """(how many, the warning) for the placed dots whose base diameter could not be measured (NaN: too few of its
    edge's rays seen, as on an over-exposed scan's clipped dots), which the diameter tolerance then does not check;
    None if there are none."""
    placed = dots[(dots["line"] >= 0) & ~np.isfinite(dots["diameter_mm"].to_numpy(float))]
    if placed.empty:
        return None
    n = len(placed)
    where = ", ".join(f"{r.side + ' ' if both else ''}line {r.line + 1} cell {r.cell + 1} dot {r.dot}"
                      for r in placed.head(5).itertuples()) + (" ..." if n > 5 else "")
    clipped = (info.get("clipped") or {}).get("clipped_dots", 0)
    what = ("; lower the exposure (or move the lamp so its reflection leaves the sheet) and image it again" if clipped
            else ": look at them on the overlay (a dot in a neighbour's shadow, on a fold or a mark)")
    whose = f"{n} dots' base diameters" if n != 1 else "1 dot's base diameter"
    return n, (f"{whose} could not be measured (too little of the edge seen"
               f"{': highlights clipped' if clipped else ''}): {where}; not checked against the diameter tolerance "
               f"(diameter_mm empty in dots.csv){what}")


def _forced_turn_doubt(turned_xy_mm: np.ndarray, turned_deg: int, assigned, prior, side: str,
                       both: bool) -> str:
    """A forced quarter turn (orientation=90 or 270) where the sheet's own orientation (the auto one,
    :func:`~braillecheck.lattice.orientation.fit_oriented`: the other axis choice, clearly better by its TURN_MARGIN)
    reads it otherwise: said first in the warnings (new user 24: --orientation 90 on an upright sheet, FAIL with 495
    violations and the 8-dot braille, the scale check's and the sheet finder's warnings, no word of the orientation
    given). The same axis turned by 180 deg (a forced 180 on a sheet that reads upright, or 0 on one that reads
    upside down) is contradicted where the auto orientation (the rows' use and the lines' margins,
    :func:`~braillecheck.lattice.orientation.upside_down`) reads the other way and the cells say so as well: they read
    mirrored as turned (:func:`~braillecheck.dots.sign.reading_cues`' score -WEAK_SCORE or less) and as printed in the
    sheet's own reading (review 25 F6: --orientation 180 on an upright sheet renumbered its findings from the other
    corner with the light-sign warning alone). Returns the warning, or ''."""
    from .lattice.orientation import fit_oriented, quarter_turn

    if len(turned_xy_mm) < 6:
        return ""
    as_lies = quarter_turn(turned_xy_mm, -(turned_deg // 90))
    try:
        own, _, _, own_deg, own_how = fit_oriented(as_lies, prior, "auto")
    except BrailleCheckError:  # (InspectionFailed too: the sheet's own reading fits no lattice either)
        return ""
    if turned_deg % 180 == 0:
        return _forced_half_turn_doubt(turned_deg, assigned, own, own_deg, own_how, side, both)
    if own_deg % 180 == turned_deg % 180:
        return ""

    def placed(a):
        return float((a["line"] >= 0).mean()) if len(a) else 0.0

    return (f"{side + ': ' if both else ''}orientation={turned_deg} was given, but the sheet reads "
        + ("upright" if own_deg == 0 else f"turned by {own_deg} deg") + f" ({placed(own):.0%} of its dots placed in "
        f"braille cells, against {placed(assigned):.0%} turned by {turned_deg} deg): drop it "
        "(orientation=auto finds the turn); the warnings and violations below are of the turned reading")


#: the lattice's scatter warning (:func:`braillecheck.lattice.curl._scatter_warning`), which a half-turned camera file
#: sets off (the calibration's plane applied to the image turned)
SCATTER_SAID = "the dots scatter by "


def _scatter_of(summary: dict, any_warning: bool = True) -> float | None:
    """The largest side's flat residual (mm) where a side's lattice scatter warning is set (`any_warning` False:
    every side's, warned or not), else None."""
    sides = [v for v in (summary.get("surface") or {}).values() if isinstance(v, dict) and v.get(
        "residual_flat_mm") is not None and (not any_warning or SCATTER_SAID in (v.get("warning") or ""))]
    return max(float(v["residual_flat_mm"]) for v in sides) if sides else None


class _SurfaceRead(Exception):
    """Raised by :meth:`Inspector.inspect` of an Inspector marked ``_surface_only`` (the half-turn check's turned-back
    reading) once the lattice and the paper's surface are fitted: the surfaces (summary.json ``surface``'s form) and
    the dots' count are all that check reads; the rest of the inspection (measurements, findings, the sanity checks)
    is not run (review 27 L2: ~2 s of CPU on every refused camera sheet with a light given)."""

    def __init__(self, surface: dict, n_dots: int):
        super().__init__("surface read")
        self.surface, self.n_dots = surface, n_dots


def _flat_on_plane(plane_xy_mm: np.ndarray | None, prior) -> bool:
    """Whether detections (their plane places, mm; a refusal's, for the light's sign) sit on a braille lattice on the
    calibration's plane as flat as a sheet read (no scatter warning: :func:`~braillecheck.lattice.curl.fit_curl`'s
    flat residual, mirrored as a sheet's back), in one lattice fit: a camera file turned 180 deg against its
    calibration scatters (the bundled photo turned: 0.80 mm against 0.016 mm turned back). False where no lattice
    fits them or none are given (the turned-back check then runs)."""
    from .lattice.curl import MIN_DOTS as CURL_MIN_DOTS
    from .lattice.curl import _design, _lattice_residuals, _robust_scale, _scatter_warning

    if plane_xy_mm is None or len(plane_xy_mm) < CURL_MIN_DOTS:
        return False
    xy = np.asarray(plane_xy_mm, float)
    for mirror in ((-1.0, 1.0), (1.0, 1.0)):  # (pits: a sheet's back, read mirrored; or bumps under a turned light)
        try:
            assign, _, _, _, _ = fit_oriented(xy * mirror, prior, "auto")
        except InspectionFailed:
            continue
        on = (assign["line"] >= 0).to_numpy()
        if on.sum() < CURL_MIN_DOTS:  # (too few to tell its scatter)
            continue
        a = assign[on]
        design = _design(a["line"].to_numpy(), a["cell"].to_numpy(), a["dot"].to_numpy())
        r = _lattice_residuals(xy[on] * mirror, design)
        return _scatter_warning(_robust_scale(np.hypot(*r.T)), int(on.sum()), None) is None
    return False


def _contradicted_turn(orientation: dict, orient, side: str | None = None) -> int | None:
    """The orientation given (deg) where :func:`_forced_turn_doubt` said the sheet (`side`'s, or any side's) reads
    otherwise, else None: the warnings that turn explains (the scale check's pitches, detections off the lattice as
    8-dot braille) say it as their cause instead of the calibration's or 8-dot braille (new user 26 item 8)."""
    if orient.is_auto or not any(o.get("note") for s, o in orientation.items() if side is None or s == side):
        return None
    return orient.quarter_turns * 90


def _forced_half_turn_doubt(turned_deg: int, assigned, own, own_deg: int, own_how: str, side: str,
                            both: bool) -> str:
    """:func:`_forced_turn_doubt` for a forced 0 or 180 deg: the warning where the sheet's own reading (`own`, turned
    by `own_deg`, `own_how` its rows' and margins' words) is the other half turn and its cells read as printed, the
    forced reading's mirrored; else ''."""
    from .dots.sign import WEAK_SCORE, reading_cues

    if own_deg != (turned_deg + 180) % 360 or not len(assigned) or not len(own):
        return ""
    forced, mine = reading_cues(assigned[["line", "cell", "dot"]]), reading_cues(own[["line", "cell", "dot"]])
    if forced["score"] > -WEAK_SCORE or mine["score"] < WEAK_SCORE:
        return ""
    return (f"{side + ': ' if both else ''}orientation={turned_deg} was given, but the sheet reads "
            + ("upright" if own_deg == 0 else "turned by 180 deg") + f" ({own_how}; its cells read as printed so, "
            f"score {mine['score']:+.1f} over {mine['cells']} cells, and mirrored turned by {turned_deg} deg, score "
            f"{forced['score']:+.1f}): drop it (orientation=auto finds the turn); the warnings and findings below are "
            "of the turned reading, their lines and cells counted from the other corner")


def _doubts_scale(why: str) -> bool:
    """Whether a refusal's cause (:meth:`Inspector._why`) doubts the scale given: the heavy print's clause is then left
    out (a plain sheet told 150 dpi at 300 read its dots' shading as print 60 % darker than the paper)."""
    return SCALE_FAR_OFF in why or SCALE_DOUBTED in why


def _ranges(numbers) -> str:
    """[1, 2, 3, 5] -> '1-3, 5'."""
    from itertools import groupby

    runs = [[n for _, n in g] for _, g in groupby(enumerate(sorted(numbers)), key=lambda t: t[1] - t[0])]
    return ", ".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else f"{r[0]}" for r in runs)


def _lines_word(numbers) -> str:
    """[2] -> 'line 2', [1, 2, 3, 5] -> 'lines 1-3, 5' (the numbers as given: people's, from 1)."""
    return f"line{'s' if len(numbers) > 1 else ''} {_ranges(numbers)}"


def _from_1(numbers) -> list:
    """summary.json's lines or cells (from 0, as dots.csv) as people count them, from 1 (the messages')."""
    return [int(v) + 1 for v in numbers]


class Inspector:
    """Inspects sheets against a standard; holds what they share (camera, rectification maps, profile).

    Every setting is checked here, once: a bad value raises :class:`BrailleCheckError` naming the
    parameter before any sheet is read.

    Parameters
    ----------
    calibration : str, pathlib.Path or CameraModel, optional
        A camera calibration with an inspection plane (camera photos).
    px_per_mm, dpi : float, optional
        The scale of a flatbed scan instead (give exactly one of calibration, px_per_mm, dpi).
    standard : str or Profile
        A profile name (``marburg-medium``, ``nls-800``, ``ada-2010``, ``california-sign``) or YAML file.
    dot_options : DotOptions, optional
        How dots are detected; not changed (the nominal diameter is taken from the profile on a copy).
    side : str
        ``recto`` (this side's bumps), ``verso`` (the other side's pits, mirrored) or ``both``.
    rectified_px_per_mm : float, optional
        Scale of the rectified image of a camera photo (default: the photo's own at the plane, at
        most :data:`MAX_DOT_PX` pixels across the standard's nominal dot).
    expect : str or pathlib.Path, optional
        The job (BRF, PEF or Unicode braille) to check the content against; `page` of it (1-based).
    orientation : str
        ``auto`` or how the sheet lies: ``0``, ``90``, ``180``, ``270``.

    Examples
    --------
    >>> ins = Inspector(dpi=200)                                # doctest: +SKIP
    >>> result = ins.inspect("page.png")                        # doctest: +SKIP
    >>> result.violations[["kind", "line", "cell", "value_mm"]]  # doctest: +SKIP
    """

    def __init__(self, *, calibration: str | Path | CameraModel | None = None, px_per_mm: float | str | None = None,
                 dpi: float | None = None, standard: str | Profile = "marburg-medium",
                 dot_options: DotOptions | None = None, side: str = "recto", rectified_px_per_mm: float | None = None,
                 expect: str | Path | None = None, page: int = 1, orientation: str = "auto"):
        #: the option that gave the scale, and its value as given (for the messages about it)
        self.auto_scale, px_per_mm, self._scale_given = parse_scale(calibration, px_per_mm, dpi)
        self.side = Side.parse(side, "side")
        self.orientation = Orientation.parse(orientation)
        self.camera = load_camera(calibration) if isinstance(calibration, (str, Path)) else calibration
        if self.camera is not None and not self.camera.has_plane:
            raise no_plane_error(self.camera.source)
        self.px_per_mm = px_per_mm
        self.profile = standard if isinstance(standard, Profile) else load_profile(standard)
        # a copy: the caller's options stay as they were
        given = dot_options or DotOptions()
        #: a threshold given (otsu too: new user 26 item 9), said where the sheet's detector does not use it
        self._threshold_given = given.threshold is not None
        self.dot_options = dataclasses.replace(given, nominal_diameter_mm=self.profile.dot_diameter_mm.nominal,
                                               threshold="otsu" if given.threshold is None else given.threshold)
        self.dot_settings = DotSettings.parse(self.dot_options)
        if px_per_mm is not None and not self.auto_scale:
            param, value = self._scale_given
            dot_mm = self.profile.dot_diameter_mm.nominal
            dot_px = dot_mm * px_per_mm
            if dot_px < MIN_DOT_PX:
                raise bad_value(param, value, f"at {px_per_mm:g} px/mm the standard's {dot_mm} mm dot is "
                                              f"{dot_px:.1f} px across ({MIN_DOT_PX} px needed): is this the "
                                              f"image's scale? (200 dpi is 7.87 px/mm)")
        self.expect_file = str(expect) if expect is not None else None
        self.expected = None
        if expect is not None:
            from .braille import load_pages

            pages = load_pages(expect)
            if not 1 <= page <= len(pages):
                from .words import counted

                raise BrailleCheckError(f"{expect}: page={page} does not exist (the job has "
                                        f"{counted(len(pages), 'page')})",
                                        param="page")
            self.expected = pages[page - 1]
            self._job_pages = pages
            self.page = page
        elif page != 1:
            raise BrailleCheckError(f"page={page}: picks a page of the expect job; give expect too", param="page")
        self.rectified_px_per_mm = rectified_px_per_mm
        self._rectifiers: dict = {}

    def rectifier_for(self, width: int, height: int) -> tuple[Rectifier, str]:
        key = (width, height)
        if key in self._rectifiers:
            return self._rectifiers[key]
        note = ""
        if self.camera is None:
            w_mm, h_mm = width / self.px_per_mm, height / self.px_per_mm
            least_mm = MIN_IMAGE_DOTS * self.profile.dot_diameter_mm.nominal
            if min(w_mm, h_mm) < least_mm:
                param, value = self._scale_given
                raise bad_value(param, value, f"the {width}x{height} px image would be {w_mm:.2g} x {h_mm:.2g} mm "
                                              f"(under {least_mm:g} mm, {MIN_IMAGE_DOTS} dots, across): is this the "
                                              f"image's scale?")
            r = Rectifier.for_scanner(width, height, self.px_per_mm)
        else:
            cam = self.camera
            W, H = cam.image_size
            if (width, height) != (W, H):
                fx, fy = width / W, height / H
                exact = abs(fx - fy) < 1e-9 and (abs(fx - round(fx)) < 1e-9 or abs(1 / fx - round(1 / fx)) < 1e-9)
                if not exact:
                    # a photo turned by a quarter (an app that applied its EXIF orientation tag) said as such
                    turned = ("; it looks turned by 90 deg (an app or a viewer that applied the photo's orientation "
                              "tag?): inspect the file the camera wrote, in its sensor's frame"
                              if (width, height) == (H, W) else "")
                    raise BrailleCheckError(f"image is {width}x{height} px but the calibration "
                                            f"{cam.source or ''} is for {W}x{H} px{turned}: inspect the camera's own "
                                            "image, uncropped and at its full size (or calibrate at this size; "
                                            "--px-per-mm auto reads it without a calibration, relative pitches only)")
                cam = cam.scaled_to(width, height)
                note = f"image is {width}x{height} px, calibration {W}x{H} px: intrinsics scaled by {fx:g}"
            scale = self.rectified_px_per_mm
            if scale is None:  # the photo's own scale, up to MAX_DOT_PX across a dot
                finest = round(MAX_DOT_PX / self.profile.dot_diameter_mm.nominal, 2)
                scale = finest if round(cam.plane_scale_px_per_mm(), 2) > finest else None
            r = Rectifier.for_camera(cam, scale)
        self._rectifiers[key] = (r, note)
        return r, note

    def inspect(self, image, name: str | None = None, rectified: tuple | None = None) -> InspectionResult:
        """Inspect one sheet.

        Parameters
        ----------
        image : str, pathlib.Path or numpy.ndarray
            The sheet's photo or scan (a path, or an image: grey, or colour in OpenCV's BGR order; float in
            [0, 1], 0-255 or 16-bit).
        name : str, optional
            The sheet's name in the results (default: the file's stem, or "sheet").
        rectified : tuple, optional
            ``(rect, valid, rectifier, note)`` when the image is already on the rectified grid
            (:func:`braillecheck.photometric.inspect_lit` passes its re-lit image so).

        Returns
        -------
        InspectionResult

        Raises
        ------
        InspectionFailed
            The sheet cannot be inspected (no dots, no braille lattice).
        BrailleCheckError
            The image cannot be read or does not fit the calibration.
        """
        if self._half_turn_applies(image, rectified):  # (a camera file turned 180 deg against its calibration)
            return self._inspect_half_turn_checked(image, name)
        t0 = time.perf_counter()
        timings = {}
        digest = {}  # the SHA-256 of the bytes read (summary.json input_sha256: which image this result is of)
        colour: dict = {}  # a colour image's BGR, for the colour cue of a scan's light (_glass_sign)
        if rectified is not None:
            img = None
            name = name or "sheet"
        elif isinstance(image, (str, Path)):
            name = name or Path(image).stem
            img = read_gray(image, "sheet image", digest=digest,
                            colour=colour if self._scan or self.camera is not None else None)
            refuse_bilevel(img, image)
        else:
            img = gray_of_array(image)
            name = name or "sheet"
            arr = np.asarray(image)
            if arr.ndim == 3 and arr.shape[2] >= 3:
                colour["bgr"] = arr[:, :, :3]
        timings["read_s"] = time.perf_counter() - t0
        t = time.perf_counter()
        sides = list(self.side.sides())
        orient = self.orientation
        if rectified is not None:
            rect, valid, rectifier, note = rectified
        elif self.auto_scale:  # the scale and the plane from the lattice itself (selfcal)
            rectifier, rect, valid, auto = self._auto_plane(img, sides, name)
            note, orient = "", Orientation.parse("0")  # the plane is the upright sheet's
        else:
            rectifier, note = self.rectifier_for(img.shape[1], img.shape[0])
            rect, valid = rectifier.rectify(img)
        timings["rectify_s"] = time.perf_counter() - t
        # (a uniform image: nothing to search; after the image's size and scale are checked, which name their own
        # cause, and not where --px-per-mm auto's trials have searched it already)
        blank = _blank_refusal(rect, self._scan, valid) if rectified is None and not self.auto_scale else ""
        if blank:
            raise InspectionFailed(f"{name}: no {sides[0]} dots found on the sheet; {blank}"
                                   f"{self._failed_calibration_clause()}")
        t = time.perf_counter()
        settings, to_image = self._light_in_rect(rectifier, rect.shape)
        if rectified is not None:  # an image already on the rectified grid (inspect --lights' relit image) comes
            settings = self.dot_settings  # with its light in that grid's frame: not mapped a second time
        kept: dict = {}  # the detection copy of the contrast, for the centre noise below
        # the diameters (the blur probe, the clip-aware radii) are measured in the centre noise's thread below,
        # while the lattice is fitted to the centres (nothing before the measurement needs them but a curl's
        # unrolling, the colour cue of a scan's light and a failure's notes, which wait for them)
        later: dict = {}
        # (a colour camera view: the paper's colour helps find its edge on a desk of its brightness)
        small_colour = sheet_colour(rectifier, colour.get("bgr")) if rectified is None and not self.auto_scale else None
        try:
            found, info, sheet = detect_dots(rect, valid, rectifier.px_per_mm, settings, sides=sides,
                                             return_sheet=True, keep=kept, later=later, colour=small_colour,
                                             ceiling=not self._scan)  # (a scanner's light is even)
        except InspectionFailed as exc:  # (the detector's refusals: a light too steep for the dots) named
            raise InspectionFailed(f"{name}: {exc}") from None
        diameters = later.get("diameters")
        for said in self._options_not_used(info, kept):  # (new user 23: said once, not silently ignored)
            info.setdefault("warnings", []).append(said)

        def diameters_in(frame: pd.DataFrame, rows=None) -> None:  # the later diameters into frame and info
            if diameters is not None:
                diameters.fill(frame, np.arange(len(frame)) if rows is None else rows)
                diameters.fill_info(info)

        if len(found) < MIN_IMAGE_DOTS:  # for the message: a blank image is said to be blank
            info["brightness_spread"] = brightness_spread(rect, valid)
        if self.camera is None and not self.auto_scale:  # for the message: the view's size at the scale given
            info["scale_given"] = list(self._scale_given)
            info["view_mm"] = [rect.shape[1] / rectifier.px_per_mm, rect.shape[0] / rectifier.px_per_mm]
        elif self.camera is not None:  # for the message: the view's size at the calibration's scale and its board
            info["calibration_view"] = {"square_mm": self.camera.meta.get("square_size_mm"),
                                        "view_mm": [rect.shape[1] / rectifier.px_per_mm,
                                                    rect.shape[0] / rectifier.px_per_mm]}
        if to_image is not None:  # for the messages that name a light: in the input image, as given
            info["frame_to_image"] = to_image.round(6).tolist()
        glass = self.__dict__.get("_glass_turned")  # the second pass of a sheet the scan's colour turned round
        if glass is not None:
            glass_turned(info, glass)
        elif info.get("light_sign") == "weak":  # one kind of dot: what the scan's colour says (a flatbed's glass)
            if rectified is None and self._scan:  # (the cue reads the dots' diameters: only a scan's cue runs)
                diameters_in(found)
                diameters = None
            turn = self._glass_sign(colour.get("bgr"), found, info, rectifier, rectified, sides)
            colour.clear()  # nor through a second pass of the sheet
            if turn is not None:
                return self._turned_by_glass(image, name, rectified, turn)
        colour.clear()  # the colour is read once, above: not held through the rest (a scan's BGR is 3x its grey)
        self._not_the_board(img, info, name)
        low = self._low_light(found, rect, valid & sheet, rectifier.px_per_mm, info)
        found = _print_or_shadows(found, info, low, self.dot_settings.nominal_diameter_mm / 2)
        # print as dark as the dots' shading: not measured (said with what to try) once the lattice says the view holds
        # braille (a view without it, the calibration's checkerboard photographed, is refused as no braille sheet,
        # the print named beside; review 20)
        heavy = heavy_print_refusal(info)
        timings["dots_s"] = time.perf_counter() - t
        # every dot's centre noise from the image itself (the measuring system's, not the printer's): in a
        # second thread while the lattice is fitted (numpy and OpenCV beside Python), joined below
        noise_info: dict = {}
        noise_job = Background(_centre_noise_after, diameters, rect, valid & sheet, found.copy(), rectifier.px_per_mm,
                               self.dot_settings.nominal_diameter_mm, noise_info, info.get("light_vector"),
                               detection_copy=(kept["small_contrast"], kept["small_sheet"]))
        unrolled_sides: set = set()  # the curled sides whose later diameters are scaled to the surface below
        n_detected = found.shape[1]  # (the noise's columns go after the detector's, as if joined here)
        found["_found_row"] = np.arange(len(found))
        plane = rectifier.rect_px_to_plane(found[["x_rect_px", "y_rect_px"]].to_numpy())
        found["plane_x_mm"], found["plane_y_mm"] = plane[:, 0], plane[:, 1]
        t = time.perf_counter()
        parts, fits, orientation, absent, curls = [], {}, {}, {}, {}
        for side in sides:
            sel = found[found["side"] == side].copy()
            xy = sel[["plane_x_mm", "plane_y_mm"]].to_numpy()
            if side == "verso":
                xy = xy * [-1.0, 1.0]  # seen from the back: mirrored
            try:
                if len(sel) == 0:
                    raise InspectionFailed(f"no {side} dots found on the sheet")
                assign, fit, xy, turned_deg, how = fit_oriented(xy, self._prior(), orient)
                # the centres' lean along the light with the dots' size, measured on this sheet's
                # lattice and taken off (dots.lean; a sheet without it is left as it is)
                shift = self._lean_shift(sel, assign, info, side, rectifier)
                if shift is not None:
                    sel[["plane_x_mm", "plane_y_mm"]] = sel[["plane_x_mm", "plane_y_mm"]].to_numpy() + shift
                    xy = sel[["plane_x_mm", "plane_y_mm"]].to_numpy() * ([-1.0, 1.0] if side == "verso" else 1.0)
                    assign, fit, xy, turned_deg, how = refit_oriented(xy, (assign, fit, xy, turned_deg, how),
                                                                      self._prior(), orient)
                if self.auto_scale:
                    turned_deg, how = auto["turned_deg"], auto["orientation_how"]
            except InspectionFailed as exc:
                if diameters is not None:
                    diameters.fill_info(info)
                if self.side != "both":
                    self._not_the_board(img, info, name, failing=True)
                    why = self._why(info, found, rect, valid, img, sides)
                    if not orient.is_auto and not self.auto_scale:  # (new user 24: a forced turn, never named)
                        why = (f"; orientation={orient.quarter_turns * 90} was given: if the sheet lies otherwise, "
                               f"leave it out (orientation=auto finds the turn){why}")
                    heavy = heavy if heavy and not _doubts_scale(why) else ""
                    failed = InspectionFailed(f"{name}: {exc}{why}{_unsure_clause(info, why)}{_low_clause(info)}"
                                              f"{'; ' + heavy if heavy else ''}{self._failed_calibration_clause()}")
                    failed.detection = info  # how the dots were found (a batch reads the light from it)
                    if self.__dict__.get("_half_turn_checking"):  # (its detections' plane places: a turn's evidence)
                        failed.plane_xy_mm = found[["plane_x_mm", "plane_y_mm"]].to_numpy()
                    raise failed from None
                # --side both on a sheet with one side only: that side's detections (stains, if
                # any) are kept, unassigned, and the other side is measured
                absent[side] = str(exc)
                orientation[side] = {"rotation_deg": None, "how": f"no {side} braille: {exc}"}
                sel = sel.reset_index(drop=True)
                sel[["line", "cell", "dot"]] = -1
                sel["deviation_mm"] = sel["x_mm"] = sel["y_mm"] = np.nan
                sel["reason"] = "not_braille"
                sel["surface_x_mm"], sel["surface_y_mm"] = sel["plane_x_mm"], sel["plane_y_mm"]
                sel["side"] = side
                parts.append(sel)
                continue
            orientation[side] = {"rotation_deg": turned_deg, "how": how}
            doubt = _forced_turn_doubt(xy, turned_deg, assign, self._prior(), side, both=self.side == "both") if (
                not orient.is_auto and not self.auto_scale) else ""
            if doubt:  # (said first of the sheet's warnings: it explains the others)
                orientation[side]["note"] = doubt
            sel = sel.reset_index(drop=True)
            # a curled sheet: its surface fitted, the dots placed and measured along the paper
            surface = sel[["plane_x_mm", "plane_y_mm"]].to_numpy()
            if rectifier.camera is not None and not self.auto_scale:
                curls[side], surface, refit = unroll_side(
                    surface, assign, fit, rectifier.camera, side == "verso", self._prior(), turned_deg,
                    info.get("light_vector"), _highlight_clipped(rect, sel, self.profile, rectifier.px_per_mm))
                if refit is not None:
                    assign, fit, xy = refit
                    # the centres' blend and lean measured again, on the unrolled paper (on the plane the
                    # curl's distortion was in each dot's lattice residual), and the dots placed again
                    again = self._lean_on_surface(sel, assign, info, side, rectifier, curls[side])
                    if again is not None:
                        try:
                            assign, fit, xy, _, _ = fit_oriented(again * ([-1.0, 1.0] if side == "verso" else 1.0),
                                                                 self._prior(), str(turned_deg))
                            surface = again
                        except InspectionFailed:
                            pass  # (the first placing stands)
                    if diameters is None:
                        sel["diameter_mm"] = sel["diameter_mm"] / curls[side].surface_scale(
                            sel[["plane_x_mm", "plane_y_mm"]].to_numpy())
                    else:  # the diameters come later (measured beside this fit): scaled to the surface then
                        unrolled_sides.add(side)
            sel["surface_x_mm"], sel["surface_y_mm"] = surface[:, 0], surface[:, 1]
            for c in ("line", "cell", "dot", "deviation_mm", "reason"):
                sel[c] = assign[c].to_numpy()
            sheet_xy = fit.to_sheet(xy)
            sel["x_mm"], sel["y_mm"] = sheet_xy[:, 0], sheet_xy[:, 1]
            sel["side"] = side
            fits[side] = fit
            parts.append(sel)
        if len(absent) == len(sides):
            if diameters is not None:
                diameters.fill_info(info)
            self._not_the_board(img, info, name, failing=True)
            why = self._why(info, found, rect, valid, img, sides)
            heavy = heavy if heavy and not _doubts_scale(why) else ""
            failed = InspectionFailed(f"{name}: " + "; ".join(absent.values()) + why + _unsure_clause(info, why)
                                     + _low_clause(info) + ("; " + heavy if heavy else "")
                                     + self._failed_calibration_clause())
            failed.detection = info
            raise failed
        if heavy:  # (the lattice found braille under the print)
            if diameters is not None:
                diameters.fill_info(info)
            failed = InspectionFailed(f"{name}: {heavy}")
            failed.detection = info
            raise failed
        if self.__dict__.get("_surface_only") and curls:  # (the half-turn check: the surfaces are all it reads)
            raise _SurfaceRead({side: c.as_dict() for side, c in curls.items()}, sum(len(p) for p in parts))
        dots = pd.concat(parts, ignore_index=True)
        noise = noise_job.result()
        if diameters is not None:
            diameters_in(found, found["_found_row"].to_numpy())
            for c, v in diameters.columns(dots["_found_row"].to_numpy()).items():
                dots[c] = v
            for side in unrolled_sides:  # measured on the image, along the paper: scaled to the curled surface
                on = (dots["side"] == side).to_numpy()
                dots.loc[on, "diameter_mm"] = dots.loc[on, "diameter_mm"].to_numpy() / curls[side].surface_scale(
                    dots.loc[on, ["plane_x_mm", "plane_y_mm"]].to_numpy())
        lit_diameters = self.__dict__.get("_lit_diameters")  # inspect --lights: the diameters as the images read them
        if lit_diameters is not None:
            lit_diameters(dots)
        found, dots = (_with_noise(frame, noise, n_detected) for frame in (found, dots))
        worn = self.__dict__.get("_worn")  # the second pass of a sheet with weak dots on its lattice's empty sites
        dropped = None  # min_strength raised on a sheet said to carry print: significant weak candidates on sites
        printed = "print" in info and not info["print"].get("glare")  # (a clipped glare's dark is no print's)
        if worn is None and "weak" in kept and fits and printed:  # ink strokes: weak candidates on sites
            info["weak_sites"] = {"not_looked_at": "printed ink on the sheet (its strokes read as weak dots on sites)"}
            if self.dot_settings.min_strength > DotOptions.min_strength:  # or the dots min_strength dropped?
                dropped = self._dropped_by_min_strength(dots, kept, fits, rectifier.px_per_mm, info, low)
        elif worn is None and "weak" in kept and fits:  # weak candidates on empty sites (braillecheck.worn)
            from .worn import look_again

            worn = look_again(dots, kept, list(fits), self.profile, rectifier.px_per_mm, self.dot_settings.min_strength,
                              info.get("light_vector"), (low or {}).get("shadow_mm"))
            if len(worn["read"]):
                again = self._worn_again(image, name, rectified, worn)
                if again is not None:
                    return again
        dots = dots.sort_values(["side", "line", "cell", "dot"], kind="stable").reset_index(drop=True)
        dots["dot_id"] = np.arange(len(dots))
        low_found = self._worn_said(dots, worn, info, rectifier.px_per_mm) if worn is not None else None
        for side in fits:  # detections left off the lattice are neither measured nor checked: said past a share
            said = off_lattice_warning(dots[dots["side"] == side], fits[side], side if self.side == "both" else "",
                                       forced_turn=_contradicted_turn(orientation, orient, side))
            if said:
                info.setdefault("warnings", []).append(said)
        hidden = hidden_in_text(dots, valid, sheet, rectifier.px_per_mm)
        left_out_said = None
        if hidden:
            info["hidden_in_text_mm2"] = hidden
            left_out_said = (
                f"{hidden:.0f} mm^2 within the braille's extent were left out of the sheet found (not paper to the "
                "sheet finder: something over the paper there, a finger, a clip, a shadow, a stain): the dots there "
                "are not inspected nor reported missing; take it away and photograph the sheet again (--expect counts "
                "the job's dots there)")
            info.setdefault("warnings", []).append(left_out_said)
        covered = covered_in_text(dots, later.get("covered"), rectifier.px_per_mm)
        covered_said = None
        if covered:
            area, step = covered
            info["covered_in_text_mm2"] = area
            kind = (f"{100 * (1 - np.exp(step)):.0f} % darker" if step < 0
                    else f"{100 * (np.exp(step) - 1):.0f} % brighter")
            covered_said = (
                f"{area:.0f} mm^2 within the braille's extent, {kind} than the paper, hold no dots: if something lies "
                "on the sheet there (a coin, a clip, a label, a finger), its dots are not inspected nor reported "
                "missing; take it away and photograph the sheet again (--expect counts the job's dots there); a "
                "stain the dots show through needs nothing")
            info.setdefault("warnings", []).append(covered_said)

        from .unread import message as unread_message
        from .unread import unread_sites

        # the lattice's sites where no dot can be seen (a clipped glare, paper at black) or a weak candidate was not
        # read: the sheet is inspected in part only (verdict 'incomplete', said)
        weak_unread = (worn["dots"] if worn is not None and (low_found is None or not len(low_found))
                       and self._weak_said(worn) else dropped)
        incomplete = unread_sites(dots, list(fits), self.profile, rect, valid & sheet, rectifier.px_per_mm,
                                  weak_unread, even_light=self._scan,
                                  detections_px=found[["x_rect_px", "y_rect_px"]].to_numpy(float))
        if incomplete and weak_unread is not None and self._dropped_by_option(weak_unread):  # (the option's cause,
            # not the light's)
            incomplete["min_strength"] = self.dot_settings.min_strength
            if not any(s_["at_white"] or s_["at_black"] or s_.get("shadow_unread") for s_ in
                       incomplete["sides"].values()):
                incomplete["causes"] = ["min_strength" if c == "light" else c for c in incomplete["causes"]]
        unread_said = unread_message(incomplete, self.side == "both") if incomplete else None
        if unread_said:
            info.setdefault("warnings", []).append(unread_said)
        from .unread import (
            covered_message,
            covered_sites,
            hidden_message,
            hidden_sites,
            object_outlines,
            rim_dots,
            shadow_edge_message,
            shadow_edge_sites,
            with_covered,
            with_hidden,
            with_shadow_edge,
            withhold_at_rim,
        )

        # the lattice running into a dark area over the sheet (a hand, a ruler, a shadow, a lid's band), the text
        # going on there: its sites could not be read (new user 24: the right 38 % black, 232 of 362 dots, PASS)
        band_notes: list = []  # (a band over the rows of the line before the first read, not said hidden)
        hidden = hidden_sites(dots, list(fits), self.profile, rect, valid, rectifier.px_per_mm, incomplete,
                              notes=band_notes)
        # an object lying on the text (a label, a coin: new user 25, PASS with 6 / 10 dots under it, and with
        # --expect those dots 'missing'): the sites under it hidden too, where the text goes on round it
        on_text = covered_sites(dots, list(fits), self.profile, later.get("covered"), rectifier.px_per_mm, incomplete)
        scan = bool((info.get("sheet") or {}).get("scan"))
        at_rim = rim_dots(hidden, on_text)  # (dots read it cuts: not measured, withheld below)
        outlines = object_outlines(on_text)  # (its rim its own edge, not a shadow's: unread.shadow_edge_sites)
        merged = with_covered(hidden, on_text)
        # (the light's unread sites all at the sensor's black within the same area: said with it, counted apart in
        # incomplete.unread)
        black = _black_within(incomplete, merged, self.profile) if unread_said in info.get("warnings", []) else 0
        if on_text and covered_said in info.get("warnings", []):  # (the same object: its sites counted, not "if
            # something")
            info["warnings"].remove(covered_said)
        if hidden and left_out_said in info.get("warnings", []):  # (one dark area, one warning: the paper the sheet
            # finder left out within the text is that area; its own warning, "a finger, a clip, a shadow ... take it
            # away", said the same with less: review 25, DSBI M+1 with its right 40 % black had both)
            info["warnings"].remove(left_out_said)
        if merged:
            # (an object that is also a dark area, a black blob on the text: one warning for both, its sites once,
            # not "hidden by something lying on the sheet" and "hidden by a dark area" for the same sites)
            said = covered_message if on_text else hidden_message
            if black:
                info["warnings"].remove(unread_said)
            info.setdefault("warnings", []).append(said(merged, self.side == "both", scan, rim_dots=len(at_rim),
                                                        black=black))
        hidden = merged
        # (a scan's band before the first line read only: on a camera view the dark beyond the paper's own edge is
        # the table, and a sheet with a margin under a line pitch got the note with nothing over it; below the last
        # line the note's reasoning, a line of a-j with its rows 1-2 under the band, does not hold: late review 27)
        band_notes = [n for n in band_notes if n["before"]] if scan else []
        if band_notes and not hidden:
            from .unread import band_note_message

            info.setdefault("warnings", []).append(band_note_message(band_notes, self.side == "both", scan))
        if hidden:
            incomplete = with_hidden(incomplete, hidden)
        # a shadow's hard edge across the text (new user 26: a hand's, a phone's at 45 % of the light): the dots it
        # crosses withheld, its empty sites not read, the sheet incomplete (cause 'shadow_edge'), said
        shadow_edge = shadow_edge_sites(dots, list(fits), self.profile, rect, valid & sheet, rectifier.px_per_mm,
                                        incomplete, objects=outlines)
        at_edge = rim_dots(shadow_edge)
        if shadow_edge:
            incomplete = with_shadow_edge(incomplete, shadow_edge)
            info.setdefault("warnings", []).append(shadow_edge_message(shadow_edge, self.side == "both", scan))
        if self.expected is None:  # (with --expect, content.outside_view counts the job's dots beyond the edge)
            for side in fits:
                cut = runs_to_edge(dots[dots["side"] == side], valid, self.profile, rectifier.px_per_mm, rect)
                if cut:
                    info.setdefault("edge_cut", {})[side] = cut
                    info.setdefault("warnings", []).append(edge_warning(cut, side if self.side == "both" else "",
                                                                        scan=self._scan))
            from .unread import with_edge

            # braille seen cut at the edge (or whole dots in a scan's margin) is not inspected as a glare's is not:
            # incomplete, cause 'edge' (review 23: a glare's sheet was incomplete, exit 1, a cut one PASSed, exit 0)
            incomplete = with_edge(incomplete, info.get("edge_cut"))
        unsure = info.pop("sheet_unsure", None)
        if unsure:  # the whole view searched as the sheet: it matters where something off the braille was found
            off = int((dots["line"] < 0).sum()) + int((info.get("not_braille") or {}).get("dots", 0))
            if off and _contradicted_turn(orientation, orient) is not None:  # (off the lattice as the turn given
                # reads it, said by the off-lattice warning: not a question of where the paper is; review 27 M5)
                info["sheet"]["unsure"] = (unsure + f" ({off} detections off the braille's lattice as the orientation "
                                           "given reads it, which the sheet contradicts: no warning)")
            elif off:
                info.setdefault("warnings", []).append(f"{unsure} ({off} detections off the braille's lattice)")
            else:  # a view the paper fills, or a plain desk: said in summary.json, not warned
                info["sheet"]["unsure"] = unsure + " (every detection on the braille's lattice: no warning)"
        cells_turned = self.__dict__.get("_cells_turned")  # the second pass of a sheet both faces' cells turned round
        if cells_turned is not None:
            cells_sign_note(info, cells_turned, cells_turned["light"], True)
        elif self.dot_settings.light.is_auto:  # both kinds, as wide: the light's sign from both faces' cells
            cue = two_face_evidence(dots, info)
            if cue is not None:
                here = np.asarray(info.get("frame_to_image", np.eye(2)), float) @ np.asarray(info["light_vector"])
                if cue["turn"]:
                    return self._turned_by_cells(image, name, rectified, dict(cue, light=light_name(-here)))
                cells_sign_note(info, cue, light_name(here), False)
        # a guessed light sign: what the cells' reading direction says (of a forced turn's reading, said as its)
        face_evidence(dots, info, forced_turn=_contradicted_turn(orientation, orient, "recto"))
        glass_weak_clause(info)  # and why the scan's colour did not tell it
        px = rectifier.plane_to_input_px(dots[["plane_x_mm", "plane_y_mm"]].to_numpy())
        dots["x_px"], dots["y_px"] = px[:, 0], px[:, 1]
        timings["lattice_s"] = time.perf_counter() - t
        t = time.perf_counter()
        meas = []
        for side in sides:
            m = measure(dots[dots["side"] == side])
            if self.side == "both":
                m.insert(0, "side", side)
            meas.append(m)
        measurements = pd.concat(meas, ignore_index=True)
        measurements = apply_profile(measurements, self.profile)
        measurements, uncertainty = add_uncertainty(measurements, dots, rectifier.camera)
        uncertainty["centre_noise"] = noise_info
        if self.auto_scale:  # the scale is the nominal lattice's: sizes relative to it, not measured
            from .check import ABSOLUTE_KINDS

            absolute = measurements["kind"].isin(ABSOLUTE_KINDS).to_numpy()
            measurements.loc[absolute, "status"] = "not_measured"
            measurements["ok"] = measurements["ok"].astype("boolean")
            measurements.loc[absolute, "ok"] = pd.NA  # neither in nor out of tolerance: not measured
        flat = None
        if self.camera is None and not self.auto_scale:  # a camera's photo given a scale: said (session 22)
            from .flat_check import flat_scan_check

            param, value = self._scale_given
            # (a relit image of --lights comes on the scan's grid, img None: the grid's size is the scan's)
            flat = flat_scan_check(dots, (img.shape[1], img.shape[0]) if img is not None else
                                   (rectifier.width_px, rectifier.height_px),
                                   f"{param}={value:g}" if isinstance(value, float) else f"{param}={value}")
        # (where the flat check warns, the scale check refers to it: one cause, one piece of advice; review 23)
        scale = scale_check(measurements, self.profile, mode="camera" if rectifier.camera is not None else
                            "auto" if self.auto_scale else "scanner", px_per_mm=rectifier.px_per_mm,
                            not_flat=flat is not None and flat["flat"] is False,
                            given=self._scale_given if isinstance(self._scale_given[1], (int, float)) else None,
                            forced_turn=_contradicted_turn(orientation, orient))
        if scale["doubtful"] and scale["reads_at_px_per_mm"] is None and self.camera is None:
            read = self._scale_read_again(scale, img, sides, float((dots["line"] < 0).mean()) if len(dots) else 1.0)
            from .sanity import scale_doubt

            # (doubted only where another scale was read, and not as another standard's braille at the scale given:
            # review 26, every DSBI page at its own 200 dpi was "violations measured at a doubtful scale"; a scale
            # that could not be read again leaves the doubt standing)
            read_ppm = scale["reads_at_px_per_mm"]
            if read:
                scale["doubtful"] = read_ppm is not None and scale_doubt(read_ppm, self._scale_given) != "standard"
        content = None
        if self.expected is not None:
            from .content import MIN_AGREEMENT, MIRRORED_ADVICE, WHERE, compare, lines_out_of_step

            side = "recto" if self.side == "both" else self.side.value
            on_side = dots[dots["side"] == side]
            seen = self._sites_seen(on_side, valid & sheet, rectifier.px_per_mm, valid)
            if seen is not None and not (self._scan and _highlight_clipped(rect, on_side, self.profile,
                                                                           rectifier.px_per_mm).any()):
                # (a job's dot is missing only where the paper round its site was seen: not at the sensor's white
                # or black; on a scan a dot read on paper at white shows that one is seen on it: unread_sites)
                seen = _minus_clipped(seen, rect, self.profile, rectifier.px_per_mm, WHERE.index("unread"))
            if seen is not None and incomplete and side in incomplete["sides"]:  # (sites a glare hides: not looked at)
                seen = _minus_unread(seen, incomplete["sides"][side]["unread"], WHERE.index("unread"))
            if seen is not None and incomplete and side in (incomplete.get("hidden") or {}).get("sides", {}):
                seen = _minus_unread(seen, incomplete["hidden"]["sides"][side]["hidden"], WHERE.index("hidden"))
            if seen is not None and incomplete and side in (incomplete.get("shadow_edge") or {}).get("sides", {}):
                seen = _minus_unread(seen, incomplete["shadow_edge"]["sides"][side]["unread"], WHERE.index("unread"))
            rows, content = compare(on_side, self.expected, seen=seen)
            if content.get("match") is False:  # another text's braille: where its dots would lie means nothing
                content.pop("outside_view", None)
                # said where the user looks (it was in findings.csv only), with the job's page that does agree
                other = ""
                for q, job_page in enumerate(getattr(self, "_job_pages", []), 1):
                    if q != self.page and job_page:
                        _, c = compare(on_side, job_page)
                        if c.get("match"):
                            other = f": page {q} of the job agrees ({100 * c['agreement']:.0f} %), give --page {q}"
                            break
                info.setdefault("warnings", []).append(
                    f"wrong job: only {100 * content.get('agreement', 0):.0f} % of the dots agree with "
                    f"{self.expect_file} page {self.page} ({100 * MIN_AGREEMENT:.0f} % needed): another job's sheet, "
                    f"or the wrong --expect / --page{other}")
                from .braille import looks_like_print

                if looks_like_print(self.expect_file):
                    info.setdefault("warnings", []).append(
                        f"{self.expect_file}: the job file mixes upper- and lower-case letters, as print text does (a "
                        "BRF has one case): it was read as braille of other text; give the job's braille (BRF, PEF "
                        "or Unicode braille), not its print")
            if content.get("match") and content.get("mirrored"):
                info.setdefault("warnings", []).append(
                    f"mirrored: the sheet's cells read as {self.expect_file}'s mirrored (compared un-mirrored, "
                    f"{100 * content['agreement']:.0f} % of the dots agree): {MIRRORED_ADVICE}")
            said = lines_out_of_step(content)
            if said:
                info.setdefault("warnings", []).append(
                    f"lines out of step with {self.expect_file}: {'; '.join(said)} (the other lines compared with the "
                    "job's lines they are)")
            if content.get("outside_view"):
                info.setdefault("warnings", []).append(outside_view_warning(
                    content["outside_view"], bool((info.get("sheet") or {}).get("scan"))))
            content.update(expect=self.expect_file, page=self.page)
            if self.side == "both":
                rows.insert(0, "side", side)
            measurements = pd.concat([measurements, rows], ignore_index=True) if len(rows) else measurements
        if content and (content.get("outside_view") or {}).get("dots"):  # the job's dots not inspected: incomplete,
            # as the same sheet's cut is without --expect (new user 24: a scan cut through its text, INCOMPLETE exit 1,
            # PASSed with exit 0 given --expect, 151 of the job's dots not inspected)
            from .unread import with_outside_view

            incomplete = with_outside_view(incomplete, content["outside_view"])
        measurements["status"] = measurements["status"].fillna("violation")
        from .dots.clipped import withhold_large

        measurements, withheld = withhold_large(measurements, dots, info.get("blur"))
        if withheld:
            info["clipped_edges"] = {k: v for k, v in withheld.items() if k != "warning"}
            if withheld.get("warning"):
                info.setdefault("warnings", []).append(withheld["warning"])
        if low is not None and low["too_low"]:  # diameters in another dot's shadow: uncertain, not violations
            from .dots.low_light import shadowed_dots, uncertain_diameters, warning

            xy_mm = dots[["x_rect_px", "y_rect_px"]].to_numpy(dtype=float) / rectifier.px_per_mm
            radii = np.full(len(dots), self.dot_settings.nominal_diameter_mm / 2)
            shade = shadowed_dots(xy_mm, radii, (dots["side"] == "recto").to_numpy() & (dots["line"] >= 0).to_numpy(),
                                  info["light_vector"], low["shadow_mm"])
            if low["past_second"]:  # the shadow covers the next dot whole: no dot's shading is one the fit is for
                shade[:] = True
            low["shadowed"] = int(shade.sum())
            uncertain = shade
            half = (info.get("base_circles") or {}).get("shadow_half_angle_deg")
            if half is not None and half > SHADOW_HALF_ANGLE_DEG and shade.any():  # (the circles fitted to the lit
                # rays only: a too-low light's shadow reaches past every bump's base but on those, as a tall dome's
                # does under a scanner's lamp; a nominal scan under a 10 deg light then read 4 of its unshadowed
                # dots' diameters out of tolerance, merged session 23): every dot's diameter is uncertain
                uncertain = np.ones(len(dots), bool)
                low["sector_widened_deg"] = half
            measurements, low["uncertain"] = uncertain_diameters(measurements,
                                                                 set(dots.loc[uncertain, "dot_id"].tolist()))
            if low["shadowed"]:
                info.setdefault("warnings", []).append(warning(low))
            else:  # the shadows are long, but no dot lies in another's along the light (a diagonal light: the next
                # dot along it is farther than down the page; review 19: "shadows reach the next dot", 0 dots)
                low["too_low"] = False
                low["not_said"] = "no dot lies in another bump's shadow along the light"
        if "print_edge" in dots.columns:  # dots with print across their base edge: their diameter is no verdict
            from .check import withhold_on_print

            measurements, n_print = withhold_on_print(measurements, dots)
            if n_print:
                info.setdefault("print", {})["withheld"] = n_print
        if at_rim:  # dots an object on the text or a dark area cuts: no size, no place (unread.withhold_at_rim)
            held_before = int((measurements["status"] == "withheld").sum()) if len(measurements) else 0
            measurements, n_rim_rows = withhold_at_rim(measurements, at_rim)
            # (`only_rim`: the rows withheld for the rim alone, not already for a clipped edge or print: the report
            # says each count once)
            info["rim_dots_withheld"] = {"dots": len(at_rim), "rows": n_rim_rows, "only_rim": int(
                (measurements["status"] == "withheld").sum()) - held_before if n_rim_rows else 0}
        if at_edge:  # dots a shadow's edge crosses: no size, no place (unread.shadow_edge_sites)
            measurements, n_edge_rows = withhold_at_rim(measurements, at_edge)
            info["shadow_edge_withheld"] = {"dots": len(at_edge), "rows": n_edge_rows}
        from .check import unresolved_diameters

        measurements, n_unresolved = unresolved_diameters(measurements)
        if n_unresolved:
            advice = _diameter_advice(measurements, self.px_per_mm if self._scan else None,
                                      self._scale_given[0] == "px_per_mm")
            info["unresolved_diameters"] = n_unresolved
            info.setdefault("warnings", []).append(
                f"{n_unresolved} dot diameter{'s' if n_unresolved > 1 else ''} read outside the tolerance by less than "
                f"{'their' if n_unresolved > 1 else 'its'} expanded uncertainty (k = 2): status uncertain, not "
                f"reported as violation{'s' if n_unresolved > 1 else ''} (the measurement cannot tell; see "
                f"measurements.csv){advice}")
        if low_found is not None and len(low_found):  # weak dots read: low_dot rows where the profile has a minimum
            from .check import decide
            from .worn import low_dot_rows, withhold_clipped

            rows = low_dot_rows(low_found, self.profile)
            if len(rows):
                rows["uncertainty_mm"] = np.nan
                rows["status"] = decide(rows)
                rows = withhold_clipped(rows, low_found)
                for cut_at in (at_edge, at_rim):  # (a weak dot on a shadow's edge or at an object's rim: its
                    # strength is the step's or the rim's, not its height; a coin's rim: 3 false low_dot, FAIL)
                    if cut_at:
                        rows, _ = withhold_at_rim(rows, cut_at)
                if self.side == "both":
                    rows.insert(0, "side", low_found["side"].to_numpy())
                measurements = pd.concat([measurements, rows], ignore_index=True)
        viol = select_violations(measurements)
        timings["measure_s"] = time.perf_counter() - t
        out_cols = DOT_COLUMNS + (["side"] if self.side == "both" else [])
        summary = self._summary(name, dots, measurements, viol, fits, rectifier, info, timings, note)
        if digest:
            summary["input_sha256"] = digest["sha256"]
        summary["orientation"] = orientation
        summary.update(uncertainty=uncertainty, scale_check=scale,
                       warnings=[o["note"] for o in orientation.values() if o.get("note")]
                       + ([scale["warning"]] if scale["warning"] else []))
        if flat is not None:
            summary["flat_scan_check"] = flat
            if flat["warning"]:
                summary["warnings"].append(flat["warning"])
        summary["counts"]["uncertain"] = int((measurements["status"] == "uncertain").sum())
        summary["counts"]["uncertain_outside"] = n_unresolved  # of those, read outside the tolerance (diameters)
        if low is not None and low.get("uncertain"):  # of those, diameters in a shadow under a too-low light
            summary["counts"]["uncertain_low_light"] = int(low["uncertain"])
        summary["counts"]["withheld"] = int((measurements["status"] == "withheld").sum())
        summary["verdict"] = "fail" if len(viol) else "pass"
        if scale["doubtful"]:  # every size measured (pitches, diameters) depends on the scale the check doubts
            summary["counts"]["violations_scale_doubtful"] = int(len(viol))
        summary["counts"]["unread_sites"] = 0  # (on every sheet, a PASS too: new user 24)
        # the dots read at the rim of a dark area or an object, cut by it, withheld (late review 26 L2: said on
        # stderr only): counted beside the unread sites, and in the incomplete section with the hidden sites
        rim = info.get("rim_dots_withheld") or {}
        summary["counts"]["rim_dots_withheld"] = int(rim.get("dots", 0))
        edge_held = info.get("shadow_edge_withheld") or {}  # (the dots a shadow's edge crosses, likewise)
        summary["counts"]["shadow_edge_withheld"] = int(edge_held.get("dots", 0))
        if incomplete:  # not a plain PASS: what was read passes, but part of the braille could not be seen
            from .unread import listed as listed_sites

            summary["incomplete"] = listed_sites(incomplete)
            summary["counts"]["unread_sites"] = incomplete.get("unread_sites", 0)
            if rim:
                summary["incomplete"]["rim_dots_withheld"] = dict(rim)
            if edge_held:
                summary["incomplete"]["shadow_edge_withheld"] = dict(edge_held)
            if not len(viol):
                summary["pass"], summary["verdict"] = False, "incomplete"
        if self.auto_scale:
            summary["counts"]["not_measured"] = int((measurements["status"] == "not_measured").sum())
            summary["scale"] = dict(auto, mode="auto", absolute_pitches_measured=False)
            uncertainty["calibration"] = ("not included: --px-per-mm auto (the scale and the plane come from the "
                                          "standard's nominal lattice: absolute sizes are not measured, and the "
                                          "uncertainty of that scale is not known)")
            from .selfcal import NOTE  # imported by the auto-scale run already

            summary["notes"].insert(0, NOTE)
        summary["notes"] += [f"no {side} braille: {why}" for side, why in absent.items()]
        if self.profile.dot_height_mm is not None:  # (sweep 22: a sheet embossed 0.15 mm high PASSed unsaid)
            from .height_check import height_limits, height_not_measured_note

            summary["height"] = {"measured": False, "limits": height_limits(self.profile.dot_height_mm)}
            summary["notes"].append(height_not_measured_note(self.profile))
        blurred = blur_warning(info.get("blur"), scanner=self.camera is None and not self.auto_scale,
                               photo_too=self._scale_given[0] == "px_per_mm")
        if blurred:
            info.setdefault("warnings", []).append(blurred)
        unmeasured = None if self.auto_scale else _diameters_not_measured(dots, info, self.side == "both")
        if unmeasured:  # (sweep 21: an over-exposed scan's undersized dot, its diameter NaN, PASSed unsaid)
            summary["counts"]["diameters_not_measured"] = unmeasured[0]
            info.setdefault("warnings", []).append(unmeasured[1])
        # the detector's warnings (a guessed light sign, blur, clipping, ...) are warnings: summary.json
        # `warnings` holds every one stderr shows (a QA script reading it missed these; detection.warnings
        # keeps the detector's own list)
        summary["warnings"] += info.get("warnings", [])
        failed_calibration = self._failed_calibration_clause()
        if failed_calibration:
            summary["warnings"].append(failed_calibration.removeprefix("; "))
        if curls:
            summary["surface"] = {side: c.as_dict() for side, c in curls.items()}
            summary["warnings"] += [curl_message(side, c) for side, c in curls.items() if c.found]
            summary["warnings"] += [cockle_message(side, c.cockle) for side, c in curls.items()
                                    if not c.found and c.cockle is not None and c.cockle.found]
            if scale["ok"] or scale.get("uniform_pct") is not None:
                # a failed scale check (a wrong calibration) already explains a scattered lattice; a uniform scale
                # error does not (review 22 L2)
                summary["warnings"] += [f"{side}: {c.warning}" for side, c in curls.items() if c.warning]
        if content is not None:
            summary["content"] = content
            summary["counts"]["wrong_cells"] = content["wrong_cells"]
        dot_plane = dots.set_index("dot_id")[["plane_x_mm", "plane_y_mm"]]
        dot_surface = dots.set_index("dot_id")[["surface_x_mm", "surface_y_mm"]]
        from .findings import find_findings  # violations grouped into their likely causes

        t = time.perf_counter()
        findings, _ = find_findings(dots[out_cols], measurements, viol, summary)
        summary["counts"]["findings"] = int(len(findings))
        summary["timings_s"]["findings"] = round(time.perf_counter() - t, 4)
        summary["timings_s"]["total"] = round(time.perf_counter() - t0, 4)
        return InspectionResult(name, dots[out_cols].copy(), measurements, viol, summary, rect, rectifier, found,
                                dot_plane, findings, dot_surface)

    @property
    def _scan(self) -> bool:
        """A flatbed scan: a given scale, no camera (the only view with a glass under the sheet)."""
        return self.camera is None and not self.auto_scale

    def _not_the_board(self, img, info: dict, name: str, failing: bool = False) -> None:
        """Refuses a view of the calibration's own checkerboard (the reference view inspected by mistake: a new
        user's run read 29 "dots" on its corners and reported line shifts of 0.6-1.2 mm, FAIL). Looked for only
        where the calibration names its board, and where many long straight lines of contrast were taken out of
        the detections (a board's squares' edges) or the sheet is `failing` (no lattice: a low-resolution board
        photo shows fewer such lines; a new user's left01.jpg of OpenCV's samples was told to light it from one
        side)."""
        meta = self.camera.meta if self.camera is not None else {}
        lines = (info.get("not_braille") or {}).get("edge_lines") or []
        if img is None or "board_width" not in meta or (len(lines) < BOARD_CHECK_MIN_LINES and not failing):
            return
        from .calibration import board_in_view

        pattern = (int(meta["board_width"]), int(meta["board_height"]))
        if board_in_view(img, pattern):
            failed = InspectionFailed(f"{name}: this is a view of the calibration's checkerboard ({pattern[0]}x"
                                      f"{pattern[1]} inner corners found), not a braille sheet: inspect the sheet's "
                                      "photo (a reference or calibration view goes to braillecheck calibrate)")
            failed.detection = info
            raise failed

    def _glass_sign(self, bgr, found: pd.DataFrame, info: dict, rectifier, rectified, sides) -> dict | None:
        """The light's sign from the scan's colour on a sheet of one kind of dot (:func:`dots.light.glass_sign`).

        Only a flatbed scan (a given scale, no camera) has a glass; the colour is read here, for such
        sheets only (the inspection reads grey). Records ``info["glass_sign"]``. Where the colour calls
        the guess's kind of dot, the sign is settled (``light_sign: "colour"``, a warning that says so);
        where it calls the other kind, returns the cue with ``light``: the ``--light`` value (the guess's
        light turned round, in the input image's frame) the sheet is inspected with instead. None
        otherwise (the guess and its warning stand).
        """
        from .dots.light import glass_sign
        from .dots.sign import light_name

        pits_only = tuple(sides) == ("verso",)
        if rectified is not None or not self._scan:
            info["glass_sign"] = {"call": "weak", "why": "not a flatbed scan (a camera view: no glass under the sheet)"}
            return None
        if bgr is not None and bgr.shape[:2] != (rectifier.height_px, rectifier.width_px):
            bgr = None  # (not the image's own grid)
        kind = found[found["side"] == ("verso" if pits_only else "recto")]
        kind = kind[np.isfinite(kind["diameter_mm"].to_numpy())]
        # a scan's rectified grid is the image's own
        cue = glass_sign(bgr, kind[["x_rect_px", "y_rect_px"]].to_numpy(), rectifier.px_per_mm,
                         kind["response"].abs().to_numpy())
        info["glass_sign"] = cue
        if cue["call"] == "weak":
            return None
        to_image = np.asarray(info.get("frame_to_image", np.eye(2)), float)
        here = to_image @ np.asarray(info["light_vector"], float)
        guess = "pits" if pits_only else "bumps"
        if cue["call"] == guess:
            cue.update(turned=False, light=light_name(here))
            glass_turned(info, cue)
            return None
        return dict(cue, turned=True, light=light_name(-here), guess_light=light_name(here))

    def _turned_by_glass(self, image, name, rectified, cue: dict) -> InspectionResult:
        """The sheet inspected again as with ``--light`` `cue["light"]` (the scan's colour turned the guess
        round), as a batch's borrowed light does; a failure says that the colour turned it."""
        return self._inspected_again(image, name, rectified, cue, "_glass_turned",
                                     f"with the light from the scan's colour ({glass_reading(cue)}")

    def _turned_by_cells(self, image, name, rectified, cue: dict) -> InspectionResult:
        """The sheet inspected again as with ``--light`` `cue["light"]`: both faces' cells read mirrored with the
        light's sign as the tied templates guessed it (:func:`dots.sign.two_face_evidence`)."""
        return self._inspected_again(image, name, rectified, cue, "_cells_turned",
                                     f"with the light's sign from both faces' cells (score {cue['score']:+.1f}")

    def _inspected_again(self, image, name, rectified, cue: dict, mark: str, why: str) -> InspectionResult:
        """The sheet inspected again with the light `cue["light"]`, the second pass marked by `cue` in its
        attribute `mark` (it writes what turned it); a failure's message starts with `why` and the light."""
        other = self.with_light(cue["light"])
        setattr(other, mark, cue)
        if self.__dict__.get("_worn") is not None:  # (worn's second pass turned: its weak dots were looked for
            # under the wrong light, the verso's filtered by the shadows of the wrong side's dots cast the wrong way,
            # their sites named on the wrong lattice: the turned sheet looks for its own, as with the light given)
            other.__dict__.pop("_worn", None)
            other.dot_settings = dataclasses.replace(other.dot_settings, weak_sites_px=None)
        try:
            return other.inspect(image, name, rectified)
        except InspectionFailed as exc:
            text = str(exc)
            head = f"{name}: " if name and text.startswith(f"{name}: ") else ""
            failed = InspectionFailed(f"{head}{why}: inspected as with light={cue['light']}): {text[len(head):]}")
            failed.detection = getattr(exc, "detection", None)
            raise failed from None

    def _worn_again(self, image, name, rectified, worn: dict) -> InspectionResult | None:
        """The sheet inspected again with the weak candidates on its lattice's empty sites (`worn`, from
        :func:`braillecheck.worn.look_again`) kept as dots; None when that pass fails (the first pass says them)."""
        other = copy.copy(self)
        other.dot_settings = dataclasses.replace(self.dot_settings, weak_sites_px=worn["read"])
        other._worn = worn
        try:
            return other.inspect(image, name, rectified)
        except InspectionFailed:
            worn["failed"] = True
            return None

    def _options_not_used(self, info: dict, kept: dict) -> list[str]:
        """The dot options given that this sheet's detection did not use, each a warning: the threshold detector's
        (threshold, weighted_centroid) where the matched detector read the dots, the matched detector's
        (min_strength) where the threshold detector did, and mode='ink' on a sheet whose dots look embossed (read
        as ink all the same, by their dark marks). Combinations meaningless before any image are refused by the
        CLI (braillecheck.cli.inspect)."""
        from .dots.detect import choose_mode
        from .options import Mode

        o, out = self.dot_options, []
        if info.get("detector") == "matched":
            given = [f"threshold={o.threshold}"] * self._threshold_given + [
                "weighted_centroid=True"] * bool(o.weighted_centroid)
            if given:
                out.append(f"{' and '.join(given)} not used: the threshold detector's, and this sheet's dots were "
                           "read as embossed, by the matched detector (their highlight and shadow); to threshold "
                           "them give detector='threshold'")
        elif info.get("detector") == "threshold" and o.min_strength != DotOptions.min_strength:
            out.append(f"min_strength={o.min_strength:g} not used: the matched detector's, and this sheet's dots were "
                       f"read by the threshold detector ({'as ink' if info.get('mode') == 'ink' else 'as given'})")
        sample = kept.get("small_contrast")
        if o.mode == "ink" and sample is not None and choose_mode(
                sample[kept["small_sheet"]][::3], Mode.AUTO) is Mode.EMBOSSED:
            out.append("mode='ink' given, but the dots look embossed (a highlight as strong as their shadow beside "
                       "them, as bumps and pits show, where ink is only dark): read as ink all the same, by their dark "
                       "marks (a bump's shaded wall, so the diameters are a wall's); if they are embossed, leave "
                       "mode='ink' out (or give mode='embossed')")
        return out

    def _dropped_by_min_strength(self, dots: pd.DataFrame, kept: dict, fits, px_per_mm: float, info: dict,
                                 low) -> list | None:
        """With min_strength raised above its default on a sheet said to carry print (the weak-site pass skipped):
        when many of the lattice's empty sites hold a candidate under min_strength that stands MIN_SIGMA noise
        sigmas out, the warning (in `info`) and those candidates (:func:`braillecheck.worn.look_again`'s dots: the
        sheet is incomplete for them, its sites not inspected), else None. Review 23: at min_strength 0.99 or 1
        the nominal camera scene read 205 or 163 of its 362 dots, the dropped dots' shading was said as printed ink
        (so the weak-site pass was skipped), and it PASSed with exit 0 and no word of the dots not read."""
        from .worn import MIN_SIGMA, look_again

        worn = look_again(dots, kept, list(fits), self.profile, px_per_mm, self.dot_settings.min_strength,
                          info.get("light_vector"), (low or {}).get("shadow_mm"))
        # only the candidates the default min_strength reads as dots: a printed sheet's ink strokes stand out of the
        # noise on empty sites too, weaker (review 24: a printed sheet at min_strength 0.5, all 149 dots read, had
        # 17 significant candidates and was said incomplete)
        worn["dots"] = [d for d in worn["dots"] if d["strength"] >= DotOptions.min_strength]
        n, placed = len(worn["dots"]), int((dots["line"] >= 0).sum())
        info["weak_sites"]["significant"] = n
        if n < max(MIN_WEAK_WARNED, DROPPED_SHARE * placed):
            return None
        ms = self.dot_settings.min_strength
        info.setdefault("warnings", []).append(
            f"{n} of the lattice's empty sites hold a candidate under min_strength={ms:g} that stands {MIN_SIGMA:g}+ "
            f"noise sigmas out ({placed} dots read): dots that min_strength dropped? They are not read (the sheet is "
            "said to carry printed ink, so they are not looked at again) and the sheet is not passed: inspect it "
            f"again with a lower min_strength (the default is {DotOptions.min_strength:g}; 1 is the sheet's median "
            "dot, so near 1 half of a sound sheet's dots are dropped)")
        return worn["dots"]

    def _weak_said(self, worn: dict) -> bool:
        """Whether the weak candidates on empty sites that the second pass did not read are warned of (and make the
        sheet incomplete): from MIN_WEAK_WARNED of them, or from one as strong as the default min_strength reads as
        a dot where min_strength was raised above it (new user 24: at min_strength 0.9 a real 0.9 mm dot, strength
        0.73 at 50 sigma, was dropped and the sheet PASSed, said in summary.json only)."""
        return len(worn["dots"]) >= MIN_WEAK_WARNED or self._dropped_by_option(worn["dots"])

    def _dropped_by_option(self, weak: list) -> bool:
        """Whether min_strength is raised above its default and one of the `weak` candidates (worn's dots) is as strong
        as the default reads as a dot: the option dropped it."""
        return (self.dot_settings.min_strength > DotOptions.min_strength
                and any(d["strength"] >= DotOptions.min_strength for d in weak))

    def _worn_said(self, dots: pd.DataFrame, worn: dict, info: dict, px_per_mm: float) -> pd.DataFrame:
        """``detection.weak_sites`` and the warning for the weak dots on empty sites: those the second pass read
        (returned: dot_id, side, line, cell, dot, strength), or those it could not."""
        from .worn import bump_shadow_warning, recovered, unread_warning, warning

        second = self.__dict__.get("_worn") is worn  # (else the first pass: its weak dots were not read)
        found = recovered(dots if second else dots.iloc[:0], worn, px_per_mm)
        info["weak_sites"] = {"min_strength": worn["min_strength"], "min_sigma": worn["min_sigma"],
                              "sides": worn["sides"], "read_as_dots": int(len(found)),
                              "dots": worn["dots"][:500], **({"note": worn["note"]} if "note" in worn else {})}
        if len(found):
            info.setdefault("warnings", []).append(warning(found, worn, self.profile))
        else:
            said = unread_warning(worn)
            # (fewer than MIN_DOTS: in summary.json only; a warning there fired on 3 of 8 clean DSBI pages, two of
            # its three candidates no dot by the annotations; review 20)
            if said and self._weak_said(worn):
                if len(worn["dots"]) < MIN_WEAK_WARNED:  # (warned for the raised min_strength's sake)
                    said += (f" (min_strength={self.dot_settings.min_strength:g} given: the default "
                             f"{DotOptions.min_strength:g} reads {'them' if len(worn['dots']) > 1 else 'it'} as a dot)")
                info.setdefault("warnings", []).append(said)
            elif said:
                info["weak_sites"]["said"] = said
        hidden = bump_shadow_warning(worn, bool((info.get("sheet") or {}).get("scan")))
        if hidden:  # (a verso pit candidate where a bump's shadow ends, not read: review 24, in summary.json only)
            info.setdefault("warnings", []).append(hidden)
        return found

    def _half_turn_applies(self, image, rectified) -> bool:
        """Whether this inspection checks a camera image for a half turn against its calibration (the outermost call
        only: not the second passes, a turned light's or worn's, nor the check's own)."""
        return (self.camera is not None and rectified is None and not self.auto_scale
                and not self.__dict__.get("_half_turn_checking") and isinstance(image, (str, Path, np.ndarray)))

    def _inspect_half_turn_checked(self, image, name):
        """:meth:`inspect`, and where a camera image reads as a sheet that does not lie flat on the calibration's
        plane (the lattice's scatter warning) or is refused for its light's sign under the light given, the image
        turned back by 180 deg is inspected too: where that reads flat, the image is said to be turned against its
        calibration (new user 26 item 5: a camera file turned 180 deg, as a viewer applying the photo's
        orientation tag writes it, was refused as "light from another side" with --light top and FAILed with 142
        violations blamed on flatness or a moved camera with --light bottom; a quarter turn is caught by the
        image's size, :meth:`rectifier_for`). The result or the refusal as it lies, the turn said first."""
        checked = copy.copy(self)  # (marked on a copy, which shares the rectification maps: a Dask worker's
        checked._half_turn_checking = True  # threads share one Inspector)
        try:
            first = checked.inspect(image, name)
        except InspectionFailed as exc:
            if ONE_KIND_CAUSE not in str(exc) or self.dot_settings.light.is_auto:
                raise
            # (the turned-back reading only where the detections as the image lies do not sit flat on the
            # calibration's plane: a sheet's back lit as given sits flat, review 27 L2)
            if _flat_on_plane(getattr(exc, "plane_xy_mm", None), self._prior()):
                raise
            said = checked._half_turn_said(image, None)
            if not said:
                raise
            text = str(exc)
            label = name or (Path(image).stem if isinstance(image, (str, Path)) else "sheet")
            head = f"{label}: " if text.startswith(f"{label}: ") else ""
            # (the turn first, then the refusal as it lies in full: review 27 L2, it was cut at its first ';')
            failed = InspectionFailed(f"{head}{said}; as the image lies: {text[len(head):]}")
            failed.detection = getattr(exc, "detection", None)
            raise failed from None
        scatter = _scatter_of(first.summary)
        if scatter is None:
            return first
        said = checked._half_turn_said(image, (scatter, len(first.dots)))
        if said:
            warnings = first.summary.setdefault("warnings", [])
            warnings[:] = [said] + [w for w in warnings if SCATTER_SAID not in w]
            first.summary["turned_file"] = {"turned_deg": 180, "scatter_as_it_lies_mm": round(scatter, 4)}
        return first

    def _half_turn_said(self, image, first: tuple | None) -> str:
        """The warning that the image is turned by 180 deg against its calibration, where the image turned back
        reads flat (no scatter warning; `first`: the scatter and the dots as it lies, None for a refusal), with the
        light turned with it or as given; else ''."""
        img = read_gray(image, "sheet image") if isinstance(image, (str, Path)) else gray_of_array(image)
        back = np.ascontiguousarray(img[::-1, ::-1])
        light = self.dot_settings.light
        v = (light.named_direction if light.name != "angle" else
             (np.cos(np.radians(light.angle_deg)), np.sin(np.radians(light.angle_deg))))
        # (a refusal for the light's sign, `first` None: the image and the light turned together keep every dot's
        # sign, refused again; only the light as given can read the turned-back image otherwise: review 27 L2)
        tries = [("the light turned with it", self.with_light(light_name(-np.asarray(v, float))))] if (
            v and first is not None) else []
        for how, other in tries + [("the light as given" if v else "the light found", self)]:
            probe = copy.copy(other)  # (read up to the paper's surface only: its scatter is what is checked)
            probe._surface_only = True
            try:
                res = probe.inspect(back)
                summary, n_dots = res.summary, len(res.dots)
            except _SurfaceRead as read:
                summary, n_dots = {"surface": read.surface}, read.n_dots
            except (InspectionFailed, BrailleCheckError):
                continue
            back_scatter = _scatter_of(summary, any_warning=False)
            if back_scatter is None or _scatter_of(summary) is not None or (
                    first is not None and n_dots < 0.9 * first[1]):
                continue
            light_given = other.dot_settings.light
            as_lies = f", against {first[0]:.3f} mm as it lies" if first is not None else ""
            return (f"the image looks turned by 180 deg against its calibration ({self.camera.source or 'the camera'}"
                    f" is for the camera's own frame): turned back, its {n_dots} dots lie flat on the "
                    f"calibration's plane (scatter {back_scatter:.3f} mm{as_lies}) with {how} (light="
                    f"{light_given}); a viewer or an app that applied the photo's orientation tag, or rotated it, "
                    "turned it: inspect the file the camera wrote, in its sensor's frame, or turn this one back by "
                    "180 deg (orientation=180 does not: it turns the sheet's reading, after the calibration's "
                    "undistortion and plane)" + ("; the verdict and the warnings below are of the image as it lies"
                                                 if first is not None else ""))
        return ""

    def with_light(self, light: str) -> "Inspector":
        """This Inspector with another `light` (``top``, an angle...): the same profile, camera and
        rectification maps (shared, not copied). A batch re-inspects a sheet so with a light
        borrowed from its other sheets (:mod:`braillecheck.batch`)."""
        other = copy.copy(self)
        other.dot_options = dataclasses.replace(self.dot_options, light=str(light))
        # (the weak dots a second pass keeps on the lattice's empty sites, braillecheck.worn, are kept through a
        # turn of the light: lost, an interpoint sheet under a hot spot read its 25 weak dots, then turned by its
        # cells read none, and they were said unread)
        other.dot_settings = dataclasses.replace(DotSettings.parse(other.dot_options),
                                                 weak_sites_px=self.dot_settings.weak_sites_px)
        return other

    def _failed_calibration_clause(self) -> str:
        """'; the calibration ... did not pass its checks ...' where the calibration file keeps failed checks (a
        calibration that FAILed is written to be looked at: a sheet measured or refused with it says so), or ''."""
        failed_checks = self.camera.meta.get("calibration_failed_checks") if self.camera is not None else None
        if not failed_checks:
            return ""
        return (f"; the calibration {self.camera.source or ''} did not pass its checks when it was made "
                f"({failed_checks}): the measurements carry an error it cannot state; calibrate again "
                "(more views, tilted, covering the whole frame; see `braillecheck calibrate`'s report)")

    def _low_light(self, found, rect, usable, px_per_mm: float, info: dict) -> dict | None:
        """The bumps' shadow length and the light's elevation (dots.low_light), in ``detection.low_light``."""
        from .dots.low_light import DEFAULT_HEIGHT_MM, measure_shadow

        if not len(found) or info.get("light_vector") is None or info.get("mode") == "ink":
            return None
        h = self.profile.dot_height_mm.nominal if self.profile.dot_height_mm is not None else DEFAULT_HEIGHT_MM
        bumps = (found["side"] == "recto").to_numpy()
        args = (info["light_vector"], px_per_mm, self.dot_settings.nominal_diameter_mm, h,
                self.profile.dot_pitch_mm.nominal)
        xy = found[["x_rect_px", "y_rect_px"]].to_numpy(dtype=float)
        low = measure_shadow(rect, usable, xy, bumps, np.abs(found["response"].to_numpy(dtype=float)), *args)
        if low is not None:
            info["low_light"] = low
        return low

    @staticmethod
    def _lean_shift(sel: pd.DataFrame, assign: pd.DataFrame, info: dict, side: str, rectifier=None):
        """The plane shift (N, 2) mm of one side's dots: each peak centre blended with its own base
        circle (:func:`dots.lean.blend_correction`), then :func:`dots.lean.lean_correction`; or None."""
        if "lateral_width_mm" not in sel.columns or info.get("light_vector") is None:
            return None
        placed = assign["line"].to_numpy() >= 0
        if not placed.any():
            return None
        circle = along = None
        if rectifier is not None and "x_circle_px" in sel.columns:
            circle = rectifier.rect_px_to_plane(sel[["x_circle_px", "y_circle_px"]].to_numpy()[placed])
        if rectifier is not None and "x_circle_along_px" in sel.columns:
            along = rectifier.rect_px_to_plane(sel[["x_circle_along_px", "y_circle_along_px"]].to_numpy()[placed])
        _, total, blend, lean = _centre_corrections(sel, assign[placed], placed,
                                                    sel[["plane_x_mm", "plane_y_mm"]].to_numpy()[placed], circle,
                                                    info["light_vector"], side, along)
        if blend:
            info.setdefault("centre_blend", {})[side] = blend
        if lean:
            info.setdefault("centre_lean", {})[side] = lean
        if total is None:
            return None
        shift = np.zeros((len(sel), 2))
        shift[placed] = total
        return shift if shift.any() else None

    @staticmethod
    def _lean_on_surface(sel: pd.DataFrame, assign: pd.DataFrame, info: dict, side: str, rectifier, curl):
        """A curled side's detections on the unrolled paper (N, 2) mm with the peak-circle blend and the
        lean with the dots' size measured there (:meth:`_lean_shift`'s, on the surface), or None."""
        if "lateral_width_mm" not in sel.columns or info.get("light_vector") is None:
            return None
        placed = assign["line"].to_numpy() >= 0
        if not placed.any():
            return None
        U = curl.unroll(rectifier.rect_px_to_plane(sel[["x_rect_px", "y_rect_px"]].to_numpy()))
        def unrolled(name):  # the placed dots' circles (x_{name}_px, y_{name}_px) on the paper, or None
            if f"x_{name}_px" not in sel.columns:
                return None
            circle_px = sel[[f"x_{name}_px", f"y_{name}_px"]].to_numpy()[placed]
            ok = np.isfinite(circle_px).all(1)
            got = np.full((int(placed.sum()), 2), np.nan)
            if ok.any():
                got[ok] = curl.unroll(rectifier.rect_px_to_plane(circle_px[ok]))
            return got

        circle, along = unrolled("circle"), unrolled("circle_along")
        xy, _, blend, lean = _centre_corrections(sel, assign[placed], placed, U[placed], circle,
                                                 info["light_vector"], side, along)
        info.setdefault("centre_on_surface", {})[side] = {**({"blend": blend} if circle is not None else {}),
                                                           "lean": lean}
        U[placed] = xy
        return U

    def _light_in_rect(self, rectifier, shape):
        """The dot settings with a given light turned into the rectified image's frame (`--light` is in
        the input image's; a calibrated plane or --px-per-mm auto's upright sheet may be turned, or
        mirrored, against it), and the direction map back to the input image (None: the same frame)."""
        h, w = shape[:2]
        d = max(rectifier.px_per_mm, 1.0)
        c = np.array([[w / 2, h / 2], [w / 2 + d, h / 2], [w / 2, h / 2 + d]])
        try:
            q = np.asarray(rectifier.plane_to_input_px(rectifier.rect_px_to_plane(c)), float).reshape(-1, 2)
        except Exception:  # noqa: BLE001 (a point the camera model cannot map: keep the frames as they are)
            return self.dot_settings, None
        J = np.stack([q[1] - q[0], q[2] - q[0]], 1) / d  # columns: the input image's steps per rectified x, y
        det = float(np.linalg.det(J)) if np.isfinite(J).all() else 0.0
        if abs(det) < 1e-12:
            return self.dot_settings, None
        J = J / np.sqrt(abs(det))
        if np.allclose(J, np.eye(2), atol=2e-3):  # within 0.1 deg: the same frame (every scan)
            return self.dot_settings, None
        # a given light is turned into the rectified frame; an auto one's angle is said in the input image's
        to_rect = tuple(float(x) for x in np.linalg.inv(J).ravel())
        settings = dataclasses.replace(self.dot_settings, light=dataclasses.replace(self.dot_settings.light,
                                                                                    to_rect=to_rect))
        return settings, J

    def _auto_plane(self, img, sides, name):
        """--px-per-mm auto: the scale, the plane and the warped image from the lattice (selfcal)."""
        from .selfcal import detect_at_auto_scale, lattice_plane

        dot_pitch = self.profile.dot_pitch_mm.nominal
        failed = best = None
        try:
            for s, found, info in detect_at_auto_scale(img, self.dot_options, sides, dot_pitch):
                best = best or (s, found, info)
                try:
                    r, rect, valid, auto = lattice_plane(img, found, s, sides[0], self._prior(), dot_pitch,
                                                         self.orientation)
                except InspectionFailed as exc:
                    failed = failed or exc
                    continue
                auto["px_per_mm"] = s
                return r, rect, valid, auto
        except InspectionFailed as exc:
            failed = exc
        raise InspectionFailed(f"{name}: {failed or 'no braille lattice at any scale'}"
                               f"{_blank_note(img) or _auto_why(best, self._prior().dot_pitch_mm)}")

    def _why(self, info: dict, found: pd.DataFrame, rect: np.ndarray | None = None,
             valid: np.ndarray | None = None, img: np.ndarray | None = None, sides=None) -> str:
        """'; ' and the likely cause of a sheet with no braille lattice and what to try, or ''. With the rectified
        image `rect` (1.0 the sensor's white) and its `valid` pixels, an over-exposed view is told; with the input
        image `img` (a scan's), a scale given as a number is checked against the one the sheet reads at."""
        from .dots.diagnose import FILLS_VIEW_CAUSE, MIN_LIGHT_PEAKS, SCALE_FAR_OFF, explain_failure
        from .dots.light import LOWER_LIGHT, TOO_STEEP

        if rect is not None:
            info["white_share"] = white_share(rect, valid)
        why = explain_failure(info, found[["plane_x_mm", "plane_y_mm"]].to_numpy(), self._prior().dot_pitch_mm)
        kinds = found["side"].to_numpy() if "side" in found else np.array([])
        light = self.dot_settings.light
        if (self.side != "both" and self.dot_options.mode != "ink" and len(kinds) >= MIN_LIGHT_PEAKS
                and (kinds == self.side.value).mean() < ONE_KIND_SHARE
                and (why.startswith(FILLS_VIEW_CAUSE) or (not why and not light.is_auto))):
            # every detection of the other kind: a sheet of the other side's dots, or the light from another side
            # (bumps lit from below read as pits lit from above), is likelier than a faint paper edge (a new user's
            # sheet turned round, light=top: "no sheet found")
            other = {"recto": ("pits", "bumps"), "verso": ("bumps", "pits")}[self.side.value]
            own = int((kinds == self.side.value).sum())
            scale = why[why.index("; " + SCALE_FAR_OFF):] if "; " + SCALE_FAR_OFF in why else ""
            why = ((f"all {len(kinds)}" if not own else f"all but {own} of the {len(kinds)}")
                   + f"{ONE_KIND_CAUSE}{other[0]}"
                   + ("" if light.is_auto else f" under the light given (light={light}), as {other[1]} lit from the "
                      "opposite side do: if the light comes from another side, give that side")
                   + "; " + (PITS_ONLY_HINT if self.side.value == "recto" else BUMPS_ONLY_HINT)
                   + scale)  # (a wrong calibration's scale is said still: 25 mm squares for a 12 mm board)
        threshold = self.dot_options.threshold
        if not why and TOO_STEEP in (info.get("ink_check") or {}).get("read_as", ""):
            # read as ink for want of a highlight (dots.light.steep_light_failed), and that reading did not hold
            why = (f"the light is {TOO_STEEP} for the dots' highlight (read as ink, by their shaded walls, as an "
                   f"embossed reading kept too few dots): {LOWER_LIGHT}")
        thresholded = info.get("detector") == "threshold" and TOO_STEEP not in (info.get("ink_check") or {}).get(
            "read_as", "")  # (the threshold the user chose: not the steep light's fallback to an ink reading)
        if thresholded and (threshold not in ("otsu", "adaptive") or (self.dot_options.detector == "threshold"
                                                                        and info.get("mode") != "ink")):
            # the likely cause, said first (new user 23: detector='threshold' with threshold=0.5451 or 0.9 was refused
            # as "all 362 detections read as pits ... check the light", or "no sheet found ... the calibration's
            # scale is wrong")
            fixed = threshold not in ("otsu", "adaptive")
            cause = (f"the fixed threshold={threshold} is the likely cause (a grey level set for another image: on "
                     "this one it takes too much or too little for dots): try threshold='otsu' (or "
                     "threshold='adaptive')" if fixed else
                     f"the threshold detector (detector='threshold', threshold='{threshold}') is the likely cause")
            if info.get("mode") != "ink":  # an embossed sheet: its highlight and shadow are the matched detector's
                cause += (", or for embossed dots" if fixed else ": embossed dots are read by their highlight and "
                          "shadow:") + " leave detector='auto' (the matched detector)"
            why = f"{cause}; other causes: {why}" if why else cause
        if not why and self.side == "recto" and self.dot_options.mode != "ink":
            # a few scattered detections and no lattice: most often a sheet whose dots are all pits
            why = PITS_ONLY_HINT
        elif not why and self.side == "verso" and self.dot_options.mode != "ink" and self.dot_settings.light.is_auto:
            # pits alone do not tell their sign (bumps lit from the other side look the same): the light does
            why = ("pits alone do not tell the light's side (they look like bumps lit from the other side): give "
                   "where the light comes from, e.g. light=top (bottom, left, right or an angle in degrees)")
        elif not why and self.side == "verso" and self.dot_options.mode != "ink":
            # the light given (or lent by a batch) and still no pits: most often a sheet of bumps only
            why = BUMPS_ONLY_HINT
        small = self.profile.dot_diameter_mm.min
        if self.dot_options.min_dot_mm >= small:  # (new user 20/21: "--side verso; --light" for --min-dot-mm 5)
            option = (f"--min-dot-mm {self.dot_options.min_dot_mm:g} leaves out every mark under "
                      f"{self.dot_options.min_dot_mm:g} mm across, and {self.profile.name}'s dots are "
                      f"{small:g}-{self.profile.dot_diameter_mm.max:g} mm: give a smaller one (the default is 0.5)")
            why = f"{option}; {why}" if why else option
        scale = self._scale_doubt(info, found, why, img, sides)
        if scale:  # (a scale given finer than the image's was refused as pits or no lattice, scale unnamed; said first,
            # the other causes after it: new user 24, --dpi 300 on a 200 dpi scan led with "no braille sheet")
            why = f"{scale}; other causes: {why}" if why else scale
        return f"; {why}" if why else ""

    def _scale_doubt(self, info: dict, found: pd.DataFrame, why: str, img: np.ndarray | None = None,
                     sides=None) -> str:
        """With a scale given as a number (--dpi, --px-per-mm), whether a failed sheet reads as braille at another
        scale: the scale it reads at, as a question ('' if not so, or if
        :func:`~braillecheck.dots.diagnose.explain_failure` said the scale already). A scan told 300 dpi at 200 dpi
        has its dots 1.67 mm apart (braille's 1.8-3.4 mm): said from the detections' spacing. Told 600 dpi at 300 the
        detector, looking for dots twice their size, finds few dots or other things at braille-like spacings: with
        the scan's image `img` the sheet is read once more at the scale read from the sheet (--px-per-mm auto's
        search, only for a sheet refused, and only where its screen at :data:`SCALE_SCREEN_SHARE` of the image's size
        reads the sheet at another scale). Both were refused as pits or no lattice, the scale never named (new user
        20)."""
        given = info.get("scale_given")
        if (not given or given[0] not in ("dpi", "px_per_mm") or not isinstance(given[1], (int, float))
                or self.camera is not None):
            return ""
        far_off = SCALE_FAR_OFF in why  # (said already: only the scale the sheet reads at is added)
        param, value = given[0], float(given[1])
        lo, hi = self._prior().dot_pitch_mm
        nominal = self.profile.dot_pitch_mm.nominal
        option = "--dpi" if param == "dpi" else "--px-per-mm"

        def at(px_per_mm):  # (a resolution near a scanner's usual one named as that, with the px/mm: new user 23)
            from .sanity import nearest_common_dpi

            dpi = px_per_mm * 25.4
            near = nearest_common_dpi(dpi)
            if param == "dpi" and near is not None:
                return f"{option} {near} ({dpi:.0f} dpi as read, {px_per_mm:.2f} px/mm)" + other_standard(near)
            return ((f"{option} {dpi:.0f} ({px_per_mm:.2f} px/mm)" if param == "dpi" else f"{option} {px_per_mm:.2f}")
                    + other_standard(None))

        def other_standard(near):  # (the scale read assumes the standard's pitches, as the scale check's warning says:
            # new user 24 followed "Try --dpi 217" on a 200 dpi scan of a larger braille, and its pitches passed)
            usual = "" if near is not None or param != "dpi" else " (that is no scanner's usual resolution)"
            return (f"{usual}, or the sheet is made to another standard than {self.profile.name}: then give the "
                    "scan's own resolution and that standard (--standard)")

        xy = found[["plane_x_mm", "plane_y_mm"]].to_numpy() if "plane_x_mm" in found else np.zeros((0, 2))
        if "side" in found and len(xy):  # one kind's detections (review 21: an interpoint page's nearest neighbour is
            # the other side's pit, 0.9 mm at --dpi 400: "about --dpi 145" for a 200 dpi scan)
            kinds = found["side"].to_numpy()
            values, counts = np.unique(kinds, return_counts=True)
            xy = xy[kinds == values[np.argmax(counts)]]
        if len(xy) >= SCALE_DOUBT_MIN_DOTS and not far_off:
            from .dots.diagnose import typical_spacing_mm

            spacing_mm = typical_spacing_mm(xy)
            if not SCALE_DOUBT_IN[0] * lo <= spacing_mm <= SCALE_DOUBT_IN[1] * hi:
                return (f"the detections are typically {spacing_mm:.2f} mm apart at {option} {value:g}, braille dots "
                        f"{lo:g}-{hi:g} mm: {SCALE_DOUBTED} They would be {nominal:g} mm apart, as "
                        f"{self.profile.name}'s, at about {at(self.px_per_mm * spacing_mm / nominal)}")
        if img is None or why.startswith(("the image is blank", "over-exposed")):
            return ""
        sides = sides or list(self.side.sides())
        try:  # (a screen at a quarter of the pixels: the full search costs several readings of the sheet)
            import cv2

            small = cv2.resize(img, None, fx=SCALE_SCREEN_SHARE, fy=SCALE_SCREEN_SHARE, interpolation=cv2.INTER_AREA)
            _, _, _, screen = self._auto_plane(small, sides, "")
        except Exception:  # noqa: BLE001 (no lattice at any scale in the screen: the full search is not run)
            return ""
        if abs(screen["px_per_mm"] / SCALE_SCREEN_SHARE / self.px_per_mm - 1) < SCALE_SCREEN_RATIO:
            return ""
        try:  # (only a refused sheet whose screen doubts the scale: the search costs several readings of the sheet)
            _, _, _, auto = self._auto_plane(img, sides, "")
        except Exception:  # noqa: BLE001 (a doubt's search: whatever it meets, the sheet's own refusal stands)
            return ""
        ratio = auto["px_per_mm"] / self.px_per_mm
        if abs(ratio - 1) < SCALE_DOUBT_RATIO:
            return ""
        return (f"the sheet reads as braille at about {auto['px_per_mm']:.2f} px/mm ({auto['px_per_mm'] * 25.4:.0f} "
                f"dpi), {ratio:.2f} times the scale given ({option} {value:g})" + (": try " if far_off else
                                                                                  f": {SCALE_DOUBTED} Try ")
                + at(auto["px_per_mm"]))

    def _scale_read_again(self, scale: dict, img: np.ndarray | None, sides, off_share: float) -> bool:
        """A sheet whose scale check warned and whose pitches disagree kind by kind: the scale it reads at said in the
        warning, in a refused sheet's words (new user 25: a wrong --dpi got the scale to try only when the sheet was
        refused). Where its dots lie on the lattice (`off_share`, the detections left off it, within
        :data:`OFF_LATTICE_SHARE`: a sheet to another standard's proportions, DSBI's pages at their 200 dpi) from its
        dot pitch, as --px-per-mm auto reads it; else (the dots read wrong at the scale given: M+5 told 600 dpi at 200,
        39 % off the lattice) the sheet is read once more at the scale read from it (--px-per-mm auto's search, as a
        refused sheet's :meth:`_scale_doubt`; it costs about as much as reading the sheet). Returns whether
        the scale was read (the scale given's, or another)."""
        from .sanity import dot_pitch_scale, is_given_scale, reads_at

        ratio = dot_pitch_scale(scale["deviation_pct"], None) if off_share <= OFF_LATTICE_SHARE else None
        if ratio is not None:
            read_ppm = self.px_per_mm * ratio
        elif img is None:
            return False
        else:
            try:
                _, _, _, auto = self._auto_plane(img, list(sides), "")
            except Exception:  # noqa: BLE001 (a hint's search: whatever it meets, the warning stands as it is)
                return False
            read_ppm = float(auto["px_per_mm"])
        if is_given_scale(read_ppm, self.px_per_mm):
            return True
        scale["reads_at_px_per_mm"] = read_ppm
        said = reads_at(read_ppm, self._scale_given, self.profile.name)
        scale["warning"] = scale["warning"].replace(
            f" Or is the sheet made to another standard than {self.profile.name}?", f" {said[0].upper()}{said[1:]}.")
        return True

    def _sites_seen(self, side_dots: pd.DataFrame, inspected: np.ndarray, px_per_mm: float,
                    frame: np.ndarray | None = None):
        """``seen(line, cell, dot)``: whether these lattice sites (the sheet's frame) lie where a dot can be found
        (`inspected`: the rectified image's pixels with data, on the sheet found; a dot's whole disc and rim
        within it, a nominal diameter from its edge). A site's pixel is predicted from the side's placed dots by a
        quadratic map from the nominal lattice (it follows a tilt or a curl over the sheet; a site far beyond the
        view is far outside either way). With `frame` (the pixels with data), ``seen.where(line, cell, dot)`` tells
        the sites not seen apart (:data:`~braillecheck.content.WHERE`): beyond the image's edge (or within
        :data:`EDGE_MARGIN_MM` of it), inside the paper's outline (the convex hull of the sheet found: something
        over the paper there, which the sheet finder left out) or beyond the paper found."""
        import cv2

        p = self.profile
        model = site_model(side_dots, p)
        if model is None:  # too few to place a site: every site counts as seen (as before)
            return None
        nominal, coef = model
        k = max(1, int(round(p.dot_diameter_mm.nominal * px_per_mm)))
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1,) * 2)
        inspected_raw = inspected
        inspected = cv2.erode(inspected.astype(np.uint8), disc, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
        h, w = inspected.shape

        def seen(line, cell, dot):
            xy = np.rint(nominal(line, cell, dot)[:, :coef.shape[0]] @ coef).astype(np.int64)
            inside = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
            out = np.zeros(len(xy), bool)
            out[inside] = inspected[xy[inside, 1], xy[inside, 0]]
            return out

        if frame is not None:
            seen.where = _site_places(nominal, coef, frame, inspected_raw, px_per_mm)
        seen.site_px = lambda line, cell, dot: nominal(line, cell, dot)[:, :coef.shape[0]] @ coef
        return seen

    def _prior(self) -> LatticePrior:
        p = self.profile
        return LatticePrior(nominal_cell_pitch_mm=p.cell_pitch_mm.nominal,
                            nominal_line_pitch_mm=p.line_pitch_mm.nominal)

    def _summary(self, name, dots, meas, viol, fits, rectifier, info, timings, note):
        def stats(kind):
            v = meas.loc[meas["kind"] == kind, "value_mm"]
            if v.empty:
                return None
            return {"n": int(len(v)), "median_mm": float(v.median()), "mean_mm": float(v.mean()),
                    "std_mm": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                    "min_mm": float(v.min()), "max_mm": float(v.max())}

        kinds = collections.Counter(viol["kind"].tolist())  # (the counts without a pandas comparison per kind)
        by_kind = {k: int(kinds[k]) for k in KINDS + CONTENT_KINDS
                   + (CONTENT_LINE_KINDS if self.expected is not None else ())}
        on = (dots["line"] >= 0).to_numpy()
        cells = set(zip(dots["side"].to_numpy()[on].tolist(), dots["line"].to_numpy()[on].tolist(),
                        dots["cell"].to_numpy()[on].tolist()))
        summary = {
            "sheet": name,
            "standard": self.profile.name,
            "standard_title": self.profile.title,
            "standard_sources": self.profile.sources,
            "standard_file": self.profile.path,
            "side": self.side.value,
            "pass": bool(len(viol) == 0),
            "counts": {
                "dots": int(len(dots)),
                "unassigned_dots": int((dots["line"] < 0).sum()),
                "cells": len(cells),
                "lines": len({c[:2] for c in cells}),
                "measurements": int(len(meas)),
                "violations": int(len(viol)),
                "violations_by_kind": by_kind,
            },
            "lattice": {side: fit.as_dict() for side, fit in fits.items()},
            "measured": {k: stats(k) for k in KINDS},
            "px_per_mm": float(rectifier.px_per_mm),
            "mode": "camera" if rectifier.camera is not None else "auto" if self.auto_scale else "scanner",
            "calibration": (self.camera.source if self.camera is not None else None),
            "calibration_rms_px": (self.camera.rms_px if self.camera is not None else None),
            "calibration_time": (self.camera.meta.get("calibration_time") if self.camera is not None else None),
            "detection": info,
            "notes": [note] if note else [],
            "timings_s": {k[:-2]: round(v, 4) for k, v in timings.items()},
            "versions": {"braillecheck": __version__, "python": platform.python_version(), "numpy": np.__version__,
                         "opencv": _v("opencv-python-headless"), "scipy": _v("scipy"),
                         "scikit-image": _v("scikit-image"), "pandas": pd.__version__},
        }
        return summary


def _centre_corrections(sel: pd.DataFrame, a: pd.DataFrame, placed: np.ndarray, xy: np.ndarray, circle, light,
                        side: str, along=None):
    """The placed dots' centres `xy` (mm, on the plane or the unrolled paper) blended with their base circles'
    `circle` (the same frame; None: no blend) by :func:`dots.lean.blend_correction`, then corrected for the lean
    with the dots' size (:func:`dots.lean.lean_correction`); `along`: the blend's second candidate along the light
    (the circles off the edge less its weak wall, dots.base_circle.shadow_side_circles), or None.
    Returns (the corrected centres, the sum of the
    corrections or None when neither applied, the blend's notes or None, the lean's notes)."""
    from .dots.lean import blend_correction, lean_correction

    total, blend = None, None
    if circle is not None:
        blend = {}
        got = blend_correction(a["line"], a["cell"], a["dot"], xy, circle, light, blend, along_mm=along)
        if got is not None:
            total, xy = got, xy + got
    lean: dict = {}
    got = lean_correction(a["line"], a["cell"], a["dot"], xy, sel["lateral_width_mm"].to_numpy()[placed], light, lean,
                          kind="bumps" if side == "recto" else "pits")
    if got is not None:
        total, xy = (got if total is None else total + got), xy + got
    return xy, total, blend, lean


#: the words of the cause of a sheet whose detections all read as the other kind (after 'all N')
ONE_KIND_CAUSE = " detections read as "


def _print_or_shadows(found, info: dict, low: dict | None, radius_mm: float):
    """`found` as it was, or without the print's verdict where the dots' own shadows reach past the print test's
    reach (:data:`~braillecheck.dots.not_braille.PRINT_REACH_MM` beyond a dot's radius): under a light of 5-7 deg
    a clean sheet's shadows were said as printed ink (review 19) and their diameters withheld for it. The print
    test is then no evidence: its warning is taken back (said in ``detection.print``) and the low light's own
    rules decide the diameters."""
    from .dots.detect import PRINT_SAID
    from .dots.not_braille import PRINT_REACH_MM

    said = info.get("print")
    if not said or low is None or not low.get("shadow_mm") or low["shadow_mm"] <= radius_mm + PRINT_REACH_MM:
        return found
    said["not_said"] = (f"the dots' shadows ({low['shadow_mm']:.1f} mm from their centres) reach past the print "
                        f"test's {radius_mm + PRINT_REACH_MM:.1f} mm: the dark area is theirs as much as any print's")
    info["warnings"] = [w for w in info.get("warnings", []) if not w.startswith(PRINT_SAID)]
    return found.drop(columns=["print_edge"], errors="ignore")


#: under a light lower than this (deg, the elevation the dots' shadows give: dots.low_light) heavy print is not
#: refused: the dots' own shadows are dark without a highlight beside them as well (print20's refusals were measured
#: at 25-50 deg)
HEAVY_PRINT_MIN_ELEVATION_DEG = 20.0


def heavy_print_refusal(info: dict) -> str | None:
    """The refusal of a sheet whose printed ink is heavy (``detection.print.heavy``,
    :data:`~braillecheck.dots.detect.HEAVY_PRINT_CONTRAST`), with what to try; None otherwise (or where the print's
    verdict was taken back for the dots' own long shadows)."""
    said = info.get("print") or {}
    if not said.get("heavy") or said.get("not_said"):
        return None
    elevation = (info.get("low_light") or {}).get("elevation_deg")
    if elevation is not None and elevation < HEAVY_PRINT_MIN_ELEVATION_DEG:
        # under a light this low a dot's cast shadow runs far beyond its highlight and is dark without one too (a
        # clean interpoint sheet at 17 deg: 0.7 % of it 'unlit', 61 % dark): the print is said, not refused
        said["heavy_not_refused"] = (f"the light is {elevation:.0f} deg above the paper: the dots' own shadows are "
                                     "dark without a highlight beside them too")
        return None
    if said.get("unlit_beside_white_share"):  # (a clipped glare's, dots.detect._said_print)
        from .dots.detect import GLARE_REFUSAL

        return GLARE_REFUSAL.format(unlit=100 * said["unlit_share"], share=100 * said["unlit_beside_white_share"])
    return (f"printed ink under or beside the braille {100 * said['ink_contrast']:.0f} % darker than the paper, "
            f"where the dots' highlights are {100 * said['highlight_contrast']:.0f} % brighter "
            f"({100 * said['unlit_share']:.1f} % of the sheet dark without a dot's highlight beside it; see "
            "detection.print): the print is as strong as the dots' shading, its letters' tops read as dots and the "
            "dots on its strokes lose their highlight, so missing dots and false violations cannot be told apart: not "
            "inspected. To check the embossing, "
            + ("photograph it with a calibrated camera and the light 25-35 deg above the paper (a scanner's lamp is "
               "fixed: its dots' highlights cannot be brightened against the ink), "
               if (info.get("sheet") or {}).get("scan") else
               "photograph it with the light 25-35 deg above the paper (the dots' highlights brighter against the "
               "ink), ")
            + "inspect the sheet before printing or a sample embossed without print, or, where the print lies apart "
            "from the braille, a view cropped to the braille")


def _low_clause(info: dict) -> str:
    """A refusal's clause where the dots' shadows say the light is too low (dots.low_light)."""
    low = info.get("low_light") or {}
    if not low.get("too_low") or (info.get("sheet") or {}).get("scan"):  # (a scanner's lamp is fixed: "raise the
        # light" is no advice for it; review 27 M3: a DSBI page's refusal told to raise it to 20-45 deg)
        return ""
    from .dots.low_light import RAISE

    return (f"; the light is too low (~{low['elevation_deg']:.0f} deg above the paper, from the shadows beside the "
            f"dots: {low['shadow_mm']:.1f} mm): shadows reach the next dot and hide which side the dots are on; "
            f"{RAISE}")


def site_model(side_dots: pd.DataFrame, p, linear: bool = False):
    """(``nominal(line, cell, dot)``, ``coef``): a lattice site's rectified pixel is ``nominal(...) @ coef``, a
    quadratic map from the standard `p`'s nominal lattice fitted to the side's placed dots (it follows a tilt or a curl
    over the sheet); None with fewer than 12 placed dots (linear under 30, or `linear`: a site beyond the text, where
    the quadratic terms extrapolate: a whole scan's next cell was put 1.8 mm off)."""
    a = side_dots[side_dots["line"] >= 0]
    if len(a) < 12:
        return None

    def nominal(line, cell, dot):
        line, cell, dot = (np.asarray(v, np.float64) for v in (line, cell, dot))
        u = cell * p.cell_pitch_mm.nominal + (dot - 1) // 3 * p.dot_pitch_mm.nominal
        v = line * p.line_pitch_mm.nominal + (dot - 1) % 3 * p.dot_pitch_mm.nominal
        return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], 1)

    basis = nominal(a["line"], a["cell"], a["dot"])
    if len(a) < 30 or linear:
        basis = basis[:, :3]
    coef, *_ = np.linalg.lstsq(basis, a[["x_rect_px", "y_rect_px"]].to_numpy(np.float64), rcond=None)
    return nominal, coef


def runs_to_edge(side_dots: pd.DataFrame, frame: np.ndarray, p, px_per_mm: float,
                 image: np.ndarray | None = None) -> dict | None:
    """Where the braille runs to the image's edge (a page larger than the scanner's bed, a sheet the frame cuts).

    A placed cell's own lattice sites beyond `frame`'s edge (the rectified pixels with data) or within a nominal dot
    diameter of it, where no dot could be found whole, on a line of :data:`EDGE_LINE_CELLS` cells or more: the cell
    is cut through. The line after the last (before the first) read, where the edge cuts through its sites and dots
    show there (`image`, the rectified view: at the sites within :data:`EDGE_DOT_MM` of the edge the brightness
    varies :data:`EDGE_DOT_RATIO` times as much as between the cells, at :data:`EDGE_DOT_SHARE` of them: the cut
    dots' shading). Text cut in the gap between two lines is not told from text that ends there (a whole page's text
    can end there: DSBI's pages, 5-8 mm from the scan's edge): that is not said.

    Returns ``{"lines": the placed lines (0-based, as dots.csv) whose cut is seen (a cell cut through, cut dots at the
    edge): they run on beyond it, "before"/"after": whether a line before the first or after the last placed one lies
    there (its cut dots seen), "sites": how many sites of those, "edges" and "region_mm" (where they are: the image's
    sides, the sites' extent in the sheet frame, x0 y0 x1 y1), "may_continue": the lines (0-based) that only end near a
    side (:func:`_lines_end_at_side`: no cut dot seen, the text may continue beyond it or end there), "sides": what was
    measured there, "margin": whole dots within a scan's margin (:func:`_margin_dots`)}``, or None."""
    import cv2

    model = site_model(side_dots, p, linear=True)
    if model is None:
        return None
    nominal, coef = model
    a = side_dots[side_dots["line"] >= 0]
    cells = a[["line", "cell"]].drop_duplicates().to_numpy(np.int64)
    h, w = frame.shape
    # (a scan's frame is the whole image: the distance to its edge without a transform of its 4 M pixels, 30 ms)
    edge_px = (None if frame.all()
               else cv2.distanceTransform(np.pad(frame.astype(np.uint8), 1), cv2.DIST_L2, 3)[1:-1, 1:-1])

    def at_edge(line, cell, dot, reach_px):
        xy = np.rint(nominal(line, cell, dot)[:, :coef.shape[0]] @ coef).astype(np.int64)
        inside = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
        near = ~inside
        x, y = xy[inside, 0], xy[inside, 1]
        near[inside] = (edge_px[y, x] if edge_px is not None
                        else np.minimum.reduce([x, y, w - 1 - x, h - 1 - y]) + 1) < reach_px
        return near, xy, inside

    def depth_mm(line, cell, dot):
        """How far inside the image's data each site's centre lies (mm; beyond its side below 0 on a scan, 0 beyond
        a frame's edge), and the image's side it lies nearest (left, right, top, bottom)."""
        xy = np.rint(nominal(line, cell, dot)[:, :coef.shape[0]] @ coef).astype(np.int64)
        to_side = np.stack([xy[:, 0], w - 1 - xy[:, 0], xy[:, 1], h - 1 - xy[:, 1]], 1) + 1
        near_side = np.array(["left", "right", "top", "bottom"])[np.argmin(to_side, 1)]
        d = to_side.min(1).astype(np.float64)
        if edge_px is not None:
            x, y = np.clip(xy[:, 0], 0, w - 1), np.clip(xy[:, 1], 0, h - 1)
            d = np.where(d > 0, edge_px[y, x], 0.0)
        return d / px_per_mm, near_side

    def sites(line, cell):
        return np.repeat(line, 6), np.repeat(cell, 6), np.tile(np.arange(1, 7), len(line))

    def ends_of(text):
        return pd.DataFrame(text, columns=["line", "cell"]).groupby("line")["cell"].agg(["min", "max"])

    lines_cells = pd.Series(cells[:, 0]).value_counts()
    text = cells[np.isin(cells[:, 0], lines_cells.index[lines_cells >= EDGE_LINE_CELLS].to_numpy())]
    line, cell, dot = sites(text[:, 0], text[:, 1])
    beyond, xy_site, _ = at_edge(line, cell, dot, p.dot_diameter_mm.nominal * px_per_mm)
    if image is not None and beyond.any():  # a cut cell's site inside the image, within a dot's diameter of its edge:
        # cut only where a dot's shading shows there (capture_random seed 1: a verso cell's empty dot-3 site 1 mm
        # inside the frame's side said the line cut, every true dot in the frame)
        read = pd.MultiIndex.from_arrays([line, cell, dot]).isin(
            pd.MultiIndex.from_frame(a[["line", "cell", "dot"]].astype(np.int64)))
        beyond &= ~read  # (a dot read there is no cut)
        r_px = max(1, int(round(p.dot_diameter_mm.nominal / 2 * px_per_mm)))
        # (and a site whose centre lies past the edge by less than a dot's radius: part of its disc lies inside, where
        # a dot's shading shows or not; capture_random seed 23: a cell's empty dot-3 site 0.13 mm past the frame's
        # side said the sheet incomplete, every true dot in the frame. A site farther out is not seen: cut)
        near = beyond & (depth_mm(line, cell, dot)[0] > 0)
        past = np.nonzero(beyond & ~near)[0]  # (the few sites past the edge: 0-10)
        near[past[_disc_partly_inside(xy_site[past], frame, r_px)]] = True
        if near.any():
            shows, base = _site_strength(line[near], cell[near], dot[near], xy_site[near], at_edge, image, r_px,
                                         px_per_mm, False)
            beyond[np.nonzero(near)[0][~(shows & (base > 0))]] = False
    # (the lines whose cut is seen: a placed cell cut through, cut dots showing at the edge; certain. Those that only
    # end near a side, `_lines_end_at_side`, may continue: listed apart, review 23: cut_by_edge's lines 2-4 cut, all
    # 7 said to continue)
    lines = {int(v) for v in line[beyond]}
    n_sites = int(beyond.sum())
    cut_sites = [(line[beyond], cell[beyond], dot[beyond])]
    first, last = int(cells[:, 0].min()), int(cells[:, 0].max())
    if image is not None:  # the next cell and the next line: cut dots at the edge
        # (not the next cell after a line's end: a scan's shaded rim along its side showed as cut dots there on 2 of
        # DSBI's 26 recto pages, math+4 and math+6, against places as far from the edge between the lines)
        for end, step in ((first, -1), (last, 1)):
            cols = np.unique(cells[cells[:, 0] == end, 1])
            probe = (end + step,)
            if len(cols) < EDGE_LINE_CELLS and len(text):  # a line of a cell or two at the edge: the rest of it cut
                # off there (a page cut below its 5th line's top row, one dot of it read, PASSed with 4 lines whole),
                # its sites and the next line's at the text's columns
                cols, probe = np.unique(text[:, 1]), (end, end + step)
            for at in probe:
                probe_sites = sites(np.full(len(cols), at), cols)
                shown = _dots_at_edge(*probe_sites, at_edge, image, p, px_per_mm, frame=frame)
                lines |= shown
                n_sites += 6 * len(shown)
                if shown:
                    cut_sites.append(probe_sites)
        # the cell after a long line's last (before its first) at the image's side, against the places between the
        # lines as near the side (a page wider than the scanner's bed: its lines, cut between two cells, were read to
        # the last whole cell and PASSed unsaid)
        ends = ends_of(text)
        for col, step in (("max", 1), ("min", -1)):
            # (and the cell after that: a line that ends a word space short of the side, its next word cut there; new
            # user 25: the bundled photo cropped through cell 18, line 3's cut dots after its space not seen)
            next_sites = tuple(np.concatenate(v) for v in zip(
                sites(ends.index.to_numpy(), ends[col].to_numpy() + step),
                sites(ends.index.to_numpy(), ends[col].to_numpy() + 2 * step)))
            side_lines = _dots_at_edge(*next_sites, at_edge, image, p, px_per_mm, between_lines=True, frame=frame)
            lines |= side_lines
            n_sites += 6 * len(side_lines)
            if side_lines:
                keep = np.isin(next_sites[0], list(side_lines))
                cut_sites.append(tuple(v[keep] for v in next_sites))
    measured: list = []
    ended = _lines_end_at_side(ends_of(text), at_edge, p, px_per_mm, depth_mm, measured, edge_px is None)
    may = sorted(ended - lines)
    follow = _lines_end_at_edge(text, lines, at_edge, depth_mm)
    margin = None
    if image is not None and edge_px is None:  # a scan: whole dots within the sheet finder's margin, not read
        margin = _margin_dots(a, cells, ends_of(cells), at_edge, depth_mm, image, p, px_per_mm)
    if not lines and not may and margin is None and not follow:
        return None
    lines = sorted(lines)
    out = {"lines": [v for v in lines if first <= v <= last], "before": bool(lines) and lines[0] < first,
           "after": bool(lines) and lines[-1] > last, "sites": n_sites, "may_continue": may}
    if follow:
        out["may_follow"] = follow
    if lines:  # where the cut is seen: the image's sides and the sites' extent in the sheet frame (dots.csv's
        # x_mm, y_mm: dot 1 of the first cell of the first line at 0)
        cl, cc, cd = (np.concatenate(v) for v in zip(*cut_sites))
        _, near = depth_mm(cl, cc, cd)
        uv = nominal(cl, cc, cd)[:, 1:3] - nominal([first], [int(cells[:, 1].min())], [1])[0, 1:3]
        out["edges"] = sorted({str(v) for v in near})
        out["region_mm"] = [round(float(v), 1) for v in (*uv.min(0), *uv.max(0))]
    if measured:
        out["sides"] = measured
    if margin is not None:
        out["margin"] = margin
    return out


#: a site of the line beyond the first or the last one read whose centre lies this near the image's edge, or beyond it
#: by less than a dot's radius, shows part of its dot there (:func:`runs_to_edge`), mm
EDGE_DOT_MM = 1.5
#: ... its brightness varies this many times as much (the standard deviation over the dot's disc within the image)
#: as at the places between the cells on its row
EDGE_DOT_RATIO = 2.0
#: ... at this share of those sites at least (a line's dots fill a third to a half of its sites) and at EDGE_DOT_MIN
EDGE_DOT_SHARE = 0.2
EDGE_DOT_MIN = 5
#: ... beside a line's end, the image's outermost this much left out of the discs (mm)
EDGE_TRIM_MM = 0.4
#: ... and the sites whose centre lies this near the image's side looked at: the sheet finder's 2.5 mm margin
#: (`dots.sheet.find_sheet`), where no dot is read, and a dot's radius (a whole dot 1.5-3.2 mm from the side was not
#: read; mm)
EDGE_SIDE_MM = 3.3
#: a placed line of fewer cells is left out of the cells cut through (a stray mark placed on a line of its own: DSBI
#: M+8's one detection 3 mm from the scan's top)
EDGE_LINE_CELLS = 3


#: the long lines whose next cell's nearest column would lie beyond the image's side or within a nominal dot diameter
#: of it (no dot could be found whole there, nor its shading seen: cut dots 0.5 mm beyond the side) at this share of
#: them at least, and EDGE_SIDE_LINES of them, end together at that side: the text runs on beyond it (a page wider
#: than the scanner's bed cut in the gap between two cells; its lines were read to the last whole cell and PASSed
#: unsaid). On DSBI's whole pages that column lies 2.7 mm or more inside the scan's side (math+10's left)
EDGE_SIDE_SHARE = 0.8
EDGE_SIDE_LINES = 3
#: prose cut at the side ends raggedly there: a line whose cell at the edge is a word space ends a cell earlier (a page
#: wider than the bed cut at 150 mm: 6 of 10 lines reach the side, the other 4 end a space before it; DSBI math+6 cut
#: at 144 of its 216 mm: 10 and 3; both PASSed unsaid). The lines that reach the side or end one empty cell before
#: it, at EDGE_SIDE_SHARE of them and EDGE_SIDE_LINES, with this many reaching the side itself, run on beyond it (a
#: whole page's ragged right side, a line ending where the next word did not fit, has a third to a half of its lines
#: within a cell of its longest: short of the share, and its margin keeps them from the side)
EDGE_SIDE_REACH = 2


def _lines_end_at_edge(text: np.ndarray, seen: set, at_edge, depth_mm) -> list:
    """The text cut in the gap before its first or after its last long line (`text`: the cells of the lines of
    :data:`EDGE_LINE_CELLS` or more, not a stray mark placed on a line of its own: DSBI M+8's 3 mm from the scan's top
    was said; `seen`: the lines seen cut): the next line's nearest row (dots 1 and 4 after the last,
    3 and 6 before the first) at the text's columns lies beyond the image's edge (the frame's, a photo's) at
    :data:`EDGE_SIDE_SHARE` of them: the edge runs in the gap after the line read, where no cut dot can show, so more
    lines may follow beyond it (not within a dot's diameter inside, as a side's next cell: DSBI M+4's first line 7.3 mm
    from the scan's top, a line before it 2.3 mm inside, would be said; a cut through that row shows its dots; the
    text may end there too: a warning, as a side's lines that may continue; new user 25: the bundled photo cropped
    in the gap below line 5, 235 of 362 dots, PASSed unsaid). Returns a dict a side (``at``: "before" or "after",
    ``edge``: the image's side, ``line``: the line read nearest it (0-based), ``within_mm``: its outer row's
    distance to the edge) for each such side, an empty list if none."""
    if not len(text):
        return []
    first, last = int(text[:, 0].min()), int(text[:, 0].max())
    cols = np.unique(text[:, 1])
    reach_px = 0.5  # (beyond the edge: outside the image, or off a photo's frame, whose inside lies 1 px or more in)
    out = []
    for end, step, row, outer in ((first, -1, (3, 6), (1, 4)), (last, 1, (1, 4), (3, 6))):
        if end + step in seen or end in seen:  # (its cut dots seen: said so)
            continue
        line = np.full(2 * len(cols), end + step)
        near, _, _ = at_edge(line, np.repeat(cols, 2), np.tile(row, len(cols)), reach_px)
        if near.mean() < EDGE_SIDE_SHARE:
            continue
        own = np.unique(text[text[:, 0] == end, 1])
        depth, side = depth_mm(np.full(2 * len(own), end), np.repeat(own, 2), np.tile(outer, len(own)))
        names, counts = np.unique(depth_mm(line, np.repeat(cols, 2), np.tile(row, len(cols)))[1][near],
                                  return_counts=True)
        out.append({"at": "before" if step < 0 else "after", "edge": str(names[np.argmax(counts)]),
                    "line": int(end), "within_mm": round(float(np.median(depth)), 1)})
    return out


def _lines_end_at_side(ends: pd.DataFrame, at_edge, p, px_per_mm: float, depth_mm=None,
                       measured: list | None = None, scan: bool = False) -> set:
    """The lines (`ends`: each long line's first and last cell, by line) that run on beyond the image's left or right
    side; an empty set if none. The lines' ends: together (:data:`EDGE_SIDE_SHARE`, :data:`EDGE_SIDE_LINES`: the
    nearest column of the cell after the last lies beyond the side or within a nominal dot diameter of it) or ragged
    (those and the lines one empty cell short of it, :data:`EDGE_SIDE_REACH`). The lines' starts: a page's lines
    begin together at its margin, so lines that start together near the side are no cut by themselves (a scan
    cropped 3-3.6 mm left of the text was said cut): said where the cell before the first lies wholly beyond the side
    on the share of them (its nearest column's dots beyond it by a dot's radius or more: the edge may lie in the gap
    before the first column, no cut dot to see), or ragged as the ends are, with a line at least starting one cell
    later (a word space at the edge). `depth_mm` (``depth_mm(line, cell, dot)`` -> mm inside the image, the side
    nearest) and `measured`: each side said gets a dict appended (``edge``; ``lines`` of ``of`` reach the side, their
    outermost columns ``within_mm`` of it at most; ``a_space_before``: the lines said that end a cell before it;
    ``text_margin_mm``: the text's outermost column there, ``other_text_margin_mm``: on the other side)."""
    if len(ends) < EDGE_SIDE_LINES:
        return set()
    out = set()
    lines = ends.index.to_numpy()
    n = len(lines)
    radius_cells = p.dot_diameter_mm.nominal / 2 / p.cell_pitch_mm.nominal
    for col, step, dots in (("max", 1, (1, 2, 3)), ("min", -1, (4, 5, 6))):
        # (at the lines' ends on a scan, the next cell's nearest column within the sheet finder's margin and a radius:
        # no dot of it read there either, those the margin holds said by _margin_dots)
        reach_mm = EDGE_SIDE_MM if scan and step > 0 else p.dot_diameter_mm.nominal

        def at_side(k, inward=0.0, reach_px=reach_mm * px_per_mm, col=col, step=step, dots=dots):
            # (the nearest column of the k-th cell after the next, `inward` cells toward the text)
            cell = ends[col].to_numpy() + step * (1 + k) - step * inward
            near, _, _ = at_edge(np.repeat(lines, 3), np.repeat(cell, 3), np.tile(dots, n), reach_px)
            return near.reshape(-1, 3).all(axis=1)

        reach = at_side(0)
        ragged = reach | at_side(1)
        if step > 0:
            together = reach
        else:  # (a line one cell later than the rest: its cell before lies half a cell's pitch farther in than the
            # reach at least, not a rotated page's next line a little farther in)
            together = at_side(0, radius_cells, 0.5)
            later = ragged & ~reach & ~at_side(0, -0.5)
            ragged = reach | later
        if together.sum() >= EDGE_SIDE_LINES and together.mean() >= EDGE_SIDE_SHARE:
            said = reach | together
        elif (reach.sum() >= EDGE_SIDE_REACH and ragged.sum() >= EDGE_SIDE_LINES and ragged.mean() >= EDGE_SIDE_SHARE
              and (step > 0 or later.any())):
            said = ragged
        else:
            continue
        out |= {int(v) for v in lines[said]}
        if depth_mm is not None and measured is not None:
            outer = ends[col].to_numpy()  # (each line's outermost column: dots 4-6 at its end, 1-3 at its start)
            here, side = depth_mm(lines, outer, np.full(n, 4 if step > 0 else 1))
            other, _ = depth_mm(lines, ends["min" if step > 0 else "max"].to_numpy(), np.full(n, 1 if step > 0 else 4))
            names, counts = np.unique(side[said], return_counts=True)
            at = said & reach
            measured.append({"edge": str(names[np.argmax(counts)]), "lines": int(at.sum()), "of": int(n),
                             "within_mm": round(float(here[at].max()), 1) if at.any() else None,
                             "a_space_before": int((said & ~reach).sum()),
                             "text_margin_mm": round(float(here.min()), 1),
                             "other_text_margin_mm": round(float(other.min()), 1)})
    return out


#: whole dots within a scan's margin (the sheet finder's, :func:`~braillecheck.dots.sheet.find_sheet`, left out of the
#: search next to the image's border) on the sites of the placed cells and of the cells beside each line's ends, this
#: many at least, are said (:func:`_margin_dots`; a scan cropped 2 mm left of the text: 9 of 362 dots left unread) ...
MARGIN_DOT_MIN = 1
#: ... where the brightness varies this many times as much as at the places as far from the edge (a whole dot: 3-6
#: times on DSBI math+6 cut at 150 mm, 10 of 10 at 3; a shading band across DSBI M+7's left margin 2-3 times)
MARGIN_DOT_RATIO = 3.0


def _margin_dots(placed: pd.DataFrame, cells: np.ndarray, ends: pd.DataFrame, at_edge, depth_mm, image: np.ndarray,
                 p, px_per_mm: float) -> dict | None:
    """Whole dots not read within a scan's margin: the sites of the placed cells (`cells`) and of the cell after each
    line's last and before its first (`ends`) with no placed dot, whose centre lies a dot's radius or more inside the
    image and within the sheet finder's margin of it (and a radius), where the brightness varies as a dot's does
    (:func:`_site_strength`, against the places between the lines as near a left or right side, between the cells
    near the top or bottom), :data:`MARGIN_DOT_MIN` of them at least. Returns ``{"dots", "edges", "margin_mm",
    "lines" (0-based)}`` or None."""
    from .dots.sheet import SCAN_MARGIN_MM as margin_mm
    r_mm = p.dot_diameter_mm.nominal / 2
    beside = np.concatenate([np.stack([ends.index.to_numpy(), ends[c].to_numpy() + s], 1)
                             for c, s in (("max", 1), ("min", -1))])
    both = np.unique(np.concatenate([cells, beside]), axis=0)
    line, cell = np.repeat(both[:, 0], 6), np.repeat(both[:, 1], 6)
    dot = np.tile(np.arange(1, 7), len(both))
    def key(line, cell, dot):  # (a site as one integer: lines and cells from -1 up)
        return (np.asarray(line, np.int64) + 1) * 1_000_000 + (np.asarray(cell, np.int64) + 1) * 10 + dot

    empty = ~np.isin(key(line, cell, dot), key(placed["line"], placed["cell"], placed["dot"].to_numpy(np.int64)))
    depth, side = depth_mm(line, cell, dot)
    band = empty & (depth >= r_mm) & (depth < margin_mm + r_mm)
    if band.sum() < MARGIN_DOT_MIN:
        return None
    strong = np.zeros(len(line), bool)
    r = max(1, int(round(r_mm * px_per_mm)))
    for across in (True, False):  # (left and right: between the lines; top and bottom: between the cells)
        on = band & (np.isin(side, ["left", "right"]) == across)
        if on.any():
            xy = np.rint(at_edge(line[on], cell[on], dot[on], 0)[1]).astype(np.int64)
            hit, base = _site_strength(line[on], cell[on], dot[on], xy, at_edge, image, r, px_per_mm, across,
                                       MARGIN_DOT_RATIO)
            strong[np.nonzero(on)[0]] = hit & (base > 0)
    if strong.sum() < MARGIN_DOT_MIN:
        return None
    said = sorted({int(v) for v in line[strong]})
    return {"dots": int(strong.sum()), "edges": sorted({str(v) for v in side[strong]}), "margin_mm": margin_mm,
            "lines": [v for v in said if v >= 0]}


def _disc_partly_inside(xy: np.ndarray, frame: np.ndarray, r_px: int) -> np.ndarray:
    """Whether each site's disc (`xy`, rectified pixels; radius `r_px`) has two of its columns or rows within `frame`'s
    data at least (as :func:`_site_strength` needs to weigh its shading): a site just past the edge is seen in part."""
    h, w = frame.shape
    out = np.zeros(len(xy), bool)
    for i, (x, y) in enumerate(np.asarray(xy, np.int64)):
        patch = frame[max(0, y - r_px):max(0, min(h, y + r_px + 1)), max(0, x - r_px):max(0, min(w, x + r_px + 1))]
        out[i] = int(patch.sum()) >= 2 * (2 * r_px + 1)
    return out


def _dots_at_edge(line, cell, dot, at_edge, image: np.ndarray, p, px_per_mm: float, between_lines: bool = False,
                  frame: np.ndarray | None = None) -> set:
    """The lines of the sites (`line`, `cell`, `dot`: a line not read) that the image's edge cuts through where dots
    show there (:data:`EDGE_DOT_MM`, :data:`EDGE_DOT_RATIO`, :data:`EDGE_DOT_SHARE`, :data:`EDGE_DOT_MIN`); an empty
    set if none. The sites are weighed against places where no dot is as near the edge: midway between the cells on
    their row, or with `between_lines` (a cell beyond a line's end, at the image's side) midway between the lines at
    the same distance from the edge, where a scan's shaded rim along its side shows as much (DSBI math+4, math+6).
    With `frame` (the rectified pixels with data) only the sites whose disc lies partly within it are weighed
    (:func:`_disc_partly_inside`): a site wholly past a photo's frame cannot show its dot (new user 25: the bundled
    photo cropped through cell 18, 5 of its 21 sites at the edge showing cut dots, 5 of 39 with those past it)."""
    r = max(1, int(round(p.dot_diameter_mm.nominal / 2 * px_per_mm)))
    near, xy, inside = at_edge(line, cell, dot, (EDGE_SIDE_MM if between_lines else EDGE_DOT_MM) * px_per_mm)
    h, w = image.shape
    # (beyond the edge by less than a dot's radius: part of its disc lies inside)
    close = near & (np.minimum.reduce([xy[:, 0] + r, w - 1 - xy[:, 0] + r, xy[:, 1] + r, h - 1 - xy[:, 1] + r]) >= 0)
    if frame is not None and close.any():
        close[np.nonzero(close)[0][~_disc_partly_inside(xy[close], frame, r)]] = False
    if close.sum() < 3:
        return set()

    strong, base = _site_strength(line[close], cell[close], dot[close], xy[close], at_edge, image, r, px_per_mm,
                                  between_lines)
    shown = {int(v) for v in line[close][strong]}
    if base <= 0 or int(strong.sum()) < EDGE_DOT_MIN or strong.mean() < EDGE_DOT_SHARE:
        return set()
    return shown


def _site_strength(line, cell, dot, xy, at_edge, image: np.ndarray, r: int, px_per_mm: float,
                   between_lines: bool, ratio: float | None = None) -> tuple:
    """(`strong`: each site's brightness (`xy`, rectified pixels) varies `ratio` (:data:`EDGE_DOT_RATIO`) times as
    much as at the places where no dot is, as far from the edge (:func:`_dots_at_edge`), `base`: those places'
    median)."""
    ratio = EDGE_DOT_RATIO if ratio is None else ratio
    h, w = image.shape
    # (beside a line's end: the image's outermost EDGE_TRIM_MM left out of every disc, sites and places alike: a scan's
    # dark first column, 53 against the paper's 150 on DSBI math+4, in a disc or not by a pixel of the lattice's skew)
    t = int(round(EDGE_TRIM_MM * px_per_mm)) if between_lines else 0

    def spread(xy):
        out = np.full(len(xy), np.nan)
        for i, (x, y) in enumerate(xy):
            patch = image[max(t, y - r):min(h - t, y + r + 1), max(t, x - r):min(w - t, x + r + 1)]
            if patch.size >= 2 * (2 * r + 1):  # (two columns or rows of the dot's box within the image at least)
                out[i] = float(np.std(patch))
        return out

    # (where no dot is, as far from the edge as the sites: midway between a site's cell and the next along its row,
    # and the one before)
    if between_lines:  # (the gap's middle row: a dot pitch below the line's last row, at the site's column)
        mid = np.where(dot > 3, 5, 2)
        gaps = np.concatenate([spread(at_edge(line + off, cell, mid, 0)[1]) for off in (0.5, -0.5)])
    else:
        row = np.where(dot > 3, dot - 3, dot)
        gaps = np.concatenate([spread(at_edge(line, cell + off, row, 0)[1]) for off in (0.7, -0.3)])
    at = spread(xy)
    base = float(np.nanmedian(gaps)) if np.isfinite(gaps).any() else 0.0
    if between_lines:  # each site against its own two places too (a shadow across the page's side: DSBI math+4)
        local = np.fmax(*gaps.reshape(2, -1))
        strong = np.isfinite(at) & (at >= ratio * np.fmax(base, local))
    else:
        strong = np.isfinite(at) & (at >= ratio * base)
    return strong, base


def edge_cut_certain(cut: dict) -> bool:
    """Whether :func:`runs_to_edge`'s `cut` shows braille not inspected for certain: a line's cut dots or cells seen at
    the edge, or whole dots within a scan's margin not read (the verdict 'incomplete', cause 'edge'); a line that only
    ends near a side (``may_continue``) is not (the text may end there: a warning)."""
    return bool(cut.get("lines") or cut.get("before") or cut.get("after") or cut.get("margin"))


def edge_warning(cut: dict, side: str = "", scan: bool = True) -> str:
    """The warning for text that runs to the image's edge (:func:`runs_to_edge`'s `cut`, its lines from 0), without
    --expect; `scan`: a scan's words (the scanner's bed), else a camera photo's (its frame). Its lines count from 1."""
    def lines_(numbers):
        return _lines_word(_from_1(numbers))

    said = []
    certain = edge_cut_certain(cut)
    if cut["lines"]:
        said.append(f"{lines_(cut['lines'])} run{'' if len(cut['lines']) > 1 else 's'} on beyond it (cut "
                    f"{'cells or dots' if len(cut['lines']) > 1 else 'cell or dots'} seen at its "
                    f"{' and '.join(cut.get('edges') or ['image'])} edge)")
    if cut["before"] or cut["after"]:
        said.append("more lines lie beyond it (their cut dots seen), " + " and ".join(
            w for w, on in (("before the first line read", cut["before"]), ("after the last line read", cut["after"]))
            if on))
    may = cut.get("may_continue") or []
    for m in cut.get("sides", ()):  # what was measured at a side the lines end at together or raggedly
        space = (f", {m['a_space_before']} more a cell (a word space) before it" if m["a_space_before"] else "")
        said.append(f"{m['lines']} of {m['of']} lines end within {m['within_mm']:.1f} mm of the image's {m['edge']} "
                    f"edge, where no next cell could be read whole{space} (the text's margin there "
                    f"{m['text_margin_mm']:.1f} mm, on the other side {m['other_text_margin_mm']:.1f} mm)"
                    + (f": {lines_(may)} may continue beyond it (no cut dot seen: the {'page' if scan else 'sheet'}'s "
                       f"text may end there, or the {'scan' if scan else 'photo'} may have cut it)" if may else ""))
    for f in cut.get("may_follow", ()):  # the text's first or last line near the top or bottom: cut in a gap?
        said.append(f"the {'first' if f['at'] == 'before' else 'last'} line read (line {f['line'] + 1}) ends within "
                    f"{f['within_mm']:.1f} mm of the image's {f['edge']} edge, where no line "
                    f"{'before' if f['at'] == 'before' else 'after'} it could be read whole: more lines may lie beyond "
                    f"it (no cut dot seen, as none shows where the edge runs between two lines: the "
                    f"{'page' if scan else 'sheet'}'s text may end there, or the {'scan' if scan else 'photo'} may "
                    "have cut it)")
    margin = cut.get("margin")
    if margin:  # whole dots the sheet finder's margin along a scan's border kept from the search
        n = margin["dots"]
        said.append(f"at least {n} whole dot{'s' if n > 1 else ''} within the scan's {margin['margin_mm']:g} mm margin "
                    f"at its {' and '.join(margin['edges'])} edge"
                    + (f" ({lines_(margin['lines'])})" if margin["lines"] else "")
                    + f" {'were' if n > 1 else 'was'} not read"
                    + ("" if cut["lines"] or cut["before"] or cut["after"] else
                       " (the text may continue beyond the edge)"))
    whole = "scan the whole page" if scan else "photograph the whole sheet"
    room = f"with {EDGE_ROOM_MM:g} mm or more of paper round the text in the {'scan' if scan else 'frame'}"
    if cut["lines"] or cut["before"] or cut["after"]:  # (the text goes on beyond the image: a page larger than the
        # scanner's bed is the question then, not where no dot is seen beyond the edge: review 23)
        todo = (f"{whole}{' (is the page larger than the scanner bed? then scan it in parts)' if scan else ''}, "
                f"{room}")
    elif margin:  # (whole dots inside the image, in the margin the sheet finder does not search)
        todo = (f"scan it again {room} (the scan's {margin['margin_mm']:g} mm margin is not read), the whole page if "
                "its text goes on beyond the edge")
    else:
        todo = f"if it does, {whole}, {room}"
    return (f"{side + ': ' if side else ''}the braille runs to the image's edge: {'; '.join(said)}: "
            + ("not inspected, not reported missing, so the sheet is not passed (verdict 'incomplete'; its violations, "
               "if any, stand)" if certain else "what lies beyond the edge is not inspected nor reported missing")
            + f"; {todo}; or give --expect (it counts the job's dots there)")


#: the paper to leave round the text in a scan or a photo (mm): the sheet finder's margin along a scan's border
#: (dots.sheet.SCAN_MARGIN_MM, 2.5 mm) is not searched, and a dot's radius more (review 23)
EDGE_ROOM_MM = 3.0


#: a job's dot not seen this near the image's edge (or its data's) is beyond it (a scanner bed's rim, 2.5 mm, a dot's
#: diameter and its rim)
EDGE_MARGIN_MM = 5.0
#: the sheet found's parts whose outline (convex hull) is the paper's: those of this share of the largest's area or more
#: (a crease or a finger across the sheet cuts the paper found in two)
PAPER_PART_SHARE = 0.1


def _highlight_clipped(rect: np.ndarray, sel: pd.DataFrame, p, px_per_mm: float) -> np.ndarray:
    """Per detection of `sel` (x_rect_px, y_rect_px): whether it lies on paper clipped at the sensor's white (a glare:
    :data:`~braillecheck.unread.SEEN_ON_WHITE` of its disc, a nominal dot and
    :data:`~braillecheck.unread.DISC_MARGIN_MM` round it, at white; a bright photo's dots' highlights alone clip on
    every dot of the bundled sheets): its centre leans off the dot's (the cockle's fit leaves it out,
    :func:`~braillecheck.lattice.curl.unroll_side`)."""
    from .unread import DISC_MARGIN_MM, SEEN_ON_WHITE, _disc_shares

    radius_px = (p.dot_diameter_mm.nominal / 2 + DISC_MARGIN_MM) * px_per_mm
    return _disc_shares(rect, sel[["x_rect_px", "y_rect_px"]].to_numpy(float), radius_px)[0] >= SEEN_ON_WHITE


def _black_within(unread: dict | None, hidden: dict | None, p) -> int:
    """The count of the light's unread sites (:func:`~braillecheck.unread.unread_sites`) when every one of them is at
    the sensor's black and each side's lie within a cell pitch of that side's hidden region (the same dark area,
    :func:`~braillecheck.unread.hidden_sites` / ``covered_sites``); 0 otherwise (a glare, weak dots, a shadow, or
    black elsewhere: said on their own)."""
    if not unread or not hidden or not unread.get("sides"):
        return 0
    reach_mm = float(p.cell_pitch_mm.nominal)
    n = 0
    for side, s in unread["sides"].items():
        h = (hidden.get("sides") or {}).get(side)
        if (h is None or s.get("at_white") or s.get("weak_unread") or s.get("shadow_unread")
                or s.get("at_black", 0) != s.get("unread_sites", -1)):
            return 0
        (ux0, uy0, ux1, uy1), (hx0, hy0, hx1, hy1) = s["region_mm"], h["region_mm"]
        if ux0 < hx0 - reach_mm or uy0 < hy0 - reach_mm or ux1 > hx1 + reach_mm or uy1 > hy1 + reach_mm:
            return 0
        n += int(s["unread_sites"])
    return n


def _minus_clipped(seen, rect: np.ndarray, p, px_per_mm: float, code: int):
    """`seen` (:meth:`Inspector._sites_seen`) less the sites where the image cannot show a dot
    (:func:`~braillecheck.unread.clipped_at`: the paper round them at the sensor's white or black), ``where`` telling
    them by `code`: a job's dot not found there is unread, not missing (new user 25: 8 / 18 'missing_dot' rows
    under a hot spot, each dot's patch 93-100 % at 255, beside the sites unread_sites said unread)."""
    from .unread import clipped_at

    def blocked(line, cell, dot):
        out = np.array(seen(line, cell, dot), bool)
        if out.any():
            out[out] = clipped_at(rect, seen.site_px(line, cell, dot)[out], p, px_per_mm)
        return out

    return _minus_sites(seen, blocked, code)


def _minus_unread(seen, unread, code: int | None = None):
    """`seen` (:meth:`Inspector._sites_seen`) with the sites :mod:`braillecheck.unread` could not read taken out
    (`unread`: [line, cell, dot] as dots.csv): the job's dots there were not looked at (new user 23: under a 1.2 x
    hot spot, 46 of 47 'missing_dot' violations of --expect lay on the sites summary.json said unread). With `code`
    (:data:`~braillecheck.content.WHERE`'s), ``where`` tells those sites by it (the light's unread sites, a dark
    area's hidden ones: new user 24, a glare's sites were advised as "a finger, a clip ... take it away")."""
    listed = {tuple(int(v) for v in site) for site in unread}

    def blocked(line, cell, dot):
        return np.array([(int(a), int(b), int(c)) in listed for a, b, c in zip(line, cell, dot)], bool)

    return _minus_sites(seen, blocked, code)


def _minus_sites(seen, blocked, code: int | None = None):
    """`seen` (:meth:`Inspector._sites_seen`, or one of these wrappers) with the sites `blocked(line, cell, dot)` (a
    boolean per site) not looked at; with `code` (:data:`~braillecheck.content.WHERE`'s) its ``where`` tells them by
    it, else ``where`` is `seen`'s."""
    def looked_at(line, cell, dot):
        return np.array(seen(line, cell, dot), bool) & ~blocked(line, cell, dot)

    if hasattr(seen, "where"):
        if code is None:
            looked_at.where = seen.where
        else:
            def where(line, cell, dot):
                out = np.array(seen.where(line, cell, dot))
                out[blocked(line, cell, dot)] = code
                return out

            looked_at.where = where
    return looked_at


def _site_places(nominal, coef, frame: np.ndarray, sheet: np.ndarray, px_per_mm: float):
    """``where(line, cell, dot)`` for :meth:`Inspector._sites_seen`: per site, 0 beyond the image's edge (outside
    `frame`, the rectified pixels with data, or within :data:`EDGE_MARGIN_MM` of its edge), 1 inside the paper's
    outline (the convex hull of the parts of the sheet found, `sheet`), 2 beyond the paper found."""
    import cv2

    h, w = frame.shape

    def where(line, cell, dot):  # (called only for sites not seen: the masks made then)
        framed = np.pad(frame.astype(np.uint8), 1)  # the image's own edge is an edge too
        edge_px = cv2.distanceTransform(framed, cv2.DIST_L2, 3)[1:-1, 1:-1]
        n, labels, stats, _ = cv2.connectedComponentsWithStats(sheet.astype(np.uint8), connectivity=8)
        outline = np.zeros((h, w), np.uint8)
        if n > 1:
            area = stats[1:, cv2.CC_STAT_AREA]
            parts = 1 + np.nonzero(area >= PAPER_PART_SHARE * area.max())[0]
            ys, xs = np.nonzero(np.isin(labels, parts))
            step = max(1, len(xs) // 200_000)
            hull = cv2.convexHull(np.stack([xs[::step], ys[::step]], 1).astype(np.int32))
            cv2.fillConvexPoly(outline, hull, 1)
        xy = np.rint(nominal(line, cell, dot)[:, :coef.shape[0]] @ coef).astype(np.int64)
        inside = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
        out = np.zeros(len(xy), np.int64)
        at = xy[inside]
        far = edge_px[at[:, 1], at[:, 0]] >= EDGE_MARGIN_MM * px_per_mm
        out[np.nonzero(inside)[0][far]] = np.where(outline[at[far, 1], at[far, 0]] > 0, 1, 2)
        return out

    return where


#: a part of the braille's extent this large (mm^2; a fingertip is 15 mm across, a cell 6 x 10 mm) left out of the
#: sheet found is warned (:func:`hidden_in_text`)
HIDDEN_MIN_MM2 = 25.0


def _text_outline(placed: pd.DataFrame, x0: int, y0: int, shape: tuple) -> np.ndarray:
    """The placed dots' outline (each side's convex hull on the rectified grid) as a uint8 mask of `shape` whose
    corner is the grid's pixel (x0, y0)."""
    import cv2

    text = np.zeros(shape, np.uint8)
    for _, g in placed.groupby("side"):
        if len(g) >= 3:
            hull = cv2.convexHull((np.rint(g[["x_rect_px", "y_rect_px"]].to_numpy()) - [x0, y0]).astype(np.int32))
            cv2.fillConvexPoly(text, hull, 1)
    return text


def hidden_in_text(dots: pd.DataFrame, valid: np.ndarray, sheet: np.ndarray, px_per_mm: float) -> float:
    """The area (mm^2) within the placed dots' outline (each side's convex hull on the rectified grid) that the sheet
    finder left out (`valid` but not `sheet`), away from the image's edge by :data:`EDGE_MARGIN_MM`; 0.0 below
    :data:`HIDDEN_MIN_MM2`. Where text runs through it, something lay over the paper (the dots there were not
    looked for)."""
    import cv2

    placed = dots[dots["line"] >= 0]
    if sheet is None or valid is None or len(placed) < 3:
        return 0.0
    h, w = valid.shape
    # on the placed dots' box and the edge margin around it (a DSBI page's 4 M pixels: 7.6 -> 1 ms)
    m = int(np.ceil(EDGE_MARGIN_MM * px_per_mm)) + 1
    xy = np.rint(placed[["x_rect_px", "y_rect_px"]].to_numpy()).astype(np.int64)
    x0, y0 = np.clip(xy.min(0) - m, 0, [w, h])
    x1, y1 = np.clip(xy.max(0) + m + 1, 0, [w, h])
    box = valid[y0:y1, x0:x1]
    left = box & ~sheet[y0:y1, x0:x1]
    if not left.any():  # (a clean sheet: the paper found holds the text's box)
        return 0.0
    left &= _text_outline(placed, x0, y0, (y1 - y0, x1 - x0)) > 0
    if not left.any():
        return 0.0
    # the distance to the image's edge (beyond the box only where the box meets it) or to pixels without data
    pads = [(int(y0 > 0), int(y1 < h)), (int(x0 > 0), int(x1 < w))]
    framed = np.pad(np.pad(box.astype(np.uint8), pads, constant_values=1), 1)
    edge_px = cv2.distanceTransform(framed, cv2.DIST_L2, 3)[1 + pads[0][0]:framed.shape[0] - 1 - pads[0][1],
                                                            1 + pads[1][0]:framed.shape[1] - 1 - pads[1][1]]
    area = float((left & (edge_px >= EDGE_MARGIN_MM * px_per_mm)).sum()) / px_per_mm ** 2
    return area if area >= HIDDEN_MIN_MM2 else 0.0


#: a covered patch's rim this wide (mm) is left out of the test for detections inside it (its edge makes strays)
COVER_RIM_MM = 1.5


def covered_in_text(dots: pd.DataFrame, covered: list | None, px_per_mm: float) -> tuple | None:
    """The patches over the paper (:attr:`~braillecheck.dots.sheet.Sheet.covered`) that lie within the placed dots'
    outline (each side's convex hull on the rectified grid) by :data:`~braillecheck.dots.sheet.COVER_MIN_MM2` or
    more and hold no detection (off the lattice too) more than :data:`COVER_RIM_MM` inside their edge: their area
    in the outline (mm^2) and the largest one's step (log brightness against the paper); None if there are none. A
    patch the dots show through (a stain) holds detections; one that hides them (a coin, a clip, a label) none."""
    import cv2

    from .dots.sheet import COVER_MIN_MM2

    placed = dots[dots["line"] >= 0]
    if not covered or len(placed) < 3:
        return None
    xy_all = dots[["x_rect_px", "y_rect_px"]].to_numpy()
    rim = max(1, int(round(COVER_RIM_MM * px_per_mm)))
    total, step, largest = 0.0, 0.0, 0.0
    for patch in covered:
        outline = np.asarray(patch["outline_px"], np.int32)
        x0, y0 = outline.min(0) - 1
        x1, y1 = outline.max(0) + 2
        shape = (int(y1 - y0), int(x1 - x0))
        inside = cv2.fillPoly(np.zeros(shape, np.uint8), [outline - [x0, y0]], 1)
        text = _text_outline(placed, x0, y0, shape)
        area = float(np.count_nonzero(inside & text)) / px_per_mm ** 2
        if area < COVER_MIN_MM2:
            continue
        core = cv2.erode(inside, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rim + 1,) * 2))
        ij = np.rint(xy_all - [x0, y0]).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < shape[0])
        if core[ij[ok, 1], ij[ok, 0]].any():
            continue
        total += area
        if area > largest:
            largest, step = area, float(patch["step_log"])
    return (total, step) if total else None


def outside_view_warning(out: dict, scan: bool = False) -> str:
    """The content check's warning for the job's dots not inspected (``content.outside_view``), by where they lie
    (beyond the image's edge, inside the photographed paper but not read, beyond the paper found), what to try for
    each (`scan`: a scanner's image: the whole page scanned, not photographed)."""
    whole = ("scan the whole page (is the page larger than the scanner's bed? scan it in parts)" if scan
             else "photograph the whole sheet")
    n, c, lines = out["dots"], out["cells"], _from_1(out["lines"])  # (its lines from 0, the warning's from 1)
    head = (f"{n} dot{'s' * (n != 1)} of the job ({c} cell{'s' * (c != 1)}, line{'s' * (len(lines) != 1)} "
            f"{_ranges(lines)}) {'were' if n != 1 else 'was'} not inspected")
    beyond, inside, off, unread, hidden = (out.get(k, 0) for k in ("beyond_image", "inside_paper", "beyond_paper",
                                                                    "unread", "hidden"))
    if not (inside or off or unread or hidden):  # (also a summary without the split)
        return (f"{head}: they lie outside the inspected view, beyond the image's edge: not checked, not reported "
                f"missing, so the sheet is not passed (verdict 'incomplete'; its violations, if any, stand); {whole} "
                "to check them")
    said = []

    def _lie(k):  # (new user 25: "1 lie inside the photographed paper")
        return f"{k} {'lies' if k == 1 else 'lie'}"

    if beyond:
        said.append(f"{_lie(beyond)} beyond the image's edge ({whole})")
    if inside:
        said.append(f"{_lie(inside)} inside the photographed paper, on a part of it the sheet finder left out: "
                    "something lay over the paper there or hid it (a finger, a clip, a crease's shadow, a stain); "
                    "take it away (flatten a crease) and photograph the sheet again")
    if unread:  # (new user 24: a measured glare's sites were advised as "a finger, a clip, ...; take it away")
        said.append(f"{_lie(unread)} on the lattice sites the light left unread (see the 'incomplete' warning: the "
                    "paper at the sensor's white or black there, or a shadow's edge across them, the cause and what to "
                    "try measured)")
    if hidden:
        said.append(f"{_lie(hidden)} where a dark area over the sheet, or something lying on it, hides the braille "
                    "(see the 'incomplete' warning: light the whole sheet, take away what lies over it or shades it)")
    if off:
        said.append(f"{_lie(off)} beyond the paper found, away from the image's edge: the sheet is smaller than the "
                    "job's page (the wrong --page, or a sheet cut), or part of the paper was not found (photograph "
                    "it on a plain background darker than the paper)")
    return (f"{head}: not checked, not reported missing, so the sheet is not passed (verdict 'incomplete'; its "
            "violations, if any, stand): " + "; ".join(said))


def off_lattice_warning(side_dots: pd.DataFrame, fit, side: str = "", forced_turn: int | None = None) -> str | None:
    """The warning for a side whose detections are left off its lattice beyond :data:`OFF_LATTICE_SHARE` (and
    :data:`OFF_LATTICE_MIN`), with what they may be and what to try; None below. Those in a fourth dot row under
    their line's cells (:data:`FOURTH_ROW_SHARE` of them or more) are said as 8-dot braille's dots 7 and 8.
    `forced_turn`: an orientation given that the sheet contradicts (:func:`_contradicted_turn`): said as its cause."""
    n = len(side_dots)
    off = (side_dots["line"] < 0).to_numpy()
    n_off = int(off.sum())
    if n == 0 or n_off < OFF_LATTICE_MIN or n_off <= OFF_LATTICE_SHARE * n:
        return None
    where = f"{side}: " if side else ""
    head = (f"{where}{n_off} of {n} detections ({n_off / n:.1%}) lie off the braille's lattice: they are not "
            "measured and not checked")
    if forced_turn is not None:  # (new user 26 item 8: "8-dot braille" of an upright sheet read turned by 90 deg)
        return (f"{head}: off the lattice as the orientation given reads it (orientation={forced_turn}, which the "
                "sheet contradicts: the warning above); drop it before reading them as anything else")
    # a fourth row: each off detection's height below the top row of the nearest line above it, in dot pitches
    placed = side_dots[~off]
    pitch_v = float(fit.dot_pitch_v_mm) if np.isfinite(fit.dot_pitch_v_mm) and fit.dot_pitch_v_mm > 0 else np.nan
    if len(placed) and np.isfinite(pitch_v):
        row = ((placed["dot"].to_numpy() - 1) % 3).astype(float)
        tops = (pd.Series(placed["y_mm"].to_numpy() - row * pitch_v).groupby(placed["line"].to_numpy()).median()
                .to_numpy())
        y = side_dots.loc[off, "y_mm"].to_numpy(float)
        rel = (y[:, None] - tops[None, :]) / pitch_v
        rel = np.where(rel > -0.5, rel, np.inf).min(1)  # below the nearest line's top row
        fourth = np.abs(rel - 3) < 0.35
        if fourth.mean() >= FOURTH_ROW_SHARE:
            return (f"{head}: {int(fourth.sum())} of them lie in a fourth dot row under their line's cells, as 8-dot "
                    "braille's dots 7 and 8 do; 8-dot braille is not supported (its cells are read as 6-dot cells and "
                    "dots 7 and 8 are left out): inspect 6-dot braille only, or check dots 7 and 8 by hand")
    return (f"{head}. They may be a second block of text at other pitches, a line of marks on the sheet (pen, "
            "stains, holes: clean the sheet or photograph it without them) or braille at pitches the standard's "
            "lattice does not fit (try another --standard, or a profile with the sheet's pitches); see dots.csv "
            "(reason) for where they are")


def _unsure_clause(info: dict, why: str = "") -> str:
    """'; ' and the sheet finder's doubt (no paper edge: the whole view searched) for a failed inspection's message,
    also kept in the detection's warnings; or ''. A sheet with no lattice is where the advice matters most, and the
    failure's message is all the command line and a batch show of it (session 16's review)."""
    from .dots.diagnose import FILLS_VIEW_CAUSE, OVEREXPOSED_CAUSE

    unsure = info.pop("sheet_unsure", None)
    if not unsure:
        return ""
    info.setdefault("warnings", []).append(unsure)
    # (not where the cause said already says it, nor after an over-exposure, which takes the paper's edge too, nor
    # where every detection read as the other kind: the light or the side is the cause there, and the paper's edge
    # beside the point; a new user's sheet with --light bottom had both)
    return "" if (FILLS_VIEW_CAUSE in why or OVEREXPOSED_CAUSE in why or ONE_KIND_CAUSE in why) else f"; {unsure}"


def _centre_noise_after(diameters, rect, valid, found: pd.DataFrame, *args, **kwargs):
    """:func:`~braillecheck.uncertainty.centre_noise` of `found` once its later diameters (which it reads) are in."""
    if diameters is not None:
        diameters.fill(found, np.arange(len(found)))
    return centre_noise(rect, valid, found, *args, **kwargs)


def _with_noise(frame: pd.DataFrame, noise: pd.DataFrame, at: int) -> pd.DataFrame:
    """`frame` (rows of the detections, by their ``_found_row``) with the centre noise's columns inserted at
    column `at`, ``_found_row`` dropped."""
    rows = frame["_found_row"].to_numpy()
    columns = [c for c in frame.columns if c != "_found_row"]
    joined = frame[columns[:at]].copy()
    for c in noise.columns:
        joined[c] = noise[c].to_numpy()[rows]
    for c in columns[at:]:
        joined[c] = frame[c]
    return joined


#: the distributions whose versions summary.json reads from their installed metadata
METADATA_VERSIONS = ("opencv-python-headless", "scipy", "scikit-image")


def versions_ahead() -> None:
    """Look up the versions of :data:`METADATA_VERSIONS` (importlib.metadata, with the email parser it loads:
    ~30 ms of CPU the first time), e.g. in a thread before the first summary needs them."""
    for dist in METADATA_VERSIONS:
        _v(dist)


@functools.lru_cache(maxsize=None)
def _v(dist: str) -> str | None:
    """An installed distribution's version (once per process: the metadata search takes ms per sheet)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def glass_reading(cue: dict) -> str:
    """What the colour cue read, in words, for the messages."""
    kind = "the other side's pits" if cue["call"] == "pits" else "this side's bumps"
    return (f"its dots are {kind} by the scan's colour, br_even_c {cue['br_even_c']:+.2f}, br_disk "
            f"{cue['br_disk']:+.2f} (pits under {cue['even_c_thresholds'][0]:g} / {cue['disk_thresholds'][0]:g}, "
            f"bumps over {cue['even_c_thresholds'][1]:g} / {cue['disk_thresholds'][1]:g})")


def glass_turned(info: dict, cue: dict) -> None:
    """The detector's notes of a sheet whose light's sign the scan's colour settled: ``light_sign``
    ``"colour"``, ``glass_sign``, ``light`` (the rule), and the guess's warning replaced by one that says
    which cue decided (an empirical one: the user can give the light)."""
    info["light_sign"] = "colour"
    info["glass_sign"] = dict(cue)
    side = cue["light"]
    if cue.get("turned"):
        how = (f"the majority guess ({'pits' if cue['call'] == 'bumps' else 'bumps'} lit from {cue['guess_light']}) "
               f"turned round: inspected as with light={side}")
    else:
        how = f"as the majority guess had them, lit from {side}"
    info["light"] = f"auto, sign from the scan's colour ({cue['call']}): {how}; {info.get('light', '')}"
    warnings = [w for w in info.get("warnings", []) if not w.startswith("the light's sign is a guess")]
    warnings.append(f"the light's sign from the scan's colour: one kind of dot on the sheet; {glass_reading(cue)}: "
                    f"{how}. An empirical cue of flatbed scans on tinted paper: give light={side} to be sure")
    info["warnings"] = warnings


def glass_weak_clause(info: dict) -> None:
    """The guess's warning with why the scan's colour did not settle the sign (``glass_sign.why``)."""
    cue = info.get("glass_sign")
    if info.get("light_sign") != "weak" or not cue or cue.get("call") != "weak" or cue["why"].startswith("not a flat"):
        return  # (a camera view has no glass: nothing to say)
    warnings = info.get("warnings", [])
    for i, w in enumerate(warnings):
        if w.startswith("the light's sign is a guess") and "scan's colour" not in w:
            warnings[i] = f"{w} (the scan's colour did not tell it either: {cue.get('why', 'weak')})"


def user_warnings(summary: dict) -> list[str]:
    """What a user must be told about a sheet's result (the commands print it on stderr, naming the
    input): the scale check, the --px-per-mm auto note and the detector's warnings (the light's
    sign a guess, ...). All of it is in `summary` (``warnings``, ``notes``, ``detection.warnings``)."""
    said = (list(summary.get("warnings", []))
            + [n for n in summary.get("notes", []) if n.startswith("--px-per-mm auto")]
            + list(summary.get("detection", {}).get("warnings", [])))
    return list(dict.fromkeys(said))  # each once (the detector's are in both warnings and detection.warnings)


def inspect_sheet(image, *, calibration=None, px_per_mm=None, dpi=None, standard="marburg-medium",
                  dot_options: DotOptions | None = None, side: str = "recto") -> InspectionResult:
    """Inspect one sheet: ``Inspector(...).inspect(image)``.

    Parameters
    ----------
    image : str, pathlib.Path or numpy.ndarray
        The sheet's photo or scan.
    calibration, px_per_mm, dpi, standard, dot_options, side
        As for :class:`Inspector`.

    Returns
    -------
    InspectionResult
    """
    return Inspector(calibration=calibration, px_per_mm=px_per_mm, dpi=dpi, standard=standard,
                     dot_options=dot_options, side=side).inspect(image)

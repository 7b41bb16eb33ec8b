"""Dot detection as a list of stages: from a rectified (metric) image to dot centres and diameters."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np

from ..background import Background
from ..errors import BrailleCheckError, InspectionFailed
from ..lazy_pandas import pd
from ..lazy_scipy import map_coordinates
from ..options import Detector, DotOptions, DotSettings, Mode
from .base_circle import refine_dots
from .clipped import clipping_warning
from .contrast import local_contrast
from .filters import shrink, shrink_mask
from .light import (
    LOWER_LIGHT,
    TOO_STEEP,
    ink_or_steep_light,
    light_direction,
    steep_light_failed,
    too_steep_for_two_kinds,
)
from .matched import matched_candidates
from .not_braille import (
    PRINT_SHARE,
    UNLIT_SHARE,
    dark_off_dots,
    dark_unlit,
    edge_lines,
    edge_rows,
    print_on_edges,
    sheet_sigma,
    straight_lines,
)
from .peaks import merge_close
from .sheet import find_sheet
from .threshold import threshold_candidates

#: Candidates are found on a copy at this scale (px/mm; the images at or under it as they are);
#: centres and diameters are then refined at full resolution. The dot (1.4 mm) is then 11 px
#: across: DSBI's 200 dpi scans (7.9 px/mm) lose recall at 5.5 px/mm.
DETECT_PX_PER_MM = 8.0
#: the detection copy is cut to the sheet's bounding box with this margin (mm), beyond the reach
#: of every filter and window of the detectors (the contrast is 0 off the sheet): the cost follows
#: the sheet's area, not the frame's
SHEET_BOX_MARGIN_MM = 5.0


def detect_dots(rect: np.ndarray, valid: np.ndarray, px_per_mm: float,
                opts: DotOptions | DotSettings | None = None, sides=("recto", "verso"), return_sheet: bool = False,
                keep: dict | None = None, later: dict | None = None, colour: np.ndarray | None = None,
                ceiling: bool = True):
    """Detect dots in a rectified image (`ceiling`: the centres read below the highlights' clipping level where the
    view's light falls off across it, :func:`~braillecheck.dots.base_circle.clip_ceiling`; not on a scan).

    Parameters
    ----------
    rect : numpy.ndarray
        Rectified grey image, float in [0, 1], on a metric grid.
    valid : numpy.ndarray
        Boolean mask of the pixels that carry image data.
    px_per_mm : float
        Scale of `rect`, pixels per mm.
    opts : DotOptions or DotSettings, optional
        Detection options (parsed here if given as DotOptions).
    sides : sequence of str
        The faces inspected (``recto``, ``verso``): only their dots get the full-resolution
        refinement (diameter, centre offset); the others keep their detection-copy centres and no
        diameter, for overlays (the two sides' dots do not interact after the template fit).
    return_sheet : bool
        Also return the sheet's mask (:func:`~braillecheck.dots.sheet.find_sheet`, `rect`'s shape).
    colour : numpy.ndarray, optional
        The view's colour for the sheet finder (:func:`~braillecheck.pipeline.sheet_colour`; camera views).
    keep : dict, optional
        Filled with the whole frame's local contrast at the detection scale and its sheet mask
        (``small_contrast``, ``small_sheet``: what :func:`braillecheck.uncertainty.centre_noise`
        measures the paper's noise on, without computing them again).
    later : dict, optional
        When given, the diameters are left to be measured later: ``later["diameters"]`` gets a
        :class:`LaterDiameters` whose :meth:`~LaterDiameters.measure` (in another thread, while the lattice is
        fitted to the centres) and :meth:`~LaterDiameters.fill` give the dots' ``diameter_mm``,
        ``clipped_share``, ``clipped_edge_share`` and ``clipped_blind`` and `info`'s blur and clipping notes as
        without it (until then NaN, 0 and False). Nothing else in the table depends on them. ``later["covered"]``
        gets the sheet finder's patches over the paper (:attr:`~braillecheck.dots.sheet.Sheet.covered`), if any.

    Returns
    -------
    dots : pandas.DataFrame
        One row per dot: x_rect_px, y_rect_px (pixel centres at integers), diameter_mm, response
        (signed: > 0 this side's bumps, < 0 the other side's pits or ink), contrast, side
        (``recto`` or ``verso``), lateral_width_mm (the width across the light, NaN for ink).
    info : dict
        How the dots were found (mode, detector, light, candidates...), for the summary.
    sheet : numpy.ndarray
        Only with `return_sheet`: boolean mask of the sheet (inside its margin).
    """
    settings = DotSettings.parse(opts)
    info: dict = {}
    found = find_sheet(rect, valid, px_per_mm, colour=colour)
    sheet = found.mask
    info["sheet_area_share"] = round(np.count_nonzero(sheet) / sheet.size, 4)  # (the mean, without a float pass)
    info["sheet"] = found.info()
    if found.warning:  # warned where it can matter: the pipeline's (Inspector.inspect), once the lattice is fitted
        info["sheet_unsure"] = found.warning
    if found.beside:  # part of the paper perhaps not searched: said wherever the inspection ends
        info.setdefault("warnings", []).append(found.beside)
    if found.cut:  # the braille runs on past the sheet found: said wherever the inspection ends
        info.setdefault("warnings", []).append(found.cut)
    if found.covered and later is not None:  # (said by the pipeline where within the braille's extent they hold no dot)
        later["covered"] = found.covered
    if found.second:  # another sheet (a facing page) with braille in the view, not inspected
        info.setdefault("warnings", []).append(found.second)
    contrast = local_contrast(rect, sheet, px_per_mm, steps=not found.scan)  # (a shadow's edge: camera views)
    # candidates are found on a copy at about DETECT_PX_PER_MM, of the sheet's bounding box
    factor = detection_factor(px_per_mm)
    small_px_per_mm = px_per_mm / factor
    y0, y1, x0, x1 = sheet_box(sheet, SHEET_BOX_MARGIN_MM * px_per_mm, int(factor) if float(factor).is_integer() else 1)
    # (contiguous: at factor 1 the box is a view, which every remap of the patches would copy again)
    small_contrast = np.ascontiguousarray(shrink(contrast[y0:y1, x0:x1], factor))
    small_sheet = shrink_mask(sheet[y0:y1, x0:x1], factor)
    info["detection_px_per_mm"] = float(small_px_per_mm)
    if (y0, x0, y1, x1) == (0, 0) + sheet.shape:  # the straight lines below are sought on the whole frame's copy
        frame_contrast, frame_sheet = small_contrast, small_sheet
    else:
        frame_contrast, frame_sheet = shrink(contrast, factor), shrink_mask(sheet, factor)
    # the long straight lines of contrast (another sheet's edge, a crease) need the image alone: they are
    # sought in a second thread while the dots are detected (OpenCV and numpy's array operations let go
    # of the interpreter's lock: on two cores the two run at once)
    # (with the contrast's noise on the copy, which the print's measures below threshold at as well: computed once)
    lines_found = Background(_lines_and_sigma, frame_contrast, frame_sheet, small_px_per_mm,
                             _seen_paper(rect, frame_sheet, factor))
    try:
        dots = _detect(rect, contrast, sheet, px_per_mm, settings, sides, info, factor, small_px_per_mm,
                       (y0, y1, x0, x1), small_contrast, small_sheet, later, scan=found.scan,
                       ceiling=ceiling and not found.scan)
    finally:
        segments, frame_sigma = lines_found.result()
    # rows of detections along an edge or a crease are not braille: out before the lattice
    on_row, rows = edge_rows(dots, px_per_mm, settings.min_pitch_mm)
    # and detections on a long straight line of contrast, however far apart (another sheet's edge)
    on_line, lines = edge_lines(dots, frame_contrast, frame_sheet, small_px_per_mm, px_per_mm, segments=segments)
    kept_beside = sum(ln.get("kept", 0) for ln in lines)
    lines = [ln for ln in lines if ln["dots"]]
    if kept_beside:  # detections beside such a line that a dot stands out of (a printed rule, a text's baseline)
        info["kept_beside_lines"] = int(kept_beside)
    if keep is not None:
        keep.update(small_contrast=frame_contrast, small_sheet=frame_sheet)
    on_line &= ~on_row
    if on_row.any() or on_line.any():
        info["not_braille"] = {"edge_rows": rows, "edge_lines": lines, "dots": int((on_row | on_line).sum())}
        where = [f"in {len(rows)} row{'s' if len(rows) > 1 else ''}" if rows else "",
                 f"on {len(lines)} line{'s' if len(lines) > 1 else ''}" if lines else ""]
        n_off = int((on_row | on_line).sum())
        info.setdefault("warnings", []).append(
            f"{n_off} detection{'s' if n_off > 1 else ''} {' and '.join(w for w in where if w)} along an edge or a "
            f"crease {'were' if n_off > 1 else 'was'} not taken for braille (see detection.not_braille)")
        dots = dots[~(on_row | on_line)]
    dots = _said_print(dots, info, contrast, frame_contrast, frame_sheet, small_px_per_mm, px_per_mm, settings,
                       frame_sigma, rect=rect, factor=factor)
    weak = info.pop("_weak", None)  # (never in the summary: arrays)
    if keep is not None and weak is not None and info.get("detector") == "matched":
        keep["weak"] = weak
    if later is not None and "diameters" in later:  # which row of the refined dots each detection is
        later["diameters"].rows = dots.index.to_numpy()
    info["dots"] = int(len(dots))
    return (dots.reset_index(drop=True), info, sheet) if return_sheet else (dots.reset_index(drop=True), info)


#: how the print's warning begins (the pipeline takes it back where the dots' own shadows explain the dark area)
PRINT_SAID = "printed ink"
#: print at least this much darker than the paper (its strokes' :data:`~braillecheck.dots.not_braille.UNLIT_PERCENTILE`
#: contrast) is heavy: its strokes are as dark as a dot's shaded half or darker, the paper above a letter is a dot's
#: lit half to the detector and a dot on a stroke loses its highlight (rendered 60 % print, every line, 35-50 deg:
#: 18-22 % recall of the scenes read, up to 900 false violations a sheet; 30 %: 73-95 %): such a sheet is refused
#: with what to try, not measured (dots.detect's print warning, Inspector.inspect)
HEAVY_PRINT_CONTRAST = 0.4
#: or darker than the dots' highlights are bright (the sheet's bright pixels' contrast) by this factor: 30 % print under
#: a 50 deg light (highlights +0.20: ratio 1.4; 73-89 % recall, 60-250 false violations a sheet) is heavy, under
#: 25-35 deg (+0.33-0.34: 0.82-0.85; read whole) it is not, nor 15 % print under 50 deg (0.73)
HEAVY_PRINT_SHARE_OF_LIT = 1.1


#: the dark without a dot's highlight beside it is a clipped glare's, not print's, where at least this share of it has
#: paper at the sensor's white within the highlight's reach (:func:`_said_print`): a dot's highlight there is no
#: brighter than the paper and only its shadow is seen (a sweep: an interpoint sheet under a hot spot 0.7 x the paper's
#: white was refused as printed ink 37 % darker than the paper)
GLARE_UNLIT_SHARE = 0.5
#: what is said of it (the pipeline refuses a heavy one with :data:`GLARE_REFUSAL`)
GLARE_SAID = ("dark marks without a dot's highlight beside them ({unlit:.1f} % of the sheet, {share:.1f} % beside "
              "paper at the sensor's white): the dots' highlights lost in a clipped glare (a lamp's hot spot or "
              "over-exposure), only their shadows seen, not print; dots there may be missed or their side misread: "
              "move the lamp so its reflection leaves the sheet (or light it through a diffuser) or lower the "
              "exposure, and photograph it again (see detection.print)")
GLARE_REFUSAL = ("the dots' highlights are lost in a clipped glare over {unlit:.1f} % of the sheet (dark without a "
                 "highlight beside it, {share:.1f} % beside paper at the sensor's white: a lamp's hot spot or "
                 "over-exposure, not print; see detection.print): only the dots' shadows are seen there, so missing "
                 "dots, their side and false violations cannot be told apart: not inspected. Move the lamp so its "
                 "reflection leaves the sheet (or light it through a diffuser) or lower the exposure, and photograph "
                 "it again")


def _lines_and_sigma(contrast, sheet, contrast_px_per_mm: float, paper=None):
    """:func:`~braillecheck.dots.not_braille.straight_lines` of the detection copy, and the contrast's noise on its
    sheet it thresholds at (:func:`~braillecheck.dots.not_braille.sheet_sigma`, for :func:`_said_print`; on
    `paper`, the sheet's pixels not at the sensor's white, where given: :func:`_seen_paper`)."""
    sigma = sheet_sigma(contrast, sheet if paper is None else paper)
    return straight_lines(contrast, sheet, contrast_px_per_mm, sigma), sigma


#: the paper's noise is measured off the paper at the sensor's white where at least this share of the sheet is at it
#: (a clipped glare: its contrast is 0, no noise, and counted it made the noise of a hot spot 1.2 x white, 40 % of
#: the sheet clipped, read low: the paper's texture elsewhere was 'dark' at 4 sigma, 1.4 % of the sheet, said to be
#: printed ink; DSBI's scans: at most 0.08 % of a page at 254-255, unchanged)
CLIPPED_PAPER_SHARE = 0.01


def _seen_paper(rect: np.ndarray, frame_sheet: np.ndarray, factor: float) -> np.ndarray | None:
    """`frame_sheet` (the detection copy's sheet mask) without its pixels at the sensor's white, where they are
    :data:`CLIPPED_PAPER_SHARE` of it or more; None otherwise (the noise measured on the whole sheet)."""
    from .clipped import CLIP_WHITE_TOL

    n = int(np.count_nonzero(frame_sheet))
    if n < 100 or float(np.max(rect)) < 1 - CLIP_WHITE_TOL:
        return None
    white = shrink((np.asarray(rect) >= 1 - CLIP_WHITE_TOL).astype(np.float32), factor) > 0.5
    if white.shape != frame_sheet.shape:
        return None
    paper = frame_sheet & ~white
    if n - int(np.count_nonzero(paper)) < CLIPPED_PAPER_SHARE * n or np.count_nonzero(paper) < 100:
        return None
    return paper


def _said_print(dots, info: dict, contrast, frame_contrast, frame_sheet, small_px_per_mm: float, px_per_mm: float,
                settings, frame_sigma: float | None = None, rect: np.ndarray | None = None,
                factor: float = 1.0) -> pd.DataFrame:
    """Printed ink on the sheet (a carton's text and rules, :func:`~braillecheck.dots.not_braille.dark_off_dots`):
    said in `info` (``print``) and warned about with what to try; the dots whose base edge it crosses get
    ``print_edge`` True (their diameters are then not a verdict: the pipeline withholds their violations; the
    column only where print is said). `rect` (the rectified image, 1.0 the sensor's white) and `factor` (the frame
    copy's reduction): where dark marks without a highlight beside them are found, they are sought again with the
    pixels at the sensor's white counted as highlights (:func:`~braillecheck.dots.not_braille.dark_unlit`'s
    `white`: a clipped glare hides the dots' highlights). Returns `dots`."""
    share = dark_off_dots(dots, frame_contrast, frame_sheet, small_px_per_mm, px_per_mm,
                          settings.nominal_diameter_mm / 2, frame_sigma)
    light = info.get("light_vector")
    # (and the dark without a highlight beside it: false detections on heavy print's strokes hide it from the above)
    unlit, ink, lit = dark_unlit(frame_contrast, frame_sheet, small_px_per_mm, light,
                                 settings.nominal_diameter_mm / 2, dots, px_per_mm, frame_sigma)
    beside_white = 0.0
    if unlit >= UNLIT_SHARE and rect is not None:
        from .clipped import CLIP_WHITE_TOL

        white = shrink((np.asarray(rect) >= 1 - CLIP_WHITE_TOL).astype(np.float32), factor) > 0
        if white.shape == frame_contrast.shape and white.any():
            beside_white = unlit - dark_unlit(frame_contrast, frame_sheet, small_px_per_mm, light,
                                              settings.nominal_diameter_mm / 2, dots, px_per_mm, frame_sigma,
                                              white=white)[0]
    if share < PRINT_SHARE and unlit < UNLIT_SHARE:
        return dots
    edge = print_on_edges(dots, contrast, px_per_mm, settings.nominal_diameter_mm / 2,
                          np.asarray(light) if light is not None else None)
    dots = dots.assign(print_edge=edge)
    kept = info.get("kept_beside_lines", 0)
    info["print"] = {"dark_share": round(share, 4), "unlit_share": round(unlit, 4), "ink_contrast": round(-ink, 3),
                     "highlight_contrast": round(lit, 3), "dots_on_print": int(edge.sum()),
                     "kept_beside_lines": int(kept)}
    glare = beside_white >= GLARE_UNLIT_SHARE * unlit > 0
    if glare:  # the dark without a highlight is beside paper at the sensor's white: a hot spot's, not ink's
        info["print"]["unlit_beside_white_share"] = round(beside_white, 4)
        info["print"]["glare"] = True  # (no print: braillecheck.worn looks at the weak candidates on sites)
    heavy = unlit >= UNLIT_SHARE and (-ink >= HEAVY_PRINT_CONTRAST or -ink >= HEAVY_PRINT_SHARE_OF_LIT * lit)
    if heavy:  # refused by the pipeline (once the dots' own shadows are ruled out: Inspector.inspect)
        info["print"]["heavy"] = True
    if glare:
        info.setdefault("warnings", []).append(GLARE_SAID.format(share=100 * beside_white, unlit=100 * unlit))
        return dots
    info.setdefault("warnings", []).append(
        f"{PRINT_SAID} (text or rules) or other dark marks (a stain's rim) on the sheet: "
        f"{100 * max(share, unlit):.1f} % of it is dark away from the dots or without a dot's highlight beside it"
        f"{f' (the ink {100 * -ink:.0f} % darker than the paper)' if unlit >= UNLIT_SHARE else ''}, "
        f"{int(edge.sum())} dot{'s' if edge.sum() != 1 else ''} with print across the base edge (see detection.print):"
        " dots on the print may be missed or doubled by its strokes, and their diameters and centres pulled; their "
        "diameters are not a verdict (withheld). To check them, inspect the sheet before printing or a sample "
        "embossed without print, or photograph with the light 25-35 deg above the paper, which sets the dots' "
        "highlights apart from the ink")
    return dots


def _detect(rect, contrast, sheet, px_per_mm, settings, sides, info, factor, small_px_per_mm, box, small_contrast,
            small_sheet, later: dict | None = None, scan: bool = False, ceiling: bool = True) -> pd.DataFrame:
    """:func:`detect_dots` from the detection copy on: the dots before the rules of what is not braille (`scan`:
    the image is the grid, every pixel carries data: the blur is the scanner's, probed as a Gaussian)."""
    y0, y1, x0, x1 = box
    mode = choose_mode(small_contrast[small_sheet][::3] if settings.mode is Mode.AUTO else None, settings.mode)
    if mode is Mode.INK and settings.mode is Mode.AUTO:  # or embossed under a steep light?
        mode = ink_or_steep_light(small_contrast, small_px_per_mm, settings.nominal_diameter_mm, info)
        if "unsure" in info["ink_check"]:  # a label's few dots: said where the user looks
            info.setdefault("warnings", []).append(info["ink_check"]["unsure"])
        if mode is Mode.INK and not settings.light.is_auto:  # a light given: the user takes the dots for embossed
            info.setdefault("warnings", []).append(
                f"the light was given ({settings.light}), but the dots look like ink (dark, the same from every "
                "side: see detection.ink_check): read as ink; if they are embossed, give --embossed (mode='embossed')")
    info["mode"] = mode.value
    steep = too_steep_for_two_kinds(info, settings)
    if steep:  # bumps and pits under a light too steep for their highlight: neither reading holds
        info["refused"] = steep
        raise InspectionFailed(steep)
    detector = choose_detector(settings.detector, mode)
    info["detector"] = detector.value
    light_unit = responses = None
    steep_ink = False  # an embossed sheet under a light too steep for its matched reading, read as ink
    pits_only = tuple(sides) == ("verso",)  # the verso alone inspected: the user says the sheet shows pits
    if mode is not Mode.INK:
        info["light_evidence"] = {}
        light_unit, info["light"], responses = light_direction(small_contrast, small_px_per_mm,
                                                               settings.nominal_diameter_mm, settings.light,
                                                               evidence=info["light_evidence"],
                                                               majority_are_pits=pits_only)
        info["light_vector"] = [float(light_unit[0]), float(light_unit[1])]
        off_deg = info["light_evidence"].get("given_contradicted_deg")
        if off_deg is not None:  # said where the user looks, not only in summary.json
            info.setdefault("warnings", []).append(
                f"the light was given as {settings.light}, but the dots' highlights and shadows lie on another "
                f"axis ({off_deg:.0f} deg away; 20 deg allowed): measured with the light as given; check light= "
                "(or leave it auto)")
    if detector is Detector.MATCHED:
        to_small = lambda xy: (np.asarray(xy, float) - (factor - 1) / 2 - np.array([x0, y0])) / factor  # noqa: E731
        small_settings = settings if settings.weak_sites_px is None else dataclasses.replace(
            settings, weak_sites_px=to_small(settings.weak_sites_px))  # (braillecheck.worn's sites, as detected)
        seeds, response, light_unit = matched_candidates(small_contrast, small_sheet, small_px_per_mm, light_unit,
                                                         responses, small_settings, info)
        weak = info.pop("_weak", None)  # the candidates under min_strength, for braillecheck.worn: full resolution
        if weak is not None:
            info["_weak"] = dict(weak, xy_px=weak["xy_px"] * factor + (factor - 1) / 2 + np.array([x0, y0]),
                                 factor=factor)
        steep_ink = steep_light_failed(info, response, settings, pits_only)
        if steep_ink:  # ink after all: the sheet is read by its dark marks, the dots' shaded walls
            mode, detector, light_unit, responses = Mode.INK, Detector.THRESHOLD, None, None
            info.update(mode=mode.value, detector=detector.value)
            if TOO_STEEP in info["ink_check"]["read_as"]:
                info.setdefault("warnings", []).append(
                    "the light is too steep for the dots' highlight (an embossed reading kept too few of the sheet's "
                    "dark marks: see detection.ink_check): read as ink, by each dot's shaded wall, which does not "
                    f"tell bumps from pits; to read the dots' relief, {LOWER_LIGHT}")
        else:
            _warn_weak_sign(info, settings, pits_only)
    if detector is not Detector.MATCHED:
        seeds, response, info["candidates"] = threshold_candidates(rect[y0:y1, x0:x1], small_contrast, small_sheet,
                                                                   factor, small_px_per_mm, settings,
                                                                   mode is Mode.INK, light_unit, responses)
    # detection copy -> full-resolution pixel centres
    seeds = seeds * factor + (factor - 1) / 2 + np.array([x0, y0], np.float64)
    inspected = _inspected(response, mode, sides, len(seeds))
    others_px, others_response = seeds[~inspected], (response[~inspected] if response is not None else None)
    response = response[inspected] if response is not None else None
    peak_px = seeds[inspected] if detector is Detector.MATCHED and len(seeds) else None
    lateral: dict = {}
    clipped: dict = {}
    radii_later: dict | None = {} if later is not None else None
    circles: dict = {}
    # (the PSF is fitted to an embossed dot's base edge, a ramp-and-step: on a scan's fixed optics, and on ink
    # dots, whose edge is a plain step that the model's ramp takes for a 0.11 mm defocus, the Gaussian probe)
    centres, radii, kept = refine_dots(contrast, seeds[inspected], response, light_unit, px_per_mm,
                                       settings.nominal_diameter_mm, settings.min_dot_mm, peak_px,
                                       centre_from_peak=settings.centre.value == "peak",
                                       blur=info.setdefault("blur", {}), lateral=lateral,
                                       image=rect if mode is not Mode.INK else None, clipped=clipped,
                                       later=radii_later, measure_psf=not scan and mode is not Mode.INK,
                                       ceiling=ceiling, circles=circles)
    if circles:  # tall domes: the bumps' circles left out more of their shadow side (base_circle.shadow_sector_deg)
        info["base_circles"] = circles
    if radii_later is not None:  # the radii, the clipped shares and their notes come later (LaterDiameters)
        later["diameters"] = LaterDiameters(radii_later["radii"], clipped, info, len(centres), px_per_mm)
        later["diameters"].begin()  # (measured from now on, beside the rest of the detection)
        share = edge_share = np.zeros(len(centres))
        blind = np.zeros(len(centres), bool)
    else:
        share, edge_share, blind = _clipped_notes(clipped, info, len(centres))
    # the side from the seed: the filter's peak is where its sign is clearest
    response = response[kept] if response is not None else -np.ones(len(centres))
    width = lateral.get("width_px", np.full(len(centres), np.nan))
    circle = lateral.get("circle_px", np.full((len(centres), 2), np.nan))
    circle_along = lateral.get("circle_along_px", np.full((len(centres), 2), np.nan))
    if len(others_px):
        centres = np.concatenate([centres, others_px])
        radii = np.concatenate([radii, np.full(len(others_px), np.nan)])
        response = np.concatenate([response, others_response])
        width = np.concatenate([width, np.full(len(others_px), np.nan)])
        circle = np.concatenate([circle, np.full((len(others_px), 2), np.nan)])
        circle_along = np.concatenate([circle_along, np.full((len(others_px), 2), np.nan)])
        share = np.concatenate([share, np.zeros(len(others_px))])
        edge_share = np.concatenate([edge_share, np.zeros(len(others_px))])
        blind = np.concatenate([blind, np.zeros(len(others_px), bool)])
    dots = dot_table(centres, radii, response, contrast, px_per_mm, mode)
    if mode is Mode.INK and pits_only and steep_ink:  # the user says the sheet shows pits: its dark marks are theirs
        dots["side"] = "verso"
    dots["lateral_width_mm"] = width / px_per_mm  # across the light (dots.lean's size cue); NaN for ink
    # the base circle's centre of a matched dot (its centre is the template peak's): dots.lean's blend
    dots["x_circle_px"], dots["y_circle_px"] = circle[:, 0], circle[:, 1]
    # its circle with the along-light centre off the edge less its weak wall (base_circle.shadow_side_circles)
    dots["x_circle_along_px"], dots["y_circle_along_px"] = circle_along[:, 0], circle_along[:, 1]
    dots["clipped_share"] = share  # edge rays blinded by clipping (dots.clipped; uncertainty widens with it)
    dots["clipped_edge_share"] = edge_share  # edge rays whose lit facet clips at white (dots.clipped.withhold_large)
    dots["clipped_blind"] = blind  # remeasured from every ray, its lit side blinded (uncertainty.DIAMETER_BLIND_MM)
    # two detections of one side closer than a dot's diameter overlap on paper: one dot (and, under a
    # light as low as 17 deg on a sheet curled away from it, the far end of its long shadow, 1.1 mm off)
    return merge_close(dots, px_per_mm * max(settings.min_pitch_mm * 0.5, settings.nominal_diameter_mm))


def _clipped_notes(clipped: dict, info: dict, n_dots: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The refined dots' clipped shares, edge shares and blind remeasures out of `clipped`; its notes and warning
    into `info`."""
    share = clipped.pop("share", np.zeros(n_dots))
    edge_share = clipped.pop("edge_share", np.zeros(n_dots))
    blind = clipped.pop("blind_remeasured", np.zeros(n_dots, bool))
    if clipped:
        info["clipped"] = clipped
        over = clipping_warning(clipped, n_dots)
        if over:
            info.setdefault("warnings", []).append(over)
    return share, edge_share, blind


class LaterDiameters:
    """The dots' diameters (the blur probe's correction, the clip-aware radii: about a tenth of a DSBI page's
    main-thread CPU) measured after the detection returned, so that they can be measured in a second thread
    while the lattice is fitted to the centres (:func:`detect_dots`'s `later`). The same numbers, columns and
    notes as measured in turn: :meth:`fill` puts the columns in the rows they would have been in, and `info`'s
    keys and warnings where they would have been inserted."""

    def __init__(self, radii_fn, clipped: dict, info: dict, n_refined: int, px_per_mm: float):
        self._radii_fn, self._clipped, self._n, self._px_per_mm = radii_fn, clipped, n_refined, px_per_mm
        self._keys_at = list(info)  # the notes as they were when the radii would have been measured
        self._warnings_at = len(info.get("warnings", []))
        self._lock = threading.Lock()
        self._done = None
        self.rows = None  # each detection's row of the refined dots (>= n_refined: not refined); set by detect_dots

    def begin(self) -> None:
        """Start :meth:`measure` in a thread of its own now (its first caller then waits for it, or takes its
        result): a DSBI page's diameters, about 45 ms of CPU, run beside the detection's last steps (the rules of
        what is not braille, the print, the light's elevation) instead of first in the centre noise's thread,
        which the lattice's fit then waited for (benchmarks/README.md, "Session 20, a DSBI page")."""
        if self._done is None:
            Background(self.measure)

    def measure(self):
        """Measure the radii (once; a second call, from any thread, waits for the first and returns its result):
        (radii px of the refined dots, clipped share, clipped edge share)."""
        with self._lock:
            if self._done is None:
                radii = self._radii_fn()
                share = self._clipped.pop("share", np.zeros(self._n))
                edge_share = self._clipped.pop("edge_share", np.zeros(self._n))
                blind = self._clipped.pop("blind_remeasured", np.zeros(self._n, bool))
                self._done = (radii, share, edge_share, blind)
            return self._done

    def columns(self, rows: np.ndarray) -> dict:
        """The dots' diameter_mm, clipped_share, clipped_edge_share and clipped_blind columns, for detections `rows`
        (the detection table's row numbers)."""
        radii, share, edge_share, blind = self.measure()
        r = self.rows[np.asarray(rows, int)]
        refined = r < self._n
        at = np.where(refined, r, 0)
        return {"diameter_mm": np.where(refined, radii[at] * 2 / self._px_per_mm, np.nan) if self._n else
                np.full(len(r), np.nan),
                "clipped_share": np.where(refined, share[at], 0.0) if self._n else np.zeros(len(r)),
                "clipped_edge_share": np.where(refined, edge_share[at], 0.0) if self._n else np.zeros(len(r)),
                "clipped_blind": np.where(refined, blind[at], False) if self._n else np.zeros(len(r), bool)}

    def fill(self, frame: pd.DataFrame, rows: np.ndarray) -> None:
        """Put the columns into `frame` (in place), whose rows are the detections `rows`."""
        for c, v in self.columns(rows).items():
            frame[c] = v

    def fill_info(self, info: dict) -> None:
        """The clipping's notes and warning into `info`, where they would have been inserted (once)."""
        self.measure()
        if self._clipped is None or getattr(self, "_info_done", False):
            return
        self._info_done = True
        if not self._clipped:
            return
        after = [k for k in info if k not in self._keys_at]
        warnings = list(info.get("warnings", []))
        over = clipping_warning(self._clipped, self._n)
        if over:
            warnings.insert(self._warnings_at, over)
        order = [k for k in self._keys_at if k in info] + ["clipped"]
        if over and "warnings" not in order:
            order.append("warnings")
        order += [k for k in after if k not in order]
        values = dict(info, clipped=self._clipped)
        if over:
            values["warnings"] = warnings
        info.clear()
        info.update((k, values[k]) for k in order)


def detection_factor(px_per_mm: float) -> float:
    """The reduction from `px_per_mm` to the detection copy's scale, :data:`DETECT_PX_PER_MM`.

    Any factor >= 1 (an integer one averages whole blocks); 1, the image itself, at or under that
    scale.
    """
    return max(1.0, px_per_mm / DETECT_PX_PER_MM)


def sheet_box(sheet: np.ndarray, margin_px: float, step: int) -> tuple[int, int, int, int]:
    """The rows y0:y1 and columns x0:x1 of the sheet's bounding box with `margin_px` all round, in the image.

    The box starts on a multiple of `step` (the detection copy's reduction factor), so that its
    reduced copy has the same pixels as the whole frame's. The whole frame when there is no sheet.
    """
    rows, cols = np.flatnonzero(sheet.any(axis=1)), np.flatnonzero(sheet.any(axis=0))
    if not len(rows):
        return 0, sheet.shape[0], 0, sheet.shape[1]
    m = int(np.ceil(margin_px))
    y0, x0 = max(0, rows[0] - m) // step * step, max(0, cols[0] - m) // step * step
    return int(y0), int(min(sheet.shape[0], rows[-1] + 1 + m)), int(x0), int(min(sheet.shape[1], cols[-1] + 1 + m))


def _warn_weak_sign(info: dict, settings: DotSettings, pits_only: bool = False) -> None:
    """A warning when the light's sign (bump or pit) was decided by the majority rule alone.

    A sheet with one kind of dot does not tell bumps lit from one side from pits lit from the
    other (no cue measured on the templates separates them on DSBI's scans or on rendered sheets:
    see benchmarks/README.md); its dots are then taken for this side's bumps, or for the other
    side's pits where the verso alone is inspected (`pits_only`).
    """
    if not settings.light.is_auto or "majority" not in str(info.get("light", "")):
        return
    info["light_sign"] = "weak"
    if pits_only:
        info.setdefault("warnings", []).append(
            "the light's sign is a guess (one kind of dot on the sheet, taken for the other side's pits as the "
            "verso alone is inspected): if these are bumps, inspect the recto; give the light's side to be sure, "
            "e.g. light=top (top, bottom, left, right, or an angle in degrees)")
        return
    info.setdefault("warnings", []).append(
        "the light's sign is a guess (one kind of dot on the sheet, taken for this side's bumps): if these are "
        "the pits of a sheet seen from its back, inspect them as its verso, side='verso'; if the light comes from "
        "the other side, give the light's side, e.g. light=bottom (top, bottom, left, right, or an angle in degrees)")


def choose_mode(contrast_sample: np.ndarray, mode: Mode) -> Mode:
    """Ink or embossed: a sheet whose darkest contrast is over 3 times its brightest is ink.

    `contrast_sample`: local contrast values on the sheet (any subsample; not needed for a given mode,
    which is kept).
    """
    if mode is not Mode.AUTO:
        return mode
    hi = float(np.percentile(contrast_sample, 99.95)) if contrast_sample.size else 0.0
    lo = float(np.percentile(contrast_sample, 0.05)) if contrast_sample.size else 0.0
    return Mode.INK if -lo > 3.0 * max(hi, 1e-6) else Mode.EMBOSSED


def choose_detector(detector: Detector, mode: Mode) -> Detector:
    """The threshold detector for ink, the matched one for embossed dots; a given one is kept.

    Raises BrailleCheckError for the matched detector on ink (it needs highlight and shadow).
    """
    if detector is Detector.AUTO:
        return Detector.THRESHOLD if mode is Mode.INK else Detector.MATCHED
    if detector is Detector.MATCHED and mode is Mode.INK:
        raise BrailleCheckError("the matched detector finds embossed dots by their highlight and shadow; "
                                "ink dots have neither: use detector='threshold' (or 'auto')", param="detector")
    return detector


def _inspected(response, mode: Mode, sides, n: int) -> np.ndarray:
    """Which detections belong to the inspected sides (all of them for ink or both sides)."""
    if response is not None and mode is not Mode.INK and set(sides) != {"recto", "verso"}:
        return (response >= 0) if "recto" in sides else (response < 0)
    return np.ones(n, bool)


def dot_table(centres_px: np.ndarray, radii_px: np.ndarray, response: np.ndarray, contrast: np.ndarray,
              px_per_mm: float, mode: Mode) -> pd.DataFrame:
    """The detections as a table (see :func:`detect_dots`); the contrast is sampled at each centre."""
    sampled = (map_coordinates(contrast, [centres_px[:, 1], centres_px[:, 0]], order=1) if len(centres_px)
               else np.zeros(0))
    dots = pd.DataFrame({
        "x_rect_px": centres_px[:, 0], "y_rect_px": centres_px[:, 1],
        "diameter_mm": radii_px * 2 / px_per_mm,
        "response": response, "contrast": sampled,
    })
    dots["side"] = np.where((dots["response"] >= 0) | (mode is Mode.INK), "recto", "verso")
    return dots

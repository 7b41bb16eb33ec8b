"""Why nothing braille-like was found: the cause, from what detection saw, and what to try.

When a sheet yields no braille lattice, the lattice's own message ("the dots do not form a braille
lattice") names the symptom. :func:`explain_failure` adds the most likely cause, in this order:

0. over-exposed: a large share of the view at the sensor's white (:data:`OVEREXPOSED_SHARE`);
1. no sheet: no bright, smooth region of sheet size in the view (:mod:`.sheet`);
2. not a sheet: the region taken for the paper is far from sheet-shaped (:data:`MIN_SOLIDITY`) or
   darker than what lies around it (a calibration board, a printed picture, a photo of a scene);
3. no dots or no raking light: too few light-and-shadow responses for a braille page (a blank sheet, or
   dots under flat light), or the dots' responses share no direction
   (:data:`MIN_AXIS_COHERENCE`; flat, diffuse or overhead light leaves embossed dots without the
   highlight and shadow the detector looks for);
4. no sheet edge: in a camera view, the region taken for the sheet fills the view (paper and table
   alike in brightness, or the sheet not told from it);
5. scale far off: the detections' typical spacing is far from any braille dot pitch (a wrong
   ``dpi`` / ``px_per_mm`` or calibration);
6. otherwise the sheet and light look right, and what is left is said with the options to try.
"""

from __future__ import annotations

import numpy as np

from ..lazy_scipy import cKDTree

#: the light's evidence: below this coherence of the response directions (0 uniform, 1 all on one axis)
#: the dots have no common light direction
MIN_AXIS_COHERENCE = 0.35
#: fewer strong light-and-shadow responses than this on a sheet (a braille page has hundreds of
#: dots) are no evidence of raking light, whatever their coherence
MIN_LIGHT_PEAKS = 20
#: an image whose brightness (0.5-99.5 % percentiles, 0-1 scale) spreads less than this is blank: a
#: dot's highlight and shadow alone are several per cent of the paper's brightness
BLANK_SPREAD = 0.01
#: a sheet's area over its convex hull's: a page, also curled, torn at a corner or cut by the view's
#: edge, is nearly convex (0.9 or more); under this the bright region found is no sheet of paper
MIN_SOLIDITY = 0.75
#: a camera view (not a scan) whose sheet region covers this share of it has no paper edge found in it
FILLS_VIEW_SHARE = 0.98
#: the start of that cause's sentence
FILLS_VIEW_CAUSE = "no sheet found: no edge of the paper was found in the view"
#: a view with this share of its pixels at the sensor's white is over-exposed: the paper itself is clipped (a
#: sheet exposed right keeps its paper below white; a hot spot's glare clips a few per cent), and its dots'
#: highlights cannot show above it
OVEREXPOSED_SHARE = 0.25
#: the start of that cause's sentence
OVEREXPOSED_CAUSE = "over-exposed: "


def explain_failure(info: dict, dots_xy_mm: np.ndarray | None, dot_pitch_mm: tuple) -> str:
    """A sentence with the cause of a failed inspection and what to try ('' when none is clear).

    Parameters
    ----------
    info : dict
        Detection notes (:func:`~braillecheck.dots.detect.detect_dots`'s second return).
    dots_xy_mm : numpy.ndarray or None
        (N, 2) detections on the plane, mm.
    dot_pitch_mm : tuple
        (smallest, largest) dot pitch of any braille standard, mm.
    """
    spread = info.get("brightness_spread")
    if spread is not None and spread < BLANK_SPREAD:
        return (f"the image is blank: its brightness varies by {spread * 100:.1f} % of full scale "
                f"({BLANK_SPREAD * 100:g} % or more for a sheet with dots): is it the right file, exposed right?")
    white = info.get("white_share")
    sheet = info.get("sheet") or {}
    if white is not None and white >= OVEREXPOSED_SHARE:
        what = ("lower the scanner's brightness (or set its white point above the paper's) and scan it again"
                if sheet.get("scan") else "lower the exposure (or the light) and photograph it again")
        return (f"{OVEREXPOSED_CAUSE}{white * 100:.0f} % of the view is at the sensor's white "
                f"({OVEREXPOSED_SHARE * 100:.0f} % or more: the paper clipped, its dots' highlights lost): {what}")
    far_off = _scale_far_off(dots_xy_mm, dot_pitch_mm)
    calibrated = info.get("calibration_view") or {}
    # (a calibration of the wrong board square, 25 for 12 mm: the view 2x its size in mm; a new user was told only of
    # the paper's edge)
    calibration_scale = ""
    if far_off and calibrated.get("square_mm"):  # the square the calibration was made with, to check against the board
        far_off += f": it was made with squares of {calibrated['square_mm']:g} mm; are the board's that size?"
    if calibrated.get("view_mm"):
        (w_mm, h_mm), square = calibrated["view_mm"], calibrated.get("square_mm")
        board = f" (its board's squares {square:g} mm)" if square else ""
        calibration_scale = (f"; at the calibration's scale{board} the view is {w_mm:.0f} x {h_mm:.0f} mm: if the "
                             "sheet and what lies around it are not that size, the calibration's scale is wrong: "
                             "calibrate again with --square the board's square as measured, in mm")
    scale_clause = f"; {far_off}" if far_off else calibration_scale  # (the scale's doubt, for the sheet's messages)
    if sheet and not sheet.get("found", True):
        scale = scale_clause
        if info.get("scale_given") and info.get("view_mm"):  # a scale given as a number: the view's size at it
            (param, value), (w_mm, h_mm) = info["scale_given"], info["view_mm"]
            scale = (f"; at {param}={value:g} the image is {w_mm:.0f} x {h_mm:.0f} mm: if the sheet is not that "
                     f"size, check {param}")
        return (f"no sheet found ({sheet.get('why', 'no bright paper region')}){scale}: photograph the whole sheet, "
                "in focus, on a plain background darker than the paper")
    if sheet and sheet.get("found", True):
        odd = []
        if sheet.get("solidity", 1.0) < MIN_SOLIDITY:
            odd.append(f"is not sheet-shaped (it fills {sheet['solidity'] * 100:.0f} % of its convex hull; a page "
                       f"{MIN_SOLIDITY * 100:.0f} % or more)")
        bg = sheet.get("background_level")
        if bg is not None and sheet.get("paper_level", 1.0) < bg:
            odd.append(f"is darker than what lies around it ({sheet['paper_level']:.2f} against {bg:.2f})")
        if odd:
            return (f"no braille sheet: the region taken for the paper {' and '.join(odd)}: is this a braille "
                    "sheet? (a calibration board, a printed picture or a photo of a scene have no braille "
                    "lattice); photograph the whole sheet on a plain background darker than the paper")
    evidence = info.get("light_evidence") or {}
    if info.get("mode") != "ink" and evidence and evidence.get("peaks", MIN_LIGHT_PEAKS) < MIN_LIGHT_PEAKS:
        # a blank sheet shows no highlight-and-shadow pairs either: both causes are named, the sheet's first
        # (and a label of a few dots, well lit, shows as few: a sweep's 4-dot label was told only of the light)
        return (f"no dots, too few, or no raking light: only {evidence['peaks']} spots on the sheet show a highlight "
                f"beside a shadow ({MIN_LIGHT_PEAKS} needed): is there braille on this sheet? A label of fewer dots "
                "is too small for the light and the lattice to be told from it; else it is lit flat, "
                "diffusely or from overhead: light it from one side at a low angle (15-45 deg above the paper), or "
                "for ink dots give mode='ink'")
    if info.get("mode") != "ink" and evidence and evidence.get("coherence", 1.0) < MIN_AXIS_COHERENCE:
        return (f"no raking light: the dots' highlights and shadows share no direction (coherence "
                f"{evidence['coherence']:.2f}, {MIN_AXIS_COHERENCE} needed), as under flat, diffuse or overhead "
                "light: light the sheet from one side at a low angle (15-45 deg above the paper), or for ink "
                "dots give mode='ink'")
    if (sheet.get("found", False) and not sheet.get("scan") and sheet.get("background_level", 0.0) is None
            and sheet.get("share", 0.0) >= FILLS_VIEW_SHARE):
        return (f"{FILLS_VIEW_CAUSE} (the region taken for the sheet fills "
                f"{sheet['share'] * 100:.0f} % of it), so what lies around the paper was inspected too: if the paper "
                "does not fill the view, its edge is too faint against the table (paper and table alike in "
                "brightness): photograph the whole sheet on a plain background much darker (or much lighter) than "
                f"the paper{scale_clause}")
    return far_off


#: the words a refusal's cause begins with where the detections' spacing says the scale is far off
SCALE_FAR_OFF = "scale far off"


def typical_spacing_mm(xy_mm: np.ndarray) -> float:
    """The detections' typical spacing: the median distance to each one's nearest neighbour (mm, as `xy_mm`)."""
    d, _ = cKDTree(xy_mm).query(xy_mm, k=2)
    return float(np.median(d[:, 1]))


def _scale_far_off(dots_xy_mm, dot_pitch_mm) -> str:
    """'scale far off: ...' where 12 or more detections are typically far from any braille dot pitch apart, or ''."""
    if dots_xy_mm is None or len(dots_xy_mm) < 12:
        return ""
    spacing_mm = typical_spacing_mm(dots_xy_mm)
    lo, hi = dot_pitch_mm
    if 0.7 * lo <= spacing_mm <= 1.4 * hi:
        return ""
    return (f"{SCALE_FAR_OFF}: the detections are typically {spacing_mm:.2f} mm apart, braille dots "
            f"{lo:g}-{hi:g} mm: check the dpi / px_per_mm (--dpi, --px-per-mm) or the "
            "calibration's plane and square size (calibrate's --square)")

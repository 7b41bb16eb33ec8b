"""Scale sanity check on every sheet: is the calibration for this camera and set-up?

A wrong calibration (another camera at the same resolution, a moved camera, the sheet
not where the reference board lay) scales the sheet wrongly, often differently across
and down. Every pitch then fails its tolerance and the printer gets the blame. Two
checks on the sheet's own median pitches catch it:

* the dot pitch across (dots 1-4) against the dot pitch down (dots 1-2): every braille
  standard has one dot pitch for both;
* every median pitch (dot across, dot down, cell, line) against the standard's tolerance: a median
  outside the tolerance and more than `SCALE_CHECK_PCT` from the nominal.

A sheet off by more than that gets a warning (it is not a violation: a sheet may really be
printed to another scale, or to another standard). A median inside its tolerance is no sign of a
wrong scale, however far from the nominal the tolerance reaches (ADA's cell pitch, 6.121-7.620 mm,
is 11 % either side of its nominal); a scale error small enough to keep every kind inside still shows
as every kind off alike (UNIFORM_PCT).
"""

from __future__ import annotations

import numpy as np

from .lazy_pandas import pd

#: Largest deviation (per cent) of a median pitch from the nominal (for a median outside its
#: tolerance: inside it no deviation is warned), or of the across / down dot pitch ratio from 1,
#: that passes without a warning. Chosen from measurement
#: (benchmarks/bench_scale_check.py): right scales stay within 2.4 % on DSBI's real
#: Marburg-sized scans (OPD, SYF; the across / down ratio of SYF+4 is the largest) and
#: within 0.1 % on synthetic sheets, while the wrong-camera case is off by 20 % or more.
#: A scale error under 3 % (a forgotten 2.8 mm plane offset is 1.1 %) cannot be told
#: from the print this way.
SCALE_CHECK_PCT = 3.0

#: A smaller scale error shows as every median pitch off from the nominal ALIKE: from UNIFORM_PCT, the
#: kinds (at least three, the cell and line pitches among them) all of one sign and within UNIFORM_SPREAD_PCT of
#: each other, the sheet gets a warning too (sweep 22: a sheet lifted 3.5-5 mm off the reference board's plane,
#: +1.4-2.0 %; a zoom of +1.5 %; a board square told 12.25 for 12 mm, +2.1 %: the four kinds within 0.1 % of each
#: other, and silent). An embosser's pitches come from separate mechanisms (the head's pins across, the paper
#: feed down, the head's steps, the line feed) and another standard's differ kind by kind (e.g. 2.5 / 6.0 / 10.0
#: against 2.34 / 6.2 / 10.0 mm); only a scaled print (an ink print fitted to the page) scales them all alike.
UNIFORM_PCT = 1.0
UNIFORM_SPREAD_PCT = 0.4
#: an inch-based embosser's pitches (0.1 / 0.24 / 0.4 in) against 2.5 / 6 / 10 mm: +1.6 % alike, named first
#: (review 22: such a sheet, inside marburg-medium's tolerances, was told "an embosser's pitches seldom do")
INCH_PCT = (25.4 / 25.0 - 1) * 100

_KINDS = {"dot_horizontal": "dot_pitch_mm", "dot_vertical": "dot_pitch_mm", "cell": "cell_pitch_mm",
          "line": "line_pitch_mm"}
_LABEL = {"dot_horizontal": "dot pitch across", "dot_vertical": "dot pitch down", "cell": "cell pitch",
          "line": "line pitch"}
#: fewest measurements of a kind for its median to count
MIN_N = 5


#: a flatbed scanner's usual resolutions (dpi): the one a scan's pitches point to is named in the scale warning
COMMON_DPI = (75, 100, 150, 200, 240, 300, 400, 600, 720, 800, 1200, 1600, 2400)
#: a resolution the pitches point to within this share of a common one is named as that one (else as read)
COMMON_DPI_PCT = 2.0


def nearest_common_dpi(dpi: float) -> int | None:
    """The scanner's usual resolution (:data:`COMMON_DPI`) within COMMON_DPI_PCT of `dpi`, or None."""
    near = min(COMMON_DPI, key=lambda c: abs(c / dpi - 1))
    return near if abs(near / dpi - 1) * 100 <= COMMON_DPI_PCT else None


def _resolution_hint(dev: dict, px_per_mm: float | None) -> str:
    """On a scan given a scale (`px_per_mm`) whose pitches are all off alike (the same sign, within a tenth of their
    median, or UNIFORM_SPREAD_PCT): the resolution they point to, to try (new user 23: --dpi 300 or 150 on a 200 dpi
    scan was told to check the resolution, not which); else ''."""
    d = np.array(list(dev.values()), float)
    if px_per_mm is None or len(d) < 2 or not (np.all(d > 0) or np.all(d < 0)):
        return ""
    mid = float(np.median(d))
    if float(d.max() - d.min()) > max(UNIFORM_SPREAD_PCT, 0.1 * abs(mid)):
        return ""
    ppm = px_per_mm * (1 + mid / 100)  # the measured mm are px / px_per_mm: the sheet's px per nominal mm
    dpi = ppm * 25.4
    near = min(COMMON_DPI, key=lambda c: abs(c / dpi - 1))
    if abs(near / (px_per_mm * 25.4) - 1) * 100 <= COMMON_DPI_PCT:  # (the resolution given: not the scale's error)
        return ""
    common = nearest_common_dpi(dpi)
    # (a condition, not an order: a sheet embossed 20 % large and scanned at the 200 dpi given points to 240 dpi, and
    # --dpi 240 would pass it; review 24)
    given = f"{px_per_mm * 25.4:.0f} dpi ({px_per_mm:.2f} px/mm)"
    size = (f"; if it was scanned at the {px_per_mm * 25.4:.0f} dpi given, the braille itself is {abs(mid):.0f} % "
            f"{'larger' if mid > 0 else 'smaller'} than the standard's")
    if common is not None:
        return (f" The pitches point to {near} dpi ({near / 25.4:.2f} px/mm; {dpi:.0f} dpi as read) against the "
                f"{given} given: if the scan was made at {near} dpi, give --dpi {near}{size}.")
    return (f" The pitches point to about {dpi:.0f} dpi ({ppm:.2f} px/mm) against the {given} given: if that is the "
            f"scan's resolution, give --px-per-mm {ppm:.2f}{size}.")


#: the kinds' scales (their medians over their nominals) within this share of each other: the sheet's pitches are
#: read right and only their scale is off, so the scale the sheet reads at is said from its dot pitch (as
#: --px-per-mm auto reads it); further apart (M+5 told 600 dpi at 200: dot pitch -13 %, line pitch -27 %) the
#: pipeline decides: from the dot pitch still where the dots lie on the lattice (DSBI's pages at their 200 dpi: another
#: standard's proportions), else read again at the sheet's own scale (:func:`reads_at`)
KINDS_AGREE_PCT = 8.0


def dot_pitch_scale(dev: dict, agree_pct: float | None = KINDS_AGREE_PCT) -> float | None:
    """The sheet's scale over the scale given, from its dot pitch's median (across and down), where every kind's median
    agrees with it within `agree_pct` (the pitches read right, their scale off; None: not asked); else None."""
    dots = [dev[k] for k in ("dot_horizontal", "dot_vertical") if k in dev]
    if not dots or len(dev) < 2:
        return None
    scales = np.array([1 + d / 100 for d in dev.values()])
    ratio = 1 + float(np.mean(dots)) / 100
    return ratio if agree_pct is None or float(np.abs(scales / ratio - 1).max()) * 100 <= agree_pct else None


def is_given_scale(px_per_mm_read: float, px_per_mm_given: float) -> bool:
    """Whether a scale read from the sheet names the resolution given: it lies within COMMON_DPI_PCT of it (the
    reading's own uncertainty: new user 27, DSBI's math+2 at 200 dpi given --dpi 220 read at 219 dpi, 1.00 times the
    scale given, was told "try --dpi 219" and its violations marked at a doubtful scale, 220 dpi being no scanner's
    usual resolution), or the scanner's usual one nearest to it is the one given, within COMMON_DPI_PCT: then the
    pitches' error is not the scale's."""
    if abs(px_per_mm_read / px_per_mm_given - 1) * 100 <= COMMON_DPI_PCT:
        return True
    dpi = px_per_mm_read * 25.4
    near = min(COMMON_DPI, key=lambda c: abs(c / dpi - 1))
    return abs(near / (px_per_mm_given * 25.4) - 1) * 100 <= COMMON_DPI_PCT


#: braille's standards differ in their dot pitch by up to about this share of each other (2.0-2.9 mm; the bundled
#: profiles' 2.34-2.5 mm): a usual resolution given, a scale read within it is likelier another standard's braille than
#: a wrong resolution (:func:`reads_at`)
STANDARDS_SPREAD = 0.2


def scale_doubt(px_per_mm_read: float, given: tuple) -> str:
    """What a scale read from the sheet (`px_per_mm_read`) says of the scale `given` (('dpi' or 'px_per_mm', value)):
    'standard' (a usual resolution given, none read, within :data:`STANDARDS_SPREAD`: the sheet is likelier made to
    another standard, the scale right), 'either' (within the spread otherwise: another standard, or the scale off,
    cannot be told apart: a scan at 254 dpi read at 278) or 'scale' (beyond the spread: the scale given is off)."""
    param, value = given[0], float(given[1])
    given_ppm = value / 25.4 if param == "dpi" else value
    if abs(px_per_mm_read / given_ppm - 1) > STANDARDS_SPREAD + 1e-9:
        return "scale"
    if (param == "dpi" and value == round(value) and nearest_common_dpi(px_per_mm_read * 25.4) is None
            and nearest_common_dpi(value) == value):
        return "standard"
    return "either"


def reads_at(px_per_mm_read: float, given: tuple, profile_name: str) -> str:
    """The scale check's and a refusal's words for a sheet that reads as braille at `px_per_mm_read` against the scale
    `given` (('dpi' or 'px_per_mm', value)), by :func:`scale_doubt`: 'the sheet reads as braille at about 8.90 px/mm
    (226 dpi), 0.76 times the scale given (--dpi 300): try --dpi 226 (...), or the sheet is made to another standard
    ...' (new user 25: a wrong --dpi got it only when the sheet was refused); the other standard first where it is the
    likelier cause, both alike where they cannot be told apart (review 26: DSBI's own 200 dpi told "try --dpi 228",
    a true 254 dpi "try --dpi 278")."""
    param, value = given[0], float(given[1])
    option = "--dpi" if param == "dpi" else "--px-per-mm"
    given_ppm = value / 25.4 if param == "dpi" else value
    dpi = px_per_mm_read * 25.4
    near = nearest_common_dpi(dpi)
    if param == "dpi" and near is not None:
        try_ = f"{option} {near} ({dpi:.0f} dpi as read, {px_per_mm_read:.2f} px/mm)"
    elif param == "dpi":
        try_ = f"{option} {dpi:.0f} ({px_per_mm_read:.2f} px/mm) (that is no scanner's usual resolution)"
    else:
        try_ = f"{option} {px_per_mm_read:.2f}"
    read = (f"the sheet reads as braille at about {px_per_mm_read:.2f} px/mm ({dpi:.0f} dpi), "
            f"{px_per_mm_read / given_ppm:.2f} times the scale given ({option} {value:g})")
    kind = scale_doubt(px_per_mm_read, given)
    if kind == "standard":  # (DSBI's 200 dpi pages, their braille larger than marburg-medium's)
        return (f"{read}, and {dpi:.0f} dpi is no scanner's usual resolution while {value:g} dpi is one: the sheet is "
                f"likelier made to another standard than {profile_name} (give that standard: --standard); if the "
                f"scan's resolution is not {value:g} dpi, try {option} {dpi:.0f}")
    if kind == "either":  # (braille's standards differ by as much: which of the two cannot be read from the pitches)
        return (f"{read}, within the spread of braille's standards: either the sheet is made to another standard than "
                f"{profile_name} (then the scale given is right: give that standard, --standard) or the scale given is "
                f"off (then try {try_})")
    return (f"{read}: try {try_}, or the sheet "
            f"is made to another standard than {profile_name}: then give the scan's own resolution and that standard "
            "(--standard)")


def _MORE(threshold_pct: float, off: list) -> str:
    """The warning's clause after its problems: what more than the threshold means for them."""
    return (f", more than {threshold_pct:g} % off (a median pitch: from its nominal, and outside its tolerance)" if off
            else f", more than {threshold_pct:g} %")


#: the scale check's words where the flat check warned (a camera photo given --dpi / --px-per-mm N)
_FLAT = ("the pitch changes across the sheet as well (the warning 'not a flat scan?'): a camera's photo read as a flat "
         "scan has its pitches measured wrong by as much; calibrate the camera or lay the sheet flat on a scanner's "
         "glass (that warning's advice) before the resolution given is in question")


def scale_check(measurements: pd.DataFrame, profile, *, threshold_pct: float = SCALE_CHECK_PCT,
                mode: str = "camera", not_flat: bool = False, px_per_mm: float | None = None,
                given: tuple | None = None, forced_turn: int | None = None) -> dict:
    """Median pitches against each other and against the standard.

    measurements: measure/check output (kind, value_mm); profile: standards.Profile;
    mode: 'camera', 'scanner' or 'auto' (--px-per-mm auto: the scale read from the sheet; names what to check in the
    warning); not_flat: an image given a scale whose pitch changes across the sheet as a camera photo's does
    (:func:`~braillecheck.flat_check.flat_scan_check` warned: its advice stands, the warning here refers to it
    rather than ask about the scanner's resolution: review 23, one tilt got two warnings with conflicting advice);
    px_per_mm: a scan's scale as given (mode 'scanner'): the warning names the resolution the pitches point to
    (:func:`_resolution_hint`), unless not_flat (a photo's pitches point to no scanner's resolution); given: that scale
    as the user gave it (('dpi' or 'px_per_mm', value)): where the pitches are not all off alike, the scale the sheet
    reads at from its dot pitch (:func:`dot_pitch_scale`, :func:`reads_at`), or ``reads_at`` None in the result
    where its kinds disagree (the pipeline then reads the sheet again at its own scale); forced_turn: the orientation
    given (deg) where the sheet reads otherwise (pipeline._forced_turn_doubt warned): the pitches off are said as the
    turned reading's, not as the calibration's, the scanner's or the standard's (new user 26 item 8), and not doubtful.
    Returns a dict: ok, threshold_pct, medians_mm, deviation_pct (median / nominal - 1, per
    kind), outside_pct (per kind, how far its median lies outside the profile's tolerance, per cent of the nominal:
    0 inside it), across_down_pct (across / down - 1), uniform_pct (the median deviation when every kind is off
    alike, see UNIFORM_PCT; else None), warning (None or one line), doubtful (a scan's scale given as a number, and
    warned: every size measured depends on it), reads_at_px_per_mm (the sheet's scale, where said; else None).

    A kind is off where its median is outside its tolerance and more than `threshold_pct` from its nominal
    (newuser22: an ADA sign at 6.6 mm cell pitch, inside ada-2010's 6.121-7.620 mm but -3.9 % from the nominal 6.871,
    was warned as a scale error).
    """
    m = measurements
    if "side" in m.columns and (m["side"] == "recto").any():
        m = m[m["side"] == "recto"]  # one side is enough; the recto is measured on both
    med, dev, outside = {}, {}, {}
    for kind, q in _KINDS.items():
        v = m.loc[m["kind"] == kind, "value_mm"].to_numpy(dtype=float)
        if len(v) >= MIN_N:
            t = getattr(profile, q)
            med[kind] = float(np.median(v))
            dev[kind] = (med[kind] / t.nominal - 1) * 100
            outside[kind] = max(t.min - med[kind], med[kind] - t.max, 0.0) / t.nominal * 100
    ratio = None
    if "dot_horizontal" in med and "dot_vertical" in med:
        ratio = (med["dot_horizontal"] / med["dot_vertical"] - 1) * 100
    problems = []
    if ratio is not None and abs(ratio) > threshold_pct:
        problems.append(f"dot pitch across {med['dot_horizontal']:.3f} mm vs down {med['dot_vertical']:.3f} mm "
                        f"({ratio:+.1f} %)")
    off = [k for k, d in dev.items() if abs(d) > threshold_pct and outside[k] > 0]
    if off:  # every kind's median named (sweep 22: a cell pitch at +2.99 % was left out beside three at +3.0 %):
        # those off first, with the tolerance they are outside of, then the others
        def band(k):
            t = getattr(profile, _KINDS[k])
            return f"{t.min:g}-{t.max:g} mm"

        problems.append(", ".join(f"{_LABEL[k]} {med[k]:.3f} mm ({dev[k]:+.1f} % from nominal, outside {band(k)})"
                                  for k in off)
                        + "".join(f"{'; the others: ' if i == 0 else ', '}{_LABEL[k]} {med[k]:.3f} mm "
                                  f"({dev[k]:+.1f} %{', inside ' + band(k) if not outside[k] else ''})"
                                  for i, k in enumerate(k for k in dev if k not in off)))
    d = np.array(list(dev.values()), float)
    uniform = (mode != "auto" and len(d) >= 3 and "cell" in dev and "line" in dev and np.all(np.abs(d) >= UNIFORM_PCT)
               and (np.all(d > 0) or np.all(d < 0)) and float(d.max() - d.min()) <= UNIFORM_SPREAD_PCT)
    uniform_pct = float(np.median(d)) if uniform else None
    warning = None
    reads_at_ppm = None
    given_read = False  # (the dot pitch read at the scale given, within its uncertainty: the scale not in doubt)
    inch = uniform and abs(uniform_pct - INCH_PCT) <= UNIFORM_SPREAD_PCT
    if uniform and not problems:
        what = ("the sheet lifted off the plane where the reference board lay (a book, a clipboard: "
                "calibrate again with `braillecheck calibrate --plane-offset-mm`), the camera zoomed, refocused or "
                "moved since calibrating, or the board's square not what calibrate's --square said" if mode == "camera"
                else "the scanner's resolution (--dpi / --px-per-mm)")
        if not_flat and mode == "scanner":
            what = ("the warning 'not a flat scan?' first (the pitch changes across the sheet: a camera's photo read "
                    "as a flat scan has its pitches measured wrong by as much, before the resolution given is in "
                    "question)")
        warning = (f"scale check: every pitch is {abs(uniform_pct):.1f} % {'longer' if uniform_pct > 0 else 'shorter'} "
                   f"than {profile.name}'s nominal alike ("
                   + ", ".join(f"{_LABEL[k]} {dev[k]:+.2f} %" for k in dev)
                   + ("): as an inch-based embosser's pitches are (0.1 / 0.24 / 0.4 in: 2.54 / 6.096 / 10.16 mm, "
                      f"{INCH_PCT:+.1f} % from 2.5 / 6 / 10 mm); if the embosser is metric, " if inch else
                      "): a scale error looks like this (the kinds come from separate mechanisms of an embosser); ")
                   + f"check {what}, or whether the print itself was scaled (an ink print fitted to the page); the "
                   "pitches' violations and tolerances depend on it")
    elif problems and mode == "auto":  # (no scale was given: the pitches' proportions, not a setting, are off; sw. 21:
        # "is the scanner's resolution (--dpi / --px-per-mm) right?" to a user who gave --px-per-mm auto)
        warning = (f"scale check: {'; '.join(problems)}{_MORE(threshold_pct, off)}: the scale was read from the "
                   f"sheet as {profile.name}'s pitches, and the sheet's are not in their proportions: is it made to "
                   f"another standard than {profile.name}? Give that standard (--standard), or calibrate the camera "
                   "to measure the sheet's sizes")
    elif problems:
        what = ("is this calibration for this camera and set-up (same camera, lens, focus, resolution; sheet where "
                "the reference board lay, or `braillecheck calibrate --plane-offset-mm` given its height)?"
                if mode == "camera" else
                "is the scanner's resolution (--dpi / --px-per-mm) right?")
        hint = _resolution_hint(dev, px_per_mm) if mode == "scanner" and not not_flat else ""
        ratio_read = dot_pitch_scale(dev) if mode == "scanner" and not not_flat and given and px_per_mm else None
        given_read = not hint and ratio_read is not None and is_given_scale(px_per_mm * ratio_read, px_per_mm)
        if given_read:  # (the dot pitch reads at the scale given: no doubt of it, no other --dpi to try; new user 27)
            option = "--dpi" if given[0] == "dpi" else "--px-per-mm"
            what = (f"the dot pitch reads at the scale given (the sheet reads as braille at about "
                    f"{px_per_mm * ratio_read:.2f} px/mm, {ratio_read:.2f} times {option} {float(given[1]):g}): the "
                    "pitches off are the sheet's own, not the scale's.")
        if hint:  # (the pitches, all off alike, point to a resolution: it is said)
            reads_at_ppm = px_per_mm * (1 + float(np.median(list(dev.values()))) / 100)
        elif ratio_read is not None and not given_read:
            reads_at_ppm = px_per_mm * ratio_read  # (the same words as a refused sheet's: new user 25, M3)
            said = reads_at(reads_at_ppm, given, profile.name)
            hint = f" {said[0].upper()}{said[1:]}."
        if not_flat and mode == "scanner":  # (a photo read as a flat scan: the flat check's advice, not the dpi's)
            what = f"{_FLAT}."
        warning = (f"scale check: {'; '.join(problems)}{_MORE(threshold_pct, off)}: {what}{hint}"
                   + ("" if reads_at_ppm else f" Or is the sheet made to another standard than {profile.name}?"))
    if warning and forced_turn is not None and (problems or uniform):
        warning = (f"scale check: {'; '.join(problems) or 'every pitch off alike'}{_MORE(threshold_pct, off)}: as "
                   f"the orientation given reads them (orientation={forced_turn}, which the sheet contradicts: the "
                   "warning above), its lines, cells and dots taken for each other's; not a question of the "
                   "calibration, the scale or the standard before the orientation is dropped")
        reads_at_ppm = None
    return {"ok": warning is None, "threshold_pct": float(threshold_pct), "medians_mm": med,
            "deviation_pct": dev, "outside_pct": outside, "across_down_pct": ratio, "uniform_pct": uniform_pct,
            # (doubted: a scan's scale given as a number, its warning's scale read unless the pipeline reads it
            # again, and not likelier another standard's braille at the scale given: review 26, DSBI's own 200 dpi)
            "warning": warning, "doubtful": bool(warning) and mode == "scanner" and not not_flat and (
                forced_turn is None) and not given_read and (
                reads_at_ppm is None or given is None or scale_doubt(reads_at_ppm, given) != "standard"),
            "reads_at_px_per_mm": reads_at_ppm}


def report_notes(summary: dict) -> list[tuple[str, str]]:
    """What the QA reports (HTML and PDF) say of a sheet beside its findings, as (kind, sentence): its
    warnings (``warning``: the scale check, the light, the blur, ...), then its ``uncertain`` and
    ``withheld`` counts."""
    out = [("warning", w) for w in summary.get("warnings", [])]
    n = summary.get("counts", {}).get("uncertain", 0)
    if n:
        out_n = summary.get("counts", {}).get("uncertain_outside", 0)
        low = summary.get("counts", {}).get("uncertain_low_light", 0) or 0
        # (the low light's rows are uncertain before the outside ones are decided: the three counts are disjoint)
        where = (f"within their expanded uncertainty (k = 2) of the tolerance: {n - low - out_n} inside it, {out_n} "
                 "dot diameter(s) outside it (not proven violations, so not reported as such)" if out_n else
                 "inside the tolerance by less than their expanded uncertainty (k = 2)")
        if low:  # (dots.low_light: their diameters cannot be told from a neighbour's shadow)
            where = (f"{low} dot diameter(s) in another dot's shadow under a light too low (the warning above), "
                     f"the other {n - low} " + where)
        out.append(("uncertain", f"{n} measurement(s) uncertain: {where}; see the status column of measurements.csv"))
    n = summary.get("counts", {}).get("withheld", 0)
    n_print = min(n, (summary.get("detection", {}).get("print") or {}).get("withheld", 0))
    rim = (summary.get("incomplete") or {}).get("rim_dots_withheld") or {}
    n_rim = min(n - n_print, int(rim.get("only_rim", rim.get("rows", 0)) or 0))
    if n_rim:  # (late review 26 L2: said as clipped edges' diameters)
        out.append(("withheld", f"{n_rim} measurement(s) withheld (diameters, pitches and places) of the "
                                f"{rim.get('dots', 0)} dot(s) read at the rim of what hides part of the braille "
                                "(the incomplete warning above), cut by it: not measured, neither violations nor "
                                "passes (status withheld in measurements.csv; summary.json "
                                "incomplete.rim_dots_withheld)"))
    n -= n_rim
    edge = (summary.get("incomplete") or {}).get("shadow_edge_withheld") or {}
    n_edge = min(n - n_print, int(edge.get("rows", 0) or 0))
    if n_edge:  # (review 27 M1: said as clipped edges' diameters)
        out.append(("withheld", f"{n_edge} measurement(s) withheld (diameters, pitches and places) of the "
                                f"{edge.get('dots', 0)} dot(s) a shadow's edge crosses (the incomplete warning "
                                "above): lit on one side and shaded on the other, not measured, neither violations "
                                "nor passes (status withheld in measurements.csv; summary.json "
                                "incomplete.shadow_edge_withheld)"))
    n -= n_edge
    if n - n_print:
        out.append(("withheld", f"{n - n_print} dot diameter(s) withheld: over the tolerance by less than a clipped "
                                "edge's bias, so not reported as violations (status withheld in measurements.csv; the "
                                "warning above says what to try)"))
    if n_print:
        out.append(("withheld", f"{n_print} dot diameter(s) withheld: out of the tolerance on dots with printed ink "
                                "across their base edge, which the measurement cannot tell from the dot's, so not "
                                "reported as violations (status withheld in measurements.csv; the warning above says "
                                "what to try)"))
    return out


def report_html(summary: dict) -> list[str]:
    """HTML paragraphs for the QA report: :func:`report_notes`, the warnings marked, the counts' word in bold."""
    import html

    out = []
    for kind, text in report_notes(summary):
        if kind == "warning":
            out.append(f"<p class='fail'>warning: {html.escape(text)}</p>")
        else:
            out.append("<p>" + html.escape(text).replace(kind, f"<b>{kind}</b>", 1) + "</p>")
    return out

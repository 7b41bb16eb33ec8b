"""Stage 2 of dot detection: the light's direction, and which sign of the response is a bump."""

from __future__ import annotations

import cv2
import numpy as np

from ..options import Light, Mode
from .filters import noise_sigma, odd_responses
from .peaks import drop_side_lobes, local_maxima, odd_window_px

#: strong dots each sign needs before its template's width is trusted to tell bumps from pits
SIGN_CUE_MIN_DOTS = 40
#: a sheet that looks like ink by its contrast (dark much stronger than bright) is embossed under a
#: steep light when its dots' median patch, taken about their darkest points, is this far from
#: point-symmetric (|T - T turned 180 deg| / |T + T turned|): rendered ink 0.004-0.008 with or
#: without motion blur and defocus, embossed under lights 35-70 deg high 0.32-0.51
#: (benchmarks/ink_or_steep.py; benchmarks/README.md, session 8)
STEEP_LIGHT_ASYMMETRY = 0.1
#: the ink check (:func:`ink_or_steep_light`) measures from this many dark points on (one cell's; the lattice needs
#: as many). Under :data:`SIGN_CUE_MIN_DOTS` of them the median patch about the darkest pixels keeps the pixel grid's
#: offsets (rendered ink labels of 6-39 dots, 300 dpi scans: 0.03-0.10 about the pixels, 0.004-0.017 about the
#: sub-pixel darkest points; embossed, light 35-60 deg: 0.31-0.42 both ways): there the sub-pixel patches decide
INK_CHECK_MIN_DOTS = 6
#: ... and a few dots' asymmetry from this to :data:`STEEP_LIGHT_ASYMMETRY` is not sure either way: said, with what
#: to give (the labels above, camera views with noise x4, blur, defocus, handheld: ink at most 0.042)
FEW_DOTS_UNSURE = 0.05
#: a sheet whose patches as they lie are under this share of their asymmetry turned to one sense has both kinds
#: of dot (:func:`two_kinds_seen`): interpoint, light 54.5 deg, capture_random seed 43: 0.072 against 0.37;
#: one kind (the matrix's elevation_60): the two within a few per cent
TWO_KINDS_SHARE = 0.5
#: an embossed reading under a steep light holds together where it keeps at least this share as many dots of the
#: sheet's kind as the ink check found dark marks (each dot's shaded wall is one; :func:`steep_light_failed`). A
#: Lambertian wall of slope a lit from an elevation e gains sin(e + a) - sin(e) over the paper: nothing once
#: e >= 90 - a / 2 (70 deg for the cap's 40 deg walls), where its shaded side still darkens by sin(e) - sin(e - a),
#: 0.44. The matched detector asks a dot for its highlight: light 65 deg high, the nominal sheet kept 311-323 of its
#: 362 dots (86-89 %: read and passed with the rest missing), 70 deg 27 (7.5 %) or a scattered few (refused as
#: "scale far off"); read as ink, its dark marks, 100 % (rms 0.005-0.007 mm). Light 60 deg: 362 of 362.
STEEP_KEPT_SHARE = 0.9
#: ... and where it keeps this share or more, fewer than this share of them is warned about (dots missed)
STEEP_WARN_SHARE = 0.98
#: a sheet with both kinds of dot (:func:`two_kinds_seen`) under a steep light is read where its dots' median patch
#: (turned to one sense, paper at 0) keeps a highlight of at least this share of its shade (``highlight_over_shade``:
#: the patch's brightest contrast over its darkest). Rendered nominal sheets, one kind or interpoint alike: light 60
#: deg high 0.22 (interpoint read at 100 %), 65 deg 0.16-0.17 (interpoint read at 86-89 %, one kind by the count
#: rule above), 70 deg 0.11, 80 deg 0.04 (interpoint read at 0-7 %); capture_random's interpoint seeds at 54.5-59.2
#: deg 0.24-0.29 (read at 100 %). Under it the two kinds' dark marks cannot be told apart as ink either: refused
#: (:func:`too_steep_for_two_kinds`)
STEEP_MIN_HIGHLIGHT = 0.19
#: the words every steep-light refusal and reading carries (the refusal below, the ink check's ``read_as``): what
#: the detector, the pipeline's cause and --px-per-mm auto's trials look for
TOO_STEEP = "too steep"
#: and what they advise
LOWER_LIGHT = ("lower the light to 25-45 deg above the paper, from one side only (two lamps on opposite sides, as "
               "a scanner with two lamps has, cancel the dots' shading as a steep light does)")
#: a light given by the user is questioned when the template-width cue (which applies to sheets
#: with both kinds of dot) calls the other sign's template the wider by this factor or more (on the
#: 24 DSBI pages where the cue applies, under --light top, the bumps' template is the wider by
#: 1.034 (SYF+4) to 1.326 by RMS radius; benchmarks/README.md, session 8)
GIVEN_LIGHT_DOUBT_RATIO = 1.02
#: below this share of the other kind's strong dots, the rarer kind's template is trusted to be the
#: wider (bumps) only if it is (DSBI math+8: 126 bumps among 897 pits, the bumps' template wider)
SIGN_CUE_MIN_SHARE = 0.25


def light_direction(contrast: np.ndarray, px_per_mm: float, nominal_diameter_mm: float, light: Light | str = "auto",
                    evidence: dict | None = None, majority_are_pits: bool = False):
    """The unit vector (image x, y) pointing towards the light, and how it was found.

    Parameters
    ----------
    contrast : numpy.ndarray
        Local contrast (:func:`~braillecheck.dots.contrast.local_contrast`).
    px_per_mm : float
        Scale of `contrast`, pixels per mm.
    nominal_diameter_mm : float
        Nominal dot diameter, mm (sizes the odd matched filter).
    light : Light or str
        ``auto``, a named side (sign and rough axis) or an exact angle (taken as given).
    evidence : dict, optional
        Filled with how clear the light's axis is: ``peaks`` (strong odd-filter responses) and
        ``coherence`` (0: their directions are uniform, as under flat light; 1: all on one axis).
    majority_are_pits : bool
        Where the sign goes by the majority rule, the majority kind is the other side's pits (the
        sheet is inspected for its verso alone: the user says it shows pits), not this side's bumps.

    Returns
    -------
    light_unit : numpy.ndarray
        (2,) unit vector towards the light.
    how : str
        The rule that decided, for the summary.
    responses : tuple of numpy.ndarray or None
        The odd filter's x and y responses (for reuse), None for a given angle.
    """
    light = Light.parse(light)
    if light.name == "angle":
        return np.array(light.rect_direction()), f"given ({light.angle_deg:g} deg)", None
    given = None if light.is_auto else np.array(light.rect_direction())
    radius_px = nominal_diameter_mm / 2 * px_per_mm
    responses = odd_responses(contrast, radius_px)
    axis_unit = _dots_axis(*responses, radius_px, evidence)
    if axis_unit is None:
        if given is not None:
            return given, f"given ({light})", responses
        return np.array([0.0, -1.0]), "auto (no dots seen; assumed top)", responses
    if given is not None:
        # a named side gives the sign and roughly the axis: the axis itself is measured, within
        # 20 deg of it (a scanner's lamp is rarely square to the page: 3 deg off on DSBI's scans)
        if abs(axis_unit @ given) < np.cos(np.radians(20)):
            axis_deg = light.image_angle_deg(axis_unit if axis_unit @ given > 0 else -axis_unit)
            if evidence is not None:
                evidence["given_contradicted_deg"] = round(float(np.degrees(np.arccos(abs(axis_unit @ given)))), 1)
            return given, (f"given ({light}; the dots' own axis, at {axis_deg:.0f} deg in the image, is "
                           f"more than 20 deg away, not used)"), responses
        light_unit = axis_unit if axis_unit @ given > 0 else -axis_unit
        measured_deg = light.image_angle_deg(light_unit)
        return light_unit, f"given ({light}), axis measured at {measured_deg:.1f} deg in the image", responses
    light_unit, how = _majority_sign(responses, axis_unit, radius_px)
    if majority_are_pits:
        light_unit, how = -light_unit, how + ", taken for the other side's pits (the verso alone inspected)"
    return light_unit, f"auto ({light.image_angle_deg(light_unit):.0f} deg in the image; sign: {how})", responses


def _dots_axis(response_x: np.ndarray, response_y: np.ndarray, radius_px: float, evidence: dict | None = None):
    """The light's axis (a unit vector, sign arbitrary) from the odd filter's x and y responses, or
    None when no dot stands out of the noise.

    Towards the light a bump is bright: its response vector points to the light, a pit's away from
    it. The axis is the mode of the response directions (mod 180 deg) at the peaks of the response
    magnitude: every dot shares it, while the long edges of stains, folds and page borders spread
    over all directions and would pull a mean. It is then refined by the doubled-angle mean of the
    peaks within 20 deg of the mode.
    """
    # (cv2.magnitude: sqrt(x^2 + y^2) in float32, within an ulp of np.hypot at a sixth of its cost)
    magnitude = cv2.magnitude(response_x, response_y) if response_x.dtype == np.float32 else np.hypot(
        response_x, response_y)
    peaks = local_maxima(magnitude, magnitude > 6 * noise_sigma(response_x), odd_window_px(radius_px * 3.2))
    xs, ys = peaks[:, 0], peaks[:, 1]
    if evidence is not None:
        z = (response_x[ys, xs] + 1j * response_y[ys, xs]) if len(xs) else np.zeros(0, complex)
        # each peak's direction doubled (an axis), weighted by its strength
        coherence = float(np.abs((z ** 2 / np.maximum(np.abs(z), 1e-12)).sum()) / max(np.abs(z).sum(), 1e-12))
        evidence.update(peaks=int(len(xs)), coherence=round(coherence, 3))
    if len(xs) == 0:
        return None
    angle_deg = np.mod(np.degrees(np.arctan2(response_y[ys, xs], response_x[ys, xs])), 180.0)
    hist = np.bincount(np.minimum((angle_deg / 5).astype(int), 35), weights=magnitude[ys, xs], minlength=36)
    hist = hist + np.roll(hist, 1) + np.roll(hist, -1)
    mode_deg = (np.argmax(hist) + 0.5) * 5
    near = np.abs((angle_deg - mode_deg + 90) % 180 - 90) < 20
    doubled = ((response_x[ys, xs] + 1j * response_y[ys, xs])[near]) ** 2
    axis = np.angle(doubled.sum()) / 2
    return np.array([np.cos(axis), np.sin(axis)])


def _majority_sign(responses, axis_unit: np.ndarray, radius_px: float):
    """The light's sign by majority: returns (light_unit, how).

    A bump lit from one side looks, to first order, like a pit lit from the other, so the image
    alone does not tell them apart. This side's dots are taken to be the majority of the main
    lobes (after side-lobe suppression). On interpoint sheets with as many pits as bumps this is a
    guess, settled later by the templates' widths (:func:`bump_sign_from_templates`).
    """
    response = responses[0] * axis_unit[0] + responses[1] * axis_unit[1]
    window_px = odd_window_px(radius_px * 3.2)
    threshold = 6 * noise_sigma(response)
    magnitude = np.abs(response)
    points = np.concatenate([local_maxima(magnitude, response > threshold, window_px),
                             local_maxima(np.abs(-response), -response > 6 * noise_sigma(-response), window_px)])
    values = response[points[:, 1], points[:, 0]]
    points, values = drop_side_lobes(points.astype(np.float64), values, axis_unit, radius_px)
    n_pos, n_neg = int((values > 0).sum()), int((values < 0).sum())
    how = f"majority, {max(n_pos, n_neg)} of {n_pos + n_neg} main lobes"
    return (-axis_unit if n_neg > n_pos else axis_unit), how


def template_radius_px(template: np.ndarray, floor: float = 0.2) -> float:
    """RMS radius (pixels) of a template's energy about its centroid, above `floor` of its peak (so
    that a template learned from few noisy patches is not made wide by its noise)."""
    a = np.abs(template)
    w = np.clip(a - floor * a.max(), 0, None) ** 2
    h = template.shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    cy, cx = (w * yy).sum() / w.sum(), (w * xx).sum() / w.sum()
    return float(np.sqrt((w * ((yy - cy) ** 2 + (xx - cx) ** 2)).sum() / w.sum()))


def bump_sign_from_templates(templates: dict, learned: dict) -> tuple[bool, str]:
    """Whether the dots of negative response are this side's bumps, from each sign's template width.

    To first order a bump lit from one side looks like a pit lit from the other (the crater
    illusion), which is why the light's sign is hard. The second-order difference: a bump casts
    its shadow onto the paper beyond its base, and the die's cavity makes it wider than the pin's
    dent on the other face, while a pit's shading stays inside its rim. So where both kinds of dot
    are on the sheet (:data:`SIGN_CUE_MIN_DOTS` strong ones each), the wider template is the bumps'.
    A sheet with one kind of dot only keeps the majority rule of :func:`light_direction`.
    This is an empirical cue, not a law (see README, "Orientation, light and interpoint sheets");
    where the light is known, give it.

    Parameters
    ----------
    templates : dict
        {+1: template of the positive responses, -1: of the negative ones}.
    learned : dict
        How many strong dots each template was learned from.

    Returns
    -------
    flip : bool
        True when the negative-response dots are the bumps.
    how : str
        The rule, for the summary; '' when the cue does not apply.
    """
    if learned.get(1, 0) < SIGN_CUE_MIN_DOTS or learned.get(-1, 0) < SIGN_CUE_MIN_DOTS:
        return False, ""
    r_pos, r_neg = template_radius_px(templates[1]), template_radius_px(templates[-1])
    n_pos, n_neg = learned[1], learned[-1]
    if min(n_pos, n_neg) < SIGN_CUE_MIN_SHARE * max(n_pos, n_neg) and (r_neg > r_pos) == (n_neg > n_pos):
        # one kind far rarer, and the wider template the numerous kind's: on one-sided camera views
        # the numerous "dots" of the other sign were the bumps' lobes and paper noise, wide as a
        # median of such patches, and the cue turned the light round; the majority rule decides
        return False, ""
    flip = r_neg > r_pos
    wide, narrow = (r_neg, r_pos) if flip else (r_pos, r_neg)
    return flip, f"the wider template is the bumps' ({wide:.2f} px against {narrow:.2f} px RMS radius)"


def width_cue(templates: dict, learned: dict) -> dict:
    """The template-width cue's numbers for the summary: each sign's RMS radius (px) and strong dots.

    ``ratio`` is the positive-response template's RMS radius over the negative one's (> 1: the
    dots taken for this side's bumps have the wider template, as bumps should).
    """
    r_pos, r_neg = template_radius_px(templates[1]), template_radius_px(templates[-1])
    return {"bump_rms_radius_px": round(r_pos, 3), "pit_rms_radius_px": round(r_neg, 3),
            "bumps_learned": int(learned.get(1, 0)), "pits_learned": int(learned.get(-1, 0)),
            "ratio": round(r_pos / max(r_neg, 1e-9), 3)}


def given_light_doubt(templates: dict, learned: dict, light: Light | str) -> str | None:
    """A warning when a light given by the user is contradicted by the template-width cue, else None.

    The cue (:func:`bump_sign_from_templates`) decides auto's sign where a sheet has both kinds of
    dot; where it applies and calls the given light's pits the wider (by
    :data:`GIVEN_LIGHT_DOUBT_RATIO`), the given side is probably the wrong one: the measurement
    goes on as given, with this warning naming the other side.
    """
    light = Light.parse(light)
    if light.is_auto:
        return None
    flip, how = bump_sign_from_templates(templates, learned)
    if not flip or not how:
        return None
    r_pos, r_neg = template_radius_px(templates[1]), template_radius_px(templates[-1])
    if r_neg < GIVEN_LIGHT_DOUBT_RATIO * r_pos:
        return None
    other = {"top": "bottom", "bottom": "top", "left": "right", "right": "left"}.get(light.name)
    other = other or f"{(light.angle_deg + 180) % 360:g}"
    return (f"the light was given as {light}, but the dots it makes pits have the wider template "
            f"({r_neg:.2f} px against the bumps' {r_pos:.2f} px RMS radius), as bumps have: the light may come "
            f"from the other side (light={other}); measured as given")


def ink_or_steep_light(contrast: np.ndarray, px_per_mm: float, nominal_diameter_mm: float, info: dict) -> Mode:
    """For a sheet whose contrast looks like ink: ink, or embossed dots under a steep light.

    Under a light high above the paper (60 deg) a bump's slope away from the light darkens much
    more than its slope towards it brightens, so its darkest contrast is several times its
    brightest, as ink's is. But an ink dot looks the same from every side: its image is
    point-symmetric about its darkest point (so are defocus and motion blur), while an embossed
    dot's shading has a lit side and a shaded side. The median contrast patch about the sheet's
    darkest points (one per dot, the strong ones) is compared with itself turned by 180 deg:
    :data:`STEEP_LIGHT_ASYMMETRY` or more is embossed. Where both kinds are on the sheet (interpoint) a bump's
    lit side lies towards the light from its darkest point and a pit's away from it, and the two cancel in that
    median: the patches are also taken about the sub-pixel darkest points, each turned to the sense of the
    sheet's principal odd pattern (:func:`_aligned_patches`), and that median's asymmetry counts too
    (``aligned_asymmetry``; ``subpixel_asymmetry`` as they lie, for :func:`two_kinds_seen`). (The odd filter's
    coherence does not tell
    them apart: motion blur lines ink dots' edges up on one axis too, 0.7-0.9 at 0.6-1 mm of blur.)
    Records ``info["ink_check"]``.
    """
    radius_px = nominal_diameter_mm / 2 * px_per_mm
    smooth = cv2.GaussianBlur(contrast, (0, 0), radius_px / 2)
    darkest = local_maxima(-smooth, -smooth > 6 * noise_sigma(smooth), odd_window_px(radius_px * 3.2))
    h = int(np.ceil(2.2 * radius_px))
    height, width = contrast.shape
    inside = ((darkest[:, 0] >= h) & (darkest[:, 1] >= h) & (darkest[:, 0] < width - h)
              & (darkest[:, 1] < height - h))
    darkest = darkest[inside]
    asymmetry = 0.0
    if len(darkest):
        depth = -smooth[darkest[:, 1], darkest[:, 0]]
        darkest = darkest[depth >= 0.5 * np.percentile(depth, 90)][:3000]
    aligned = as_they_lie = highlight = 0.0
    if len(darkest) >= INK_CHECK_MIN_DOTS:
        yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
        asymmetry = _asymmetry(np.median(contrast[darkest[:, 1, None, None] + yy, darkest[:, 0, None, None] + xx],
                                         axis=0))
        # the same about the sub-pixel darkest points (turned to one sense, the darkest points' pixel grid would
        # make an odd pattern of its own on ink), as they lie and each turned to the principal odd pattern's sense
        patches = _patches(contrast, darkest.astype(np.float64) + _subpixel_offsets(smooth, darkest), h)
        as_they_lie = _asymmetry(np.median(patches, axis=0))
        turned = np.median(_aligned_patches(patches), axis=0)
        aligned = _asymmetry(turned)
        highlight = float(turned.max() / max(-float(turned.min()), 1e-12))
    few = len(darkest) < SIGN_CUE_MIN_DOTS  # (a label's, a sign's: about the sub-pixel darkest points only)
    measured = max(as_they_lie, aligned) if few else max(asymmetry, aligned)
    embossed = measured >= STEEP_LIGHT_ASYMMETRY
    info["ink_check"] = {"dots": int(len(darkest)), "asymmetry": round(asymmetry, 3),
                         "subpixel_asymmetry": round(as_they_lie, 3), "aligned_asymmetry": round(aligned, 3),
                         "highlight_over_shade": round(highlight, 3),
                         "needed": STEEP_LIGHT_ASYMMETRY, "read_as": "embossed (steep light)" if embossed else "ink"}
    if few and (len(darkest) < INK_CHECK_MIN_DOTS or FEW_DOTS_UNSURE <= measured < STEEP_LIGHT_ASYMMETRY):
        info["ink_check"]["unsure"] = few_dots_unsure(len(darkest), measured, embossed)
    return Mode.EMBOSSED if embossed else Mode.INK


def few_dots_unsure(n_dark: int, measured: float, embossed: bool) -> str:
    """The warning for a sheet of few dark marks whose ink check (:func:`ink_or_steep_light`) is not sure."""
    why = (f"{n_dark} dark mark{'s' if n_dark != 1 else ''} on the sheet ({INK_CHECK_MIN_DOTS} needed)"
           if n_dark < INK_CHECK_MIN_DOTS else
           f"the {n_dark} dots' shading is {measured:.2f} from point-symmetric (ink under {FEW_DOTS_UNSURE}, "
           f"embossed from {STEEP_LIGHT_ASYMMETRY})")
    return (f"ink or embossed is not sure on so few dots: {why}; read as {'embossed' if embossed else 'ink'}: "
            "give --embossed or --ink (mode='embossed' or 'ink') to be sure")


def two_kinds_seen(check: dict) -> bool:
    """Whether the ink check (:func:`ink_or_steep_light`) saw both kinds of dot: its patches turned to one sense
    are far less point-symmetric than all of them as they lie (:data:`TWO_KINDS_SHARE`), as where bumps and the
    other side's pits cancel; on a sheet of one kind the two agree."""
    return check.get("subpixel_asymmetry", 0.0) < TWO_KINDS_SHARE * check.get("aligned_asymmetry", 0.0)


def _asymmetry(template: np.ndarray) -> float:
    """|T - T turned by 180 deg| / |T + T turned|: 0 for a point-symmetric patch."""
    turned = template[::-1, ::-1]
    return float(np.linalg.norm(template - turned) / max(np.linalg.norm(template + turned), 1e-12))


def _subpixel_offsets(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) sub-pixel offsets (x, y) of the extrema `points` of `image`, each axis's parabola through the
    point and its two neighbours (within half a pixel)."""
    x, y = points[:, 0], points[:, 1]
    h, w = image.shape
    out = np.zeros((len(points), 2))
    for k, (dx, dy) in enumerate(((1, 0), (0, 1))):
        ok = (x - dx >= 0) & (y - dy >= 0) & (x + dx < w) & (y + dy < h)
        c = image[y[ok], x[ok]]
        lo, hi = image[y[ok] - dy, x[ok] - dx], image[y[ok] + dy, x[ok] + dx]
        curvature = lo + hi - 2 * c
        step = np.where(np.abs(curvature) > 1e-12, (lo - hi) / (2 * np.where(curvature == 0, 1, curvature)), 0.0)
        out[ok, k] = np.clip(step, -0.5, 0.5)
    return out


def _principal_row_direction(a: np.ndarray) -> np.ndarray:
    """The first right singular vector of `a` (its rows' principal direction; the sign arbitrary, as an SVD's), from
    the eigenvectors of the smaller Gram matrix: the same vector as ``np.linalg.svd(a)[2][0]`` to rounding, 4-5 times
    less CPU (999 patches of 41 x 41 px, a 300 dpi scan's: 1.8 s against 8.9 s of CPU on a loaded machine; the
    sweep of session 21's over-exposed scan spent 37 s of its wall in three of them)."""
    if a.shape[0] <= a.shape[1]:
        _, vectors = np.linalg.eigh(a @ a.T)
        v = a.T @ vectors[:, -1]
        norm = float(np.linalg.norm(v))
        return v / norm if norm > 0 else np.linalg.svd(a, full_matrices=False)[2][0]
    return np.linalg.eigh(a.T @ a)[1][:, -1]


def _aligned_patches(patches: np.ndarray) -> np.ndarray:
    """The patches each turned by 180 deg where its odd part runs against the sheet's principal odd pattern.

    On an interpoint sheet the bumps and the other side's pits are both on the sheet: about its darkest point
    a bump's lit side lies towards the light and a pit's away from it (a pit lit from one side is, to first
    order, a bump lit from the other: the same patch turned by 180 deg), so the two kinds' odd parts cancel in
    a median of all patches and the sheet looks point-symmetric, as ink does. Turned to one sense first, the
    kinds agree. (Ink: the odd parts are the noise's and the darkest point's sub-pixel error, with no common
    pattern: benchmarks/ink_or_steep.py.)
    """
    flat = patches.reshape(len(patches), -1).astype(np.float64)
    odd = flat - patches[:, ::-1, ::-1].reshape(len(patches), -1)
    sample = odd[:: max(1, len(odd) // 500)]
    principal = _principal_row_direction(sample)
    against = odd @ principal < 0
    out = patches.copy()
    out[against] = patches[against, ::-1, ::-1]
    return out


def too_steep_for_two_kinds(info: dict, settings) -> str | None:
    """The refusal's message for a sheet with both kinds of dot under a light too steep for their highlight
    (:data:`STEEP_MIN_HIGHLIGHT`), else None. The matched detector finds a dot by its highlight: without it most
    dots are missed, and read as ink a bump's dark mark and a pit's are the same. Only where the ink check ran
    (the contrast looked like ink) and the detector and mode are auto."""
    check = info.get("ink_check")
    if (not check or not check["read_as"].startswith("embossed") or settings.detector.value != "auto"
            or not two_kinds_seen(check) or check.get("highlight_over_shade", 1.0) >= STEEP_MIN_HIGHLIGHT):
        return None
    return (f"the light is {TOO_STEEP}: the dots show almost no highlight (brightest "
            f"{check['highlight_over_shade']:.2f} of their shade, {STEEP_MIN_HIGHLIGHT:g} needed), and with bumps and "
            f"pits on the sheet their shaded walls alone do not tell the two apart; {LOWER_LIGHT}; 60 deg at most")


def steep_light_failed(info: dict, response: np.ndarray, settings, majority_are_pits: bool = False) -> bool:
    """Whether a sheet read as embossed under a steep light (:func:`ink_or_steep_light`) did not hold
    together as that: fewer of its kept dots are of the majority sign than of the other (under a
    light 70 deg high the bumps' shaded lobes pass as the sheet's dots and their template is
    borrowed). Such a sheet is read as ink, as it was before the check; `info` says so.
    The majority sign is the bumps' (response >= 0), or the pits' (< 0) where the light was
    chosen with `majority_are_pits` (the verso alone inspected: the sheet shows pits).
    """
    check = info.get("ink_check")
    if not check or not check["read_as"].startswith("embossed") or settings.detector.value != "auto":
        return False
    if two_kinds_seen(check):  # both kinds on the sheet: as many of the other sign is what is expected
        return False
    bumps, pits = int((response >= 0).sum()), int((response < 0).sum())
    kind, other = (pits, bumps) if majority_are_pits else (bumps, pits)
    marks = int(check.get("dots", 0))
    if kind < other:
        check["read_as"] = "ink (read as embossed, its dots came out of the other sign: not a sheet of one kind)"
    elif kind < STEEP_KEPT_SHARE * marks:
        # the dots show no highlight (the light too steep for their walls): the matched detector misses most
        check["read_as"] = (f"ink (read as embossed, {kind} dots of the sheet's kind were kept against its {marks} "
                            f"dark marks, {STEEP_KEPT_SHARE:.0%} needed: the light {TOO_STEEP} for the dots' "
                            "highlight)")
    else:
        if kind < STEEP_WARN_SHARE * marks:  # read, but short of the marks the ink check counted: said (review 18:
            # 62-64 deg, 91-98 % of the dots read and passed with no word)
            info.setdefault("warnings", []).append(
                f"{marks - kind} of the sheet's {marks} dark marks were not read as dots: the light may be too steep "
                "for the dots' highlight (it comes from high above the paper, or from two opposite sides); "
                f"{LOWER_LIGHT}")
        return False
    for key in ("light", "light_vector", "light_evidence", "light_sign", "sign_cue"):
        info.pop(key, None)
    return True


# --- the light's sign on a one-kind scan from the glass: the dot's colour (benchmarks/README.md, sessions 13-14) ---

#: the measuring regions about a dot's centre, mm (as benchmarks/sign_glass.py measured them): the centre
#: disc, the symmetric disc, the odd amplitude's disc, the paper ring, and the patch's half-width
GLASS_CENTRE_MM = 0.3
GLASS_DISK_MM = 1.0
GLASS_ODD_MM = 1.1
GLASS_PAPER_MM = (1.15, 1.45)
GLASS_HALF_MM = 1.6
#: at most this many of the kind's strongest dots go into the median patches
GLASS_MAX_DOTS = 2000
#: the paper's blue over red at most this (a tinted paper): on white paper a white component has no colour
#: to show, and on a paler tint it shows less (a white component w raises blue-minus-red by about
#: w (1/blue - 1/red): at 0.7 DSBI's weakest bumps would fall to about half their value, into the weak band,
#: and no further). DSBI's tan papers: 0.533-0.577 (benchmarks/README.md, session 14)
GLASS_MAX_PAPER_BLUE_OVER_RED = 0.7
#: a channel's odd amplitude at least this many grey levels (of 255): fainter dots give no ratio
GLASS_MIN_ODD_LEVELS = 1.0
#: the dots' shading's white share at least this for a pits call: its blue over red (the odd amplitudes') over the
#: paper's (``shading_white``). A pit's call is the want of a white component in the even part, which says
#: something only where the scanner puts white into the dots' image at all: DSBI's scanner does, in the
#: shading's highlights too (its 50 sets: pits 1.555-1.688, bumps 1.338-1.574; benchmarks/glass_sign.py,
#: benchmarks/README.md session 21); a uniform tint (the paper's colour times a grey image: a scanner without
#: the contact highlight, or a tinted copy) has 1.00-1.01 and no evidence either way (a sweep: every one-sided
#: sheet on cream, manila, yellow or kraft paper called pits at br_even_c +0.00, br_disk +0.00 and turned round).
#: About a third of the way from 1 to DSBI's smallest set, rounded up; a model's line, not fitted on other scanners
GLASS_MIN_SHADING_WHITE = 1.15
#: the calls, on both cues (`br_even_c`, `br_disk`): pits when both are under the first value, bumps when
#: both are over the second, weak otherwise. The gap between DSBI's largest pit and smallest bump (50 sets
#: of one kind, the detections of each: br_even_c +0.073..+0.340, br_disk +0.048..+0.142) split in three,
#: rounded outwards (a wider weak band); held out book by book, the same rule called 49 of 50 sets right
#: and 1 weak, none wrong (benchmarks/glass_sign.py; benchmarks/README.md, session 14)
GLASS_EVEN_C = (0.16, 0.26)
GLASS_DISK = (0.08, 0.12)


def _patches(channel: np.ndarray, xy: np.ndarray, half_px: int) -> np.ndarray:
    """(N, 2h+1, 2h+1) bilinear patches of `channel` centred on the sub-pixel points `xy` (one remap per
    chunk of dots; OpenCV's maps are under 32767 rows)."""
    size = 2 * half_px + 1
    g = np.arange(-half_px, half_px + 1, dtype=np.float32)
    out = np.empty((len(xy), size, size), np.float32)
    chunk = 32000 // size
    for k in range(0, len(xy), chunk):
        part = xy[k:k + chunk].astype(np.float32)
        mx = (part[:, 0, None, None] + g[None, None, :]).repeat(size, 1).reshape(-1, size)
        my = (part[:, 1, None, None] + g[None, :, None]).repeat(size, 2).reshape(-1, size)
        out[k:k + chunk] = cv2.remap(channel, mx, my, cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REFLECT).reshape(-1, size, size)
    return out


def _channel_cue(channel: np.ndarray, xy: np.ndarray, px_per_mm: float) -> dict:
    """One channel's even-part cues about `xy`, in units of its own odd amplitude (see :func:`glass_sign`)."""
    half = int(np.ceil(GLASS_HALF_MM * px_per_mm))
    yy, xx = np.mgrid[-half:half + 1, -half:half + 1]
    r_mm = np.hypot(xx, yy) / px_per_mm
    paper = (r_mm >= GLASS_PAPER_MM[0]) & (r_mm < GLASS_PAPER_MM[1])
    p = _patches(channel, xy, half)
    ring = np.median(p[:, paper], axis=1)
    t = np.median(p, axis=0)
    t = t - np.median(t[paper])
    even, odd = (t + t[::-1, ::-1]) / 2, (t - t[::-1, ::-1]) / 2
    odd_rms = float(np.sqrt(np.mean(odd[r_mm < GLASS_ODD_MM] ** 2)))
    disk = float(np.median(p[:, r_mm < GLASS_DISK_MM].mean(axis=1) - ring))
    scale = max(odd_rms, 1e-9)
    return {"odd": odd_rms, "even_c": float(even[r_mm < GLASS_CENTRE_MM].mean()) / scale, "disk": disk / scale,
            "paper": float(np.median(ring))}


def glass_sign(bgr: np.ndarray | None, xy: np.ndarray, px_per_mm: float, strength: np.ndarray | None = None) -> dict:
    """Bumps or pits, on a flatbed scan of a sheet with one kind of dot, from the dot's colour.

    On a scanner's glass a bump's top touches the glass, a pit's floor does not. Relative to its own
    shading (the odd part of the dot's median patch, as coloured as the paper), a bump's point-symmetric
    (even) part holds a *white* additive component (contact, specular) that a pit lacks: on tinted paper
    it raises the blue channel's even part more than the red's. Two cues, each the blue channel's minus
    the red's, in each channel's own odd amplitude: ``br_even_c`` (the even part's mean within
    :data:`GLASS_CENTRE_MM` of the centre) and ``br_disk`` (the median over dots of the mean within
    :data:`GLASS_DISK_MM`, over the paper ring). Both are unchanged by the light's sign (the even part
    and the odd amplitude do not depend on it), so they are measured about the centres found under the
    guessed light. On DSBI's 50 sets of one kind (each kind's detections on a page), bumps
    +0.340..+0.735 / +0.142..+0.311, pits -0.212..+0.073 / -0.043..+0.048 (benchmarks/README.md,
    sessions 13-14). An empirical cue of one scanner and tan papers: where the paper is not tinted
    (:data:`GLASS_MAX_PAPER_BLUE_OVER_RED`), or the image is grey, it says ``weak``. (The shading is
    not exactly as coloured as the paper: its odd amplitude in blue over red is 0.76-0.97 against the
    paper's 0.54, a white share in the highlights too; the cue compares the even part's white share
    with the odd part's.) A pits call is the want of white where the shading shows some: where the
    shading is as coloured as the paper (``shading_white``, its blue over red over the paper's, under
    :data:`GLASS_MIN_SHADING_WHITE`: a uniform tint, a scanner without the contact highlight) nothing
    white is there to be missing, and the call is ``weak``.

    Parameters
    ----------
    bgr : numpy.ndarray or None
        The scan in colour (H, W, 3), BGR, any scale; None: a grey image.
    xy : numpy.ndarray
        (N, 2) the dots' centres of the one kind (pixels of `bgr`).
    px_per_mm : float
        The scan's scale.
    strength : numpy.ndarray, optional
        Each dot's strength (|response|): the strongest :data:`GLASS_MAX_DOTS` are used.

    Returns
    -------
    dict
        ``call`` (``bumps``, ``pits`` or ``weak``), ``why`` (for a weak call), the cues and thresholds.
    """
    out: dict = {"call": "weak", "dots": int(len(xy)), "even_c_thresholds": list(GLASS_EVEN_C),
                 "disk_thresholds": list(GLASS_DISK)}
    if bgr is None or bgr.ndim != 3 or bgr.shape[2] < 3:
        out["why"] = "a grey image: no colour to read"
        return out
    half = int(np.ceil(GLASS_HALF_MM * px_per_mm))
    h, w = bgr.shape[:2]
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    inside = ((xy[:, 0] > half + 2) & (xy[:, 1] > half + 2) & (xy[:, 0] < w - half - 3)
              & (xy[:, 1] < h - half - 3))
    if strength is not None:
        strength = np.asarray(strength, float)[inside]
    xy = xy[inside]
    if strength is not None and len(xy) > GLASS_MAX_DOTS:
        xy = xy[np.argsort(-strength)[:GLASS_MAX_DOTS]]
    out["dots"] = int(len(xy))
    if len(xy) < SIGN_CUE_MIN_DOTS:
        out["why"] = f"{len(xy)} dots ({SIGN_CUE_MIN_DOTS} needed)"
        return out
    top = 65535.0 if bgr.dtype == np.uint16 else (1.0 if bgr.dtype.kind == "f" and bgr.max() <= 1.0 else 255.0)
    blue = _channel_cue(np.ascontiguousarray(bgr[:, :, 0], np.float32) * np.float32(255.0 / top), xy, px_per_mm)
    red = _channel_cue(np.ascontiguousarray(bgr[:, :, 2], np.float32) * np.float32(255.0 / top), xy, px_per_mm)
    b_over_r = blue["paper"] / max(red["paper"], 1e-9)
    # the shading's white share: its blue over red (odd amplitudes) over the paper's; 1 where the dots' image is the
    # paper's colour times a grey image (a uniform tint: nothing white anywhere for the even part to lack)
    shading_white = (blue["odd"] / max(red["odd"], 1e-9)) / max(b_over_r, 1e-9)
    out.update(br_even_c=round(blue["even_c"] - red["even_c"], 4), br_disk=round(blue["disk"] - red["disk"], 4),
               paper_blue_over_red=round(b_over_r, 4), odd_levels_blue=round(blue["odd"], 2),
               odd_levels_red=round(red["odd"], 2), shading_white=round(shading_white, 4))
    if b_over_r > GLASS_MAX_PAPER_BLUE_OVER_RED:
        out["why"] = (f"the paper is not tinted (blue over red {b_over_r:.2f}, at most "
                      f"{GLASS_MAX_PAPER_BLUE_OVER_RED:g} needed): a white component has no colour to show")
        return out
    if min(blue["odd"], red["odd"]) < GLASS_MIN_ODD_LEVELS:
        out["why"] = f"the dots' shading is too faint in a channel (under {GLASS_MIN_ODD_LEVELS:g} grey levels)"
        return out
    even_c, disk = out["br_even_c"], out["br_disk"]
    if even_c < GLASS_EVEN_C[0] and disk < GLASS_DISK[0] and shading_white < GLASS_MIN_SHADING_WHITE:
        out["why"] = (f"no white component anywhere in the dots' image (their shading as coloured as the paper: blue "
                      f"over red {shading_white:.2f} times the paper's, {GLASS_MIN_SHADING_WHITE:g} needed), so its "
                      f"want at the centre (br_even_c {even_c:+.2f}, br_disk {disk:+.2f}) does not tell pits from "
                      f"bumps: a uniform tint or a scanner without the contact highlight")
    elif even_c < GLASS_EVEN_C[0] and disk < GLASS_DISK[0]:
        out["call"] = "pits"
    elif even_c > GLASS_EVEN_C[1] and disk > GLASS_DISK[1]:
        out["call"] = "bumps"
    else:
        out["why"] = (f"between the calls (pits: br_even_c under {GLASS_EVEN_C[0]:g} and br_disk under "
                      f"{GLASS_DISK[0]:g}; bumps: over {GLASS_EVEN_C[1]:g} and {GLASS_DISK[1]:g})")
    return out

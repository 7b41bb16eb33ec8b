"""The matched detector: embossed dots by their light-and-shadow signature, strengths from a template fit.

The local contrast is correlated with the signature of a bump under raking light (an odd kernel
along the light direction), so that the highlight and the shadow of one dot make a single
response; bumps respond positively and the other side's pits negatively. Generous candidates
then get their strength from a joint fit of the sheet's own learned dot templates.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..lazy_scipy import map_coordinates
from .filters import embossed_at, half_responses, noise_sigma
from .light import bump_sign_from_templates, given_light_doubt, two_kinds_seen, width_cue
from .peaks import check_candidate_count, odd_window_px, signed_maxima, subpixel_peaks
from .templates import fit_templates, pits_without_shadow, render_model, residual_candidates, template_positions

#: candidates whose own correlation with their template is under this share of `min_strength` are
#: not fitted jointly (amplitude 0)
SIGNIFICANT_SHARE = 0.1
#: the template positions' residual is the residual search's less the model of the amplitudes the second joint
#: fit moved by more than this (the sheet's typical dot is 1; FISTA's own tolerance is 1e-7): the rest of the
#: model within about 1e-6 of the contrast's units, a third of the dots rendered again
MODEL_CHANGE = 1e-6
#: the radius (share of the nominal one) of the second candidate score, for undersized dots
SMALL_DOT_SHARE = 0.6


#: a dot seen by its dark side alone: its odd response and its dark half's response beyond this many times
#: the candidates' threshold (3 sigma of the odd response's noise), its bright half not dark
SHADED_THRESHOLDS = 2.0
#: and no response of the other sign within this many nominal radii on its dark side (:func:`shaded_at`) as
#: strong as this share of its own (a dot's own side lobe there: 0.66-0.84 of its main lobe on capture_random seed
#: 5's pits; a bump casting the shadow a shaded pit would be: 0.75-2.6, median 1.8, on seed 12's)
SHADED_REACH = 3.0
SHADED_OTHER_SHARE = 1.0
#: and only on a sheet whose dots of that sign, seen by both halves as strong, have a bright half under this share
#: of their dark half (the median's over the median's): the light is steep. A Lambertian wall of slope a lit from
#: an elevation e brightens by sin(e + a) - sin(e) and darkens by sin(e) - sin(e - a) (nothing under e < a): 40 deg
#: walls give 0.25 at 59 deg, 0.47 at 45 deg, 0.88 at 30 deg. Measured: capture_random seeds 5 (pits, 58.7 deg) 0.14,
#: 46 (pits, 59.4 deg) 0.21, 10 (bumps, 51.2 deg) 0.25; seed 12 (bumps, 16.8 deg) 0.60; DSBI's flatbed scans 1.4-1.7
#: (a bump's top on the glass is its brightest part), where the marks seen by their dark side alone are the paper's
#: texture and the other face's pits (M+1, M+2 fell to 73-79 dots without this)
SHADED_STEEP_RATIO = 0.5
#: the least number of such dots the share is measured on (fewer: no dot is taken by its dark side alone)
SHADED_MIN_DOTS = 10


def steep_for_shading(bright: np.ndarray, dark: np.ndarray) -> tuple[bool, float]:
    """Whether dots whose bright and dark halves' responses are `bright`, `dark` (one sign's, seen by both
    halves) show the steep light's shading (:data:`SHADED_STEEP_RATIO`), and their median share."""
    if len(dark) < SHADED_MIN_DOTS or not np.median(dark) > 0:
        return False, float("nan")
    share = float(np.median(bright) / np.median(dark))
    return share <= SHADED_STEEP_RATIO, share


def shaded_at(lit: np.ndarray, far: np.ndarray, odd: np.ndarray, threshold: float, idx: np.ndarray,
              light_unit: np.ndarray, radius_px: float, embossed: np.ndarray | None = None,
              notes: dict | None = None) -> np.ndarray:
    """Candidates at the flat pixel indices `idx` whose dark side alone stands out of the noise.

    :func:`~braillecheck.dots.filters.embossed_at` asks of a dot its bright side over the threshold: a
    bump's lit half (its highlight), a pit's far half (its lit far wall). Under a steep light a facet
    turned to the light gains at most 1 / sin(elevation) over the paper (1.17 at 59 deg) while the side
    turned away darkens steeply: on a noisy image some dots' bright half is at the paper's level with an
    odd response as strong as any (capture_random seed 5, pits, 58.7 deg, noise x2.3, JPEG 82: 4 of 362
    pits, far half -0.4..+0.04 thresholds where the kept pits' median is 0.9, odd -10..-11.5 thresholds;
    seed 10, bumps, 51.2 deg, 0.26 mm motion, noise x3.5: 1 bump, lit half +0.1, odd +9.6). Such a dot is a
    candidate when its odd response and its dark half's are beyond SHADED_THRESHOLDS thresholds (6 sigma),
    its bright half is not dark (a dark mark centred there darkens both halves), and no dot of the other
    sign as strong as itself (SHADED_OTHER_SHARE) lies within SHADED_REACH nominal radii on the side its dark
    half faces: a bump's cast shadow under a low light is a pit's dark half without its lit wall, beside the
    stronger bump (seed 12, 16.8 deg: without this the shadows outnumbered the bumps and the sheet's sign
    turned; a dot's own side lobe there is weaker than its main lobe). The template fit and the
    lattice then judge it as any candidate.

    A missing bright half is a dot's only where the light is steep enough that its shading explains it:
    `embossed` (at `idx`, the candidates :func:`~braillecheck.dots.filters.embossed_at` takes) are the
    sheet's dots seen by both halves; of those of a sign as strong as a shaded one must be, the bright
    half's median over the dark half's must be at most SHADED_STEEP_RATIO (:func:`steep_for_shading`),
    else no candidate of that sign is taken by its dark side (without `embossed`, none). `notes` gets per
    sign the share and the number of dots it was measured on.
    """
    t = np.float32(SHADED_THRESHOLDS * threshold)
    t1 = np.float32(threshold)
    lit_v, far_v, r = np.ravel(lit)[idx], np.ravel(far)[idx], np.ravel(odd)[idx]
    bumps = (r > t) & (far_v < -t) & (lit_v > -t1)
    pits = (r < -t) & (lit_v < -t) & (far_v > -t1)
    for kind, sel, bright, dark in (("bumps", r > t, lit_v, -far_v), ("pits", r < -t, far_v, -lit_v)):
        seen = sel if embossed is None else sel & embossed
        steep, share = steep_for_shading(bright[seen], dark[seen]) if embossed is not None else (False, np.nan)
        if notes is not None and seen.any():
            notes[kind] = {"bright_over_dark": round(share, 3), "dots": int(seen.sum()), "steep": bool(steep)}
        if not steep:
            if kind == "bumps":
                bumps[:] = False
            else:
                pits[:] = False
    shaded = bumps | pits
    if shaded.any():
        ys, xs = np.divmod(idx[shaded], odd.shape[1])
        sign = np.where(bumps[shaded], 1.0, -1.0)
        # the other sign's dot a pit's shadow would be cast by lies towards the light (a bump's shadow), and
        # the pit a bump's dark half would be the lit rim of lies away from it
        other = np.zeros(len(xs))
        for k in np.arange(1.0, SHADED_REACH + 0.01, 0.5):
            px = xs - sign * k * radius_px * light_unit[0]
            py = ys - sign * k * radius_px * light_unit[1]
            other = np.maximum(other, -sign * map_coordinates(odd, [py, px], order=1, mode="nearest"))
        keep = shaded.copy()
        keep[shaded] = other < SHADED_OTHER_SHARE * np.abs(r[shaded])
        shaded = keep
    return shaded


def matched_candidates(contrast: np.ndarray, valid: np.ndarray, px_per_mm: float, light_unit: np.ndarray,
                       responses, settings, info: dict):
    """The matched detector's dots at the detection scale.

    Parameters
    ----------
    contrast, valid : numpy.ndarray
        Local contrast and sheet mask at the detection scale.
    px_per_mm : float
        The detection scale, pixels per mm.
    light_unit : numpy.ndarray
        (2,) unit vector towards the light (:func:`~braillecheck.dots.light.light_direction`).
    responses : tuple or None
        The odd filter's x, y responses, if at hand.
    settings : DotSettings
        Nominal diameter, smallest pitch, minimum strength, and the light (auto: its sign may be
        turned by the templates' widths).
    info : dict
        Detection notes for the summary; updated (candidates, light, centres).

    Returns
    -------
    centres_px : numpy.ndarray
        (N, 2) detection-scale pixels of the kept dots (template-fit positions).
    response : numpy.ndarray
        (N,) their signed filter responses (> 0 this side's bumps, < 0 the other side's pits).
    light_unit : numpy.ndarray
        The light's unit vector, turned round where the templates showed the other sign's dots to
        be the bumps.
    """
    radius_px = settings.nominal_diameter_mm / 2 * px_per_mm
    lit, far = half_responses(contrast, light_unit, radius_px, responses)
    odd = lit - far
    # generous candidates (3 sigma of the response noise, each sign on its own), then every
    # candidate's strength from a joint fit of the sheet's own dot templates: a side lobe or a
    # shadow explained by a stronger neighbour gets no strength of its own
    inner = cv2.erode(valid.astype(np.uint8), np.ones((2 * int(radius_px * 1.25) + 1,) * 2, np.uint8)) > 0
    threshold = 3 * noise_sigma(odd)
    # an undersized dot's highlight lies inside the nominal filter's lit half, where its weights
    # are small: the same score at SMALL_DOT_SHARE of the nominal radius finds it
    lit_s, far_s = half_responses(contrast, light_unit, SMALL_DOT_SHARE * radius_px)
    threshold_s = 3 * noise_sigma(lit_s, minus=far_s)

    def candidate(idx):  # the embossed scores over their noise, within the sheet, at the extrema only
        ok = np.ravel(inner)[idx] & np.ravel(valid)[idx]
        idx = idx[ok]
        seen = embossed_at(lit, far, odd, threshold, idx)
        seen_s = embossed_at(lit_s, far_s, None, threshold_s, idx)
        notes: dict = {}
        dark_only = shaded_at(lit, far, odd, threshold, idx, light_unit, radius_px, seen, notes) & ~seen & ~seen_s
        for kind in notes:
            shading.setdefault(kind, notes[kind])["added"] = int(dark_only.sum())
        ok[ok] = seen | seen_s | dark_only
        return ok

    shading: dict = {}  # per sign: the share of the dots' bright half, and the candidates taken by their dark side

    seeds = signed_maxima(odd, candidate, odd_window_px(px_per_mm * settings.min_pitch_mm * 0.6))
    info["candidates"] = int(len(seeds))
    if shading:
        info["candidates_shaded"] = shading
    check_candidate_count(len(seeds))
    response = odd[seeds[:, 1].astype(int), seeds[:, 0].astype(int)] if len(seeds) else np.zeros(0)
    centres = subpixel_peaks(odd, seeds, response)
    # a candidate correlating with its template under a tenth of the weakest dot kept is noise or
    # paper texture: it stays out of the joint fit (the fit's cost follows the dots)
    floor = SIGNIFICANT_SHARE * settings.min_strength
    fit = fit_templates(contrast, centres, response, radius_px, px_per_mm, floor=floor, light_unit=light_unit,
                        two_kinds=two_kinds_seen(info.get("ink_check") or {}))
    if fit.templates is not None and settings.light.is_auto:
        flip, how = bump_sign_from_templates(fit.templates, fit.learned)
        if flip:  # the other sign's dots are the bumps: the light comes from the other side
            light_unit, response = -light_unit, -response
            lit, far = far, lit
            fit.swap_signs()
            info["light_vector"] = [float(light_unit[0]), float(light_unit[1])]
        if how:
            info["light"] = f"auto ({settings.light.image_angle_deg(light_unit):.0f} deg in the image; sign: {how})"
    if fit.templates is not None:
        info["sign_cue"] = width_cue(fit.templates, fit.learned)
        doubt = given_light_doubt(fit.templates, fit.learned, settings.light)
        if doubt:  # a given light the templates contradict: measured as given, with a warning
            info.setdefault("warnings", []).append(doubt)
        # dots hidden by a stronger neighbour's lobe (a faint pit beside a bump's shadow is no
        # maximum of its own): candidates again on what the fitted dots leave unexplained, then
        # one joint fit of all with the same templates
        unexplained: dict = {}
        new_px, new_response = residual_candidates(contrast, valid, inner, light_unit, radius_px, centres, response,
                                                   fit, px_per_mm, settings.min_pitch_mm, keep=unexplained)
        info["candidates_from_residual"] = int(len(new_px))
        residual = unexplained["residual"]
        if len(new_px):
            first = np.concatenate([fit.amplitude, np.zeros(len(new_px))])
            centres = np.concatenate([centres, new_px])
            response = np.concatenate([response, new_response])
            fit = fit_templates(contrast, centres, response, radius_px, px_per_mm, previous=fit, floor=floor)
            # the second fit's residual: the first's less the model of what changed (the amplitudes that moved
            # by more than MODEL_CHANGE; the others' part of the model stays within that of the second fit's)
            change = fit.amplitude - first
            moved = np.abs(change) > MODEL_CHANGE
            residual -= render_model(contrast.shape, centres[moved], change[moved],
                                     np.where(response[moved] >= 0, 1, -1), fit.templates, signed=True)
    info["candidates_fitted"] = int(fit.fitted)
    keep = fit.amplitude >= settings.min_strength
    weak = (fit.amplitude >= floor) & ~keep  # under min_strength: looked at again on the lattice's empty sites
    if settings.weak_sites_px is not None and weak.any():  # (braillecheck.worn's second pass) kept there
        from ..worn import at_sites

        keep |= weak & at_sites(centres, settings.weak_sites_px, px_per_mm)
    info["_weak"] = {"xy_px": centres[weak & ~keep].copy(), "amplitude": fit.amplitude[weak & ~keep],
                     "sign": np.where(response[weak & ~keep] >= 0, 1, -1), "templates": fit.templates}
    if fit.templates is not None:
        # each dot where the sheet's own template fits it best, not where the generic odd filter peaks
        centres = template_positions(contrast, centres, fit.amplitude, np.where(response >= 0, 1, -1), fit.templates,
                                     keep, weight_radius_px=1.5 * radius_px, max_shift_px=0.5 * radius_px,
                                     residual=residual)
        info["centres"] = "template fit"
    keep &= ~pits_without_shadow(lit, centres, response, keep)
    return centres[keep], response[keep], light_unit

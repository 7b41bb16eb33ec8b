"""The matched detector's dot model: the sheet's own dot templates, fitted jointly at all candidates.

Every candidate's strength comes from a joint non-negative fit of the sheet's learned templates
(:func:`fit_templates`), and each kept dot's position from a shift of its template
(:func:`template_positions`). Dots hidden by a stronger neighbour's lobe are found on what the
fitted dots leave unexplained (:func:`residual_candidates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..lazy_scipy import cKDTree, csr_matrix, csr_matvec, map_coordinates
from .filters import embossed_at, half_responses, noise_sigma, sample_patches
from .peaks import SIDE_LOBE_RATIO, SIDE_LOBE_REACH, odd_window_px, signed_maxima, subpixel_peaks


def _signs(response: np.ndarray) -> np.ndarray:
    """+1 for candidates of positive (or zero) response, -1 for negative ones."""
    return np.where(response >= 0, 1, -1)


@dataclass
class TemplateFit:
    """What :func:`fit_templates` found.

    Attributes
    ----------
    amplitude : numpy.ndarray
        (N,) every candidate's strength, in units of its sign's template (the sheet's typical dot).
    templates : dict or None
        {+1: bump template, -1: pit template} (contrast patches), None when there were too few
        dots to learn from.
    learned : dict
        How many strong dots each template was learned from (0: borrowed from the other sign).
    patches : numpy.ndarray
        (M, P, P) the contrast patches of the candidates this fit sampled: all N of a first fit, the added ones
        of a fit with `previous` (:func:`fit_templates`; the first ones' are the previous fit's).
    fitted : int
        How many candidates entered the joint fit (the significant ones, :func:`fit_amplitudes`).
    correlations : numpy.ndarray or None
        (N,) each candidate's patch correlated with its sign's template (the fit's right-hand side), None
        without templates.
    """

    amplitude: np.ndarray
    templates: dict | None
    learned: dict
    patches: np.ndarray
    fitted: int = 0
    correlations: np.ndarray | None = None

    def swap_signs(self):
        """The same fit with the light from the other side: bumps and pits trade places."""
        if self.templates is not None:
            self.templates = {1: self.templates[-1], -1: self.templates[1]}
        self.learned = {1: self.learned.get(-1, 0), -1: self.learned.get(1, 0)}


def patch_half_width_px(radius_px: float) -> int:
    """Half width (pixels) of the square patch a template covers: 2.2 dot radii."""
    return int(np.ceil(2.2 * radius_px))


def fit_templates(contrast: np.ndarray, centres_px: np.ndarray, response: np.ndarray, radius_px: float,
                  px_per_mm: float, exclusive_mm: float = 1.6, comparable: float = 0.6,
                  previous: TemplateFit | None = None, floor: float = 0.0,
                  light_unit: np.ndarray | None = None, two_kinds: bool = False) -> TemplateFit:
    """Strength of every candidate, in units of the sheet's typical dot of its sign.

    The sheet's own templates, the median contrast patch of its strong bumps and of its strong
    pits, are fitted to the contrast image jointly at all candidates (non-negative least squares
    on amplitudes: contrast ~ sum_i a_i T_i(x - p_i)). Where a strong pit's shadow looks like a
    faint bump beside it, the pit's template already explains it and the bump's amplitude goes to
    zero; a real faint dot beside a strong one keeps the part of the image only it explains.

    The templates are learned only from candidates with no candidate of the other sign within
    `exclusive_mm` whose filter response is at least `comparable` times theirs: a bump and a pit
    cannot overlap on paper, so such a pair is one dot and its opposite-sign lobe (otherwise, on
    a sheet with many more pits than bumps, the bump template learns to explain pits). A weaker
    candidate on the light axis of a stronger one, within reach of its side lobes (under
    :data:`~braillecheck.dots.peaks.SIDE_LOBE_RATIO` of its response, as
    :func:`~braillecheck.dots.peaks.drop_side_lobes` has it), is that dot's side lobe: it
    leaves the dot clean (the odd filter's side lobes reach about 0.65 of their dot's response
    under soft light: by the rule above every such dot would be unusable, and the templates
    would be learned from what is left, paper texture).

    Parameters
    ----------
    contrast : numpy.ndarray
        Local contrast at the detection scale.
    centres_px : numpy.ndarray
        (N, 2) sub-pixel candidate positions, pixels.
    response : numpy.ndarray
        (N,) their signed filter responses (> 0 bumps, < 0 pits).
    radius_px : float
        Nominal dot radius, pixels.
    px_per_mm : float
        Scale, pixels per mm.
    previous : TemplateFit, optional
        A fit of the first candidates of `centres_px`; its templates are kept, its correlations reused
        (only the added candidates' patches are sampled), and all candidates are fitted again.
    floor : float
        Candidates correlating with their template less than this share of the typical dot get
        amplitude 0 without entering the joint fit (see :func:`fit_amplitudes`).
    light_unit : numpy.ndarray, optional
        (2,) unit vector towards the light: side lobes on its axis do not make their dot unclean.
    two_kinds : bool
        The sheet was seen to have both kinds of dot under a steep light
        (:func:`~braillecheck.dots.light.two_kinds_seen`): each sign's template is kept where it looks like the
        other's turned by 180 deg too (:func:`learn_templates`).

    Returns
    -------
    TemplateFit
    """
    n = len(centres_px)
    h = patch_half_width_px(radius_px)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    if n == 0:
        return TemplateFit(np.zeros(0), None, {1: 0, -1: 0}, np.zeros((0, 2 * h + 1, 2 * h + 1)))
    signs = _signs(response)
    strength = np.abs(response)
    done = 0 if previous is None else len(previous.amplitude)
    patches = sample_patches(contrast, centres_px[done:], xx, yy)
    if previous is not None:
        # (the first candidates' correlations are the previous fit's: only the added ones' patches are sampled and
        # correlated, not all of them copied and correlated again)
        b = np.concatenate([previous.correlations, correlations(patches, previous.templates, signs[done:])])
        # (the first fit's amplitudes as the start: a few added candidates change the solution little)
        start = np.concatenate([previous.amplitude, np.zeros(n - done)])
        amplitude, fitted = fit_amplitudes(None, previous.templates, centres_px, signs, h, floor, start=start,
                                           b=b)
        return TemplateFit(amplitude, previous.templates, previous.learned, patches, fitted, b)
    clean = np.ones(n, bool)
    pairs = cKDTree(centres_px).query_pairs(exclusive_mm * px_per_mm, output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        opposite = signs[i] != signs[j]
        i, j = i[opposite], j[opposite]
        # j_lobe: j is i's side lobe (so i stays clean); i_lobe: i is j's
        j_lobe = i_lobe = np.zeros(len(i), bool)
        if light_unit is not None:
            d = centres_px[j] - centres_px[i]
            dist = np.hypot(d[:, 0], d[:, 1])
            on_axis = (np.abs(d @ np.asarray(light_unit, float)) >= 0.8 * dist) & (dist <= SIDE_LOBE_REACH * radius_px)
            j_lobe = on_axis & (strength[j] < SIDE_LOBE_RATIO * strength[i])
            i_lobe = on_axis & (strength[i] < SIDE_LOBE_RATIO * strength[j])
        clean[i[(strength[j] >= comparable * strength[i]) & ~j_lobe]] = False
        clean[j[(strength[i] >= comparable * strength[j]) & ~i_lobe]] = False
    templates, learned = learn_templates(patches, signs, strength, clean, turned_alike=two_kinds)
    if templates is None:  # too few dots to learn from: strength relative to the strongest candidate
        return TemplateFit(strength / max(float(strength.max()), 1e-12), None, learned, patches)
    b = correlations(patches, templates, signs)
    amplitude, fitted = fit_amplitudes(None, templates, centres_px, signs, h, floor, b=b)
    return TemplateFit(amplitude, templates, learned, patches, fitted, b)


def learn_templates(patches: np.ndarray, signs: np.ndarray, strength: np.ndarray, usable: np.ndarray,
                    strong_share: float = 0.5, n_min: int = 20, turned_alike: bool = False):
    """The median patch of each sign's strong usable candidates.

    'Strong': at least `strong_share` of the sign's 90th percentile of `strength` and 0.35 of the
    stronger sign's. (Not of all candidates pooled: where the dots are under a tenth of the usable
    candidates, the pooled percentile falls into the paper's noise, and on a one-sided sheet the
    other sign's noise maxima passed as strong pits, with a wide template that turned the light
    round.) A side with too few (`n_min`) strong dots of its own (a one-sided sheet), or whose
    template does not look like the other side's with light and shadow swapped, borrows the mirror
    image of the other: to first order a pit is a bump with light and shadow swapped. With `turned_alike` (both
    kinds seen under a steep light) a template like the other's turned by 180 deg is kept too (:func:`_alike`).

    Returns
    -------
    templates : dict or None
        {+1: bumps, -1: pits} float64 patches, or None when neither sign has enough strong dots.
    learned : dict
        How many strong candidates each template was learned from (0: borrowed).
    """
    top = max((float(np.percentile(strength[usable & (signs == sign)], 90)) for sign in (1, -1)
               if (usable & (signs == sign)).sum() >= n_min), default=0.0)
    templates, learned = {}, {1: 0, -1: 0}
    for sign in (1, -1):
        selected = (signs == sign) & usable
        if selected.sum() < n_min:
            continue
        strong = selected & (strength >= max(strong_share * np.percentile(strength[selected], 90), 0.35 * top))
        if strong.sum() < n_min:
            continue
        # (each pixel's median along a contiguous row: numpy's values, in 2/3 of the time at 3000 patches)
        chosen = patches[np.nonzero(strong)[0][:3000]]
        templates[sign] = np.median(np.ascontiguousarray(chosen.reshape(len(chosen), -1).T), axis=1).reshape(
            chosen.shape[1:])
        learned[sign] = int(strong.sum())
    if not templates:
        return None, learned
    for sign in (1, -1):
        other = templates.get(-sign)
        own = templates.get(sign)
        if other is not None and (own is None or not _alike(own, other, turned_alike)):
            templates[sign] = -other
            learned[sign] = 0
    return {sign: t.astype(np.float64) for sign, t in templates.items()}, learned


def _alike(own: np.ndarray, other: np.ndarray, turned: bool, least: float = 0.3) -> bool:
    """Whether a sign's template looks like the other sign's with light and shadow swapped: like its negative
    (a raking light: the shading is odd, a pit's lit wall where a bump's shadow is), or, with `turned`, like it
    turned by 180 deg (a pit lit from one side is a bump lit from the other, whatever the light: under a steep
    light the shaded slope's darkening far outweighs the lit slope's brightening and the negative is no
    likeness; interpoint at 55-59 deg, capture_random seeds 43, 72: the bumps' template was replaced by the
    pits' negative, every bump fell under the strength floor and the sheet was refused). Only where both kinds
    were seen: on a one-kind sheet under a light 70 deg high the bumps' shaded lobes, taken for the other sign,
    look like the bumps turned, and kept they made a reading of lobes (benchmarks/ink_or_steep.py: 7.5 % recall
    where the sheet read as ink after all is 100 %)."""
    a = own.ravel()
    if np.corrcoef(a, -other.ravel())[0, 1] >= least:
        return True
    return bool(turned and np.corrcoef(a, other[::-1, ::-1].ravel())[0, 1] >= least)


def correlations(patches: np.ndarray, templates: dict, signs: np.ndarray) -> np.ndarray:
    """(N,) each of the (N, P, P) `patches` correlated with its sign's template (`signs`: +1, -1)."""
    flat = patches.reshape(len(patches), -1)  # (BLAS's matrix-vector products: a third of einsum's time)
    return np.where(signs == 1, flat @ templates[1].ravel(), flat @ templates[-1].ravel())


def fit_amplitudes(patches: np.ndarray | None, templates: dict, centres_px: np.ndarray, signs: np.ndarray,
                   half_width_px: int, floor: float = 0.0, start: np.ndarray | None = None,
                   b: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Non-negative amplitudes a minimising ``|contrast - sum_i a_i T_sign_i(x - p_i)|^2`` over the patches.

    The Gram matrix is the templates' cross-correlation at the candidates' offsets (sparse:
    patches further apart than their size do not overlap); FISTA solves it. Returns the (N,)
    amplitudes, 1 being as strong as the template (the median strong dot of that sign), and how
    many candidates entered the fit.

    With `floor` > 0 only the significant candidates enter the iterations: first those whose
    patch alone correlates with their template at least `floor` times the template itself (the
    amplitude each would get on its own), then, until none is left, every other candidate that
    the fitted ones leave that much unexplained (``b_i - (G a)_i >= floor G_ii``: a faint pit beside
    a bump's shadow is hidden alone and shows once the bump is fitted). The others keep amplitude
    0 (the full fit gives them under about `floor`), so that the fit's cost follows the dots, not
    the paper's texture or the noise, whose maxima are most candidates.

    `start` (N,), optional: amplitudes near the solution (a fit of most of the same candidates) to
    start the iterations from; each round of the significant set starts from the round before.
    `b` (N,), optional: the patches' :func:`correlations`, if at hand (`patches` may then be None).
    """
    if b is None:
        b = correlations(patches, templates, signs)
    gram = _gram(templates, centres_px, signs, half_width_px)
    n = len(centres_px)
    a = np.zeros(n) if start is None else np.maximum(np.asarray(start, np.float64), 0)
    if floor <= 0:
        return _fista(gram, b, a), n
    diagonal = gram.diagonal()
    active = b >= floor * diagonal
    for _ in range(10):
        idx = np.nonzero(active)[0]
        a[~active] = 0
        if len(idx):
            a[idx] = _fista(gram[idx][:, idx], b[idx], a[idx])
        unexplained = b - gram @ a
        more = ~active & (unexplained >= floor * diagonal)
        if not more.any():
            break
        active |= more
    return a, int(active.sum())


def _gram(templates: dict, centres_px: np.ndarray, signs: np.ndarray, half_width_px: int):
    """The sparse Gram matrix ``G_ij = <T_i(x - p_i), T_j(x - p_j)>`` of the candidates' templates."""
    h = half_width_px
    n = len(centres_px)
    pairs = cKDTree(centres_px).query_pairs(2 * h, output_type="ndarray")
    rows = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    offsets = centres_px[cols] - centres_px[rows]
    values = np.zeros(len(rows))
    for a in (1, -1):
        for c in (1, -1):
            m = (signs[rows] == a) & (signs[cols] == c)
            if m.any():  # <T_a(x - p_i), T_c(x - p_j)> is the templates' cross-correlation at p_j - p_i
                # the full 2-D cross-correlation (scipy.signal.correlate2d(T_a, T_c, "full"); cv2 is
                # 30 times faster than scipy.ndimage.correlate here, and scipy.signal costs 0.5 s to import)
                cross = cv2.filter2D(np.pad(templates[a], 2 * h), cv2.CV_64F, templates[c],
                                     borderType=cv2.BORDER_CONSTANT)[h:h + 4 * h + 1, h:h + 4 * h + 1]
                values[m] = map_coordinates(cross, [offsets[m, 1] + 2 * h, offsets[m, 0] + 2 * h], order=1,
                                            mode="constant")
    return csr_matrix((values, (rows, cols)), shape=(n, n))


#: FISTA stops once a step moves no amplitude by more than this (in units of the sheet's typical dot): on the
#: DSBI pages' fits the amplitudes are then within 1e-6 of the solution (3000 steps), against a kept dot's
#: 0.4 and a significant candidate's 0.04 (benchmarks/README.md, "Session 19, a DSBI page")
FISTA_STEP_TOL = 1e-7


def _fista(gram, b: np.ndarray, a: np.ndarray, iterations: int = 300, step_tol: float = FISTA_STEP_TOL) -> np.ndarray:
    """Accelerated projected gradient (FISTA) for min 1/2 a'Ga - b'a, a >= 0, from `a`: at most `iterations`
    steps, fewer once a step moves no amplitude by more than `step_tol`.

    The momentum restarts where a step goes against the one before (O'Donoghue and Candes' gradient scheme:
    ``(y - a_new) . (a_new - a) > 0``): on the DSBI pages' fits a third of the steps to the same tolerance.
    The iterations' vector operations run in place, and ``G y`` by the routine ``gram @ y`` calls
    (scipy's CSR product, into zeros), without a new array and scipy's dispatch at every step (the
    fit's cost was mostly that, at a few thousand candidates).
    """
    if len(b) == 0:
        return a
    lipschitz = float(np.abs(gram).sum(axis=1).max())
    n = len(b)
    _csr_matvec = csr_matvec()
    direct = (_csr_matvec is not None and getattr(gram, "format", "") == "csr" and gram.dtype == np.float64
              and b.dtype == np.float64 and gram.shape == (n, n))
    a = np.array(a, np.float64)
    y = a.copy()
    a_new = np.empty(n)
    g = np.empty(n)
    t = 1.0
    for _ in range(iterations):
        if direct:
            g.fill(0.0)
            _csr_matvec(n, n, gram.indptr, gram.indices, gram.data, y, g)
        else:
            g[:] = gram @ y
        g -= b
        g /= lipschitz
        np.subtract(y, g, out=g)
        np.maximum(g, 0, out=a_new)
        np.subtract(y, a_new, out=g)  # (y - a_new: the gradient step's direction, against the step taken)
        np.subtract(a_new, a, out=y)  # the step taken
        if max(float(y.max()), -float(y.min())) <= step_tol:
            return a_new
        if float(g @ y) > 0:  # the step goes against the gradient mapping: momentum off
            t = 1.0
        t_new = (1 + math.sqrt(1 + 4 * t * t)) / 2
        y *= (t - 1) / t_new
        y += a_new
        a, a_new = a_new, a
        t = t_new
    return a


def render_model(shape, centres_px: np.ndarray, amplitude: np.ndarray, signs: np.ndarray,
                 templates: dict, signed: bool = False) -> np.ndarray:
    """The fitted model ``sum_i a_i T_sign_i(x - p_i)`` as a float32 image of `shape`.

    Each dot with a positive amplitude adds its template, shifted to its sub-pixel position
    (bilinear: the same as bilinear impulses convolved with the template), into the image; the
    parts outside the image are dropped. The cost grows with the number of fitted dots, not with
    the image's area. The patches are built in float64 and summed in float32, both signs into one
    image (a float64 image per sign, summed and cast, cost 2-3 times as much on a 4 MP page for
    the same values to float32 rounding). Returns a view into an image with a margin. With `signed`, dots of
    negative amplitude are added too (a change of amplitudes); otherwise only the positive ones are.
    """
    height, width = shape
    p = next(iter(templates.values())).shape[0] if templates else 0
    margin = p + 1
    # each dot's (P + 1) x (P + 1) patch (the template at the four integer positions around it,
    # bilinear weights; top-left pixel (x0 - h, y0 - h)), built for a block of dots at a time,
    # added in turn into an image with a margin of a patch all round: what falls outside the
    # image lands in the margin, which is cut off
    acc = np.zeros((height + 2 * margin, width + 2 * margin), np.float32)
    for sign in (1, -1):
        m = (signs == sign) & ((amplitude != 0) if signed else (amplitude > 0))
        if not m.any():
            continue
        template = np.asarray(templates[sign], np.float64)
        h = p // 2
        x, y, a = centres_px[m, 0], centres_px[m, 1], amplitude[m]
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        fx, fy = x - x0, y - y0
        weights = []
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            inside = (x0 + dx >= 0) & (x0 + dx < width) & (y0 + dy >= 0) & (y0 + dy < height)
            weights.append((dx, dy, a * w * inside))
        cols = np.clip(x0 - h + margin, 0, width + margin)
        rows = np.clip(y0 - h + margin, 0, height + margin)
        layer = _disjoint_layers(rows, cols, p + 1)
        windows = np.lib.stride_tricks.sliding_window_view(acc, (p + 1, p + 1), writeable=True)
        block = 256
        patch = np.zeros((block, p + 1, p + 1))
        for c in range(0, len(x), block):
            n = min(block, len(x) - c)
            patch[:n] = 0
            for dx, dy, w in weights:
                patch[:n, dy:dy + p, dx:dx + p] += w[c:c + n, None, None] * template
            patch32 = patch[:n].astype(np.float32)
            # each layer's patches overlap none of its others: added in one indexed step (a window written
            # back once; dots in the same layer never share a pixel)
            lay = layer[c:c + n]
            for k in np.unique(lay):
                m = np.nonzero(lay == k)[0]
                windows[rows[c + m], cols[c + m]] += patch32[m]
    return acc[margin:margin + height, margin:margin + width]


def _disjoint_layers(rows: np.ndarray, cols: np.ndarray, size: int) -> np.ndarray:
    """A layer number for each square of side `size` at top-left (rows, cols): no two squares of a layer overlap.

    The squares' corners on a grid of cells of side `size`: squares whose cells are of the same parity in both
    axes and not the same cell are at least `size` + 1 apart in one axis; the squares of one cell are told
    apart by their rank in it. So at most 4 times the most squares in a cell layers."""
    if not len(rows):
        return np.zeros(0, int)
    ci, cj = rows // size, cols // size
    cell = ci * (int(cj.max()) + 1) + cj
    order = np.argsort(cell, kind="stable")
    sorted_cell = cell[order]
    first = np.searchsorted(sorted_cell, sorted_cell, side="left")
    rank = np.empty(len(rows), int)
    rank[order] = np.arange(len(rows)) - first
    return rank * 4 + (ci % 2) * 2 + (cj % 2)


def residual_candidates(contrast: np.ndarray, valid: np.ndarray, inner: np.ndarray, light_unit, radius_px: float,
                        centres_px: np.ndarray, response: np.ndarray, fit: TemplateFit, px_per_mm: float,
                        min_pitch_mm: float, keep: dict | None = None):
    """Candidates on the contrast the fitted dots leave unexplained, found as the first ones were.

    None is kept that is the same sign and closer than half the smallest pitch to a candidate
    already there (that is an imperfect template fit's rest). `keep`, if given, gets the residual image
    (``"residual"``: the contrast less the fit's model, float32), for :func:`template_positions`.

    Returns
    -------
    centres_px : numpy.ndarray
        (M, 2) sub-pixel positions, pixels.
    response : numpy.ndarray
        (M,) their signed filter responses.
    """
    model = render_model(contrast.shape, centres_px, fit.amplitude, _signs(response), fit.templates)
    residual = np.subtract(contrast, model, out=model)
    if keep is not None:
        keep["residual"] = residual
    lit, far = half_responses(residual, light_unit, radius_px)
    odd = lit - far
    threshold = 3 * noise_sigma(odd)

    def candidate(idx):  # the embossed score over its noise, within the sheet, at the extrema only
        ok = np.ravel(inner)[idx] & np.ravel(valid)[idx]
        ok[ok] = embossed_at(lit, far, odd, threshold, idx[ok])
        return ok

    seeds = signed_maxima(odd, candidate, odd_window_px(px_per_mm * min_pitch_mm * 0.6))
    if not len(seeds):
        return np.zeros((0, 2)), np.zeros(0)
    seed_response = odd[seeds[:, 1].astype(int), seeds[:, 0].astype(int)]
    new_px = subpixel_peaks(odd, seeds, seed_response)
    d_nn, j_nn = cKDTree(centres_px).query(new_px)
    fresh = ~((d_nn < 0.5 * min_pitch_mm * px_per_mm) & (np.sign(response[j_nn]) == np.sign(seed_response)))
    return new_px[fresh], seed_response[fresh]


def pits_without_shadow(lit: np.ndarray, centres_px: np.ndarray, response: np.ndarray, kept: np.ndarray,
                        min_share: float = 0.1) -> np.ndarray:
    """Kept pits whose half towards the light is not darker than the paper by `min_share` of the typical pit.

    A pit's wall towards the light is in shadow, inside the pit, whatever lies around it; what
    looks like a pit's lit half without that shadow is mostly a bump's highlight seen from just
    above it. Bumps are not held to it: a bump's shadow falls on the paper beyond its base, where
    a pit's lit wall can fill it. Returns (N,) bool, True for the pits to drop (none with fewer
    than 20 kept pits).
    """
    pits = kept & (response < 0)
    if pits.sum() < 20:
        return np.zeros(len(centres_px), bool)
    dark = map_coordinates(lit, [centres_px[:, 1], centres_px[:, 0]], order=1)
    typical = float(np.median(dark[pits]))
    if typical >= 0:
        return np.zeros(len(centres_px), bool)
    return pits & (dark / typical < min_share)


def template_positions(contrast: np.ndarray, centres_px: np.ndarray, amplitude: np.ndarray, signs: np.ndarray,
                       templates: dict, which: np.ndarray, weight_radius_px: float, iterations: int = 2,
                       max_shift_px: float = 3.0, residual: np.ndarray | None = None) -> np.ndarray:
    """Sub-pixel positions where each dot's own template, shifted, best fits the contrast.

    The candidates `which` are moved to where amplitude times the sheet's template of their sign,
    shifted, best fits the contrast left by all the other fitted dots, within `weight_radius_px` of
    the dot (Gauss-Newton on amplitude and shift, `iterations` steps of at most 1 px each). The odd
    filter is one fixed shape for every sheet; the template is this sheet's median dot, highlight,
    shadow and all (measured gains: benchmarks/README.md).

    `residual`, if given: the contrast less the fitted model (:func:`render_model` of these dots and
    amplitudes), rendered already.

    Returns
    -------
    numpy.ndarray
        (N, 2) all centres, pixels, with those of `which` refined; one whose fit moves it more
        than `max_shift_px` keeps its filter peak.
    """
    h = templates[1].shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float64)
    weight_disc = (np.hypot(xx, yy) <= weight_radius_px).astype(np.float64)
    if residual is None:
        model = render_model(contrast.shape, centres_px, amplitude, signs, templates)
        residual = np.subtract(contrast, model, out=model)
    # (contiguous once: the model is a view into an image with a margin, which each remap below copied)
    residual = np.ascontiguousarray(residual)
    out = centres_px.copy()
    for sign in (1, -1):
        idx = np.nonzero(which & (signs == sign) & (amplitude > 0))[0]
        if not len(idx):
            continue
        template = templates[sign]
        pad = 3  # the cubic's reach (2 px) beyond a shift of at most 1 px
        padded = np.pad(template, pad)
        grad_y, grad_x = np.gradient(template)
        # the Jacobian of a * T(x - shift) in (a, shift) is (T, -a dT/dx, -a dT/dy): the same
        # three images for every dot, scaled by its amplitude
        basis = np.stack([template * weight_disc, grad_x * weight_disc, grad_y * weight_disc]).reshape(3, -1)
        gram = basis @ basis.T
        start, amp_start = centres_px[idx], amplitude[idx]
        pos, amp = start.copy(), amp_start.copy()
        for it in range(iterations):
            shift = pos - start
            # the contrast at the dot with every other fitted dot taken away: the residual plus
            # this dot's own rendered part (at its start), both seen from the patch grid around pos
            # (bicubic: bilinear samples of a shifted patch are smoothed by an amount that depends on
            # the sub-pixel phase, and pull the fit towards whole pixels)
            # (the template with a border of zeros, as remap's constant border reads it: its samples
            # then all take remap's inner path, a third of the cost on a 19 x 19 patch)
            own = template[None] if it == 0 else sample_patches(padded, shift + (h + pad), xx, yy, cubic=True)
            data = (sample_patches(residual, pos, xx, yy, cubic=True)
                    + amp_start[:, None, None] * own)
            err = (data - amp[:, None, None] * template).reshape(len(idx), -1)
            g = err @ basis.T  # (n, 3): <e, T>, <e, dT/dx>, <e, dT/dy>
            scale = np.stack([np.ones_like(amp), -amp, -amp], 1)
            normal = scale[:, :, None] * gram[None] * scale[:, None, :]
            rhs = scale * g
            ok = np.abs(np.linalg.det(normal)) > 1e-12
            step = np.zeros((len(idx), 3))
            step[ok] = np.linalg.solve(normal[ok], rhs[ok, :, None])[..., 0]
            amp = amp + step[:, 0]
            pos = pos + np.clip(step[:, 1:], -1.0, 1.0)
        far = np.hypot(*(pos - start).T) > max_shift_px
        out[idx] = np.where(far[:, None], start, pos)
    return out

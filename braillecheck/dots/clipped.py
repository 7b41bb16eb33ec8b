"""Dots whose highlights clip at the sensor's white on nearly white paper (over-exposure, a hot spot).

A bump's lit facet is brighter than its paper; where the exposure (or a lamp's specular
reflection) lifts the paper close to the sensor's white, the highlight clips at white and the
step from it to the paper, the base edge on the lit side, is a few per cent: that side's rays
see noise, and a circle fitted to all rays wanders (benchmarks/README.md, "hotspot"). Such a
ray is *blinded*: the image between a quarter of the nominal radius and just beyond the base
edge reaches white, and the paper beyond the dot is within CLIP_HEADROOM of white.

For a dot with at least CLIPPED_SHARE_MIN of its edge rays blinded (:func:`clip_aware_radii`):

* the radius is measured again from the dot's centre (the template's peak moved by the sheet's
  offset, :func:`~braillecheck.dots.base_circle.peak_centres`: the base circle's own centre
  follows the noise on the blinded side) along the rays that are not blinded, each direction's
  bias (its median distance over the sheet's dots that are not clipped, less their radius)
  taken off, so that which rays are left does not set the radius; of this radius and the base
  circle's the smaller is kept (this one alone where the circle failed, from CLIP_MIN_SEEN_RAYS
  rays): clipping fails outwards (the blinded side's edge drifts into the noise of the bright
  paper, and the circle follows it: +0.46 mm on one rendered dot), and either estimate can fail
  alone. A bump with fewer than CLIP_MIN_SEEN_RAYS such rays on paper at white (a glare: only its
  shadow side's crescent is seen) has a circle fitted to blinded rays, which reads inwards (-0.2 to -0.34 mm on a
  photo under a lamp's glare, new user 23): its radius is measured from every ray that sees the edge, the shadow
  side's included (each direction's bias off), or not at all (its uncertainty widened: CLIPPED_BLIND_SHARE).
  A pit's lit facet is its far wall, inside its outline: where it clips, the circle takes the facet's inner side
  for the edge and fails inwards (-0.4 mm under a 19 deg light), so a clipped pit's radius is this one wherever
  CLIP_MIN_SEEN_RAYS rays see its edge;
* the clipped dots' radii are then shifted by their median's difference from the dots that are
  not clipped: that takes off the clipped highlight's outward reading (+0.02 mm on the rendered
  hot spot) and what keeping the smaller of two estimates takes. Only a difference clipping can
  make is taken off: outwards, and at most CLIP_OFFSET_MAX_MM in diameter. A larger one (or one
  inwards) is the dots' own: the printer may well make other dots where the light is brighter
  (a worn pin under the lamp's reflection), and taking it off would hide them (``offset_mm``
  then stays empty and ``offset_kept_mm`` says what was left on them).

The share is kept per dot (``clipped_share``): :mod:`braillecheck.uncertainty` widens the
diameter's uncertainty with it.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..lazy_pandas import pd
from .filters import sample_patches

#: a pixel of the rectified image (float, 1.0 = the sensor's white) this close to 1 is clipped
CLIP_WHITE_TOL = 1.5 / 255
#: a clipped ray is blinded where its paper is within this share of the sensor's white
#: (white / paper - 1 below it: the step from the clipped highlight to the paper)
CLIP_HEADROOM = 0.10
#: a dot is clipped when at least this share of its edge rays is blinded (one of the 18 rays a bump's
#: radius uses, outside its shadow: such a ray already reads the edge outwards, +0.035 mm on the rendered
#: hot spot against +0.021 for the dots with none)
CLIPPED_SHARE_MIN = 0.05
#: a dot with at least this share of its edge rays blinded is read from its shadow side alone (the paper at white
#: in a glare): its diameter reads inwards (the dark-to-paper step cut at white); where it was remeasured so (too few
#: rays seeing its edge outside its shadow, :func:`clip_aware_radii`'s ``blind_remeasured``) its uncertainty is
#: widened by :data:`braillecheck.uncertainty.DIAMETER_BLIND_MM`
CLIPPED_BLIND_SHARE = 0.8
#: fewest dots that are not clipped to measure the directions' biases and the clipped dots' offset on
CLIP_MIN_REFERENCE = 30
#: fewest clipped dots for their median offset
CLIP_MIN_CLIPPED = 5
#: fewest rays that see the edge for a clipped dot whose base circle failed to be measured from its centre
CLIP_MIN_SEEN_RAYS = 8
#: the largest clipped-vs-unclipped diameter difference taken off as clipping's outward reading (mm): the
#: rendered hot spot's is +0.003 to +0.02 mm; a larger one is the dots' own (a cluster of other-sized dots)
CLIP_OFFSET_MAX_MM = 0.04
#: the over-exposure warning is given from this share of the sheet's dots clipped (one dot in a glint is no
#: exposure to change; its diameter's uncertainty is widened all the same)
CLIP_WARN_SHARE = 0.01


def _rays(img: np.ndarray, centres_px: np.ndarray, radii_px: np.ndarray, theta: np.ndarray,
          origin_px: tuple[int, int] = (0, 0)) -> np.ndarray:
    """(N, rays, samples) `img` along each ray `theta` of each centre, at the distances `radii_px`."""
    return sample_patches(img, centres_px, radii_px[None, :] * np.cos(theta)[:, None],
                          radii_px[None, :] * np.sin(theta)[:, None], replicate=True, origin_px=origin_px)


def blinded_rays(image: np.ndarray, centres_px: np.ndarray, radius_px: float, theta: np.ndarray) -> np.ndarray:
    """(N, rays) whether each ray of each dot is blinded by clipping (see the module's docstring).

    `image`: the rectified grey image, float, 1.0 at the sensor's white; `radius_px` the nominal
    dot radius; `theta` the rays' directions (rad)."""
    rs = np.arange(0, radius_px * 1.9, 0.25)

    def along(sel, radii):
        return _rays(image, centres_px[sel], radii, theta)

    out = np.zeros((len(centres_px), len(theta)), bool)
    # the paper first: the ring 1.35-1.9 radii out, its median over every ray of the dot (a light's gradient
    # is flat at a dot's scale). Not each ray's own: a neighbour 1.7 mm away (interpoint) covers a ray's
    # part of the ring, and its clipped highlight passed for paper at the sensor's white
    paper = np.median(along(slice(None), rs[rs >= 1.35 * radius_px]).reshape(len(centres_px), -1), axis=1)
    near = 1.0 / np.maximum(paper, 1e-6) - 1.0 < CLIP_HEADROOM
    dots = np.flatnonzero(near)
    if len(dots):
        inside = rs[(rs >= 0.25 * radius_px) & (rs <= 1.15 * radius_px)]
        out[dots] = (along(dots, inside) >= 1.0 - CLIP_WHITE_TOL).any(axis=2)
    return out


#: a clipped lit edge reads outwards by up to this many blur sigmas (radius): the blurred step from a lit
#: facet to the paper is cut at white, and the steepest visible descent lies in its foot, where the step
#: has fallen to (white - paper) / (facet - paper) of its height; under a 15-25 deg light a facet facing it
#: is 2.5-3.5x the paper, the paper at 0.7-0.8 of white: a sixth of the step, Phi^-1(1/6) = -1.0 sigma
CLIPPED_EDGE_SIGMAS = 1.0


def clipped_edge_share(image: np.ndarray, centres_px: np.ndarray, radius_px: float, theta: np.ndarray,
                       use: np.ndarray) -> np.ndarray:
    """(N,) each dot's share of its edge rays (`use`, (N, rays)) along which the image reaches the sensor's
    white inside the dot (0.25-1.15 nominal radii), whatever the paper's level: a lit facet (a bump's lit
    side, a pit's far wall) clipped at white, its step to the paper cut off at the top (CLIPPED_EDGE_SIGMAS)."""
    n = len(centres_px)
    if n == 0 or float(np.max(image)) < 1.0 - CLIP_WHITE_TOL:
        return np.zeros(n)
    rs = np.arange(0, radius_px * 1.9, 0.25)
    inside = rs[(rs >= 0.25 * radius_px) & (rs <= 1.15 * radius_px)]
    white = (_rays(image, centres_px, inside, theta) >= 1.0 - CLIP_WHITE_TOL).any(axis=2) & use
    return white.sum(1) / np.maximum(use.sum(1), 1)


def clip_aware_radii(contrast_abs: np.ndarray, image: np.ndarray, centres_px: np.ndarray, radii_px: np.ndarray,
                     radius_px: float, px_per_mm: float, shadow_dir, kinds, info: dict | None = None, n_rays: int = 32,
                     origin_px: tuple[int, int] = (0, 0)):
    """Radii of the clipped dots, measured where their base edge is seen (see the module's docstring).

    Parameters
    ----------
    contrast_abs : numpy.ndarray
        |local contrast|, blurred as :func:`~braillecheck.dots.base_circle.refine_dots` blurs it: the
        window of the image whose first pixel is `origin_px` (x0, y0) of the image's frame.
    image : numpy.ndarray
        The rectified grey image, float, 1.0 at the sensor's white.
    centres_px : numpy.ndarray
        (N, 2) the dots' centres, pixels.
    radii_px : numpy.ndarray
        (N,) the base radii (blur-corrected; NaN: not measured), pixels.
    radius_px, px_per_mm : float
        The nominal dot radius, pixels; the scale.
    shadow_dir : numpy.ndarray or None
        (N, 2) as for :func:`~braillecheck.dots.base_circle.ray_circles` (rays within 55 deg of it unused).
    kinds : list of numpy.ndarray
        Boolean masks of the dots measured together (bumps, pits).
    info : dict, optional
        Gets ``clipped_dots``, ``remeasured`` (the clipped dots whose radius from their centre was
        the smaller), ``offset_mm`` (per kind), ``blind`` (how many bumps were measured again from every ray,
        their lit side blinded) and ``blind_remeasured`` ((N,) which).

    Returns
    -------
    radii_px : numpy.ndarray
        (N,) pixels.
    share : numpy.ndarray
        (N,) each dot's share of blinded edge rays.
    """
    from .base_circle import _ray_edges, outer_lobes

    n = len(centres_px)
    radii = radii_px.copy()
    if n == 0:
        return radii, np.zeros(0)
    theta = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    use = np.ones((n, n_rays), bool)
    if shadow_dir is not None:
        cosang = np.cos(theta)[None, :] * shadow_dir[:, 0:1] + np.sin(theta)[None, :] * shadow_dir[:, 1:2]
        use = cosang < np.cos(np.radians(55.0))
    blind_all = blinded_rays(image, centres_px, radius_px, theta)
    blind = blind_all & use
    share = blind.sum(1) / np.maximum(use.sum(1), 1)
    clipped = share >= CLIPPED_SHARE_MIN
    if info is not None:
        info.update(clipped_dots=int(clipped.sum()), remeasured=0, offset_mm={})
        info["edge_share"] = clipped_edge_share(image, centres_px, radius_px, theta, use)
        # the dots whose radius was measured again from every ray, the shadow side's included (no lit side seen):
        # uncertainty.DIAMETER_BLIND_MM widens those diameters' uncertainty, and only those
        info["blind_remeasured"] = np.zeros(n, bool)
    if not clipped.any():
        return radii, share
    # every ray's steepest descent from the dot's centre
    step = 0.25
    rs = np.arange(0, radius_px * 1.9, step)
    profiles = _rays(contrast_abs, centres_px, rs, theta, origin_px)
    profiles = np.where((rs >= radius_px * 0.25)[None, None, :], profiles, 0)
    if shadow_dir is not None:  # a pit (no cast shadow beyond it): its edge is its lit wall's, as for its circle
        profiles = outer_lobes(profiles, rs, radius_px, ~np.asarray(shadow_dir).any(axis=1))
    _, r_steep, has_edge, peak = _ray_edges(profiles, rs, step)
    edge = has_edge & (peak > 0) & np.isfinite(r_steep)
    seen = use & edge & ~blind
    # every ray that sees the edge, the shadow side's included (its cast shadow's reach is the direction's bias)
    seen_all = edge & ~blind_all
    for j, kind in enumerate(kinds):
        ref = kind & ~clipped & np.isfinite(radii)
        here = kind & clipped
        if ref.sum() < CLIP_MIN_REFERENCE or not here.any():
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # each direction's bias: its distance less the radius, median over the unclipped dots
            bias = np.nanmedian(np.where(seen & ref[:, None], r_steep - radii[:, None], np.nan), axis=0)
            bias = np.where((seen & ref[:, None]).sum(0) >= CLIP_MIN_REFERENCE, bias, np.nan)
            ok = seen & np.isfinite(bias)[None, :]
            again = np.nanmedian(np.where(ok, r_steep - bias[None, :], np.nan), axis=1)
        # a clipped dot whose circle failed (or left its seed) is measured from its centre where enough
        # rays see its edge (a dot much larger than its sheet's, in the hot spot: else no diameter at all)
        enough = ok.sum(1) >= CLIP_MIN_SEEN_RAYS
        # a clipped bump whose edge is seen on too few rays outside its shadow (the paper itself at the sensor's
        # white, a glare: only the shadow side's crescent is seen) has a base circle fitted to blinded rays,
        # which reads inwards: its radius from every ray that sees the edge, the shadow side's included, each
        # direction's bias off; NaN (not measured) where too few do
        blind_dot = here & ~enough & (np.asarray(shadow_dir).any(axis=1) if shadow_dir is not None else False)
        if blind_dot.any():  # (only where the paper round the dot is at white: a small dot's circle is its own)
            at = np.flatnonzero(blind_dot)
            ring = _rays(image, centres_px[at], rs[rs >= 1.35 * radius_px], theta)
            blind_dot[at] = np.median(ring.reshape(len(at), -1), axis=1) >= 1.0 - CLIP_WHITE_TOL
        if blind_dot.any():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                bias_all = np.nanmedian(np.where(seen_all & ref[:, None], r_steep - radii[:, None], np.nan), axis=0)
                bias_all = np.where((seen_all & ref[:, None]).sum(0) >= CLIP_MIN_REFERENCE, bias_all, np.nan)
                ok_all = seen_all & np.isfinite(bias_all)[None, :]
                wide = np.nanmedian(np.where(ok_all, r_steep - bias_all[None, :], np.nan), axis=1)
            wide = np.where(ok_all.sum(1) >= CLIP_MIN_SEEN_RAYS, wide, np.nan)
            radii[blind_dot] = wide[blind_dot]
            if info is not None:
                info["blind"] = info.get("blind", 0) + int(blind_dot.sum())
                info["blind_remeasured"] |= blind_dot
        # a pit's lit facet is its far wall, inside its outline: clipped on nearly white paper, its step to the
        # paper is lost and its circle takes the facet's inner side (against the pit's shaded floor) for the
        # edge: clipping fails inwards there (-0.4 mm in diameter on capture_random seed 261's hot spot), and a
        # pit's radius is the one from the rays that see its edge (of two readings the larger would lean outwards)
        pits = len(kinds) > 1 and j == 1
        fails = (np.isfinite(again) & enough) if pits else (again < radii)
        chosen = here & (fails | (~np.isfinite(radii) & enough))  # (NaN again: the circle's kept)
        radii[chosen] = again[chosen]
        if info is not None:
            info["remeasured"] += int(chosen.sum())
        fin = here & np.isfinite(radii)
        if fin.sum() >= CLIP_MIN_CLIPPED:
            offset = float(np.median(radii[fin]) - np.median(radii[ref]))
            name = "bumps" if j == 0 else "pits"
            # what clipping can do: outwards, small (for pits: what keeping the larger of two readings takes)
            if 0.0 <= 2 * offset / px_per_mm <= CLIP_OFFSET_MAX_MM:
                radii[here] -= offset
                if info is not None:
                    info["offset_mm"][name] = round(2 * offset / px_per_mm, 4)
            elif info is not None:  # the clipped dots differ from the others by more: their own size, kept
                info.setdefault("offset_kept_mm", {})[name] = round(2 * offset / px_per_mm, 4)
    return radii, share


def clipping_warning(info: dict | None, n_dots: int) -> str | None:
    """The over-exposure warning for stderr and summary.json, or None where no dot is clipped."""
    if not info or not info.get("clipped_dots") or info["clipped_dots"] < CLIP_WARN_SHARE * n_dots:
        return None
    k = info["clipped_dots"]
    return (f"over-exposed: {k} of {n_dots} dots have their highlights clipped at the sensor's white on paper within "
            f"{100 * CLIP_HEADROOM:.0f} % of it (a bright exposure or a lamp's reflection, a hot spot), so their lit "
            "side's base edge is not seen: their diameters are measured from the other rays, with a larger "
            "uncertainty; lower the exposure (or move the lamp so its reflection leaves the sheet) and photograph "
            "it again")


def withhold_large(measurements, dots, blur: dict | None):
    """Dot diameters that read over the tolerance on dots whose lit edge clips at white, by less than the
    clipping's outward reading: status ``withheld`` (no violation: the measurement cannot tell), and those
    dots' diameter uncertainty widened by the reading's spread.

    A lit facet clipped at white cuts the top off its blurred step to the paper: the edge then reads
    outwards by up to CLIPPED_EDGE_SIGMAS blur sigmas (the sheet's measured blur, ``blur_sigma_mm``: the
    larger of the bumps' and the pits'), i.e. a diameter up to B = 2 CLIPPED_EDGE_SIGMAS sigma large. Applied
    where that blur is too much for the tolerance (``too_blurred``, whose warning says a violation may be
    the blur's): under a 17 deg light with 0.13 mm motion at 5.8 px/mm every bump reads +0.10 mm.
    Only the large side is withheld: the bias is outwards, so a diameter under the minimum is still one.
    The uncertainty (k = 2) gets B / sqrt(3) in quadrature (a reading anywhere in [0, B] too large).

    Returns (measurements, info or None): info has ``withheld`` (rows), ``dots`` (dots with a clipped lit
    edge), ``bias_bound_mm`` (B) and ``warning``.
    """
    from ..check import decide

    if "clipped_edge_share" not in dots.columns or not len(measurements):
        return measurements, None
    # only where the blur is too much for a diameter tolerance (base_circle.blur_warning): with sharper
    # optics the clipped step's foot lies close to its edge (the matrix at 35 deg: +0.006-0.015 mm)
    sig = [b.get("blur_sigma_mm") for b in (blur or {}, (blur or {}).get("pits") or {}) if b.get("too_blurred")]
    sig = [float(v) for v in sig if v is not None and np.isfinite(v)]
    edge = dots.loc[dots["clipped_edge_share"].to_numpy(dtype=float) >= CLIPPED_SHARE_MIN, "dot_id"]
    if not sig or not len(edge):
        return measurements, None
    bound_mm = 2 * CLIPPED_EDGE_SIGMAS * max(sig)
    m = measurements.copy()
    rows = (m["kind"] == "dot_diameter").to_numpy() & m["id_a"].isin(set(edge.tolist())).to_numpy()
    m.loc[rows, "uncertainty_mm"] = np.hypot(m.loc[rows, "uncertainty_mm"].to_numpy(dtype=float),
                                             bound_mm / np.sqrt(3))
    keep_status = m["status"].isin(["not_measured"]).to_numpy()
    redo = rows & ~keep_status
    if redo.any():
        m.loc[redo, "status"] = decide(m[redo])
    over = m["value_mm"].to_numpy(dtype=float) - m["max_mm"].to_numpy(dtype=float)
    held = redo & (m["status"] == "violation").to_numpy() & (over > 0) & (over <= bound_mm)
    m.loc[held, "status"] = "withheld"
    if held.any():  # neither in nor out of tolerance: the measurement cannot tell (as not_measured)
        m["ok"] = m["ok"].astype("boolean")
        m.loc[held, "ok"] = pd.NA
    n_held = int(held.sum())
    info = dict(dots=int(len(edge)), of=int(len(dots)), bias_bound_mm=round(bound_mm, 4), withheld=n_held)
    if n_held:
        info["warning"] = (
            f"{n_held} dot diameters read over the tolerance by less than {bound_mm:.2f} mm on dots whose lit side "
            f"clips at the sensor's white ({len(edge)} of {len(dots)} dots): a clipped edge reads outwards by up to "
            f"{CLIPPED_EDGE_SIGMAS:.0f} blur sigma ({max(sig):.3f} mm here), so they are not reported as violations "
            "(status withheld); lower the exposure or raise the light (and sharpen the focus) and photograph it again")
    return m, info

"""A light too low for the dots: their shadows reach the next dot.

A bump (a spherical cap of base radius a and height h, sphere radius R = (a^2 + h^2) / 2h) lit from e deg above the
paper casts a shadow on the paper out to

    L(e) = (R - (R - h) cos e) / sin e

from its centre, away from the light: 0.9 mm at 35 deg, 1.79 mm at 15 deg, 2.62 mm at 10 deg and 5.2 mm at 5 deg for
the 1.45 x 0.45 mm dot. Under 15 deg it passes the next dot's base edge 2.5 - 0.725 = 1.775 mm away: that dot's edge
on the light's side, and an interpoint pit between, lie in the shadow, where the paper's step to the dot is the
shadow's (a pit's rim is lost in it). Every dot is still found, but those diameters cannot be trusted.

:func:`measure_shadow` measures L on the sheet itself: along the light, beyond each strong bump that has no other
dot within the longest shadow, the image's profile away from the light (the paper's level its brighter part, the
shadow's its darkest at the base); the shadow ends where the profile climbs half-way back to the paper. The
median over the dots is the sheet's L; the elevation is L(e) solved with the standard's nominal dot (its
diameter, and its nominal height, or :data:`DEFAULT_HEIGHT_MM`). :func:`shadowed_dots` lists the dots whose base
lies in a bump's shadow (the bump's base swept away from the light to L, :func:`in_swept_base`, which
:func:`braillecheck.worn.in_bump_shadow` uses for the pits at a shadow's end), and :func:`uncertain_diameters` gives
their diameters status ``uncertain`` (not violations) where the light is too low; where the shadow passes the dot
after the next (L > 2 pitches - a: about 7 deg), every diameter (on capture tuning scenes at 5 deg the dots in no
shadow read +0.07 mm on an 11 px/mm camera view and +0.22 mm on a 200 dpi interpoint scan).
"""

from __future__ import annotations

import math

import numpy as np

#: the dot height assumed for the elevation's estimate where the standard gives none (mm)
DEFAULT_HEIGHT_MM = 0.45
#: how far along the light each profile is read (mm): past a 5 deg light's shadow
PROFILE_MM = 9.0
#: profiles read per sheet at most (the strongest isolated bumps)
MAX_DOTS = 300
#: fewest isolated bumps for a measurement
MIN_DOTS = 8
#: the light is too low where the shadow passes the next dot's base by this share of the dot's radius
#: (at the standard's nominal dot pitch): measured shadows spread by about 0.1 mm about their median
REACH_MARGIN = 0.1
#: advice
RAISE = "raise it to 20-45 deg above the paper"


def shadow_length_mm(elevation_deg: float, diameter_mm: float, height_mm: float) -> float:
    """L(e): how far from a cap's centre its cast shadow reaches on the paper (mm)."""
    a, h = diameter_mm / 2, height_mm
    R = (a * a + h * h) / (2 * h)
    e = math.radians(elevation_deg)
    return (R - (R - h) * math.cos(e)) / math.sin(e)


def elevation_for(length_mm: float, diameter_mm: float, height_mm: float) -> float:
    """The elevation (deg) whose shadow reaches length_mm (L(e) falls with e: bisection over 1-89 deg)."""
    lo, hi = 1.0, 89.0
    if length_mm >= shadow_length_mm(lo, diameter_mm, height_mm):
        return lo
    if length_mm <= shadow_length_mm(hi, diameter_mm, height_mm):
        return hi
    for _ in range(40):
        mid = (lo + hi) / 2
        if shadow_length_mm(mid, diameter_mm, height_mm) > length_mm:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def measure_shadow(rect: np.ndarray, usable: np.ndarray, centres_px: np.ndarray, bumps: np.ndarray,
                   strength: np.ndarray, light_unit, px_per_mm: float, diameter_mm: float, height_mm: float,
                   dot_pitch_mm: float) -> dict | None:
    """The sheet's shadow length and light elevation from its bumps (see the module). `rect`: the image the dots
    were found in; `usable`: its pixels that show the sheet; `centres_px` (n, 2) in it; `bumps`: which are bumps;
    `light_unit`: towards the light, in that frame. None where there are too few isolated bumps to tell."""
    from scipy.ndimage import map_coordinates
    from scipy.spatial import cKDTree

    u = -np.asarray(light_unit, float)  # away from the light: where the shadows fall
    if not np.isfinite(u).all() or np.hypot(*u) < 0.5 or len(centres_px) < MIN_DOTS:
        return None
    u = u / np.hypot(*u)
    a_px = diameter_mm / 2 * px_per_mm
    reach_px = PROFILE_MM * px_per_mm
    # isolated downstream: no other bump's base within the profile's corridor (its length, a base's width either
    # side; a pit casts no shadow on the paper, and on interpoint sheets under a grazing light the pits' detections
    # crowd every corridor)
    bump_xy = centres_px[bumps]
    idx = np.flatnonzero(bumps)
    idx = idx[np.argsort(-strength[idx])]
    # every bump's neighbours at once (pairs of bumps, the same sums and tests as one by one)
    near = cKDTree(bump_xy).query_ball_point(centres_px[idx], reach_px + 2 * a_px)
    counts = np.fromiter((len(n) for n in near), int, len(near))
    owner = np.repeat(np.arange(len(idx)), counts)
    v = bump_xy[np.fromiter((j for n in near for j in n), int, int(counts.sum()))] - centres_px[idx][owner]
    along = v @ u
    across = np.abs(v[:, 0] * u[1] - v[:, 1] * u[0])
    blocks = ((np.hypot(v[:, 0], v[:, 1]) > 1e-9) & (along > -a_px) & (along < reach_px + a_px)
              & (across < 2.2 * a_px))
    chosen = idx[np.bincount(owner[blocks], minlength=len(idx)) == 0][:MAX_DOTS]
    if len(chosen) < MIN_DOTS:
        return None
    step = 0.5  # px
    s = np.arange(0.0, reach_px, step)
    c = centres_px[chosen]
    xs = c[:, 0, None] + s[None, :] * u[0]
    ys = c[:, 1, None] + s[None, :] * u[1]
    img = np.asarray(rect, np.float32)
    prof = map_coordinates(img, [ys.ravel(), xs.ravel()], order=1, mode="nearest").reshape(xs.shape)
    inside = map_coordinates(usable.astype(np.float32), [ys.ravel(), xs.ravel()], order=0,
                             mode="constant").reshape(xs.shape) > 0.5
    # each profile that stays on the sheet (one that leaves it: its edge's shadow, the table), all at once
    prof = prof[inside.all(axis=1)]
    base = s >= a_px
    first = int(np.argmax(base))
    near_base = max(2, int(round(0.5 * px_per_mm / step)))
    # (the paper's and the shadow's levels in float64, their midpoint compared in the profile's type: as one by one)
    paper = np.percentile(prof[:, base], 90, axis=1).astype(np.float64)
    dark = prof[:, base][:, :near_base].min(axis=1).astype(np.float64)
    flat = ~(paper > 0) | ((paper - dark) < 0.15 * paper)  # no shadow to speak of (a steep light)
    half = ((paper + dark) / 2).astype(prof.dtype)
    start = first + np.argmin(prof[:, first:first + near_base], axis=1)
    cols = np.arange(len(s))
    above = (prof >= half[:, None]) & (cols[None, :] >= start[:, None])
    ends = np.where(above.any(axis=1), s[np.argmax(above, axis=1)], s[-1])
    lengths = np.where(flat, a_px, ends)
    if len(lengths) < MIN_DOTS:
        return None
    L = float(np.median(lengths)) / px_per_mm
    # no shadow beyond the base (a steep light; DSBI's math+2): no elevation to tell, rather than "89 deg"
    el = elevation_for(L, diameter_mm, height_mm) if L > 1.05 * diameter_mm / 2 else None
    next_base_mm = dot_pitch_mm - diameter_mm / 2
    return {"shadow_mm": round(L, 3), "shadow_spread_mm": round(float(np.subtract(*np.percentile(lengths, [75, 25])))
                                                                / px_per_mm, 3),
            "dots": len(lengths), "elevation_deg": None if el is None else round(el, 1),
            "next_base_mm": round(next_base_mm, 3),
            "too_low": bool(L > next_base_mm + REACH_MARGIN * diameter_mm / 2),
            "past_second": bool(L > next_base_mm + dot_pitch_mm),
            "height_assumed_mm": height_mm}


def in_swept_base(points: np.ndarray, point_radii, bumps: np.ndarray, bump_radii, light_unit, shadow,
                  end_only: bool = False, bump_ids: np.ndarray | None = None) -> np.ndarray:
    """Per point (N, 2): whether a disc of `point_radii` centred there touches a bump's cast shadow: the bump's base
    (`bump_radii`) swept away from the light (`light_unit`: towards it) out to `shadow` from the bump's centre. One
    unit for every argument (mm or pixels: no conversion, so a point on a boundary stays on the side it is given on).

    `end_only`: only where the shadow ends, its far edge a step from dark to the paper across the light: the point
    beyond the end's centre (the base's last place on the sweep) along the light, within the bump's base radius of
    the sweep's axis across it, and the disc touching the end's base (a pit's shaded near wall and lit far wall is
    that step: :func:`braillecheck.worn.in_bump_shadow`). Off the end, beside the shadow or on the bump's lit side,
    a disc touches the shadow only at its side, along the light, which no odd (along-the-light) template reads.
    `bump_ids`: each bump's index among the points (a point is in no shadow of its own). False everywhere where the
    light is unknown."""
    from scipy.spatial import cKDTree

    P, B = (np.asarray(v, float).reshape(-1, 2) for v in (points, bumps))
    out = np.zeros(len(P), bool)
    u = -np.asarray(light_unit if light_unit is not None else (np.nan, np.nan), float)
    if not len(P) or not len(B) or not np.isfinite(u).all() or np.hypot(*u) < 0.5:
        return out
    u = u / np.hypot(*u)
    rp = np.broadcast_to(np.asarray(point_radii, float), (len(P),))
    rb = np.broadcast_to(np.asarray(bump_radii, float), (len(B),))
    seg = np.maximum(float(shadow or 0.0) - rb, 0.0)
    near = cKDTree(B).query_ball_point(P, float(seg.max() + rb.max() + rp.max()))
    counts = np.fromiter((len(n) for n in near), int, len(near))
    if not counts.sum():
        return out
    pi = np.repeat(np.arange(len(P)), counts)  # every (point, bump) pair within reach
    bi = np.fromiter((j for n in near for j in n), int, int(counts.sum()))
    if bump_ids is not None:
        keep = np.asarray(bump_ids)[bi] != pi
        pi, bi = pi[keep], bi[keep]
    v = P[pi] - B[bi]
    along = v @ u
    if end_only:  # from the end's centre: beyond it, within the base's radius of the axis, the discs touching
        t = along - seg[bi]
        across = np.abs(v[:, 0] * u[1] - v[:, 1] * u[0])
        hit = (t >= 0) & (across < rb[bi]) & (np.hypot(t, across) < rb[bi] + rp[pi])
    else:
        t = np.clip(along, 0.0, seg[bi])
        hit = np.hypot(v[:, 0] - t * u[0], v[:, 1] - t * u[1]) < rb[bi] + rp[pi]
    out[np.unique(pi[hit])] = True
    return out


def shadowed_dots(centres_mm: np.ndarray, radii_mm: np.ndarray, bumps: np.ndarray, light_unit,
                  shadow_mm: float) -> np.ndarray:
    """Per dot: whether its base lies in another bump's shadow (that bump's base swept away from the light out to
    shadow_mm from its centre, :func:`in_swept_base`). Centres and the light in one frame (mm)."""
    centres = np.asarray(centres_mm, float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radii_mm, float), (len(centres),))
    ids = np.flatnonzero(np.asarray(bumps, bool))
    return in_swept_base(centres, radii, centres[ids], radii[ids], light_unit, shadow_mm, bump_ids=ids)


def warning(low: dict) -> str:
    """The message for a light too low (stderr, summary.json)."""
    head = (f"the light is too low (~{low['elevation_deg']:.0f} deg above the paper, from the dots' shadows: "
            f"{low['shadow_mm']:.1f} mm from a dot's centre, the next dot's base at {low['next_base_mm']:.2f} mm): "
            f"shadows reach the next dot; {RAISE}")
    if not low.get("uncertain"):  # no diameter row changed (--px-per-mm auto measures none): nothing more to say
        return head
    which = ("every dot's diameter (the shadows pass the dot after the next: the dots' shading is not what the "
             "diameters are measured on)" if low.get("past_second") else
             "every dot's diameter (the shadows reach past the bumps' base on all but their lit rays: the circles "
             "are fitted to those alone)" if low.get("sector_widened_deg") else
             f"the diameters of the {low.get('shadowed', 0)} dots in another's shadow (their edge cannot be told from "
             "it)")
    return f"{head}. {which[0].upper() + which[1:]}: status uncertain, not reported as violations"


def uncertain_diameters(measurements, shadowed_ids: set):
    """The dot_diameter rows of the dots in `shadowed_ids` get status ``uncertain`` (ok NA where they read out of
    tolerance: neither proven in nor out). Returns (measurements, rows changed)."""
    import pandas as pd

    if not shadowed_ids or not len(measurements):
        return measurements, 0
    m = measurements
    rows = ((m["kind"] == "dot_diameter").to_numpy() & m["id_a"].isin(shadowed_ids).to_numpy()
            & m["status"].isin(["ok", "violation", "uncertain"]).to_numpy())
    if not rows.any():
        return m, 0
    m = m.copy()
    out = rows & ~m["ok"].fillna(True).astype(bool).to_numpy()
    m.loc[rows, "status"] = "uncertain"
    if out.any():
        m["ok"] = m["ok"].astype("boolean")
        m.loc[out, "ok"] = pd.NA
    return m, int(rows.sum())

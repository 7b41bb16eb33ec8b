"""The light's sign on one-kind sheets from a model fit of the dot's shading: measured, not used.

    python benchmarks/sign_shading.py [DSBI_FOLDER] [--seeds 101,102] [--sweep-seed 1] [--no-dsbi]

For Lambert shading seen from above, a pit lit from one side is the image of a bump lit from the
other (n.l is the same for h -> -h and l_xy -> -l_xy). What tells them apart is occlusion: a
bump's cast shadow falls on the paper beyond its base, a pit's rim shades its own floor. Both
hypotheses are rendered with synth's physics (:func:`braillecheck.synth._shade_dot`: a spherical
cap or dent, attached and cast shadows) and fitted to a sheet's median dot (the first template of
:func:`braillecheck.dots.templates.fit_templates`): base radius, height, the light's elevation, blur
and position free, gain in closed form; lit from the template's bright side for the bump, from its
dark side for the pit. score = ln(pit residual / bump residual): > 0 says bumps.

Printed per template of known kind: DSBI's train pages under ``--light top`` (both kinds, where 40
or more strong dots learned them), rendered sheets of synth's nominal condition seen from the
front (bumps) and the back (pits) at light elevations 15-60 deg and azimuths 0, 120, 250 deg, and
the capture matrix's one-kind conditions (auto light: the template is that of the dots taken for
bumps). Also each template's point symmetry (|T + T turned 180 deg| / |T - T turned|; first-order
shading, where bumps and pits look the same, is 0) and its darkest over its brightest contrast.
The inspection is stopped after the first template fit (no lattice).
"""

from __future__ import annotations

import functools
import itertools
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: |score| a decision would need: above every DSBI template's and every rendered sheet's under a
#: light 60 deg high (where the two hypotheses give the same image), both about 0.2
SHADING_SIGN_MARGIN = 0.5
#: the coarse grid (in the template's nominal dot radii, its patch is 2.2 of them each side of
#: the centre; elevations in degrees; blur sigma in pixels)
_GRID_A = (0.75, 0.95, 1.15, 1.35)
_GRID_HA = (0.25, 0.45, 0.65, 0.85)
_GRID_EL_DEG = (12.0, 20.0, 28.0, 36.0, 45.0, 55.0)
_GRID_BLUR_PX = (0.6, 1.2)
_SUBSAMPLES = 2


def shade_cap(x, y, radius, height, light, pit: bool) -> np.ndarray:
    """Relative radiance (flat paper 1, full shadow 0) of a spherical cap (bump) or dent (pit) at
    the origin, lit from the unit vector `light` (x, y, z up); any length unit."""
    from braillecheck.synth import _shade_dot

    return _shade_dot(x, y, 0.0, 0.0, radius, height, light, 0.0, pit)


def render_dot(shape: int, radius_px: float, height_px: float, elevation_deg: float, blur_px: float,
               dx_px: float, dy_px: float, light_xy, pit: bool, subsamples: int = _SUBSAMPLES) -> np.ndarray:
    """The contrast (0 on paper, -1 in full shadow) of one dot on a `shape` x `shape` patch centred
    on the patch's middle pixel plus (dx_px, dy_px), lit from the image direction `light_xy`."""
    h = shape // 2
    offs = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    c = (np.arange(-h, h + 1)[:, None] + offs[None, :]).ravel()
    xx, yy = np.meshgrid(c - dx_px, c - dy_px)
    e = math.radians(elevation_deg)
    light = (light_xy[0] * math.cos(e), light_xy[1] * math.cos(e), math.sin(e))
    v = shade_cap(xx, yy, radius_px, height_px, light, pit)
    v = v.reshape(shape, subsamples, shape, subsamples).mean(axis=(1, 3)) - 1.0
    if blur_px > 0.05:
        v = cv2.GaussianBlur(v, (0, 0), blur_px)
    return v


def bright_direction(template: np.ndarray) -> np.ndarray:
    """Unit vector (image x, y) from the template's dark lobe to its bright one (its dipole)."""
    h = template.shape[0] // 2
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    v = np.array([(template * xx).sum(), (template * yy).sum()], float)
    n = float(np.hypot(*v))
    return v / n if n > 0 else np.array([1.0, 0.0])


def _fit(template: np.ndarray, light_xy: np.ndarray, pit: bool, max_shift_px: float) -> tuple[float, np.ndarray]:
    """Relative residual |T - g M| / |T| of the best fit of one hypothesis, and its parameters
    (radius_px, height_px, elevation_deg, blur_px, dx_px, dy_px)."""
    t = template.astype(np.float64)
    t2 = float((t * t).sum())
    size = t.shape[0]
    r0 = (size // 2) / 2.2
    k = int(math.ceil(max_shift_px))
    padded = cv2.copyMakeBorder(t.astype(np.float32), k, k, k, k, cv2.BORDER_CONSTANT, value=0)
    best = (t2, None)
    for a, ha, el, bl in itertools.product(_GRID_A, _GRID_HA, _GRID_EL_DEG, _GRID_BLUR_PX):
        m = render_dot(size, a * r0, ha * a * r0, el, bl, 0.0, 0.0, light_xy, pit).astype(np.float32)
        m2 = float((m.astype(np.float64) ** 2).sum())
        if m2 < 1e-12:
            continue
        cc = cv2.matchTemplate(padded, m, cv2.TM_CCORR)  # the best shift, gain in closed form
        j = np.unravel_index(int(np.argmax(cc)), cc.shape)
        c = float(cc[j])
        if c > 0 and t2 - c * c / m2 < best[0]:
            best = (t2 - c * c / m2, np.array([a * r0, ha * a * r0, el, bl, j[1] - k, j[0] - k], float))
    if best[1] is None:
        return 1.0, np.zeros(6)

    def cost(p):
        a, h, el, bl, dx, dy = p
        if not (0.3 * r0 < a < 2.0 * r0 and 0.02 * r0 < h < 2.0 * r0 and 5 < el < 85 and 0.2 < bl < 4
                and abs(dx) <= max_shift_px and abs(dy) <= max_shift_px):
            return t2
        m = render_dot(size, a, h, el, bl, dx, dy, light_xy, pit)
        m2, c = float((m * m).sum()), float((m * t).sum())
        return t2 - (c * c / m2 if c > 0 and m2 > 0 else 0.0)

    p0 = best[1]
    simplex = np.array([p0] + [p0 + d for d in np.diag([0.1 * r0, 0.1 * r0, 4.0, 0.2, 0.5, 0.5])])
    r = minimize(cost, p0, method="Nelder-Mead", options=dict(initial_simplex=simplex, maxfev=240, xatol=1e-3,
                                                                fatol=1e-5 * t2))
    res2, p = (float(r.fun), r.x) if r.fun < best[0] else best
    return math.sqrt(max(res2, 0.0) / t2), p


@functools.lru_cache(maxsize=8)
def _shading_cue_cached(data: bytes, size: int) -> dict:
    template = np.frombuffer(data, np.float64).reshape(size, size)
    bright = bright_direction(template)
    shift = 0.35 * (size // 2)  # 0.77 nominal radii
    res_b, p_b = _fit(template, bright, False, shift)
    res_p, p_p = _fit(template, -bright, True, shift)
    score = math.log(max(res_p, 1e-9) / max(res_b, 1e-9))
    decided = "bumps" if score >= SHADING_SIGN_MARGIN else "pits" if score <= -SHADING_SIGN_MARGIN else None
    return {"bump_residual": round(res_b, 3), "pit_residual": round(res_p, 3), "score": round(score, 3),
            "needed": SHADING_SIGN_MARGIN, "decided": decided,
            "bump_elevation_deg": round(float(p_b[2]), 1), "pit_elevation_deg": round(float(p_p[2]), 1),
            "bump_height_over_radius": round(float(p_b[1] / max(p_b[0], 1e-9)), 2),
            "pit_height_over_radius": round(float(p_p[1] / max(p_p[0], 1e-9)), 2)}


def shading_cue(template: np.ndarray) -> dict:
    """Whether a dot template is a bump lit from its bright side or a pit lit from its dark side.

    Parameters
    ----------
    template : numpy.ndarray
        (P, P) the sheet's median dot contrast patch (:func:`~braillecheck.dots.templates.learn_templates`),
        its dot radius P // 2 / 2.2 pixels.

    Returns
    -------
    dict
        ``bump_residual``, ``pit_residual`` (relative), ``score`` (ln of their ratio, > 0 bumps),
        ``decided`` (``bumps``, ``pits`` or None under :data:`SHADING_SIGN_MARGIN`), and each fit's
        light elevation and height over radius.
    """
    t = np.ascontiguousarray(template, np.float64)
    return dict(_shading_cue_cached(t.tobytes(), t.shape[0]))


# ----------------------------------------------------------------------------- the measurement

def point_symmetry(template: np.ndarray) -> float:
    turned = template[::-1, ::-1]
    return float(np.linalg.norm(template + turned) / max(np.linalg.norm(template - turned), 1e-12))


def dark_over_bright(template: np.ndarray) -> float:
    return float(-template.min() / max(template.max(), 1e-12))


class _Stop(Exception):
    pass


def first_templates(inspect) -> dict | None:
    """The first template fit of one inspection (templates, learned, light_unit), the run stopped there."""
    import braillecheck.dots.matched as matched

    original, got = matched.fit_templates, {}

    def wrapped(*args, **kw):
        fit = original(*args, **kw)
        if kw.get("previous") is None:
            got.update(templates=fit.templates, learned=dict(fit.learned), light_unit=kw.get("light_unit"))
            raise _Stop
        return fit

    matched.fit_templates = wrapped
    try:
        inspect()
    except _Stop:
        pass
    finally:
        matched.fit_templates = original
    return got if got.get("templates") is not None else None


def _row(source, name, kind, template, learned):
    c = shading_cue(template)
    return dict(source=source, name=name, kind=kind, learned=learned, score=c["score"],
                bump_residual=c["bump_residual"], pit_residual=c["pit_residual"],
                bump_elevation_deg=c["bump_elevation_deg"], bump_h_over_a=c["bump_height_over_radius"],
                pit_elevation_deg=c["pit_elevation_deg"], pit_h_over_a=c["pit_height_over_radius"],
                point_symmetry=round(point_symmetry(template), 3),
                dark_over_bright=round(dark_over_bright(template), 2))


def dsbi_rows(folder):
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    folder = Path(folder)
    names = [n.strip() for n in (folder / "train.txt").read_text().splitlines() if n.strip()]
    ins = Inspector(dpi=200.0, side="recto", dot_options=DotOptions(light="top", mode="embossed"))
    rows = []
    for n in names:
        got = first_templates(lambda n=n: ins.inspect(folder / n))
        if got is None:
            continue
        for sign, kind in ((1, "bump"), (-1, "pit")):  # light top: the recto's bumps respond > 0
            if got["learned"].get(sign, 0) >= 40:
                rows.append(_row("DSBI", Path(n).stem, kind, got["templates"][sign], got["learned"][sign]))
    return rows


def scene_rows(specs):
    from braillecheck import scenes as sc
    from braillecheck.dots import DotOptions

    rows = []
    for source, cond, seed in specs:
        scene = sc.render_condition(cond, seed=seed)
        ins = sc.inspector_for(scene, dot_options=DotOptions(light="auto"), side="both")  # the face not said
        got = first_templates(lambda ins=ins, scene=scene: ins.inspect(scene.image))
        if got is None:
            continue
        sign = 1 if got["learned"].get(1, 0) >= got["learned"].get(-1, 0) else -1  # the dots taken for bumps
        kind = "bump" if cond.face == "front" else "pit"
        rows.append(_row(source, f"{cond.name} seed {seed}", kind, got["templates"][sign], got["learned"][sign]))
    return rows


ONE_KIND = ("nominal", "back_face", "elevation_15", "light_az_90", "light_az_180", "light_az_250", "tilt_15",
            "k1_-0.4", "cut_by_edge", "handheld", "share_20", "hotspot", "defocus", "motion_blur", "noise_x4",
            "jpeg_70", "curl_150", "hard_uneven")


def main():
    import argparse

    import pandas as pd

    from braillecheck import scenes as sc

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared" / "datasets"
                                                     / "dsbi-train"))
    ap.add_argument("--seeds", default="101,102", help="seeds of the capture matrix's one-kind conditions")
    ap.add_argument("--sweep-seed", type=int, default=1, help="seed of the elevation and azimuth sweep")
    ap.add_argument("--no-dsbi", action="store_true")
    ap.add_argument("--csv", help="write the rows here")
    a = ap.parse_args()
    rows = [] if a.no_dsbi else dsbi_rows(a.folder)
    n = sc.condition_by_name("nominal")
    sweep = [(f"sweep el {el:g}", n.replace(name=f"{face} el {el:g} az {az:g}", face=face, light_elevation_deg=el,
                                            light_azimuth_deg=az), a.sweep_seed)
             for el in (15.0, 25.0, 35.0, 45.0, 60.0) for az in (0.0, 120.0, 250.0) for face in ("front", "back")]
    matrix = [("matrix", sc.condition_by_name(c), int(s)) for s in a.seeds.split(",") for c in ONE_KIND]
    rows += scene_rows(sweep + matrix)
    df = pd.DataFrame(rows)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_rows", 500)
    print(df.to_string(index=False))
    if a.csv:
        df.to_csv(a.csv, index=False)
    print("\nranges (score; point symmetry; dark over bright):")
    for (source, kind), g in df.groupby(["source", "kind"], sort=False):
        print(f"  {source:14s} {kind:4s} n={len(g):3d}  score {g.score.min():+.3f}..{g.score.max():+.3f}  "
              f"symmetry {g.point_symmetry.min():.2f}..{g.point_symmetry.max():.2f}  "
              f"dark/bright {g.dark_over_bright.min():.2f}..{g.dark_over_bright.max():.2f}")


if __name__ == "__main__":
    main()

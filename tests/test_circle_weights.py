"""The base circle's centre: rays capped at the sheet's typical weight in their direction (dots.base_circle)."""

import numpy as np

from braillecheck.dots.base_circle import capped_weights, robust_circles

RAYS = 32
RADIUS_PX = 10.0


def _edges(n_dots: int, seed: int = 0):
    """Edge points of `n_dots` dots at the origin, each ray's point off the base edge by a bias that depends on
    its direction to the light (the lit wall's half-maximum up to 0.8 px out about +x, the sides' on the edge),
    the shadow's rays (within
    55 deg of -x) not used, and each dot's lit wall flatter by its own share (a curled sheet: the light meets
    the paper at another angle on every dot), as inverse-variance weights that follow it."""
    rng = np.random.default_rng(seed)
    theta = np.linspace(0, 2 * np.pi, RAYS, endpoint=False)
    ok = np.broadcast_to(np.cos(theta) > -np.cos(np.radians(55)), (n_dots, RAYS)).copy()
    r = RADIUS_PX + 0.8 * np.clip(np.cos(theta), 0, None)[None, :] ** 3 + rng.normal(0, 0.02, (n_dots, RAYS))
    ex, ey = r * np.cos(theta), r * np.sin(theta)
    steep = np.linspace(0.0, 3.0, n_dots)[:, None]  # the lit wall's slope over a side's, less 1, dot by dot
    weight = (1 + steep * np.clip(np.cos(theta), 0, None)[None, :]) ** 2
    return ex, ey, ok, weight / weight.max(axis=1, keepdims=True)


def test_capped_weights_take_the_dot_to_dot_part_of_a_flatter_lit_wall_off_the_centre():
    """Weighted as they come, a dot whose lit wall is flatter weighs the lit side's bias more and its centre
    moves along the light (a field over a curled sheet: capture_random seed 12); capped at the sheet's
    typical weight per direction (each dot's weights are relative to its strongest ray's: a dot whose lit
    wall is less steep than the typical one's weighs its sides more), such a dot gets the typical dot's
    centre offset (the peak's median offset takes it off), and the spread over all dots is smaller."""
    ex, ey, ok, weight = _edges(120)
    free = robust_circles(ex, ey, ok, weight)[0]
    capped = robust_circles(ex, ey, ok, capped_weights(weight, ok))[0]
    flatter = np.arange(120) < 60
    spread = {k: float(np.std(v[flatter, 0])) for k, v in (("free", free), ("capped", capped))}
    assert spread["free"] > 0.05 and spread["capped"] < 0.4 * spread["free"], spread
    assert np.std(capped[:, 0]) < 0.8 * np.std(free[:, 0])
    assert np.abs(capped[:, 1]).max() < 0.05  # across the light nothing moves either way


def test_capped_weights_still_weigh_a_dots_bad_rays_less():
    """A ray this dot sees worse than the sheet's typical one there (a clipped highlight's flat edge: its
    half-maximum 0.35 px inside on six rays, their weight a hundredth) still counts less: the centre stays where
    the dot is."""
    ex, ey, ok, weight = _edges(60, seed=1)
    theta = np.linspace(0, 2 * np.pi, RAYS, endpoint=False)
    bad = np.abs(np.angle(np.exp(1j * (theta - np.pi / 2)))) < 0.55  # six rays about +y
    shrink = 1 - 0.35 / np.hypot(ex[0, bad], ey[0, bad])
    ex[0, bad], ey[0, bad] = ex[0, bad] * shrink, ey[0, bad] * shrink
    weight[0, bad] = 0.01
    plain = robust_circles(ex, ey, ok)[0]
    capped = robust_circles(ex, ey, ok, capped_weights(weight, ok))[0]
    others = np.median(capped[1:], axis=0)
    assert abs(capped[0, 1] - others[1]) < 0.1, (capped[0], others)
    assert abs(plain[0, 1] - np.median(plain[1:, 1])) > 2 * abs(capped[0, 1] - others[1]), (plain[0], capped[0])

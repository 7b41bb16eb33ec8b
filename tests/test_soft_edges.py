"""Swell-paper / thermoform dots: smooth domes with no sharp base edge, on a sharp camera view (session 20). The blur
probe measures the dots' edges, and a dome's is as wide as a blurred cap's: it was said as "the image is blurred"
(sweep20); it is said as soft edges, smooth domes or blur. Against the render's truth."""

import numpy as np

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.dots.base_circle import SOFT_EDGES, blur_warning

SIGMA_MM = 0.34  # the dome's Gaussian: 10 % of its height at 0.73 mm, the nominal base radius


def _gauss_shade(X, Y, cx, cy, radius, height, light, ambient, pit):
    """A Gaussian dome z = h exp(-r^2 / 2 s^2) out to 2.2 s, Lambert-shaded from its normal (the renderer's hook)."""
    dx, dy = X - cx, Y - cy
    inside = dx * dx + dy * dy < (2.2 * SIGMA_MM) ** 2
    z = height * np.exp(-(dx * dx + dy * dy) / (2 * SIGMA_MM**2))
    sgn = -1 if pit else 1
    nx, ny = sgn * dx / SIGMA_MM**2 * z, sgn * dy / SIGMA_MM**2 * z
    lx, ly, lz = light
    lit = np.clip((nx * lx + ny * ly + lz) / np.sqrt(nx * nx + ny * ny + 1), 0, None) / lz
    return np.where(inside, ambient + (1 - ambient) * lit, 1.0)


def _gauss_z(X, Y, cx, cy, d):
    dx, dy = X - cx, Y - cy
    inside = dx * dx + dy * dy < (2.2 * SIGMA_MM) ** 2
    return inside, np.where(inside, d["height_mm"] * np.exp(-(dx * dx + dy * dy) / (2 * SIGMA_MM**2)), 0.0)


def test_smooth_domes_are_said_as_soft_edges_not_as_a_blurred_image(monkeypatch):
    monkeypatch.setattr(S, "_shade_dot", _gauss_shade)
    monkeypatch.setattr(S, "_dot_z", _gauss_z)
    monkeypatch.setattr(S, "_cast_by", lambda X, Y, Z, cx, cy, d, light: np.zeros(X.shape, bool))
    orig = SC.sheet_truth_dots
    monkeypatch.setattr(SC, "sheet_truth_dots",
                        lambda cond, rng: (lambda d, e: ([dict(x, height_mm=0.3) for x in d], e))(*orig(cond, rng)))
    scene = SC.render_condition(SC.NOMINAL, seed=101)  # sharp: no defocus, no motion
    res = SC.inspector_for(scene).inspect(scene.image)
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0
    said = [w for w in res.summary["warnings"] if SOFT_EDGES in w]
    assert said and "smooth domes" in said[0] and "swell paper" in said[0], res.summary["warnings"]
    assert not any("the image is blurred" in w for w in res.summary["warnings"])


def test_the_soft_edges_warning_names_both_causes():
    blur = dict(too_blurred=True, widest_edge_mm=0.25, edge_width_mm=0.22, diameter_correction_mm=-0.05)
    said = blur_warning(blur)
    assert said.startswith(SOFT_EDGES) and "smooth dome" in said and "blurred image" in said and "focus" in said

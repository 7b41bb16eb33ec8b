"""dots.lean: the centres' lean along the light with the dots' size, against a known lean."""

import numpy as np
import pytest

from braillecheck.dots.lean import blend_correction, lattice_residuals, lean_correction


def _sheet(lean_mm_per_mm: float, seed: int = 0):
    """A turned 8-line sheet of random cells: true positions, true widths, and the positions and
    widths as measured (centres leaning away from the light by `lean_mm_per_mm` times the dot's
    width over the sheet's median, plus noise; widths with noise)."""
    rng = np.random.default_rng(seed)
    line, cell, dot = np.meshgrid(np.arange(8), np.arange(24), np.arange(1, 7), indexing="ij")
    line, cell, dot = line.ravel(), cell.ravel(), dot.ravel()
    keep = rng.random(len(line)) < 0.55
    line, cell, dot = line[keep], cell[keep], dot[keep]
    col, row = (dot - 1) // 3, (dot - 1) % 3
    uv = np.column_stack([cell * 6.1 + col * 2.45, line * 10.2 + row * 2.55])
    a = np.radians(1.5)
    true = uv @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + [20.0, 15.0]
    width = rng.normal(1.45, 0.03, len(line))
    light = np.array([np.sin(np.radians(10)), -np.cos(np.radians(10))])  # towards the light: up the page
    lean = -lean_mm_per_mm * (width - np.median(width))[:, None] * light  # away from the light
    measured = true + lean + rng.normal(0, 0.004, true.shape)
    return line, cell, dot, true, measured, width + rng.normal(0, 0.015, len(line)), light


def test_lattice_residuals_are_the_dots_own_displacement():
    line, cell, dot, true, _, _, _ = _sheet(0.0)
    moved = true.copy()
    moved[40] += [0.05, -0.03]
    r = lattice_residuals(line, cell, dot, moved)
    assert np.abs(r[40] - [0.05, -0.03]).max() < 0.005, r[40]
    others = np.delete(np.hypot(*r.T), 40)
    assert np.median(others) < 1e-6, np.median(others)  # an exact (turned, any-pitch) lattice predicts itself


@pytest.mark.parametrize("seed", [0, 1])
def test_a_lean_with_the_width_is_measured_and_taken_off(seed):
    line, cell, dot, true, measured, width, light = _sheet(0.3, seed)
    info: dict = {}
    shift = lean_correction(line, cell, dot, measured, width, light, info)
    assert shift is not None, info
    assert 0.15 < -info["applied_mm_per_mm"] < 0.35, info  # the slope on the noisy width: attenuated, not made up

    def along_rms(xy):
        e = (xy - true) @ light
        return float(np.sqrt(np.mean((e - e.mean()) ** 2)))

    before, after = along_rms(measured), along_rms(measured + shift)
    assert after < 0.75 * before, (before, after)
    across = np.array([-light[1], light[0]])
    assert np.abs(shift @ across).max() < 1e-12  # along the light only


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_sheet_without_a_lean_is_left_as_it_is(seed):
    line, cell, dot, _, measured, width, light = _sheet(0.0, seed)
    info: dict = {}
    assert lean_correction(line, cell, dot, measured, width, light, info) is None
    assert abs(info["t"]) < 5, info
    assert lean_correction(line[:40], cell[:40], dot[:40], measured[:40], width[:40], light) is None  # too few
    assert lean_correction(line, cell, dot, measured, width, None) is None  # ink: no light


def test_only_the_lean_the_dots_kind_gives_is_taken_off():
    """A bump leans away from the light, a pit towards it: a clear lean of the other sign (DSBI's
    real pits) is reported as contradicting and left on."""
    line, cell, dot, _, away, width, light = _sheet(0.3, 0)  # away from the light
    info: dict = {}
    assert lean_correction(line, cell, dot, away, width, light, info, kind="pits") is None
    assert info["contradicts"] and info["t"] < -5 and "applied_mm_per_mm" not in info, info
    line, cell, dot, _, towards, width, light = _sheet(-0.3, 0)  # towards the light
    info = {}
    assert lean_correction(line, cell, dot, towards, width, light, info, kind="pits") is not None, info
    assert info["applied_mm_per_mm"] > 0.15 and "contradicts" not in info, info
    assert lean_correction(line, cell, dot, towards, width, light, kind="bumps") is None
    with pytest.raises(ValueError):
        lean_correction(line, cell, dot, towards, width, light, kind="ink")


def _along_rms(xy, true, u):
    e = (xy - true) @ u
    return float(np.sqrt(np.mean((e - e.mean()) ** 2)))


@pytest.mark.parametrize("seed", [0, 1])
def test_peak_centres_that_lean_are_blended_with_their_circles_by_the_lattices_weight(seed):
    """Peak centres leaning with the dot's size (0.3 mm/mm, plus 0.002 mm noise) and base circles
    right but noisier (0.006 mm): the blend the lattice measures takes most of the lean off along
    the light, and leaves the axis across it (where neither leans) nearly alone."""
    line, cell, dot, true, peak, _, light = _sheet(0.3, seed)
    rng = np.random.default_rng(10 + seed)
    peak = true + (peak - true - rng.normal(0, 0.004, true.shape)) + rng.normal(0, 0.002, true.shape)
    circle = true + rng.normal(0, 0.006, true.shape)
    info: dict = {}
    shift = blend_correction(line, cell, dot, peak, circle, light, info)
    assert shift is not None, info
    assert 0.0 < info["along"]["applied"] <= 1.0, info
    before, after = _along_rms(peak, true, light), _along_rms(peak + shift, true, light)
    assert after < 0.8 * before, (before, after, info)
    across = np.array([-light[1], light[0]])
    assert _along_rms(peak + shift, true, across) < 1.1 * _along_rms(peak, true, across), info


def test_unbiased_peaks_take_the_inverse_variance_share_of_their_circles_and_keep_a_real_displacement():
    """Peaks without a lean (0.003 mm noise) and circles three times noisier (0.01 mm): two unbiased
    estimates of one centre, mixed at about their inverse-variance weight (0.003^2 / (0.003^2 +
    0.01^2) = 0.08); a dot displaced on the sheet moves both and stays displaced."""
    line, cell, dot, true, _, _, light = _sheet(0.0, 0)
    rng = np.random.default_rng(3)
    true[40] += [0.05, -0.04]  # a displaced dot: both estimates see it
    peak = true + rng.normal(0, 0.003, true.shape)
    circle = true + rng.normal(0, 0.01, true.shape)
    info: dict = {}
    shift = blend_correction(line, cell, dot, peak, circle, light, info)
    for axis in ("along", "across"):
        assert 0.02 < info[axis]["applied"] < 0.16, info
    assert _along_rms(peak + shift, true, light) < _along_rms(peak, true, light), info
    r = lattice_residuals(line, cell, dot, peak + shift)
    assert np.abs(r[40] - [0.05, -0.04]).max() < 0.008, r[40]
    assert blend_correction(line, cell, dot, peak, np.full_like(circle, np.nan), light) is None  # no circles
    assert blend_correction(line, cell, dot, peak, circle, None) is None  # ink: no light


def test_a_rendered_sheets_pitches_come_from_the_blended_centres():
    """Pits (a sheet's back face) under a 45 deg light at 9 px/mm on textured paper, rendered with
    exact truth: the template peaks lean with each dot's size, height and the paper under it (on
    main: rms 0.0113 mm, pitch p95 0.0245 mm, over #15's 0.02); blended with the base circles by
    the lattice's weights they meet the bar with room (0.0072 / 0.0143 mm)."""
    from braillecheck import scenes as SC

    cond = SC.NOMINAL.replace(name="pits_45deg", width_px=1300, height_px=800, px_per_mm=9.0, face="back",
                              light_azimuth_deg=234.5, light_elevation_deg=45.3, texture=0.031)
    scene = SC.render_condition(cond, seed=1)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0, ev
    rms = float(np.sqrt(np.mean(np.square(ev["resid"]))))
    p95 = float(np.percentile(ev["pitch_err"], 95))
    assert rms <= 0.009 and p95 <= 0.018, (rms, p95)
    blend = res.summary["detection"]["centre_blend"]["verso"]
    assert blend["along"]["applied"] > 0.5, blend  # mostly the circles along the light, where the peaks lean

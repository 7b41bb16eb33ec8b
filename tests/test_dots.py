"""Unit rules of the dot detector that the scene tests do not isolate."""

import numpy as np
import pandas as pd

from braillecheck.dots.peaks import merge_close


def test_close_detections_merge_within_a_side_only():
    # a bump and a pit 0.9 mm apart at 8 px/mm are two dots (DSBI M+9 verso lost seven pits this
    # way); two bumps 0.6 mm apart are one dot, the stronger kept
    df = pd.DataFrame({"x_rect_px": [100.0, 107.2, 300.0, 304.8], "y_rect_px": [50.0, 50.0, 80.0, 80.0],
                       "response": [2.2, -2.1, 1.5, 0.9], "side": ["recto", "verso", "recto", "recto"]})
    out = merge_close(df, 8.0)
    assert list(out.index) == [0, 1, 2]


def test_a_pit_needs_its_shadowed_wall():
    import numpy as np

    from braillecheck.dots.templates import pits_without_shadow

    # the light-side half response at 30 pits (shadowed: -1), one 'pit' that is only a lit half
    # (a bump's highlight seen from above it: 0) and one bump (its lit half is bright: +1)
    lit = np.zeros((40, 40))
    centres = np.array([(x, y) for y in (5, 15, 25) for x in range(5, 35, 3)][:30] + [(20, 35), (35, 35)], float)
    for k, (x, y) in enumerate(centres.astype(int)):
        lit[y, x] = -1.0 if k < 30 else (0.0 if k == 30 else 1.0)
    s0 = np.r_[-np.ones(31), 1.0]
    out = pits_without_shadow(lit, centres, s0, np.ones(32, bool))
    assert np.nonzero(out)[0].tolist() == [30]


def test_joint_fit_of_the_significant_candidates_equals_the_full_fit():
    from braillecheck.dots.filters import sample
    from braillecheck.dots.templates import fit_amplitudes, patch_half_width_px, render_model

    # bumps and pits (the bump's mirror image) at known positions and strengths, some pairs
    # overlapping, in noise; candidates: the dots and ten times as many noise positions
    rng = np.random.default_rng(7)
    radius_px = 6.0
    h = patch_half_width_px(radius_px)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(float)
    bump = -yy / radius_px * np.exp(-(xx**2 + yy**2) / (2 * (0.7 * radius_px) ** 2))
    templates = {1: bump, -1: -bump[::-1]}
    dots = np.column_stack([rng.uniform(30, 370, 60), rng.uniform(30, 270, 60)])
    dots[40:50] = dots[:10] + rng.uniform(-14, 14, (10, 2))  # neighbours within the templates' reach
    signs = np.where(rng.random(60) < 0.5, 1, -1)
    strength = rng.uniform(0.4, 1.5, 60)
    image = render_model((300, 400), dots, strength, signs, templates) + rng.normal(0, 0.05, (300, 400))
    noise = np.column_stack([rng.uniform(20, 380, 600), rng.uniform(20, 280, 600)])
    centres = np.concatenate([dots, noise])
    cand_signs = np.concatenate([signs, np.where(rng.random(600) < 0.5, 1, -1)])
    patches = sample(image, centres[:, 0, None, None] + xx, centres[:, 1, None, None] + yy)
    full, n_full = fit_amplitudes(patches, templates, centres, cand_signs, h)
    fast, n_fast = fit_amplitudes(patches, templates, centres, cand_signs, h, floor=0.1)
    assert n_full == 660 and n_fast < 200  # the noise stays out of the fit
    assert np.abs(fast[:60] - full[:60]).max() < 0.03  # the dots' strengths are those of the full fit
    apart = np.sort(np.hypot(*(dots[:, None] - dots[None]).transpose(2, 0, 1)), 1)[:, 1] > 2 * h
    assert np.abs(fast[:60] - strength)[apart].max() < 0.1  # and those of the truth where the dots stand apart
    assert ((full >= 0.4) == (fast >= 0.4)).all()  # the same candidates are kept at min_strength 0.4


def test_noise_of_the_other_sign_is_no_strong_pit_on_a_one_sided_sheet():
    from braillecheck.dots.templates import learn_templates

    # a one-sided sheet cut by the frame (capture matrix cut_by_edge): 46 bumps (strength about 4)
    # among 260 positive and 200 negative noise maxima (0.07-0.2) usable for learning. The dots
    # are under a tenth of the candidates, so the pooled 90th percentile fell into the noise and
    # the negative noise passed as 'strong pits', whose wide template turned the light round
    rng = np.random.default_rng(0)
    strength = np.r_[rng.uniform(4.1, 4.5, 46), rng.uniform(0.07, 0.2, 260), rng.uniform(0.07, 0.2, 200)]
    signs = np.r_[np.ones(306, int), -np.ones(200, int)]
    patches = rng.normal(0, 0.01, (len(signs), 9, 9))
    patches[:46, 2:7, 4] += 0.3  # the bumps share a pattern
    templates, learned = learn_templates(patches, signs, strength, np.ones(len(signs), bool))
    assert learned == {1: 46, -1: 0}  # the pits' template borrowed from the bumps'
    assert np.allclose(templates[-1], -templates[1])


def test_a_dots_own_side_lobes_leave_it_clean_for_the_templates():
    from braillecheck.dots.templates import fit_templates, patch_half_width_px, render_model

    # a one-sided sheet lit from below (+y): 120 bumps, each with its two odd-filter side lobes on
    # the light axis (1.3 radii off, 0.55-0.72 of its response, as under soft light at 5 px/mm),
    # and weak paper texture of both signs. The bump template is learned from the bumps: with each
    # lobe taken for a pit as strong as its bump, most bumps were unusable and the templates came
    # from the texture (handheld seed 1 at 5.02 px/mm: 56 of 362 bumps, the light turned round)
    rng = np.random.default_rng(3)
    radius_px = 3.75
    h = patch_half_width_px(radius_px)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(float)
    bump = yy / radius_px * np.exp(-(xx**2 + yy**2) / (2 * (0.7 * radius_px) ** 2))
    dots = np.array([(x, y) for y in np.arange(20, 280, 25.0) for x in np.arange(20, 380, 33.0)])[:120]
    dots += rng.uniform(-2, 2, dots.shape)
    strength = rng.uniform(0.8, 1.2, len(dots))
    image = render_model((300, 400), dots, strength, np.ones(len(dots), int), {1: bump})
    image += rng.normal(0, 0.02, image.shape)
    lobes = np.concatenate([dots + [0, 1.3 * radius_px], dots - [0, 1.3 * radius_px]])
    lobe_strength = -np.tile(strength, 2) * rng.uniform(0.55, 0.72, len(lobes))
    noise = np.column_stack([rng.uniform(20, 380, 400), rng.uniform(20, 280, 400)])
    noise = noise[np.min(np.hypot(*(noise[:, None] - dots[None]).transpose(2, 0, 1)), 1) > 3 * radius_px]
    noise_response = rng.uniform(0.05, 0.25, len(noise)) * rng.choice([-1, 1], len(noise))
    centres = np.concatenate([dots, lobes, noise])
    response = np.concatenate([strength, lobe_strength, noise_response])
    fit = fit_templates(image, centres, response, radius_px, 5.0, light_unit=np.array([0.0, 1.0]))
    assert fit.learned[1] >= 0.9 * len(dots)
    assert np.corrcoef(fit.templates[1].ravel(), bump.ravel())[0, 1] > 0.95


def test_subpixel_peaks_find_a_peak_turned_against_the_pixel_grid():
    """Under light from a diagonal the odd filter's peak is an ellipse turned against the grid: the
    extremum must come from the 2-D quadratic with its cross term, not from parabolas along x and y."""
    from braillecheck.dots.peaks import subpixel_peaks

    rng = np.random.default_rng(5)
    yy, xx = np.mgrid[0:21, 0:21].astype(float)
    errors = []
    for angle_deg in (0.0, 40.0, 135.0, 250.0):
        a = np.radians(angle_deg)
        for _ in range(20):
            cx, cy = 10 + rng.uniform(-0.5, 0.5), 10 + rng.uniform(-0.5, 0.5)
            u = (xx - cx) * np.cos(a) + (yy - cy) * np.sin(a)
            v = -(xx - cx) * np.sin(a) + (yy - cy) * np.cos(a)
            peak = np.exp(-(u / 1.2) ** 2 / 2 - (v / 3.0) ** 2 / 2)  # 2.5 times longer across the light
            for sign in (1.0, -1.0):
                img = sign * peak
                seed = np.array([[np.round(cx), np.round(cy)]])
                errors.append(np.hypot(*(subpixel_peaks(img, seed, np.array([sign]))[0] - (cx, cy))))
    # (parabolas along x and y: up to 0.5 px off here; the quadratic's own misfit to a narrow peak ~0.1 px)
    assert np.max(errors) < 0.15, np.max(errors)

"""Session 21's DSBI page speed (#17): the faster forms give the values of the forms they replace."""

import numpy as np

from braillecheck.lazy_pandas import pd


def test_line_median_residual_is_the_median_of_each_sites_line_neighbours():
    """Each empty site's shift is numpy's median of its line's dots within 3 cells (odd and even counts, sites
    beyond a line's dots, lines with no dot: 0), as the per-site masked median gave it."""
    from braillecheck.worn import _line_median_residual

    rng = np.random.default_rng(21)
    for _ in range(60):
        n = int(rng.integers(1, 300))
        lines = rng.integers(0, int(rng.integers(1, 25)), n)
        cells = rng.integers(-4, int(rng.integers(1, 40)), n)
        resid = rng.normal(size=(n, 2))
        m = int(rng.integers(1, 200))
        at_lines, at_cells = rng.integers(-1, 27, m), rng.integers(-12, 48, m)
        got = _line_median_residual(lines, cells, resid, at_lines, at_cells, reach_cells=3)
        want = np.zeros((m, 2))
        for i in range(m):
            near = (lines == at_lines[i]) & (np.abs(cells - at_cells[i]) <= 3)
            if near.any():
                want[i] = np.median(resid[near], axis=0)
        assert np.array_equal(got, want)


def test_empty_sites_follow_a_curled_lines_dots():
    """On lines bent by a curl (each line's dots moved by its own smooth shift), an empty site is predicted where
    its line's dots put it: a median under 0.5 px off the truth, at most 2.5 px (the bow is 8 px from end to end)."""
    from braillecheck.standards import load_profile
    from braillecheck.worn import empty_sites

    p = load_profile("marburg-medium")
    rng = np.random.default_rng(4)
    cp, lp, dp = p.cell_pitch_mm.nominal, p.line_pitch_mm.nominal, p.dot_pitch_mm.nominal

    def at(line, cell, dot):  # 10 px/mm, each line bowed by its own sine
        u = cell * cp + (dot - 1) // 3 * dp
        v = line * lp + (dot - 1) % 3 * dp
        return 10 * u + 50, 10 * v + 40 + 4.0 * np.sin(u / 25.0 + line)

    rows, missing = [], []
    for line in range(8):
        for cell in range(20):
            for dot in range(1, 7):
                empty = rng.random() < 0.3 and 0 < cell < 19
                (missing if empty else rows).append((line, cell, dot, *at(line, cell, dot)))
    d = pd.DataFrame(rows, columns=["line", "cell", "dot", "x_rect_px", "y_rect_px"])
    e = empty_sites(d, p)
    truth = {(r[0], r[1], r[2]): r[3:] for r in missing}
    assert len(e) == len(missing)
    err = [np.hypot(r.x_rect_px - truth[r.line, r.cell, r.dot][0], r.y_rect_px - truth[r.line, r.cell, r.dot][1])
           for r in e.itertuples()]
    assert np.median(err) < 0.5 and np.max(err) < 2.5


def test_amplitude_sigma_from_windows_is_the_remapped_patches_value():
    """The bare-paper amplitude noise from windows of the image is the value of the patches sampled by remap."""
    from scipy.spatial import cKDTree

    from braillecheck.dots.filters import sample_patches
    from braillecheck.worn import amplitude_sigma

    rng = np.random.default_rng(7)
    contrast = rng.normal(0, 0.03, (700, 900)).astype(np.float32)
    inside = np.zeros(contrast.shape, bool)
    inside[30:-40, 25:-10] = True
    template = rng.normal(size=(27, 27))
    avoid = rng.uniform(0, [900, 700], size=(40, 2))
    sigma, n = amplitude_sigma(contrast, inside, template, avoid, 19.0)
    # the same grid, patches and estimator, by remap
    h = 13
    gy, gx = np.mgrid[h:700 - h:27, h:900 - h:27]
    g = np.stack([gx.ravel(), gy.ravel()], 1).astype(float)
    ok = np.ones(len(g), bool)
    for dx in (-h, 0, h):
        for dy in (-h, 0, h):
            ok &= inside[(g[:, 1] + dy).astype(int), (g[:, 0] + dx).astype(int)]
    g = g[ok]
    g = g[cKDTree(avoid).query(g)[0] > 19.0]
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float64)
    t = template.ravel()
    a = sample_patches(contrast, g, xx, yy).reshape(len(g), -1) @ t / float(t @ t)
    assert n == len(g) > 300
    assert sigma == float(1.4826 * np.median(np.abs(a - np.median(a))))
    # (white noise of 0.03: the amplitude's sigma is 0.03 / |T|)
    assert abs(sigma / (0.03 / np.sqrt(template.ravel() @ template.ravel())) - 1) < 0.1


def test_second_template_fit_reuses_the_first_fits_correlations():
    """A fit with `previous` samples only the added candidates' patches and takes the first ones' correlations:
    its right-hand side is every candidate's patch against its template, its amplitudes those of fitting all the
    candidates with the same templates at once, and the added faint dots beside strong ones get their strength."""
    from braillecheck.dots.filters import sample_patches
    from braillecheck.dots.templates import fit_amplitudes, fit_templates, patch_half_width_px, render_model

    rng = np.random.default_rng(11)
    radius_px = 4.0
    h = patch_half_width_px(radius_px)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(float)
    bump = yy / radius_px * np.exp(-(xx**2 + yy**2) / (2 * (0.7 * radius_px) ** 2))
    dots = np.array([(x, y) for y in np.arange(25, 380, 24.0) for x in np.arange(25, 480, 20.0)])
    dots += rng.uniform(-1.5, 1.5, dots.shape)
    strength = rng.uniform(0.8, 1.2, len(dots))
    faint = dots[::7] + [0, 9.0]  # dots the first fit did not have, 0.3 strong, beside strong ones
    image = render_model((400, 500), np.concatenate([dots, faint]),
                         np.concatenate([strength, np.full(len(faint), 0.3)]),
                         np.ones(len(dots) + len(faint), int), {1: bump})
    image += rng.normal(0, 0.01, image.shape)
    first = fit_templates(image, dots, strength, radius_px, 5.0, floor=0.04)
    assert first.templates is not None and first.correlations is not None
    centres = np.concatenate([dots, faint])
    response = np.concatenate([strength, np.full(len(faint), 0.3)])
    second = fit_templates(image, centres, response, radius_px, 5.0, previous=first, floor=0.04)
    assert len(second.patches) == len(faint)
    patches = sample_patches(image, centres, xx, yy)
    signs = np.ones(len(centres), int)
    b = patches.reshape(len(centres), -1) @ first.templates[1].ravel()
    assert np.allclose(second.correlations, b, rtol=1e-12, atol=1e-12)
    whole, _ = fit_amplitudes(patches, first.templates, centres, signs, h, floor=0.04)
    assert np.allclose(second.amplitude, whole, atol=1e-5)
    assert np.all(np.abs(second.amplitude[len(dots):] - 0.3 * np.median(strength)) < 0.1)

"""Unit tests of the detection and lattice stages on tiny arrays with known answers."""

import cv2
import numpy as np
import pytest

from braillecheck.dots.base_circle import fit_circles, refine_dots, robust_circles
from braillecheck.dots.contrast import local_contrast
from braillecheck.dots.filters import correlate, embossed_mask, half_responses, median, noise_sigma, odd_kernels
from braillecheck.dots.light import bump_sign_from_templates, template_radius_px
from braillecheck.dots.peaks import drop_side_lobes, local_maxima, signed_maxima, subpixel_peaks, weaker_of_close_pairs
from braillecheck.dots.templates import fit_amplitudes, render_model
from braillecheck.geometry import board_object_points, from_frame, rotation_2d, to_frame
from braillecheck.lattice import LatticeFit, quarter_turn
from braillecheck.lattice.columns import assign_columns, column_phase
from braillecheck.lattice.density import kde_mode
from braillecheck.lattice.rows import cluster_rows, viterbi_rows

# ----------------------------------------------------------------------------------- peaks

def test_local_maxima_on_a_9x9_array():
    a = np.zeros((9, 9), np.float32)
    a[2, 3], a[6, 6], a[6, 4] = 5.0, 3.0, 2.0  # (x 4, y 6) is 2 px from the stronger (x 6, y 6)
    peaks = local_maxima(a, a > 1, 3)
    assert peaks.tolist() == [[3, 2], [4, 6], [6, 6]]  # x, y in row-major order
    peaks = local_maxima(a, a > 1, 5)  # a 5 x 5 window: (4, 6) is beside the stronger (6, 6)
    assert peaks.tolist() == [[3, 2], [6, 6]]


def test_signed_maxima_each_sign_within_the_mask():
    a = np.zeros((12, 12), np.float32)
    a[2, 3], a[8, 8], a[8, 6] = 5.0, -3.0, 1.0  # a faint bump beside a strong pit is a maximum of its own
    a[5, 10] = 4.0  # outside the mask
    mask = np.ones(a.shape, bool)
    mask[:, 10:] = False
    assert signed_maxima(a, mask, 3).tolist() == [[3, 2], [6, 8], [8, 8]]  # positives first, then negatives
    # the mask as a function asked at the extrema only: the same maxima
    assert signed_maxima(a, lambda idx: np.ravel(mask)[idx], 3).tolist() == [[3, 2], [6, 8], [8, 8]]


def test_maxima_of_a_plateau_are_its_first_pixel_only():
    # a flat-topped response (a filter's exact arithmetic on a uniform patch): one maximum per
    # plateau, its first pixel in row-major order, not each of its pixels
    a = np.zeros((30, 40), np.float32)
    a[5:15, 4:20] = 2.0  # a plateau wider than the window
    a[20:23, 30:33] = 1.5  # a 3 x 3 one
    a[24, 8:38] = -1.0  # a flat trough, a row (as along a straight edge)
    assert local_maxima(a, a > 1, 5).tolist() == [[4, 5], [30, 20]]
    assert signed_maxima(a, a != 0, 5).tolist() == [[4, 5], [30, 20], [8, 24]]
    # a plateau beside a larger value within the window has no maximum
    a[5, 3] = 2.5
    assert local_maxima(a, a > 1, 5).tolist() == [[3, 5], [30, 20]]
    # uniform: no maximum or one
    assert len(local_maxima(np.full((50, 50), 0.3, np.float32), np.ones((50, 50), bool), 7)) == 1
    assert len(signed_maxima(np.zeros((50, 50), np.float32), np.ones((50, 50), bool), 7)) == 0


def test_blank_sheet_gives_next_to_no_candidates():
    """A uniform sheet: the dot filters on their direct path (correlate) give exactly equal
    responses over the flat paper and along the sheet's straight edges; every such pixel used to
    be a maximum (194,454 candidates and 24 GB on a blank 600 x 400 page)."""
    from braillecheck.dots.contrast import local_contrast
    from braillecheck.dots.light import light_direction
    from braillecheck.dots.matched import matched_candidates
    from braillecheck.dots.sheet import find_sheet
    from braillecheck.options import DotSettings

    img = np.full((400, 600), 200 / 255, np.float32)
    px_per_mm = 200 / 25.4
    sheet = find_sheet(img, np.ones(img.shape, bool), px_per_mm).mask
    contrast = local_contrast(img, sheet, px_per_mm)
    settings = DotSettings.parse(None)
    radius_px = settings.nominal_diameter_mm / 2 * px_per_mm
    light, _, responses = light_direction(contrast, px_per_mm, settings.nominal_diameter_mm, "top")
    lit, far = half_responses(contrast, light, radius_px, responses)  # as the matched detector has them
    odd = lit - far
    mask = embossed_mask(lit, far, odd, 3 * noise_sigma(odd)) & sheet
    assert mask.sum() > 10_000  # the rounding residue is over the noise floor of a noiseless image...
    assert len(signed_maxima(odd, mask, 9)) < 10  # ...but makes no more than a few maxima
    info = {}
    matched_candidates(contrast, sheet, px_per_mm, light, responses, settings, info)
    assert info["candidates"] < 10


def test_correlate_is_filter2d_to_float32_rounding():
    rng = np.random.default_rng(4)
    img = rng.normal(0, 0.05, (120, 90)).astype(np.float32)
    kx, ky = odd_kernels(5.5)  # 15 x 15: cv2.filter2D's Fourier path, correlate's direct one
    light = np.array([0.6, -0.8])
    for kernel in (kx, np.clip(kx * light[0] + ky * light[1], 0, None), np.abs(ky),
                   rng.normal(size=(17, 17)).astype(np.float32), np.ones((3, 3), np.float32)):
        ref = cv2.filter2D(img.astype(np.float64), -1, kernel.astype(np.float64), borderType=cv2.BORDER_REPLICATE)
        out = correlate(img, kernel)
        assert out.shape == img.shape and out.dtype == np.float32
        assert np.abs(out - ref).max() <= 1e-5 * np.abs(ref).max()


def _padded_bands(img, kernel):
    """The banded correlation on the image padded once (correlate's form until session 13), as a reference."""
    kernel = np.asarray(kernel, np.float32)
    hy, hx = kernel.shape[0] // 2, kernel.shape[1] // 2
    rows, cols = np.flatnonzero(kernel.any(axis=1)), np.flatnonzero(kernel.any(axis=0))
    ca, width = int(cols[0]), int(cols[-1]) + 1 - int(cols[0])
    band = max(1, 129 // width)
    padded = cv2.copyMakeBorder(img, hy, hy, hx, hx, cv2.BORDER_REPLICATE)
    out = None
    for r0 in range(int(rows[0]), int(rows[-1]) + 1, band):
        r1 = min(r0 + band, int(rows[-1]) + 1)
        part = np.ascontiguousarray(kernel[r0:r1, ca:ca + width])
        roi = padded[r0:r0 + img.shape[0] + r1 - r0 - 1, ca:ca + img.shape[1] + width - 1]
        res = cv2.filter2D(roi, -1, part, anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)[:img.shape[0], :img.shape[1]]
        out = res.copy() if out is None else out + res
    return out


def test_correlate_is_the_padded_band_sum_bit_for_bit():
    """correlate filters a band on the image itself where it can (the padded copy saved): the same
    float32 values as the padded form at every pixel, the last columns too (OpenCV's scalar tail
    rounds otherwise), on widths that are and are not multiples of the vector width."""
    rng = np.random.default_rng(7)
    for h, w in ((60, 1700), (40, 333), (33, 31), (9, 9), (30, 5), (1, 50)):
        img = rng.normal(size=(h, w)).astype(np.float32)
        for radius in (5.71, 8.4):
            kx, ky = odd_kernels(radius)
            for a in (np.pi / 2, 0.3, 2.0):
                k = kx * np.cos(a) + ky * np.sin(a)
                for kernel in (kx, np.abs(k), np.clip(k, 0, None), np.clip(-k, 0, None)):
                    out = correlate(img, kernel)
                    assert out.flags.c_contiguous and out.dtype == np.float32
                    assert np.array_equal(out, _padded_bands(img, kernel)), (h, w, radius, a)


def test_subpixel_peak_of_a_parabola():
    y, x = np.mgrid[0:9, 0:9].astype(np.float64)
    resp = 10 - (x - 4.3) ** 2 - (y - 3.8) ** 2
    got = subpixel_peaks(resp, np.array([[4.0, 4.0]]), np.array([1.0]))
    assert got[0] == pytest.approx([4.3, 3.8], abs=1e-9)
    got = subpixel_peaks(-resp, np.array([[4.0, 4.0]]), np.array([-1.0]))  # a minimum for a negative seed
    assert got[0] == pytest.approx([4.3, 3.8], abs=1e-9)


def test_close_pairs_greedy_and_not():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    strength = np.array([3.0, 2.0, 1.0])
    # every pair counts: 1 loses to 0, 2 loses to 1
    assert weaker_of_close_pairs(pts, strength, 1.5).tolist() == [False, True, True]
    # greedy: 1 loses to 0; the pair (1, 2) then no longer counts, 2 stays
    assert weaker_of_close_pairs(pts, strength, 1.5, greedy=True).tolist() == [False, True, False]
    # only a clearly weaker one loses
    assert weaker_of_close_pairs(pts, strength, 1.5, max_ratio=0.6).tolist() == [False, False, True]


def test_side_lobes_only_along_the_light_and_of_the_other_sign():
    light = np.array([0.0, -1.0])
    pts = np.array([[10.0, 10.0], [10.0, 13.0], [13.0, 10.0], [30.0, 30.0], [30.0, 33.0]])
    resp = np.array([2.0, -0.5, -0.5, 2.0, 0.5])  # a lobe above, one beside, a same-sign neighbour
    kept, r = drop_side_lobes(pts, resp, light, radius_px=2.0)
    assert kept.tolist() == [[10.0, 10.0], [13.0, 10.0], [30.0, 30.0], [30.0, 33.0]]


# --------------------------------------------------------------------------------- filters

def test_odd_filter_answers_a_bump_towards_its_light():
    kx, ky = odd_kernels(3.0)
    assert kx.shape == (9, 9) and np.sum(kx * kx) == pytest.approx(1.0)
    img = np.zeros((21, 21), np.float32)
    img[7:10, 9:12] = 1.0  # highlight above (light at the top: y negative)
    img[11:14, 9:12] = -1.0  # shadow below
    lit, far = half_responses(img, (0.0, -1.0), 3.0)
    assert (lit - far)[10, 10] > 0.5 * np.abs(lit - far).max()
    lit, far = half_responses(img, (0.0, 1.0), 3.0)  # the same dot lit from below reads as a pit
    assert (lit - far)[10, 10] < 0


def test_noise_sigma_of_gaussian_noise():
    rng = np.random.default_rng(0)
    assert noise_sigma(rng.normal(0, 0.3, (300, 300))) == pytest.approx(0.3, rel=0.05)


def test_median_is_numpys_to_the_bit():
    rng = np.random.default_rng(3)
    for v in (rng.normal(0.8, 0.05, 400_001).astype(np.float32),  # odd count
              np.round(rng.normal(0, 1, 300_000), 2).astype(np.float32),  # ties, even count
              np.concatenate([np.zeros(200_000), rng.random(100_000)]),  # the median in a run of zeros
              np.sort(rng.exponential(1.0, 250_000))):  # sorted: the strided sample still brackets it
        assert median(v) == np.median(v)
    v = rng.normal(0, 1, 200_000)
    v[7] = np.nan
    assert np.isnan(median(v))


def test_local_contrast_is_zero_on_paper_and_relative_on_a_dot():
    img = np.full((60, 60), 0.8, np.float32)
    img[30, 30] = 0.4
    c = local_contrast(img, np.ones_like(img, bool), px_per_mm=4.0)
    assert abs(c[10, 10]) < 0.01 and c[30, 30] == pytest.approx(-0.5, abs=0.02)


# ------------------------------------------------------------------------------ base circle


def test_signed_maxima_in_two_bands_of_rows_are_the_whole_images(monkeypatch):
    # a smoothed random field of 1000 x 700 with plateaus (equal values) and extrema at the cut and the
    # borders: the two bands on two threads give the same extrema in the same order as the whole image
    import braillecheck.dots.peaks as peaks

    rng = np.random.default_rng(11)
    a = cv2.GaussianBlur(rng.normal(0, 1, (1000, 700)).astype(np.float32), (0, 0), 2.0)
    a[480:520, 100:140] = 0.7  # a plateau across the cut
    a[0, 5], a[-1, -3], a[500, 350] = 9.0, -9.0, 8.0
    monkeypatch.setattr(peaks, "parallel_threads", lambda: 2)
    def every(idx):
        return np.ones(len(idx), bool)

    banded = signed_maxima(a, every, 9)
    monkeypatch.setattr(peaks, "BAND_MIN_PIXELS", a.size + 1)
    whole = signed_maxima(a, every, 9)
    assert len(whole) > 1000 and np.array_equal(banded, whole)
    assert [350, 500] in whole.tolist() and [5, 0] in whole.tolist() and [697, 999] in whole.tolist()

def test_circle_fit_on_synthetic_edge_points():
    t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    ex = (5.0 + 2.5 * np.cos(t))[None]
    ey = (-3.0 + 2.5 * np.sin(t))[None]
    cx, cy, r = fit_circles(ex, ey, np.ones_like(ex))
    assert (cx[0], cy[0], r[0]) == pytest.approx((5.0, -3.0, 2.5), abs=1e-9)
    # four outliers (a cast shadow's ragged edge) do not move the robust fit
    ex2, ey2 = ex.copy(), ey.copy()
    ex2[0, :4] += 1.5
    centre, radius, n = robust_circles(ex2, ey2, np.ones_like(ex2, bool))
    assert centre[0] == pytest.approx([5.0, -3.0], abs=1e-6) and radius[0] == pytest.approx(2.5, abs=1e-6)
    assert n[0] == 28
    # too few usable points: no radius
    ok = np.zeros_like(ex2, bool)
    ok[0, :5] = True
    assert np.isnan(robust_circles(ex2, ey2, ok)[1][0])


def test_refine_dots_reads_only_a_window_round_its_seeds_and_gets_the_whole_frames_answer(monkeypatch):
    # discs of a known radius in one corner of a large frame: refine_dots blurs and samples only the
    # window round the seeds, and measures them as on the whole frame, to the bit
    import braillecheck.dots.base_circle as base_circle

    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:900, 0:1200].astype(np.float32)
    centres = np.array([[60.0 + 25 * i + 0.3 * (j % 3), 70.0 + 22 * j] for i in range(6) for j in range(6)])
    image = np.zeros(xx.shape, np.float32)
    for cx, cy in centres:
        image += np.clip(6.0 - np.hypot(xx - cx, yy - cy), 0, 1) * np.float32(0.2)  # half-maximum 5.5 px out
    image += rng.normal(0, 0.005, image.shape).astype(np.float32)
    seeds = centres + rng.normal(0, 0.6, centres.shape)
    args = (image, seeds, np.ones(len(seeds)), np.array([0.0, -1.0]), 7.874, 1.4, 0.5)
    windowed = refine_dots(*args, lateral={})
    y0, y1, x0, x1 = base_circle._window(image.shape, seeds, 40.0)
    assert (y1 - y0) * (x1 - x0) < 0.1 * image.size
    monkeypatch.setattr(base_circle, "_window", lambda shape, points, reach: (0, shape[0], 0, shape[1]))
    whole = refine_dots(*args, lateral={})
    assert len(whole[0]) == len(seeds) and np.isfinite(whole[1]).sum() >= 30
    assert np.abs(whole[1][np.isfinite(whole[1])] - 5.5).max() < 0.3  # the discs' size
    for a, b in zip(whole, windowed):
        assert np.array_equal(a, b, equal_nan=True)


# ------------------------------------------------------------------------------- templates

def test_joint_amplitudes_explain_overlapping_dots():
    t = np.zeros((7, 7))
    t[2:5, 2:5] = 1.0
    templates = {1: t, -1: -t}
    centres = np.array([[10.0, 10.0], [13.0, 10.0], [30.0, 30.0]])
    signs = np.array([1, 1, -1])
    truth = np.array([2.0, 0.5, 1.0])
    img = render_model((40, 40), centres, truth, signs, templates)
    yy, xx = np.mgrid[-3:4, -3:4]
    patches = np.stack([img[int(y) + yy, int(x) + xx] for x, y in centres]).astype(np.float64)
    amp, n_fitted = fit_amplitudes(patches, templates, centres, signs, 3)
    assert amp == pytest.approx(truth, abs=1e-3) and n_fitted == 3
    # with a significance floor the same dots are fitted (all three are strong)
    amp_floor, _ = fit_amplitudes(patches, templates, centres, signs, 3, floor=0.1)
    assert amp_floor == pytest.approx(truth, abs=1e-3)


def test_fista_meets_the_optimality_conditions_in_half_its_steps_and_from_a_start():
    from braillecheck.dots.templates import _fista, _gram, patch_half_width_px

    # 400 overlapping bumps and pits (the DSBI fits' conditioning), amplitudes and noise: the minimiser of
    # 1/2 a'Ga - b'a over a >= 0 is where the gradient is 0 on a > 0 and >= 0 on a = 0 (KKT)
    rng = np.random.default_rng(7)
    h = patch_half_width_px(6.0)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(float)
    bump = -yy / 6.0 * np.exp(-(xx**2 + yy**2) / (2 * 4.2**2))
    templates = {1: bump, -1: -bump[::-1]}
    centres = np.column_stack([rng.uniform(30, 370, 400), rng.uniform(30, 270, 400)])
    signs = np.where(rng.random(400) < 0.5, 1, -1)
    gram = _gram(templates, centres, signs, h)
    b = gram @ rng.uniform(0, 1.5, 400) + rng.normal(0, 5, 400)

    def kkt(a):
        g = gram @ a - b
        return np.where(a > 0, np.abs(g), np.maximum(-g, 0)).max() / np.abs(b).max()

    a = _fista(gram, b, np.zeros(400), iterations=150)  # (the plain FISTA: 4e-5 at 150 steps, 1.3e-6 at 300)
    assert kkt(a) < 1e-6 and 50 < (a == 0).sum() < 350
    # started at the solution moved a little, it comes back to it
    again = _fista(gram, b, np.maximum(a + rng.normal(0, 0.01, 400), 0), iterations=150)
    assert kkt(again) < 1e-6 and np.abs(again - a).max() < 1e-5


def test_model_added_in_disjoint_layers_is_the_sum_of_every_dots_shifted_template():
    from braillecheck.dots.templates import _disjoint_layers

    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[-6:7, -6:7]
    t = -yy / 3.0 * np.exp(-(xx**2 + yy**2) / 8.0)
    templates = {1: t, -1: -t[::-1]}
    shape = (90, 120)
    centres = np.column_stack([rng.uniform(-8, 128, 300), rng.uniform(-8, 98, 300)])
    centres[:100] = centres[100:200] + rng.normal(0, 2, (100, 2))  # patches over patches, some off the image
    amp, signs = rng.uniform(-0.3, 2, 300), np.where(rng.random(300) < 0.5, 1, -1)
    truth = np.zeros((shape[0] + 40, shape[1] + 40))  # every dot's bilinearly shifted template, one by one
    for (x, y), a, s in zip(centres, amp, signs):
        if a <= 0:
            continue
        x0, y0 = int(np.floor(x)), int(np.floor(y))
        fx, fy = x - x0, y - y0
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            if 0 <= x0 + dx < shape[1] and 0 <= y0 + dy < shape[0]:
                truth[y0 + dy - 6 + 20:y0 + dy + 7 + 20, x0 + dx - 6 + 20:x0 + dx + 7 + 20] += a * w * templates[s]
    model = render_model(shape, centres, amp, signs, templates)
    assert np.abs(model - truth[20:-20, 20:-20]).max() < 1e-5
    # the layers: no two squares of one layer overlap
    rows, cols = rng.integers(0, 200, 2000), rng.integers(0, 200, 2000)
    layer = _disjoint_layers(rows, cols, 14)
    for k in np.unique(layer):
        r, c = rows[layer == k], cols[layer == k]
        apart = (np.abs(r[:, None] - r[None]) >= 14) | (np.abs(c[:, None] - c[None]) >= 14)
        assert (apart | np.eye(len(r), dtype=bool)).all()


def test_template_positions_from_a_residual_rendered_before_are_the_dots_true_centres():
    from braillecheck.dots.templates import template_positions

    rng = np.random.default_rng(5)
    yy, xx = np.mgrid[-8:9, -8:9]
    t = -yy / 4.0 * np.exp(-(xx**2 + yy**2) / 12.0)
    templates = {1: t, -1: -t[::-1]}
    truth = np.column_stack([np.repeat(np.arange(20.0, 180, 20), 7), np.tile(np.arange(20.0, 150, 20), 8)])
    truth += rng.uniform(-0.5, 0.5, truth.shape)
    signs, amp = np.where(rng.random(len(truth)) < 0.5, 1, -1), rng.uniform(0.6, 1.4, len(truth))
    noise = rng.normal(0, 0.01, (170, 200)).astype(np.float32)
    contrast = render_model((170, 200), truth, amp, signs, templates) + noise
    start = truth + rng.uniform(-0.6, 0.6, truth.shape)  # the filter's peaks, off the centres
    keep = np.ones(len(truth), bool)
    residual = contrast - render_model(contrast.shape, start, amp, signs, templates)
    given = template_positions(contrast, start, amp, signs, templates, keep, 6.0, max_shift_px=3.0,
                               residual=residual)
    rendered_here = template_positions(contrast, start, amp, signs, templates, keep, 6.0, max_shift_px=3.0)
    assert np.abs(given - rendered_here).max() < 1e-4
    off, before = np.hypot(*(given - truth).T), np.hypot(*(start - truth).T)
    assert off.max() < 0.15 and np.median(off) < np.median(before) / 3


def test_template_width_tells_the_bumps():
    narrow, wide = np.zeros((11, 11)), np.zeros((11, 11))
    narrow[4:7, 4:7] = 1.0
    wide[2:9, 2:9] = 1.0
    assert template_radius_px(wide) > template_radius_px(narrow)
    assert bump_sign_from_templates({1: narrow, -1: -wide}, {1: 50, -1: 50})[0] is True
    assert bump_sign_from_templates({1: wide, -1: -narrow}, {1: 50, -1: 50})[0] is False
    assert bump_sign_from_templates({1: narrow, -1: -wide}, {1: 50, -1: 10}) == (False, "")  # too few pits


# --------------------------------------------------------------------------------- lattice

def test_rows_split_at_gaps_and_valleys():
    v = np.array([0.0, 0.05, -0.04, 2.5, 2.52, 2.49, 5.0, 5.1])
    labels, centres, counts = cluster_rows(v, tol=1.0)
    assert labels.tolist() == [0, 0, 0, 1, 1, 1, 2, 2]
    assert centres == pytest.approx([0.0, 2.5, 5.05]) and counts.tolist() == [3, 3, 2]


def test_viterbi_labels_rows_of_two_lines_and_skips_a_stray_row():
    # two lines of three rows (dot pitch 2.5, line pitch 10) and a stray row of one dot between them
    centres = np.array([0.0, 2.5, 5.0, 7.3, 10.0, 12.5, 15.0])
    counts = np.array([10, 10, 10, 1, 10, 10, 10])
    lines, slots, _ = viterbi_rows(centres, 2.5, 10.0, counts=counts)
    assert lines.tolist() == [0, 0, 0, -1, 1, 1, 1] and slots.tolist() == [0, 1, 2, -1, 0, 1, 2]


def test_column_phase_and_cells():
    cells = np.repeat(np.arange(5), 2)
    col = np.tile([0, 1], 5)
    u = 1.3 + cells * 6.0 + col * 2.5
    phase, shear = column_phase(u, np.zeros_like(u), 6.0, 2.5)
    assert phase == pytest.approx(1.3, abs=0.02) and shear == 0.0
    cell, column, _, residual, pitch, phase = assign_columns(u, np.zeros_like(u), 6.1, 2.5)
    assert (cell - cell.min()).tolist() == cells.tolist() and column.tolist() == col.tolist()
    assert pitch == pytest.approx(6.0, abs=1e-9) and np.abs(residual).max() < 1e-9


def test_kde_mode_ignores_a_minority():
    assert kde_mode([2.5, 2.51, 2.49, 2.5, 3.5], np.ones(5), 1.8, 3.4, bandwidth=0.05) == pytest.approx(2.5, abs=0.01)


def test_lattice_frame_round_trip_and_sites():
    fit = LatticeFit(np.array([10.0, 20.0]), 30.0, 2.5, 2.5, 6.0, 10.0, 1, 1)
    site = fit.ideal(1, 2, 6)  # line 1, cell 2, dot 6: u = 2 * 6 + 2.5, v = 10 + 2 * 2.5
    assert fit.to_sheet(site[None])[0] == pytest.approx([14.5, 15.0], abs=1e-12)
    assert quarter_turn(np.array([[1.0, 0.0]]), 1)[0] == pytest.approx([0.0, -1.0], abs=1e-12)


def test_geometry_helpers():
    assert rotation_2d(np.pi / 2) @ np.array([1.0, 0.0]) == pytest.approx([0.0, 1.0], abs=1e-12)
    xy = np.array([[3.0, 4.0], [-1.0, 2.0]])
    assert from_frame(to_frame(xy, np.array([1.0, 1.0]), 0.4), np.array([1.0, 1.0]), 0.4) == pytest.approx(xy)
    obj = board_object_points(3, 2, 10.0, np.float32)
    assert obj.dtype == np.float32 and obj[:4].tolist() == [[0, 0, 0], [10, 0, 0], [20, 0, 0], [0, 10, 0]]


# ------------------------------------------------------------------------------ diameters measured later


def test_diameters_measured_later_are_those_measured_in_turn(tmp_path, monkeypatch):
    # an interpoint 150 dpi scan, inspected with --side both: with the diameters (blur probe, clip-aware radii)
    # measured in the centre noise's thread while the lattice is fitted, and with them measured in turn inside
    # detect_dots, every table and the summary (less the timings, its keys in the same order) are the same,
    # and the diameters are the rendered dots' (1.45 mm)
    import json

    import braillecheck.pipeline as pipeline
    from braillecheck import synth as S

    spec = S.SheetSpec(pages_text=",A SAMPLE SHEET\nMEASUR+ DOTS\n", back_text="#ABC #DEF\n", back_height_mm=0.12)
    scan = S.render_scanner_sheet(tmp_path, "ip", spec, dpi=150, seed=2)

    def inspected():
        r = pipeline.Inspector(dpi=150.0, side="both").inspect(tmp_path / scan["file"])
        return r, json.dumps({k: v for k, v in r.summary.items() if k != "timings_s"}, default=str)

    later, later_summary = inspected()
    in_turn_detect = pipeline.detect_dots
    monkeypatch.setattr(pipeline, "detect_dots", lambda *a, later=None, **k: in_turn_detect(*a, **k))
    in_turn, in_turn_summary = inspected()
    for a, b in ((later.dots, in_turn.dots), (later.measurements, in_turn.measurements),
                 (later.all_dots, in_turn.all_dots), (later.findings, in_turn.findings)):
        assert list(a.columns) == list(b.columns) and a.equals(b)
    assert later_summary == in_turn_summary
    d = later.dots[later.dots["line"] >= 0]
    assert len(d) > 50
    assert np.isfinite(d["diameter_mm"]).mean() > 0.9
    assert np.nanmedian(d["diameter_mm"]) == pytest.approx(spec.dot_diameter_mm, abs=0.1)


def test_later_diameters_begun_are_measured_once_in_their_own_thread_while_the_caller_goes_on():
    # begin() starts the measurement at once, beside the caller (the detection's last steps): the caller is not
    # held up by it, and the centre noise's thread, asking later, gets that one measurement's radii
    import threading
    import time

    from braillecheck.dots.detect import LaterDiameters

    ran, release = [], threading.Event()

    def radii():
        ran.append(threading.current_thread() is threading.main_thread())
        release.wait(5)
        return np.array([5.0, 6.0])

    later = LaterDiameters(radii, {}, {}, 2, 10.0)
    later.rows = np.array([0, 1])
    t = time.perf_counter()
    later.begin()
    assert time.perf_counter() - t < 1.0  # (not waited for)
    for _ in range(100):
        if ran:
            break
        time.sleep(0.01)
    assert ran == [False]  # begun at once, in another thread
    got = {}
    asker = threading.Thread(target=lambda: got.update(later.columns([1, 0])))
    asker.start()
    release.set()
    asker.join(5)
    assert np.array_equal(got["diameter_mm"], [1.2, 1.0])
    later.begin()  # (measured already: nothing more)
    assert ran == [False]


def test_later_clipping_notes_go_where_they_were_inserted():
    # the clipping's notes and warning, filled in after other notes and warnings were added, stand where the
    # detection would have put them: "clipped" after the keys there were, its warning before the later ones
    from braillecheck.dots.clipped import clipping_warning
    from braillecheck.dots.detect import LaterDiameters

    clipped: dict = {}

    def radii():
        clipped.update(share=np.array([0.5, 0.0, 0.6]), clipped_dots=2, edge_share=np.array([0.1, 0.0, 0.2]))
        return np.array([5.0, 5.5, 6.0])

    info = {"mode": "embossed", "warnings": ["first"]}
    later = LaterDiameters(radii, clipped, info, 3, 10.0)
    later.rows = np.array([2, 0, 3])  # the third detection was not refined (the other side's)
    info["dots"] = 4
    info["warnings"].append("after")
    cols = later.columns([0, 1, 2])
    assert np.array_equal(cols["diameter_mm"], [1.2, 1.0, np.nan], equal_nan=True)
    assert np.array_equal(cols["clipped_share"], [0.6, 0.5, 0.0])
    later.fill_info(info)
    later.fill_info(info)  # (once)
    assert list(info) == ["mode", "warnings", "clipped", "dots"]
    assert info["warnings"] == ["first", clipping_warning(clipped, 3), "after"]
    assert info["clipped"] == {"clipped_dots": 2}

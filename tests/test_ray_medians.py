"""The base circles' row medians and ray edges, written for speed (issue #17), give numpy's values bit for bit."""

import warnings

import numpy as np

from braillecheck.dots.base_circle import _ray_edges, _rows_nanmedian, _sorted_median


def _random_rows(rng, t):
    n, m = int(rng.integers(1, 40)), int(rng.integers(1, 70))
    a = rng.normal(size=(n, m)) * 10.0 ** rng.integers(-3, 4)
    a[rng.random((n, m)) < rng.random()] = np.nan
    if t % 5 == 0:
        a[0] = np.nan  # a row without values
    if t % 7 == 0:
        a = np.round(a)  # ties
    if t % 11 == 0:
        a[rng.random((n, m)) < 0.1] = np.inf
    return a


def test_rows_nanmedian_is_numpys():
    rng = np.random.default_rng(17)
    for t in range(400):
        a = _random_rows(rng, t)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's all-NaN rows
            want = np.nanmedian(a, axis=1)
        assert np.array_equal(_rows_nanmedian(a), want, equal_nan=True), t


def test_sorted_median_is_numpys():
    rng = np.random.default_rng(18)
    for n in range(1, 60):
        v = np.sort(rng.normal(size=n) * 7.3)
        assert _sorted_median(v) == np.median(v)


def _ray_edges_numpy(profiles, rs, step):
    """The ray edges as numpy's take_along_axis and any() read them (the formulation before issue #17's)."""
    j_max = profiles.argmax(axis=2)
    peak = np.take_along_axis(profiles, j_max[..., None], 2)[..., 0]
    half = peak / 2
    below = (profiles < half[..., None]) & (np.arange(len(rs))[None, None, :] > j_max[..., None])
    has_edge = below.any(axis=2)
    j1 = np.where(has_edge, below.argmax(axis=2), len(rs) - 1)
    j0 = np.maximum(j1 - 1, 0)
    p1 = np.take_along_axis(profiles, j1[..., None], 2)[..., 0]
    p0 = np.take_along_axis(profiles, j0[..., None], 2)[..., 0]
    r_half = rs[j0] + np.clip((p0 - half) / np.maximum(p0 - p1, 1e-9), 0, 1) * step
    slope = np.diff(profiles, axis=2)
    jj = np.arange(slope.shape[2])[None, None, :]
    window = (jj >= j_max[..., None]) & (jj <= (j1 + int(round(1.5 / step)))[..., None])
    jm = np.clip(np.where(window, slope, np.inf).argmin(axis=2), 1, slope.shape[2] - 2)
    gm, ga, gb = (np.take_along_axis(slope, (jm + d)[..., None], 2)[..., 0] for d in (0, -1, 1))
    den = ga - 2 * gm + gb
    curved = np.abs(den) > 1e-12
    offset = np.where(curved, np.clip(0.5 * (ga - gb) / np.where(curved, den, 1), -0.5, 0.5), 0)
    return r_half, rs[jm] + step / 2 + offset * step, has_edge, peak, np.maximum(-gm, 0.0) / step


def test_ray_edges_are_numpys():
    rng = np.random.default_rng(19)
    step = 0.25
    rs = np.arange(0, 8.2 * 1.9, step)
    # dots' |contrast| along 32 rays: a bump peaking at the edge (4-12 px), noise, some rays flat or never falling
    edge = rng.uniform(4, 12, size=(50, 32, 1))
    profiles = np.exp(-0.5 * ((rs[None, None, :] - edge) / rng.uniform(0.5, 2, size=(50, 32, 1))) ** 2)
    profiles += rng.normal(scale=0.05, size=profiles.shape)
    profiles[:, :, :8] = 0
    profiles[3] = 0.0  # no edge anywhere
    profiles[4, :, 20:] = 1.0  # never falls below half
    got = _ray_edges(profiles, rs, step, slopes=True)
    for g, w in zip(got, _ray_edges_numpy(profiles, rs, step), strict=True):
        assert g.dtype == w.dtype
        assert np.array_equal(g, w, equal_nan=True)

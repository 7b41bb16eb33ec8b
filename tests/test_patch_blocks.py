"""The dots stage's ray and patch sampling in blocks (issue #17): the same numbers bit for bit as the whole
arrays at once, with the memory of the result and a block, not of several whole-size temporaries."""

from __future__ import annotations

import tracemalloc

import numpy as np

from braillecheck.dots.base_circle import _ray_edges
from braillecheck.dots.filters import sample, sample_patches


def _peak_bytes(f):
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        out = f()
        return out, tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def _image(seed: int = 0, shape=(600, 800)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(0, 0.05, shape).astype(np.float32)


def test_sample_patches_blocks_are_the_whole_remap():
    """Every patch as :func:`sample` reads it from the whole position arrays at once, bit for bit (across the
    blocks' boundaries, with an origin and both interpolations), and the call holds little beyond its result: a
    DSBI page's 5,000 template patches made three more arrays of half the result's size on main."""
    img = _image()
    rng = np.random.default_rng(1)
    centres = rng.uniform([30, 30], [770, 570], (5000, 2))
    yy, xx = np.mgrid[-13:14, -13:14]
    for kw in ({}, {"cubic": True}, {"replicate": True, "origin_px": (7, 3)}):
        want = sample(img, centres[:, 0, None, None] + xx, centres[:, 1, None, None] + yy, **kw)
        got, peak = _peak_bytes(lambda kw=kw: sample_patches(img, centres, xx, yy, **kw))
        assert got.dtype == np.float64 and got.shape == (5000, 27, 27)
        assert got.tobytes() == want.tobytes()
        # main: the result (29 MB) and its float32 maps and samples (3 x 14.6 MB) at once, 2.5x the result
        assert peak < 1.2 * got.nbytes, peak / got.nbytes


def _profiles(n: int, seed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Ray profiles of dots (a bump of contrast falling off at about 8 px, with noise), 32 rays of 44 samples."""
    rng = np.random.default_rng(seed)
    rs = np.arange(44) * 0.25
    edge = rng.uniform(6, 9, (n, 32, 1))
    p = 1 / (1 + np.exp((rs[None, None, :] - edge) / 0.6)) + rng.normal(0, 0.03, (n, 32, 44))
    p[:, :, :3] = 0
    return p, rs


def test_ray_edges_blocks_are_each_dots_own():
    """A page's rays in one call give each dot's numbers as the dot alone gives them (every ray its own, bit for
    bit), and the call's temporaries are a block's, not the page's: main held several arrays of the profiles' size
    (the slopes, the descent's window) at once."""
    profiles, rs = _profiles(1500)
    (r_half, r_steep, has_edge, peak, slope), held = _peak_bytes(lambda: _ray_edges(profiles, rs, 0.25, slopes=True))
    assert r_half.shape == (1500, 32) and has_edge.dtype == bool
    for i in (0, 1, 92, 93, 747, 1499):  # (dots at the blocks' ends among them: 93 dots a block)
        one = _ray_edges(profiles[i:i + 1], rs, 0.25, slopes=True)
        for whole, alone in zip((r_half, r_steep, has_edge, peak, slope), one):
            assert whole[i].tobytes() == alone[0].tobytes()
    four = _ray_edges(profiles, rs, 0.25)
    assert len(four) == 4 and all(a.tobytes() == b.tobytes() for a, b in zip(four, (r_half, r_steep, has_edge, peak)))
    assert np.isfinite(r_half[has_edge]).all() and 6 < np.median(r_half) < 9
    # main: ~4 profile-sized float64 arrays (17 MB each) at its peak
    assert held < 0.5 * profiles.nbytes, held / profiles.nbytes

"""The rays' edges (base_circle._ray_edges) a block of dots at a time (issue #17): the same numbers bit for bit as
each dot alone, with a block's temporaries, not several arrays of the whole page's rays."""

from __future__ import annotations

import tracemalloc

import numpy as np

from braillecheck.dots.base_circle import _ray_edges


def _peak_bytes(f):
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        out = f()
        return out, tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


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

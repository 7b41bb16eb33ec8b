"""Gaussian kernel densities of 1-D values (mm), and their modes."""

from __future__ import annotations

import numpy as np


def density(values: np.ndarray, weights: np.ndarray, grid: np.ndarray, bandwidth: float) -> np.ndarray:
    """Weighted Gaussian kernel density of `values` at the points of `grid` (same units), unnormalised."""
    out = np.zeros_like(grid)
    for chunk in range(0, len(values), 4000):
        # exp(-0.5 * (dv / bandwidth) ** 2) * weights in place: the same operations, without four fresh arrays
        # (each one over glibc's mmap threshold, its pages faulted in again)
        dv = grid[:, None] - values[None, chunk:chunk + 4000]
        if dv.dtype.kind != "f":  # (integer grids and values: the division made them float64)
            dv = dv.astype(np.float64)
        dv /= bandwidth
        np.square(dv, out=dv)
        dv *= -0.5
        np.exp(dv, out=dv)
        dv *= weights[None, chunk:chunk + 4000]
        out += dv.sum(1)
    return out


def kde_peaks(values, weights, lo: float, hi: float, k: int = 3, bandwidth: float = 0.08, step: float = 0.01):
    """The `k` highest local maxima (or ends) of the kernel density of values in [lo, hi].

    Returns a list of positions (units of `values`), highest first; None when no value is near
    the range.
    """
    values = np.asarray(values)
    weights = np.asarray(weights, dtype=float)
    near = (values >= lo - 3 * bandwidth) & (values <= hi + 3 * bandwidth)
    if not near.any():
        return None
    grid = np.arange(lo, hi + step, step)
    dens = density(values[near], weights[near], grid, bandwidth)
    inner = np.nonzero((dens[1:-1] >= dens[:-2]) & (dens[1:-1] > dens[2:]))[0] + 1
    candidates = sorted(set(list(inner) + [0, len(grid) - 1]), key=lambda i: -dens[i])[:k]
    return [float(grid[i]) for i in candidates if dens[i] > 0]


def kde_mode(values, weights, lo: float, hi: float, bandwidth: float = 0.08, step: float = 0.01):
    """The highest mode of the kernel density of values in [lo, hi], or None."""
    peaks = kde_peaks(values, weights, lo, hi, 1, bandwidth, step)
    return peaks[0] if peaks else None

"""Lattice stage 3: the cell pitch, the columns' phase and shear, and each dot's cell and column."""

from __future__ import annotations

import numpy as np

from .density import kde_mode


def cell_pitch(u_mm: np.ndarray, line: np.ndarray, slot: np.ndarray, prior) -> float:
    """The cell pitch (mm): the mode of the distances along the lines between dots of one line and row.

    Falls back to the prior's nominal cell pitch when no distance lies in its range.
    """
    key = line * 3 + slot
    # every pair (i < j) of one row's sorted values, rows in increasing key, in the order
    # np.triu_indices gives them (by i, then j): xs[j] - xs[i], all rows at once
    order = np.lexsort((u_mm, key))
    xs, ks = np.asarray(u_mm, dtype=np.float64)[order], np.asarray(key)[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]]) if len(ks) else np.zeros(0, int)
    n = np.diff(np.append(starts, len(ks)))
    later = np.repeat(starts + n, n) - np.arange(len(ks)) - 1  # values after each in its row
    i = np.repeat(np.arange(len(ks)), later)
    j = i + 1 + np.arange(len(i)) - np.repeat(np.cumsum(later) - later, later)
    distances = xs[j] - xs[i]
    found = kde_mode(distances, np.ones_like(distances), *prior.cell_pitch_mm) if len(distances) else None
    return prior.nominal_cell_pitch_mm if found is None else found


def column_phase(u_mm, v_mm, cell_pitch_mm: float, dot_pitch_h_mm: float, bandwidth: float = 0.15,
                 max_shear_deg: float = 1.5, step_deg: float = 0.05, bin_mm: float = 0.02):
    """Phase (mm) of the cells' first column (u mod cell pitch) and the columns' shear (du/dv).

    The maximum over both of sum_i k(u_i - v_i * shear - phase), k a pair of circular Gaussians a
    dot pitch apart. Per shear: a histogram of u mod cell pitch, circularly correlated with k by
    FFT. A shear is taken only where it clearly (1 %) sharpens the columns.
    """
    nb = max(8, int(round(cell_pitch_mm / bin_mm)))
    b = cell_pitch_mm / nb
    x = np.arange(nb) * b

    def circ(d):
        d = np.mod(d + cell_pitch_mm / 2, cell_pitch_mm) - cell_pitch_mm / 2
        return np.exp(-0.5 * (d / bandwidth) ** 2)

    kernel = np.conj(np.fft.rfft(circ(x) + circ(x - dot_pitch_h_mm)))
    n_steps = round(max_shear_deg / step_deg)
    shears = np.tan(np.radians(np.arange(-n_steps, n_steps + 1) * step_deg))
    # every shear's histogram and correlation at once (row by row the same numbers as one at a time)
    u_mm, v_mm = np.asarray(u_mm, dtype=np.float64), np.asarray(v_mm, dtype=np.float64)
    bins = (np.mod(u_mm[None, :] - v_mm[None, :] * shears[:, None], cell_pitch_mm) / b).astype(int) % nb
    h = np.bincount((bins + nb * np.arange(len(shears))[:, None]).ravel(), minlength=nb * len(shears))
    score = np.fft.irfft(np.fft.rfft(h.reshape(len(shears), nb), axis=1) * kernel, nb, axis=1)
    best = np.argmax(score, axis=1)
    scores, phases = score[np.arange(len(shears)), best], (best + 0.5) * b
    i = int(np.argmax(scores))
    zero = len(shears) // 2
    if scores[zero] >= 0.99 * scores[i]:  # shear only where it clearly sharpens the columns
        i = zero
    return float(phases[i]), float(shears[i])


def assign_columns(u_mm: np.ndarray, v_mm: np.ndarray, cell_pitch_mm: float, dot_pitch_h_mm: float,
                   iterations: int = 3):
    """Each dot's cell and column slot (0 left, 1 right), and the refined cell pitch.

    The columns' phase and shear (:func:`column_phase`): on some scans the columns are not quite
    perpendicular to the rows. Then, `iterations` times, each dot takes the nearer of its cell's
    two column slots, and the phase and cell pitch are refitted by least squares (the dot pitch
    stays at its mode: a joint fit can slide dots between the two slots and drift).

    Parameters
    ----------
    u_mm, v_mm : numpy.ndarray
        (N,) dot coordinates along and across the lines, mm.
    cell_pitch_mm, dot_pitch_h_mm : float
        First estimates, mm.

    Returns
    -------
    cell, column : numpy.ndarray
        (N,) int: cell index (not yet starting at 0) and column slot.
    u_mm : numpy.ndarray
        (N,) u with the shear taken out, mm.
    u_residual_mm : numpy.ndarray
        (N,) distance along the lines from the dot's column, mm.
    cell_pitch_mm, phase_mm : float
    """
    v_mid = v_mm - np.median(v_mm)
    phase, shear = column_phase(u_mm, v_mid, cell_pitch_mm, dot_pitch_h_mm)
    u = u_mm - v_mid * shear
    n = len(u)
    for _ in range(iterations):
        r0 = np.mod(u - phase + cell_pitch_mm / 2, cell_pitch_mm) - cell_pitch_mm / 2
        r1 = np.mod(u - phase - dot_pitch_h_mm + cell_pitch_mm / 2, cell_pitch_mm) - cell_pitch_mm / 2
        column = (np.abs(r1) < np.abs(r0)).astype(int)
        cell = np.round((u - phase - column * dot_pitch_h_mm) / cell_pitch_mm).astype(int)
        A = np.stack([np.ones(n), cell], 1)
        sol, *_ = np.linalg.lstsq(A, u - column * dot_pitch_h_mm, rcond=None)
        phase, cell_pitch_mm = float(sol[0]), float(sol[1])
    u_residual = u - (phase + cell * cell_pitch_mm + column * dot_pitch_h_mm)
    return cell, column, u, u_residual, cell_pitch_mm, phase

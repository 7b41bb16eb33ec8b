"""rows.viterbi_rows computes every row's transitions at once (session 25, #17): the same labels and cost as the
row-by-row pass it replaced, ties included (the first of equal totals in (previous row, slot) order)."""

import numpy as np

from braillecheck.lattice.rows import _transitions, viterbi_rows


def _row_by_row(centres_mm, dot_pitch_v_mm, line_pitch_mm, counts=None, skip_cost_per_dot=2.0, lookback=4):
    """The pass as it was (main 667ab65): one row at a time, one slot at a time."""
    n = len(centres_mm)
    counts = np.ones(n) if counts is None else np.asarray(counts, float)
    before = np.concatenate([[0.0], np.cumsum(skip_cost_per_dot * counts)])
    centres_mm = np.asarray(centres_mm, dtype=np.float64)
    cost = np.full((n, 3), np.inf)
    back = np.full((n, 3, 3), -1)
    for k in range(n):
        cost[k, :] = before[k]
        rows = np.arange(max(0, k - lookback), k)
        if not len(rows):
            continue
        c, m = _transitions(centres_mm[k] - centres_mm[rows], dot_pitch_v_mm, line_pitch_mm)
        total = (cost[rows][:, :, None] + c) + (before[k] - before[rows + 1])[:, None, None]
        for r2 in range(3):
            t = total[:, :, r2].ravel()
            i = int(np.argmin(t))
            if t[i] < cost[k, r2]:
                cost[k, r2] = t[i]
                back[k, r2] = (rows[i // 3], i % 3, m[i // 3, i % 3, r2])
    total = cost + (before[-1] - before[1:])[:, None]
    k, slot = np.unravel_index(np.argmin(total), total.shape)
    lines, slots, chain = np.full(n, -1), np.full(n, -1), []
    while k >= 0:
        chain.append((k, slot))
        j, r1, m = back[k, slot]
        if j < 0:
            break
        chain[-1] = (k, slot, m)
        k, slot = j, r1
    line = 0
    for item in reversed(chain):
        if len(item) == 3:
            line += item[2]
        lines[item[0]], slots[item[0]] = line, item[1]
    return lines, slots, float(total.min())


def test_viterbi_rows_as_row_by_row():
    rng = np.random.default_rng(25)
    for t in range(400):
        n = int(rng.integers(1, 40))
        if t % 3 == 0:  # rows on a 1.25 mm grid: exact ties between slots and lines
            centres, dp, lp = np.sort(rng.integers(0, 30, n) * 1.25), 2.5, 10.0
        else:  # lines of three rows, some missing, with noise and strays
            dp, lp = rng.uniform(2.2, 2.6), rng.uniform(9.5, 11.0)
            centres = np.sort(np.arange(n) // 3 * lp + np.arange(n) % 3 * dp + rng.normal(0, 0.1, n))
        counts = rng.integers(1, 30, n) if t % 2 else None
        lookback = int(rng.integers(1, 7)) if t % 5 == 0 else 4
        got = viterbi_rows(centres, dp, lp, counts=counts, lookback=lookback)
        want = _row_by_row(centres, dp, lp, counts=counts, lookback=lookback)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]) and got[2] == want[2], t

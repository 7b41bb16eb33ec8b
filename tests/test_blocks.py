import numpy as np


def test_a_block_the_waves_reached_only_at_its_edge_is_read_on_its_own_lattice():
    from braillecheck.lattice.blocks import add_blocks
    from braillecheck.lattice.model import LatticePrior

    # six lines of text, a gap of seven blank lines, then a last line whose top row the waves of
    # follow.py placed a row off (from a stray mark in the gap, as on DSBI M+1), its other two rows
    # unplaced, and a mark 3.6 mm below it
    prior = LatticePrior()
    cell_mm, dot_h_mm, line_mm, dot_v_mm = 6.0, 2.5, 10.0, 2.5
    rng = np.random.default_rng(1)
    pts, lab = [], []
    for line in list(range(6)) + [13]:
        for cell in range(18):
            for column in (0, 1):
                for slot in (0, 1, 2):
                    if rng.random() < 0.5 or column == 0 and slot < 2:  # dots 1, 2: the rows hold together
                        pts.append((20 + cell * cell_mm + column * dot_h_mm, 20 + line * line_mm + slot * dot_v_mm))
                        lab.append((line, cell, column, slot))
    pts = np.array(pts) + rng.normal(0, 0.03, (len(pts), 2))
    lab = np.array(lab)
    last = lab[:, 0] == 13
    labels = lab.copy()
    placed = ~last
    top = last & (lab[:, 3] == 0)
    labels[top] = np.column_stack([lab[top, 0] - 1, lab[top, 1], lab[top, 2], np.full(top.sum(), 2)])  # a row off
    placed = placed | top
    labels[~placed] = -1
    pts = np.vstack([pts, [20 + 4 * cell_mm, 20 + 13 * line_mm + 2 * dot_v_mm + 3.6]])  # the mark below
    labels = np.vstack([labels, [-1, -1, -1, -1]])
    placed = np.append(placed, False)
    reason = np.where(placed, "", "off_lattice").astype(object)
    out, ok, why, n = add_blocks(pts, labels, placed, reason, (cell_mm, dot_h_mm, line_mm, dot_v_mm), 0.0, dot_v_mm,
                                 prior)
    assert n == 1
    assert ok[:-1].all() and not ok[-1]  # the last line placed, the mark not
    assert (out[:-1] == lab).all()  # every dot on its own site: line, cell, column and slot

"""Unit rules of the dot detector that the scene tests do not isolate."""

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

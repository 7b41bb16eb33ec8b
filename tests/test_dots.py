"""Unit rules of the dot detector that the scene tests do not isolate."""

import pandas as pd

from braillecheck.dots import _merge_close


def test_close_detections_merge_within_a_side_only():
    # a bump and a pit 0.9 mm apart at 8 px/mm are two dots (DSBI M+9 verso lost seven pits this
    # way); two bumps 0.6 mm apart are one dot, the stronger kept
    df = pd.DataFrame({"x_rect_px": [100.0, 107.2, 300.0, 304.8], "y_rect_px": [50.0, 50.0, 80.0, 80.0],
                       "response": [2.2, -2.1, 1.5, 0.9], "side": ["recto", "verso", "recto", "recto"]})
    out = _merge_close(df, 8.0)
    assert list(out.index) == [0, 1, 2]

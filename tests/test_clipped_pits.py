"""Pits whose lit far wall clips at the sensor's white (braillecheck.dots.clipped, capture_random's seed 261)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from braillecheck import scenes as SC


def test_clipped_pits_under_a_low_light_are_not_read_small():
    """The matrix's hot spot on an interpoint sheet under a 19 deg light (seed 9): a pit's lit facet is its far
    wall, inside its outline; clipped on nearly white paper its step to the paper is lost and the base circle
    took the facet's inner side for the edge, so clipping read those pits small (main: 4 clean pits 1.16-1.23 mm,
    true 1.45, reported as dot_diameter violations; the worst -0.29 mm), where a bump's clipping reads outwards.
    Now a clipped pit's radius is the one from the rays that see its edge (each direction's bias taken off): the clipped
    pits' median reads as the others' (main: 0.018 mm smaller, kept as theirs; now within clipping's offset, taken
    off) and 3 of the 4 false violations are gone. Left: one pit (line 5, cell 11, dot 4: 1.23 mm) whose facet
    clips on paper darker than the blinded rays' 10 % (benchmarks/README.md, session 22)."""
    from braillecheck.dots.clipped import CLIP_OFFSET_MAX_MM

    cond = SC.condition_by_name("hotspot").replace(interpoint=True, light_elevation_deg=19.0)
    scene = SC.render_condition(cond, seed=9)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] >= 0.995 and ev["precision"] >= 0.995
    clipped = res.summary["detection"]["clipped"]
    assert clipped["clipped_dots"] >= 50, clipped
    assert 0 <= clipped["offset_mm"].get("pits", -1) <= CLIP_OFFSET_MAX_MM, clipped
    t = pd.DataFrame(scene.truth["dots"])
    dots = res.dots[res.dots["line"] >= 0].reset_index(drop=True)
    ts, ds = t[t["side"] == "verso"].reset_index(drop=True), dots[dots["side"] == "verso"].reset_index(drop=True)
    pairs = SC._match(ds[["x_px", "y_px"]].to_numpy(), ts[["x_px", "y_px"]].to_numpy(),
                      SC.MATCH_MM * ts["scale_px_per_mm"].to_numpy())
    err = np.array([ds.loc[i, "diameter_mm"] - ts.loc[j, "diameter_mm"] for i, j in pairs], float)
    assert len(err) >= 0.99 * len(ts) and np.nanmin(err) > -0.25, np.sort(err)[:6]
    v = res.violations
    assert (v["kind"] == "dot_diameter").sum() <= 1, v[["kind", "side", "line", "cell", "dot_a", "value_mm"]]

"""The blind diameters' widened uncertainty (uncertainty.DIAMETER_BLIND_MM) goes with how the diameter was measured:
on the dots remeasured without their lit side (dots.clipped.clip_aware_radii's ``clipped_blind``), not on a share of
blinded rays (session 25; review 24's 6)."""

import numpy as np
from scipy.spatial import cKDTree

from braillecheck import scenes as SC
from braillecheck.dots.clipped import CLIPPED_SHARE_MIN


def test_blind_remeasured_diameters_within_their_uncertainty():
    """The capture matrix's hot spot at 0.7 x the paper's white, seed 3: five dots with 0.77 of their edge rays
    blinded (under session 24's 0.8) were remeasured from every ray and read 0.07-0.10 mm small; main gave them the
    unclipped U (0.068 mm): 94.8 % of the clipped dots under 0.8 within U. Now every remeasured dot has the blind U,
    and a clipped dot measured from its own edge keeps the ordinary one."""
    scene = SC.render_condition(SC.condition_by_name("hotspot").replace(hotspot=0.7), seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    d, t, pairs, share = SC.matched_with_clipping(scene, res)
    m = res.measurements
    U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    rect = res.rectifier.plane_to_rect_px(res.dot_plane.loc[d["dot_id"]].to_numpy())
    _, k = cKDTree(res.all_dots[["x_rect_px", "y_rect_px"]].to_numpy()).query(rect)
    blind = (res.all_dots["clipped_blind"].to_numpy(dtype=bool)[k] if "clipped_blind" in res.all_dots.columns
             else np.zeros(len(d), bool))  # (main has no such column: its coverage is what fails there)
    rows = [(d.loc[i, "diameter_mm"] - t.loc[j, "diameter_mm"], U.get(d.loc[i, "dot_id"], np.nan), share[i], blind[i])
            for i, j in pairs if np.isfinite(d.loc[i, "diameter_mm"])]
    e, u, s, b = (np.array(x) for x in zip(*rows))
    under = (s >= CLIPPED_SHARE_MIN) & (s < 0.8)
    assert under.sum() >= 80
    assert np.mean(np.abs(e[under]) <= u[under]) >= 0.99, np.mean(np.abs(e[under]) <= u[under])
    assert b.sum() >= 50
    assert (u[b] > 0.12).all()  # widened: sqrt(0.068^2 + 0.12^2)
    assert (u[(s >= CLIPPED_SHARE_MIN) & ~b] < 0.1).all()  # measured from its own edge: not widened


def test_clipped_dot_read_by_its_own_circle_keeps_its_uncertainty():
    """The defects scene under the hot spot at 0.7 (review 24's glare_err.py): the undersized dot (0.9 mm true) lies
    in the glare with nearly all its rays blinded, but the paper round it is not at white and its own circle read it
    (0.979 mm): main widened its U to 0.138 mm all the same, so a dot up to 0.14 mm under the tolerance there read
    `uncertain`; now its U is the unclipped one and it is a violation by more than it."""
    scene = SC.render_condition(SC.condition_by_name("defects").replace(hotspot=0.7), seed=1)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    m = res.measurements
    row = m[(m["kind"] == "dot_diameter") & (m["line"] == 3) & (m["cell"] == 0) & (m["dot_a"] == 1)].iloc[0]
    assert row["value_mm"] < 1.1
    assert row["uncertainty_mm"] < 0.1, row["uncertainty_mm"]
    assert row["status"] == "violation"

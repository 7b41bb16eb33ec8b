"""A sheet whose auto light its cells turn round after braillecheck.worn's second pass looks for its weak dots again
under the turned light (pipeline.Inspector._inspected_again), as with the right light given: the first pass's were
looked for under the wrong light, the verso's filtered by the bump-shadow rule with the wrong side's dots and the
light reversed, their sites named on the wrong pass's lattice."""

from __future__ import annotations

from braillecheck import scenes as SC


def test_turned_sheet_names_its_weak_dots_on_its_own_lattice():
    """The interpoint sheet under a 0.5 hot spot (tests/test_unread.py): 25 weak dots read, the light turned round by
    the cells after the weak dots' pass. Main listed them (summary.json weak_sites.dots) at sites of the first
    pass's lattice (recto line 2 cell 13 dot 5 where the turned sheet's dot is line 2 cell 7 dot 2): 11 of the 25 at
    sites that hold no dot in dots.csv; and it counted 111 'in_bump_shadow' candidates of the bumps' side. Now each
    is at the site of its dot in dots.csv, as with --light top given; the shadow rule is on the verso's pits."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="ipl5", interpoint=True, hotspot=0.5), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    det = res.summary["detection"]
    assert (det.get("light_sign_cells") or {}).get("turned") is True, det.get("light_sign_cells")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99
    ws = det["weak_sites"]
    assert ws["read_as_dots"] == len(ws["dots"]) >= 20
    taken = set(map(tuple, res.dots[["side", "line", "cell", "dot"]].itertuples(index=False)))
    named = [(w["side"], w["line"], w["cell"], w["dot"]) for w in ws["dots"]]
    assert all(k in taken for k in named), [k for k in named if k not in taken]
    assert "in_bump_shadow" not in ws["sides"].get("recto", {}), ws["sides"]

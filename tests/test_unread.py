"""Lattice sites that cannot be read (braillecheck.unread): a lamp's hot spot clipping the paper hides the dots there,
neither highlight nor shadow left. Session 22's sweep: a 1.2 x white hot spot lost 39 % of the dots and the sheet
PASSed; an interpoint sheet under a 0.5 x hot spot read 680 of 705 dots and PASSed. Now the dots a glare leaves
weak are read, the sites where no dot can be seen are said (region, share, cause, what to try) and such a sheet is
not passed: its verdict is 'incomplete'."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from scipy.spatial import cKDTree

from braillecheck import scenes as SC


def _run(cond, seed=101):
    scene = SC.render_condition(cond, seed=seed)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    return scene, res, SC.evaluate(scene, res)


def _missed(scene, res) -> pd.DataFrame:
    t = pd.DataFrame(scene.truth["dots"])
    t = t[t["in_frame"]]
    d, _ = cKDTree(res.dots[["x_px", "y_px"]].to_numpy()).query(t[["x_px", "y_px"]].to_numpy())
    return t[d >= 0.6 * t["scale_px_per_mm"]]


def _unread(res) -> set:
    inc = res.summary.get("incomplete") or {"sides": {}}
    return {(side, *map(int, s)) for side, v in inc["sides"].items() for s in v["unread"]}


def test_hot_spot_1_2_the_lost_dots_are_said_and_the_sheet_not_passed():
    """Main: 223 of 362 dots read, PASS, no word of the lost ones (the clipped glare's zero contrast lowered the
    paper's noise, its texture read as print, and the weak dots were then not looked at). Now the dots whose shadow
    shows are read (>= 80 %), every dot not read lies on a site said unread, the verdict is 'incomplete' (pass false,
    exit code 1 in a batch) and the warning names the glare, its measured clipping and what to try."""
    scene, res, ev = _run(SC.NOMINAL.replace(name="l12", hotspot=1.2))
    assert ev["recall"] >= 0.80 and ev["precision"] >= 0.99
    s = res.summary
    assert s["verdict"] == "incomplete" and s["pass"] is False and not res.passed
    inc = s["incomplete"]
    missed = _missed(scene, res)
    unread = _unread(res)
    assert all((r.side, r.line, r.cell, r.dot) in unread for r in missed.itertuples()), "a lost dot not said"
    assert inc["unread_sites"] == s["counts"]["unread_sites"] >= len(missed)
    assert 5 <= inc["share_pct"] <= 40 and inc["clipped_white_pct"] >= 90
    x0, y0, x1, y1 = inc["sides"]["recto"]["region_mm"]
    assert 0 <= x0 < x1 and 0 <= y0 < y1
    said = [w for w in s["warnings"] if w.startswith("incomplete:")]
    assert len(said) == 1 and "sensor's white" in said[0] and "move the lamp" in said[0]
    assert "printed ink" not in " ".join(s["warnings"])
    json.dumps(inc)  # (summary.json holds it)
    from braillecheck.batch import _fmt_line
    from braillecheck.report import _verdict

    assert _verdict(s) == "INCOMPLETE"
    line = _fmt_line({"state": s["verdict"], "path": "x.png", "dots": len(res.dots), "violations": 0, "findings": 0,
                      "outdir": "out/x", "unread_sites": inc["unread_sites"]})
    assert line.startswith("INCOMPLETE") and "could not be read" in line


def test_real_undersized_and_low_dots_under_the_glare_are_not_passed_silently():
    """Session 22's paper22 dropped real dots under a hot spot as paper flecks. Here a 1.0 mm dot and a 0.12 mm low
    dot at sites under the 1.2 x glare: each is read as a dot at its site or its site is said unread, and the sheet
    is not passed."""
    defects = ("undersized_dot:line=1,cell=11,dot=2,diameter_mm=1.0", "low_dot:line=5,cell=9,dot=1,height_mm=0.12")
    scene, res, ev = _run(SC.NOMINAL.replace(name="l12d", hotspot=1.2, defects=defects, clean=False))
    assert ev["precision"] >= 0.99
    unread = _unread(res)
    placed = set(zip(res.dots["line"], res.dots["cell"], res.dots["dot"]))
    for spec in defects:
        params = dict(kv.split("=") for kv in spec.split(":")[1].split(","))
        site = (int(params["line"]), int(params["cell"]), int(params["dot"]))
        assert site in placed or ("recto", *site) in unread, spec
    assert res.summary["pass"] is False


def test_a_hot_spot_that_leaves_every_dot_seen_is_complete():
    """A 0.7 x hot spot clips the paper round 214 dots, but every dot's shadow shows: no site is unread (the dots
    read on the clipped paper vouch for it, by their shadows' headroom under white), the sheet passes."""
    scene, res, ev = _run(SC.NOMINAL.replace(name="l07", hotspot=0.7))
    assert ev["recall"] >= 0.99
    assert "incomplete" not in res.summary and res.summary["verdict"] == "pass" and res.passed


@pytest.fixture(scope="module")
def interpoint_hot_spot_0_5():
    """The interpoint sheet under a 0.5 x hot spot, inspected once for the two tests that read it (#17: each had
    the same render and inspection, ~7 s of CPU, this one and test_turned_weak_sites.py's)."""
    return _run(SC.NOMINAL.replace(name="ipl5", interpoint=True, hotspot=0.5))


def test_interpoint_hot_spot_0_5_every_dot_read(interpoint_hot_spot_0_5):
    """Main: 680 of 705 dots, 25 weak candidates 'could not be read' (the second pass kept them, then the sheet's
    cells turned the light round and the turned pass dropped them), PASS. Now all are read, no site unread."""
    scene, res, ev = interpoint_hot_spot_0_5
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99
    assert "incomplete" not in res.summary
    weak = res.summary["detection"].get("weak_sites") or {}
    assert weak.get("read_as_dots", 0) == len(weak.get("dots", []))


def test_turned_sheet_names_its_weak_dots_on_its_own_lattice(interpoint_hot_spot_0_5):
    """(Was tests/test_turned_weak_sites.py.) A sheet whose auto light its cells turn round after braillecheck.worn's
    second pass looks for its weak dots again under the turned light (pipeline.Inspector._inspected_again), as with
    the right light given: the first pass's were looked for under the wrong light, the verso's filtered by the
    bump-shadow rule with the wrong side's dots and the light reversed, their sites named on the wrong pass's lattice.

    The interpoint sheet under a 0.5 hot spot: 25 weak dots read, the light turned round by the cells after the weak
    dots' pass. Main listed them (summary.json weak_sites.dots) at sites of the first pass's lattice (recto line 2
    cell 13 dot 5 where the turned sheet's dot is line 2 cell 7 dot 2): 11 of the 25 at sites that hold no dot in
    dots.csv; and it counted 111 'in_bump_shadow' candidates of the bumps' side. Now each is at the site of its dot
    in dots.csv, as with --light top given; the shadow rule is on the verso's pits."""
    scene, res, ev = interpoint_hot_spot_0_5
    det = res.summary["detection"]
    assert (det.get("light_sign_cells") or {}).get("turned") is True, det.get("light_sign_cells")
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99
    ws = det["weak_sites"]
    assert ws["read_as_dots"] == len(ws["dots"]) >= 20
    taken = set(map(tuple, res.dots[["side", "line", "cell", "dot"]].itertuples(index=False)))
    named = [(w["side"], w["line"], w["cell"], w["dot"]) for w in ws["dots"]]
    assert all(k in taken for k in named), [k for k in named if k not in taken]
    assert "in_bump_shadow" not in ws["sides"].get("recto", {}), ws["sides"]

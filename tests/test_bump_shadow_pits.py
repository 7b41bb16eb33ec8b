"""An interpoint sheet's weak pit candidates where a bump's cast shadow ends are not read as low pits
(braillecheck.worn.in_bump_shadow; capture_random's tuning seed 286)."""

from __future__ import annotations

import numpy as np

from braillecheck import scenes as SC


def test_shadow_end_is_not_a_pit():
    """A bump 0.725 mm in base radius, its shadow measured to 1.05 mm, the light from +x: a pit centred 1.45 mm
    away from the light touches the shadow, one 1.77 mm diagonal (an interpoint site) or on the lit side does not."""
    from braillecheck.worn import in_bump_shadow

    bump = np.array([[100.0, 100.0]])
    ppm = 10.0
    pts = bump + ppm * np.array([[-1.45, 0.0], [-1.25, -1.25], [1.45, 0.0], [0.0, 2.5]])
    got = in_bump_shadow(pts, bump, (1.0, 0.0), 1.05, 0.725, ppm)
    assert got.tolist() == [True, False, False, False]
    assert not in_bump_shadow(pts, bump, None, 1.05, 0.725, ppm).any()  # no light known: none


def test_curled_interpoint_sheet_reads_no_low_pits_in_bump_shadows():
    """Seed 286 of capture_random (a clean interpoint sheet curled to 217 mm, 28 deg light, 14.9 px/mm): main read 4
    weak pit candidates (0.20-0.36 of the typical dot's shading, 13-22 noise sigmas) on the verso's empty sites as
    low pits, each 1.38-1.51 mm from a bump straight away from the light, the end of its shadow: 4 low_dot and 16
    more false violations, precision 99.30 %. Now none is read (the candidates in a bump's shadow counted)."""
    cond = SC.Condition(name="random_286", width_px=2400, height_px=1800, share=0.847, rotation_deg=-10.56,
                        tilt_deg=(5.26, -1.5), k1=-0.243, background="wood", light_azimuth_deg=44.4,
                        light_elevation_deg=28.3, ambient=0.21, gradient=1.35, vignetting=0.15, blur_px=0.7,
                        motion_mm=0.085, noise=3.24, tint="cream", fibres=0.027, texture=0.036, interpoint=True,
                        curl_radius_mm=217.0)
    scene = SC.render_condition(cond, seed=286)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] >= 0.998, ev["precision"]
    v = res.violations
    assert not (v["kind"] == "low_dot").any(), v[["kind", "side", "line", "cell", "dot_a"]]
    assert len(v) <= 3, v[["kind", "side", "line", "cell", "dot_a", "value_mm"]]
    ws = res.summary["detection"]["weak_sites"]
    assert ws.get("read_as_dots", 0) == 0 and ws["sides"]["verso"]["in_bump_shadow"] > 0, ws

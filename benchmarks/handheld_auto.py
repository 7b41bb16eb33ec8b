"""#16's bar: handheld-style photos read with ``--px-per-mm auto`` (no calibration, no scale).

    python benchmarks/handheld_auto.py [--seeds 101,102] [--conditions NAME,...]

Conditions are braillecheck.scenes' handheld preset (5 px/mm, JPEG 80, uneven light, vignetting,
blur, noise, k1 -0.05) with perspective up to 15 deg and page curl, upright and upside down.
Each is inspected with ``Inspector(px_per_mm="auto")`` and scored by ``scenes.evaluate``:
recall / precision of the dots placed on the lattice, cells read right, and the turn applied
the sheet lies at (a wrong turn: under half of the cells read right; a wrong turn reads none).
`bow` is the largest sagitta of a true
line in the image (mm at the paper's centre scale): how much the curl bends the lines.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import pandas as pd

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError
from braillecheck.pipeline import Inspector

H = SC.HANDHELD
CONDITIONS = {
    "handheld": dict(H),
    "handheld_tilt15": dict(H, tilt_deg=(12.0, 9.0)),
    "handheld_tilt15_curl": dict(H, tilt_deg=(12.0, 9.0), curl_radius_mm=160.0),
    "handheld_tilt15_curl_upside_down": dict(H, tilt_deg=(12.0, 9.0), curl_radius_mm=160.0, rotation_deg=180.0),
    "handheld_curl_wood": dict(H, curl_radius_mm=160.0, background="wood"),
    "handheld_tilt15_quarter_turn": dict(H, tilt_deg=(12.0, 9.0), rotation_deg=90.0, width_px=768, height_px=1024),
}


def bow_mm(scene) -> float:
    """The largest sagitta (mm) of a true line in the image: each line's dots 1 and 4, a quadratic fit."""
    t = pd.DataFrame(scene.truth["dots"])
    s = scene.truth["px_per_mm"]
    th = np.radians(scene.condition.rotation_deg)
    worst = 0.0
    for _, g in t[(t["side"] == "recto") & t["dot"].isin([1, 4])].groupby("line"):
        if len(g) < 6:
            continue
        p = g[["x_px", "y_px"]].to_numpy() / s
        u = p @ np.array([np.cos(th), np.sin(th)])
        v = p @ np.array([-np.sin(th), np.cos(th)])
        c = np.polyfit(u, v, 2)
        worst = max(worst, abs(c[0]) * (np.ptp(u) / 2) ** 2)
    return float(worst)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="101,102")
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    a = ap.parse_args(argv)
    tot = dict(tp=0, n_true=0, n_det=0, cells_ok=0, n_cells=0, wrong_turns=0, refused=0, scenes=0)
    print("| condition | seed | bow mm | recall | precision | cells read | turn applied (sheet lies at) "
          "| auto px/mm | model | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in a.conditions.split(","):
        cond = SC.NOMINAL.replace(name=name, **CONDITIONS[name])
        for seed in (int(s) for s in a.seeds.split(",")):
            scene = SC.render_condition(cond, seed=seed)
            tot["scenes"] += 1
            c0 = time.process_time()
            want = int(round(cond.rotation_deg / 90.0)) * 90 % 360
            try:
                res = Inspector(px_per_mm="auto").inspect(scene.image, name="sheet")
            except BrailleCheckError as exc:
                tot["refused"] += 1
                print(f"| {name} | {seed} | {bow_mm(scene):.2f} | refused: {str(exc).splitlines()[0]} |||||||")
                continue
            ev = SC.evaluate(scene, res)
            turn = res.summary["orientation"]["recto"]["rotation_deg"]
            # a wrong turn reads (next to) no cell right: _cells_read scores at the offset most dots share
            right = ev["cells_ok"] > 0.5 * ev["n_cells"]
            tot["wrong_turns"] += not right
            for k in ("tp", "n_true", "n_det", "cells_ok", "n_cells"):
                tot[k] += ev[k]
            print(f"| {name} | {seed} | {bow_mm(scene):.2f} | {ev['recall']:.2%} | {ev['precision']:.2%} | "
                  f"{ev['cells_ok']}/{ev['n_cells']} | {turn} ({want}) | {res.summary['scale']['px_per_mm']:.2f} | "
                  f"{res.summary['lattice']['recto']['model']} | {time.process_time() - c0:.1f} |", flush=True)
    print(f"\n{tot['scenes']} scenes: recall {tot['tp'] / max(1, tot['n_true']):.2%}, precision "
          f"{tot['tp'] / max(1, tot['n_det']):.2%}, cells read right {tot['cells_ok']}/{tot['n_cells']} "
          f"({tot['cells_ok'] / max(1, tot['n_cells']):.2%}), wrong turns {tot['wrong_turns']}, "
          f"refused {tot['refused']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

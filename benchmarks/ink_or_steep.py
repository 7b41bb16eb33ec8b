"""Ink, or embossed dots under a steep light: the odd filter's coherence on rendered sheets.

    python benchmarks/ink_or_steep.py [--seeds 1,2,101] [--conditions nominal,motion_blur,...]

For each capture condition rendered as ink (``ink=True``; motion blur also at 0.6 and 1 mm) and
embossed under lights 45-70 deg high, with default options: the mode the detector chose, the
asymmetry of the dots' median patch about their darkest points, as they lie and each turned to the
sheet's principal odd pattern's sense (``detection.ink_check``: only
sheets that look like ink by their contrast have it), the odd filter's coherence, and recall,
precision and position rms against truth.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

INK = "nominal,motion_blur,defocus,noise_x4,jpeg_70,handheld,hard_uneven,fibres"


def main():
    from braillecheck import scenes as SC

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,101")
    ap.add_argument("--conditions", default=INK, help="rendered as ink")
    ap.add_argument("--elevations", default="45,60,70", help="nominal, embossed, light this high (deg)")
    a = ap.parse_args()
    cases = [(SC.condition_by_name(c).replace(ink=True), f"ink {c}") for c in a.conditions.split(",") if c]
    cases += [(SC.condition_by_name("motion_blur").replace(ink=True, motion_mm=mm), f"ink motion_blur {mm} mm")
              for mm in (0.6, 1.0)]
    cases += [(SC.condition_by_name("nominal").replace(light_elevation_deg=float(e)), f"embossed, light {e} deg")
              for e in a.elevations.split(",") if e]
    print("| sheet | seed | mode chosen | asymmetry / turned to one sense | coherence | recall | precision | rms mm |")
    print("|---|---|---|---|---|---|---|---|")
    for cond, label in cases:
        for seed in map(int, a.seeds.split(",")):
            scene = SC.render_condition(cond, seed=seed)
            try:
                res = SC.inspector_for(scene).inspect(scene.image)
            except Exception as exc:  # noqa: BLE001 - a refused sheet is a row of the table
                print(f"| {label} | {seed} | refused: {str(exc)[:60]} | | | | | |")
                continue
            ev = SC.evaluate(scene, res)
            det = res.summary["detection"]
            check = det.get("ink_check", {})
            asymmetry = f"{check['asymmetry']} / {check.get('aligned_asymmetry', '')}" if check else ""
            coherence = det.get("light_evidence", {}).get("coherence", "")
            rms = float(np.sqrt(np.mean(np.square(ev["resid"])))) if ev["resid"] else float("nan")
            print(f"| {label} | {seed} | {det['mode']} | {asymmetry} | {coherence} | {ev['recall']:.1%} | "
                  f"{ev['precision']:.1%} | {rms:.3f} |", flush=True)


if __name__ == "__main__":
    main()

"""Tall dots' base diameters against the renderer's truth (session 23, newuser22 H2).

    python benchmarks/tall_dots.py [--heights 0.3,0.45,...] [--dpis 200,300,600] [--kinds ada,marburg]
                                   [--elevation DEG] [--seed N]

A scanner view (synth.render_scanner_sheet, lamp at --elevation, 35 deg by default) of an ADA sign (",ROOM #AJB",
1.55 mm dots at 2.4 / 6.6 mm, ada-2010) or a Marburg block (two lines of 20 cells, 1.45 mm dots, marburg-medium) with
its dots --heights high, inspected with --light top. Per height and resolution: the median of (measured - true) base
diameter over the dots, the 90th percentile of its magnitude, the diameters' median U (k = 2), the dot_diameter
violations, and the sector the circles left out (base_circle.shadow_sector_deg; 55 deg unless widened).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

KINDS = {"ada": dict(d_mm=1.55, standard="ada-2010", text=",ROOM #AJB\n", dot=2.4, cell=6.6),
         "marburg": dict(d_mm=1.45, standard="marburg-medium", text="ABCDEFGHIJKLMNOPQRST\n" * 2, dot=2.5, cell=6.0)}


def one(tmp: Path, kind: str, height_mm: float, dpi: int, elevation_deg: float, seed: int) -> dict:
    from scipy.spatial import cKDTree

    import braillecheck as bc
    from braillecheck import synth

    k = KINDS[kind]
    spec = synth.SheetSpec(pages_text=k["text"], dot_pitch_mm=k["dot"], cell_pitch_mm=k["cell"],
                           dot_diameter_mm=k["d_mm"], dot_height_mm=height_mm, light_elevation_deg=elevation_deg)
    t = synth.render_scanner_sheet(tmp, f"{kind}_{height_mm}_{dpi}", spec, dpi=dpi, seed=seed)
    r = bc.Inspector(dpi=dpi, standard=k["standard"], dot_options=bc.DotOptions(light="top")).inspect(tmp / t["file"])
    t_xy = np.array([[d["x_px"], d["y_px"]] for d in t["dots"]])
    t_d = np.array([d["diameter_mm"] for d in t["dots"]])
    found = r.dots[np.isfinite(r.dots["diameter_mm"].to_numpy(dtype=float))]
    dist, idx = cKDTree(t_xy).query(found[["x_px", "y_px"]].to_numpy(dtype=float))
    ok = dist < 0.3 * dpi / 25.4
    err = found["diameter_mm"].to_numpy(dtype=float)[ok] - t_d[idx[ok]]
    m = r.measurements[r.measurements["kind"] == "dot_diameter"]
    circles = r.summary["detection"].get("base_circles") or {}
    return dict(median=float(np.median(err)), p90=float(np.percentile(np.abs(err), 90)),
                u=float(m["uncertainty_mm"].median()), violations=int((m["status"] == "violation").sum()),
                n=int(ok.sum()), of=len(t_d), sector=circles.get("shadow_half_angle_deg", 55.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--heights", default="0.3,0.45,0.6,0.7,0.8,0.9,1.0")
    ap.add_argument("--dpis", default="200,300,600")
    ap.add_argument("--kinds", default="ada,marburg")
    ap.add_argument("--elevation", type=float, default=35.0)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    print(f"lamp at {a.elevation:g} deg; per resolution: median (measured - true) diameter / 90th percentile of |it| "
          "mm, U median, violations, sector left out (deg)")
    with tempfile.TemporaryDirectory(prefix="tall-dots-") as tmp:
        for kind in a.kinds.split(","):
            for h in (float(x) for x in a.heights.split(",")):
                cells = []
                for dpi in (int(x) for x in a.dpis.split(",")):
                    o = one(Path(tmp), kind, h, dpi, a.elevation, a.seed)
                    cells.append(f"{dpi}: {o['median']:+.3f}/{o['p90']:.3f} U {o['u']:.3f} v{o['violations']} "
                                 f"{o['sector']:g}" + ("" if o["n"] == o["of"] else f" ({o['n']}/{o['of']} dots)"))
                print(f"{kind:8s} {h:.2f} mm  " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main()

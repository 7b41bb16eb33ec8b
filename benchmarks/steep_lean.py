"""The centres' lean along a steep light with the dots' true size (session 21).

    python benchmarks/steep_lean.py [--elevations 45,50,55,60] [--seeds 1,2] [--jitter 0.08] [--jobs 1]
                                    [--without-shadow-side]

The nominal scene (scenes.NOMINAL) under a light of each elevation, its dots' true diameters spread by
`--jitter` (twice their sd, mm; synth's own is 0.03), inspected as a user would. Per scene: the slope of the
placed dots' error along the light (after scenes.evaluate's rigid fit) on their true diameter (mm per mm) and
its correlation, the error's sd along and across the light, the rms and the pitch p95 (mm), and the bar of
capture_random (rms <= 0.015, p95 <= 0.02).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

from braillecheck import scenes as SC


def lean_of(scene, res) -> dict:
    """The placed dots' error along the light against their true diameter: slope (mm/mm), correlation, the
    error's sd along and across the light (mm), after the rigid fit of scenes.evaluate (one side: the bumps)."""
    t = pd.DataFrame(scene.truth["dots"])
    d = res.dots[res.dots["line"] >= 0]
    m = SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                  SC.MATCH_MM * t["scale_px_per_mm"].to_numpy())
    got = res.dot_plane.loc[d["dot_id"].to_numpy()[[i for i, _ in m]]].to_numpy()
    tm = t.iloc[[j for _, j in m]]
    r = SC._fit(got, tm[["x_mm", "y_mm"]].to_numpy(), similarity=False)
    u = np.array(scene.truth["light"][:2], float)
    u /= np.linalg.norm(u)
    along, across = r @ u, r @ np.array([-u[1], u[0]])
    dia = tm["diameter_mm"].to_numpy()
    return dict(slope_mm_per_mm=float(np.polyfit(dia, along, 1)[0]), corr=float(np.corrcoef(dia, along)[0, 1]),
                sd_along_mm=float(along.std()), sd_across_mm=float(across.std()))


def run(el: float, seed: int, jitter: float) -> dict:
    cond = SC.NOMINAL.replace(name=f"steep_{el:g}", light_elevation_deg=el, diameter_jitter_mm=jitter)
    scene = SC.render_condition(cond, seed=seed)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    pe = np.asarray(ev["pitch_err"], float)
    row = dict(elevation_deg=el, seed=seed, recall=ev["recall"], precision=ev["precision"],
               rms_mm=float(np.sqrt(np.mean(np.asarray(ev["resid"], float) ** 2))),
               pitch_p95_mm=float(np.percentile(pe, 95)), violations=ev["violations"], **lean_of(scene, res))
    lean = res.summary.get("detection", {}).get("centre_blend", {}).get("recto", {}).get("along", {})
    row["blend_along"] = lean.get("applied")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elevations", default="45,50,55,60")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--jitter", type=float, default=0.08, help="twice the sd of the true diameters, mm")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--without-shadow-side", action="store_true",
                    help="the bumps' circles as before session 21 (dots.base_circle.SHADOW_SIDE_CIRCLES off)")
    a = ap.parse_args(argv)
    if a.without_shadow_side:
        from braillecheck.dots import base_circle

        base_circle.SHADOW_SIDE_CIRCLES = False
    try:
        els = [float(v) for v in a.elevations.split(",")]
        seeds = [int(v) for v in a.seeds.split(",")]
    except ValueError as exc:
        print(f"error: --elevations and --seeds are comma-separated numbers ({exc})", file=sys.stderr)
        return 2
    tasks = [(e, s, a.jitter) for e in els for s in seeds]
    if a.jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(a.jobs) as pool:
            rows = pool.starmap(run, tasks, chunksize=1)
    else:
        rows = [run(*t) for t in tasks]
    df = pd.DataFrame(rows)
    df["meets"] = (df.rms_mm <= 0.015) & (df.pitch_p95_mm <= 0.02) & (df.recall >= 0.995) & (df.precision >= 0.995)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(df.round(4).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Dot diameters under blur: measured minus true diameter on capture-matrix sheets blurred in
different ways (README "Known limits", "Diameters under blur").

    python benchmarks/blur_diameters.py [--seeds 101,102] [--conditions NAME,...] [--jobs 2] [--list]

Per blur condition and seed (the nominal sheet of `braillecheck.scenes` with one blur, or a low
light with one): the median and the 5-95 % range of measured minus true diameter over the
matched dots (matched within 0.6 mm of the rendered truth), the dots' median stated U and the
share of dots whose |error| <= U, the `dot_diameter` violations (the sheet is clean: every one is
false), what `summary.json` `detection.blur` says (blur sigma, the correction taken off), and the
CPU of the dots stage's blur model (`base_circle.blur_bias_px`, every call) and of the whole
inspection. Tune on seeds 101, 102; report on 103, 104.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from braillecheck import scenes as SC
from braillecheck.dots import base_circle as BC

sys.path.insert(0, str(Path(__file__).resolve().parent))

from capture_random import map_jobs  # noqa: E402

NOMINAL = SC.NOMINAL


def conditions() -> list:
    n = NOMINAL
    return [
        n.replace(name="normal optics"),
        n.replace(name="defocus 0.2 mm", defocus_mm=0.2),
        n.replace(name="defocus 0.3 mm", defocus_mm=0.3),
        n.replace(name="motion 0.3 mm", motion_mm=0.3),
        n.replace(name="motion 0.5 mm", motion_mm=0.5),
        n.replace(name="gaussian 1.5 px", blur_px=1.5),
        n.replace(name="light 22 deg", light_elevation_deg=22.0),
        n.replace(name="light 22 deg, defocus 0.2", light_elevation_deg=22.0, defocus_mm=0.2),
        n.replace(name="light 60 deg, motion 0.3", light_elevation_deg=60.0, motion_mm=0.3),
        n.replace(name="interpoint, defocus 0.2", interpoint=True, defocus_mm=0.2),
    ]


def _timed(fn, acc: list):
    def wrapper(*a, **k):
        c0 = time.process_time()
        try:
            return fn(*a, **k)
        finally:
            acc[0] += time.process_time() - c0
    return wrapper


def run_one(args) -> dict:
    import pandas as pd

    cond, seed = args
    scene = SC.render_condition(cond, seed=seed)
    acc = [0.0]
    orig = BC.blur_bias_px
    BC.blur_bias_px = _timed(orig, acc)
    c0 = time.process_time()
    try:
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    finally:
        BC.blur_bias_px = orig
    cpu = time.process_time() - c0
    t = pd.DataFrame(scene.truth["dots"])
    d = res.dots
    if "side" not in d:
        d = d.assign(side=res.summary.get("side", "recto") if res.summary.get("side") in ("recto", "verso")
                     else "recto")
    meas = res.measurements
    dm = meas[meas["kind"] == "dot_diameter"]
    u_of = dict(zip(zip(dm["side"], dm["id_a"]) if "side" in dm else zip(["recto"] * len(dm), dm["id_a"]),
                    dm["uncertainty_mm"]))
    errs, us = [], []
    for side in ("recto", "verso"):
        ts, ds = t[t["side"] == side], d[d["side"] == side]
        if not len(ts) or not len(ds):
            continue
        m = SC._match(ds[["x_px", "y_px"]].to_numpy(), ts[["x_px", "y_px"]].to_numpy(),
                      SC.MATCH_MM * ts["scale_px_per_mm"].to_numpy())
        for i, j in m:
            if ts["in_frame"].iloc[j] and np.isfinite(ds["diameter_mm"].iloc[i]):
                errs.append(ds["diameter_mm"].iloc[i] - ts["diameter_mm"].iloc[j])
                us.append(u_of.get((side, int(ds["dot_id"].iloc[i])), np.nan))
    errs, us = np.array(errs), np.array(us)
    blur = res.summary.get("detection", {}).get("blur", {})
    viol = res.violations
    return dict(condition=cond.name, seed=seed, n=len(errs), median=float(np.median(errs)) if len(errs) else np.nan,
                p05=float(np.percentile(errs, 5)) if len(errs) else np.nan,
                p95=float(np.percentile(errs, 95)) if len(errs) else np.nan,
                u=float(np.nanmedian(us)) if np.isfinite(us).any() else np.nan,
                covered=float(np.mean(np.abs(errs) <= us)) if np.isfinite(us).any() else np.nan,
                viol=int((viol["kind"] == "dot_diameter").sum()) if len(viol) else 0,
                sigma=blur.get("blur_sigma_mm", np.nan), corr=blur.get("diameter_correction_mm", np.nan),
                blur_cpu=acc[0], cpu=cpu)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="101,102")
    ap.add_argument("--conditions", default="", help="comma-separated names (default: all; --list)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--list", action="store_true")
    a = ap.parse_args(argv)
    conds = conditions()
    if a.list:
        print("\n".join(c.name for c in conds))
        return 0
    if a.conditions:
        want = [w.strip() for w in a.conditions.split(",") if w.strip()]
        unknown = [w for w in want if w not in {c.name for c in conds}]
        if unknown:
            print(f"blur_diameters: unknown condition {unknown[0]!r} (--list shows them)", file=sys.stderr)
            return 2
        conds = [c for c in conds if c.name in want]
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except ValueError:
        print(f"blur_diameters: --seeds {a.seeds!r} is not a list of integers", file=sys.stderr)
        return 2
    tasks = [(c, s) for c in conds for s in seeds]
    rows = map_jobs(run_one, tasks, a.jobs)
    print("| condition | seed | dots | measured - true, median mm | 5-95 % mm | U median mm | within U | "
          "diameter viol. | blur sigma mm | correction mm | blur model CPU s | inspect CPU s |")
    print("|" + "---|" * 12)
    for r in rows:
        print(f"| {r['condition']} | {r['seed']} | {r['n']} | {r['median']:+.3f} | "
              f"{r['p05']:+.3f} .. {r['p95']:+.3f} | "
              f"{r['u']:.3f} | {100 * r['covered']:.1f} % | {r['viol']} | {r['sigma']} | {r['corr']} | "
              f"{r['blur_cpu']:.2f} | {r['cpu']:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

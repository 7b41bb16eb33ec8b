"""Lights 5-20 deg above the paper (and 25, 35 for reference): camera views and flatbed scans, one kind of dot and
interpoint, several resolutions, each rendered with exact truth, inspected as a user would and scored.

    python benchmarks/low_light.py [--elevations 5,7.5,10,12.5,15,17.5,20,25,35] [--kinds camera,...]
                                   [--seeds 101] [--jobs 2] [--csv out.csv]

Kinds (`--kinds`, default all):

  camera        the capture matrix's nominal camera view (11.2 px/mm, calibrated), light from the top of the page
  camera_low    the same at 6.5 px/mm (a phone held higher)
  camera_back   a one-sided sheet photographed from its back (pits only; inspected with side verso)
  camera_ip     interpoint (both sides inspected)
  scan200       a flatbed scan at 200 dpi of a one-kind sheet (bumps; inspected with dpi=200, light top)
  scan300       the same at 300 dpi
  scan200_ip    an interpoint sheet scanned at 200 dpi (both sides)

A dot's shadow on the paper reaches (R - (R - h) cos e) / sin e from its centre (a cap of base radius a, height h,
sphere radius R = (a^2 + h^2) / 2h): 1.79 mm at 15 deg for the 1.45 x 0.45 mm dot, past the next dot's base edge
(2.5 - 0.725 = 1.775 mm), 2.62 mm at 10 deg, 5.2 mm at 5 deg.

Per scene: recall and precision (a placed detection within 0.6 mm of a true dot, one to one), position rms (mm,
rigid fit), pitch p95 (mm), violations on the clean sheet (dot_diameter apart), the dots' diameter error against
the truth (median, 5th and 95th percentile, mm), diameters reported uncertain, the light's elevation the tool
estimates (``detection.low_light.elevation_deg``) and whether it said the light is too low.
"""

from __future__ import annotations

import argparse
import csv
import math
import pickle
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.errors import BrailleCheckError

sys.path.insert(0, str(Path(__file__).resolve().parent))

from capture_random import map_jobs  # noqa: E402

KINDS = ("camera", "camera_low", "camera_back", "camera_ip", "scan200", "scan300", "scan200_ip")
ELEVATIONS = (5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 25.0, 35.0)


def render(kind: str, el: float, seed: int):
    """(scene for scenes.evaluate, image or path, Inspector keyword arguments)."""
    if kind.startswith("camera"):
        extra = {"camera_low": dict(px_per_mm=6.5), "camera_back": dict(face="back"),
                 "camera_ip": dict(interpoint=True)}.get(kind, {})
        cond = SC.NOMINAL.replace(name=f"{kind}_{el:g}", light_elevation_deg=el, **extra)
        scene = SC.render_condition(cond, seed=seed)
        kw = dict(calibration=scene.camera_model(),
                  side="both" if cond.interpoint else "verso" if cond.face == "back" else "recto")
        return scene, scene.image, kw
    dpi = 300.0 if kind.startswith("scan300") else 200.0
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, back_text=S.DEFAULT_BACK_TEXT if kind.endswith("_ip") else "",
                       light_elevation_deg=el)
    folder = tempfile.mkdtemp(prefix="low_light_")
    t = S.render_scanner_sheet(folder, "scan", spec, dpi=dpi, seed=seed)
    for d in t["dots"]:
        d["scale_px_per_mm"], d["in_frame"] = dpi / 25.4, True
    scene = SimpleNamespace(truth={"dots": t["dots"], "defects": []}, condition=SimpleNamespace(calibrated=True))
    import cv2

    img = cv2.imread(f"{folder}/{t['file']}", cv2.IMREAD_GRAYSCALE)
    from braillecheck.options import DotOptions

    return scene, img, dict(dpi=dpi, dot_options=DotOptions(light="top"),
                            side="both" if kind.endswith("_ip") else "recto")


def diameter_errors(scene, res) -> tuple[np.ndarray, int]:
    """Measured minus true diameter (mm) of the placed dots matched to a true dot; how many are uncertain."""
    import pandas as pd

    t = pd.DataFrame(scene.truth["dots"])
    dots = res.dots if "side" in res.dots else res.dots.assign(side=res.summary.get("side", "recto"))
    placed = dots[dots["line"] >= 0]
    err = []
    for side in ("recto", "verso"):
        ts, ds = t[t["side"] == side], placed[placed["side"] == side]
        if not len(ts) or not len(ds):
            continue
        for i, j in SC._match(ds[["x_px", "y_px"]].to_numpy(), ts[["x_px", "y_px"]].to_numpy(),
                              SC.MATCH_MM * ts["scale_px_per_mm"].to_numpy()):
            err.append(float(ds["diameter_mm"].iloc[i]) - float(ts["diameter_mm"].iloc[j]))
    m = res.measurements
    unc = int(((m["kind"] == "dot_diameter") & (m["status"] == "uncertain")).sum())
    return np.asarray(err), unc


def run_one(args) -> dict:
    kind, el, seed, renders = args
    from braillecheck.pipeline import Inspector

    row = dict(kind=kind, elevation_deg=el, seed=seed, outcome="ok", message="")
    c0 = time.process_time()
    cached = Path(renders) / f"{kind}_{el:g}_{seed}.pkl" if renders else None
    if cached is not None and cached.exists():  # the same pixels for two versions of the inspection
        with open(cached, "rb") as fh:
            scene, img, kw = pickle.load(fh)
    else:
        scene, img, kw = render(kind, el, seed)
        if cached is not None:
            cached.parent.mkdir(parents=True, exist_ok=True)
            with open(cached, "wb") as fh:
                pickle.dump((scene, img, kw), fh)
    row["render_s"] = time.process_time() - c0
    c0 = time.process_time()
    try:
        res = Inspector(**kw).inspect(img, name="sheet")
        ev = SC.evaluate(scene, res)
        err, unc = diameter_errors(scene, res)
        vk = Counter(res.violations["kind"]) if len(res.violations) else Counter()
        low = res.summary.get("detection", {}).get("low_light", {})
        row.update(recall=ev["recall"], precision=ev["precision"],
                   rms_mm=float(np.sqrt(np.mean(np.square(ev["resid"])))) if ev["resid"] else math.nan,
                   pitch_p95_mm=float(np.percentile(ev["pitch_err"], 95)) if ev["pitch_err"] else math.nan,
                   diam_viol=vk.get("dot_diameter", 0), other_viol=sum(vk.values()) - vk.get("dot_diameter", 0),
                   diam_med=float(np.nanmedian(err)) if len(err) else math.nan,
                   diam_p5=float(np.nanpercentile(err, 5)) if len(err) else math.nan,
                   diam_p95=float(np.nanpercentile(err, 95)) if len(err) else math.nan,
                   diam_none=int(np.isnan(err).sum()),
                   diam_uncertain=unc, est_el=low.get("elevation_deg", math.nan),
                   too_low=bool(low.get("too_low", False)))
    except BrailleCheckError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0])
    except Exception as exc:  # a crash is a result too
        row.update(outcome="error", message=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["inspect_cpu_s"] = time.process_time() - c0
    return row


def _f(v, nd=3, pct=False):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{100 * v:.1f} %" if pct else f"{v:+.{nd}f}" if nd == 3 and isinstance(v, float) and v < 0 else \
        f"{v:.{nd}f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elevations", default=",".join(f"{e:g}" for e in ELEVATIONS))
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--seeds", default="101", help="comma-separated seeds (tune on 1-99, report on 101 and up)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", default=None)
    ap.add_argument("--renders", default=None, help="keep each render here (pickled) and read it back when there: "
                    "the same pixels for main and a branch")
    a = ap.parse_args(argv)
    try:
        els = [float(e) for e in a.elevations.split(",") if e.strip()]
        kinds = [k.strip() for k in a.kinds.split(",") if k.strip()]
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
        bad = [k for k in kinds if k not in KINDS]
        if bad or not all(2 <= e <= 89 for e in els):
            raise ValueError(f"unknown kind {bad[0]} (known: {', '.join(KINDS)})" if bad else "elevations 2-89 deg")
    except ValueError as exc:
        print(f"low_light: {exc}", file=sys.stderr)
        return 2
    tasks = [(k, e, s, a.renders) for k in kinds for e in els for s in seeds]
    t0 = time.perf_counter()
    rows = map_jobs(run_one, tasks, a.jobs)
    print("| kind | el deg | seed | outcome | recall | precision | rms mm | p95 mm | diam. viol. | other viol. | "
          "diam. err median / p5 / p95 mm | no diam. | diam. uncertain | est. el deg | said too low |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["outcome"] != "ok":
            print(f"| {r['kind']} | {r['elevation_deg']:g} | {r['seed']} | {r['outcome']}: {r['message'][:90]} |"
                  + " |" * 11)
            continue
        print(f"| {r['kind']} | {r['elevation_deg']:g} | {r['seed']} | ok | {_f(r['recall'], pct=True)} | "
              f"{_f(r['precision'], pct=True)} | {r['rms_mm']:.3f} | {r['pitch_p95_mm']:.3f} | {r['diam_viol']} | "
              f"{r['other_viol']} | {r['diam_med']:+.3f} / {r['diam_p5']:+.3f} / {r['diam_p95']:+.3f} | "
              f"{r['diam_none']} | {r['diam_uncertain']} | {_f(r['est_el'], 1)} | {'yes' if r['too_low'] else 'no'} |")
    print(f"\n{len(rows)} scenes, {time.perf_counter() - t0:.0f} s wall with --jobs {a.jobs}; inspect CPU "
          f"{sum(r['inspect_cpu_s'] for r in rows):.0f} s, render CPU {sum(r['render_s'] for r in rows):.0f} s")
    if a.csv:
        cols = sorted({k for r in rows for k in r})
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Printed ink under and beside the embossing (a pharma carton's text and rules): the nominal capture
condition with print (braillecheck.scenes: print_contrast, print_size_mm, print_place, print_colour)
over contrasts, text sizes, places and light elevations, inspected and scored as capture_matrix does.

    python benchmarks/print_under.py [--seeds 3,5] [--jobs 2] [--csv out.csv] [--quick | --heavy]

Seeds: tune on 3 and 5, report on 9 and 11 (session 19). --heavy: 45-70 % print under 25-50 deg lights (and 30 %
under 25 deg), session 20. Per row: recall, precision, rms, pitch p95,
stray detections, false violations (the sheets are clean), and whether the inspection said the print
(a warning naming printed ink).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from capture_matrix import run_one  # noqa: E402

from braillecheck import scenes as SC  # noqa: E402


def heavy_conditions() -> list:
    """Heavy print (session 20): 45 and 70 % contrast beside 60 %, text of 2 and 3.5 mm under and beside the dots,
    under lights of 25, 35 and 50 deg."""
    out = []
    for el in (25.0, 35.0, 50.0):
        for place in ("under", "beside"):
            for size in (2.0, 3.5):
                for c in (0.45, 0.6, 0.7):
                    out.append(SC.NOMINAL.replace(name=f"print_{place}_c{c:g}_s{size:g}_e{el:g}", print_contrast=c,
                                                  print_size_mm=size, print_place=place, light_elevation_deg=el))
    out.append(SC.NOMINAL.replace(name="print_under_c0.3_s2_e25", print_contrast=0.3, print_size_mm=2.0,
                                  light_elevation_deg=25.0))
    out.append(SC.NOMINAL.replace(name="print_beside_c0.3_s3.5_e25", print_contrast=0.3, print_size_mm=3.5,
                                  print_place="beside", light_elevation_deg=25.0))
    return out


def conditions(quick: bool = False) -> list:
    out = []
    for el in (35.0, 50.0):
        for place in ("under", "beside"):
            for size in ((3.0,) if quick else (2.0, 3.5)):
                for c in ((0.3,) if quick else (0.15, 0.3, 0.6)):
                    out.append(SC.NOMINAL.replace(name=f"print_{place}_c{c:g}_s{size:g}_e{el:g}", print_contrast=c,
                                                  print_size_mm=size, print_place=place, light_elevation_deg=el))
    out.append(SC.NOMINAL.replace(name="print_under_blue_c0.3_s3_e35_colour", print_contrast=0.3, print_size_mm=3.0,
                                  print_colour="blue", colour=True))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="3,5")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv")
    ap.add_argument("--quick", action="store_true", help="one contrast and size per place and elevation")
    ap.add_argument("--heavy", action="store_true", help="the heavy print's grid instead (45-70 %%, 25-50 deg)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    jobs = [(c, s, None) for c in (heavy_conditions() if args.heavy else conditions(args.quick)) for s in seeds]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    cols = ["condition", "seed", "outcome", "recall", "precision", "rms_mm", "pitch_p95_mm", "stray", "violations",
            "said"]
    print(" ".join(f"{c:>10}" if i else f"{c:<40}" for i, c in enumerate(cols)))
    for r in rows:
        res, pe = r.get("resid") or [], r.get("pitch_err") or []
        r["rms_mm"] = float(np.sqrt(np.mean(np.square(res)))) if len(res) else float("nan")
        r["pitch_p95_mm"] = float(np.percentile(pe, 95)) if len(pe) else float("nan")
        r["said"] = any("printed ink" in w for w in r.get("warnings", []))
        vals = [r.get(c, "") for c in cols]
        print(" ".join((f"{v:>10.4f}" if isinstance(v, float) else f"{v!s:>10}") if i else f"{v!s:<40}"
                       for i, v in enumerate(vals)))
        if r["outcome"] != "ok":
            print("    ", r["message"][:150])
    ok = [r for r in rows if r["outcome"] == "ok"]
    said_refused = sum(r["outcome"] == "refused" and "printed ink" in r["message"] for r in rows)
    print(f"refused naming the print {said_refused}; silent (read, recall < 99.5 %, print not said) "
          f"{sum(r['outcome'] == 'ok' and r['recall'] < 0.995 and not r['said'] for r in rows)}")
    print(f"read {len(ok)} of {len(rows)}; false violations {sum(r['violations'] for r in ok)}; "
          f"recall < 99.5 % on {sum(r['recall'] < 0.995 for r in ok)}; said on {sum(r['said'] for r in rows)}")
    if args.csv:
        import csv

        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, cols + ["message"], extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

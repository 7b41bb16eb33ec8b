"""Marks on the paper that are not dots (pen and pencil strokes, handwriting, a stain's tide ring, dust and
fibres; braillecheck.synth_marks via scenes.Condition.marks) on the nominal capture condition, inspected and
scored as capture_matrix does.

    python benchmarks/marks.py [--seeds 3,5] [--jobs 2] [--csv out.csv]

Seeds: tune on 3 and 5, report on 9 and 11 (session 20). Per row: recall, precision, stray detections (off the
lattice), false violations (the sheets are clean), the recall of the dots under a mark (``under``: read / dots
with a mark within 0.2 mm of their base), and what was said: ``marks`` (the marks' warning), ``off`` (detections
off the lattice), ``print`` (printed ink).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError

N = SC.NOMINAL
CONDITIONS = [
    N.replace(name="clean"),
    N.replace(name="pen_0.5_dark", marks=("pen:width_mm=0.5,contrast=0.8",)),
    N.replace(name="pen_0.8_mid", marks=("pen:width_mm=0.8,contrast=0.55",)),
    N.replace(name="pen_0.5_dark_e50", marks=("pen:width_mm=0.5,contrast=0.8",), light_elevation_deg=50.0),
    N.replace(name="pen_beside", marks=("pen:width_mm=0.5,contrast=0.8,place=beside,amplitude_mm=0.5",)),
    N.replace(name="pen_margin", marks=("pen:width_mm=0.5,contrast=0.8,place=margin,amplitude_mm=1.5,period_mm=12.6",)),
    N.replace(name="pencil", marks=("pencil",)),
    N.replace(name="note_margin", marks=("note",)),
    N.replace(name="note_over", marks=("note:place=over,contrast=0.6",)),
    N.replace(name="ring_35", marks=("ring:depth=0.35",)),
    N.replace(name="ring_arc_25", marks=("ring:depth=0.25,arc_deg=200,dx_mm=20,dy_mm=10,radius_mm=20",)),
    N.replace(name="dust", marks=("dust",)),
    N.replace(name="all_e50", marks=("pen:width_mm=0.4,contrast=0.7", "note", "ring:depth=0.3", "dust"),
              light_elevation_deg=50.0),
]


def run_one(args) -> dict:
    cond, seed = args
    from scipy.spatial import cKDTree

    scene = SC.render_condition(cond, seed=seed)
    row = dict(condition=cond.name, seed=seed)
    c0 = time.process_time()
    try:
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        ev = SC.evaluate(scene, res)
        row.update(outcome="ok", recall=ev["recall"], precision=ev["precision"], stray=ev["stray"],
                   violations=ev["violations"])
        t = [d for d in scene.truth["dots"] if d["in_frame"]]
        under = np.array([d.get("under_mark", False) for d in t])
        placed = res.dots[res.dots["line"] >= 0]
        if under.any() and len(placed):
            txy = np.array([[d["x_px"], d["y_px"]] for d in t])[under]
            dist, _ = cKDTree(placed[["x_px", "y_px"]].to_numpy()).query(txy)
            row["under"] = f"{int((dist <= SC.MATCH_MM * scene.truth['px_per_mm']).sum())}/{int(under.sum())}"
        else:
            row["under"] = f"0/{int(under.sum())}"
        w = res.summary.get("warnings", [])
        said = [k for k, key in (("marks", "marks on the sheet that are not dots"), ("off", "off the braille's "
                                 "lattice"), ("print", "printed ink")) if any(key in x for x in w)]
        row["said"] = "+".join(said) or "-"
    except BrailleCheckError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0])
    row["cpu_s"] = time.process_time() - c0
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="3,5")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv")
    ap.add_argument("--only", help="comma-separated condition names")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    conds = [c for c in CONDITIONS if not args.only or c.name in args.only.split(",")]
    jobs = [(c, s) for c in conds for s in seeds]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    cols = ["condition", "seed", "outcome", "recall", "precision", "stray", "violations", "under", "said", "cpu_s"]
    print(" ".join(f"{c:>10}" if i else f"{c:<18}" for i, c in enumerate(cols)))
    for r in rows:
        vals = [r.get(c, "") for c in cols]
        print(" ".join((f"{v:>10.4f}" if isinstance(v, float) else f"{v!s:>10}") if i else f"{v!s:<18}"
                       for i, v in enumerate(vals)))
        if r["outcome"] != "ok":
            print("    ", r["message"][:150])
    ok = [r for r in rows if r["outcome"] == "ok"]
    marked = [r for r in ok if r["condition"] != "clean"]
    print(f"read {len(ok)} of {len(rows)}; on the marked sheets: mean recall "
          f"{100 * np.mean([r['recall'] for r in marked]):.1f} %, mean precision "
          f"{100 * np.mean([r['precision'] for r in marked]):.1f} %, stray {sum(r['stray'] for r in marked)}, "
          f"false violations {sum(r['violations'] for r in marked)}; clean: violations "
          f"{sum(r['violations'] for r in ok if r['condition'] == 'clean')}")
    if args.csv:
        import csv

        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, cols, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

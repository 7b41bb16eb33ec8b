"""Paper that is not plain white (session 21): recycled paper's dark flecks, ruled and squared paper
(braillecheck.synth.PAPER_KINDS), on a 300 dpi flatbed scan (synth.render_scanner_sheet) and on the nominal
camera view (braillecheck.scenes), each inspected with the defaults and scored against the truth.

    python benchmarks/paper_marks.py [--seeds 1,2] [--papers plain,recycled,...] [--views scan,camera] [--jobs 2]

Per row: dots true and found (placed within 0.4 mm of a true dot), false (placed, no true dot), stray (off the
lattice), violations (every sheet is clean: each is false) by kind, the centres' rms error (mm, scan: against the
truth directly; camera: capture_matrix's residual), the diameters' median and largest error (mm) and the weak dots
read (braillecheck.worn).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from braillecheck import scenes as SC  # noqa: E402
from braillecheck import synth as S  # noqa: E402

PAPERS = {"plain": "plain", "recycled": "recycled", "recycled_dense": "recycled:fleck_density_per_cm2=6",
          "recycled_faint": "recycled:fleck_contrast_min=0.1,fleck_contrast_max=0.25", "ruled": "ruled",
          "squared": "squared"}
SCAN_DPI = 300.0


def _score(truth_xy_px, truth_d_mm, res, px_per_mm):
    from scipy.spatial import cKDTree

    placed = res.dots[(res.dots["line"] >= 0) & (res.dots.get("side", "recto") == "recto")]
    xy = placed[["x_px", "y_px"]].to_numpy(float)
    tp, err, derr = 0, [], []
    used = np.zeros(len(xy), bool)
    if len(xy):
        tree = cKDTree(xy)
        for p, dt in zip(truth_xy_px, truth_d_mm):
            dist, j = tree.query(p)
            if dist <= 0.4 * px_per_mm and not used[j]:
                used[j] = True
                tp += 1
                err.append(dist / px_per_mm)
                dm = placed["diameter_mm"].iloc[j]
                if np.isfinite(dm):
                    derr.append(dm - dt)
    return tp, int((~used).sum()), np.asarray(err), np.asarray(derr)


def run_one(args) -> dict:
    view, paper, seed = args
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    row = dict(view=view, paper=paper, seed=seed, message="")
    c0 = time.process_time()
    try:
        if view == "scan":
            with tempfile.TemporaryDirectory(prefix="paper21_") as tmp:
                truth = S.render_scanner_sheet(tmp, "sheet", S.SheetSpec(pages_text=S.DEFAULT_TEXT,
                                                                          paper=PAPERS[paper]), dpi=SCAN_DPI, seed=seed)
                t = [d for d in truth["dots"] if d["side"] == "recto"]
                c1 = time.process_time()
                res = Inspector(dpi=SCAN_DPI).inspect(Path(tmp) / truth["file"])
            px_per_mm = SCAN_DPI / 25.4
            txy = np.array([[d["x_px"], d["y_px"]] for d in t])
            row["n_true"] = len(t)
            tp, false, err, derr = _score(txy, np.array([d["diameter_mm"] for d in t]), res, px_per_mm)
            row.update(tp=tp, false=false, rms_mm=float(np.sqrt(np.mean(err ** 2))) if len(err) else np.nan)
        else:
            scene = SC.render_condition(SC.NOMINAL.replace(name=f"paper_{paper}", paper=PAPERS[paper]), seed=seed)
            c1 = time.process_time()
            res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
            ev = SC.evaluate(scene, res)
            t = [d for d in scene.truth["dots"] if d["side"] == "recto"]
            txy = np.array([[d["x_px"], d["y_px"]] for d in t])
            tp, false, err, derr = _score(txy, np.array([d["diameter_mm"] for d in t]), res,
                                          float(scene.truth["px_per_mm"]))
            res_mm = np.asarray(ev["resid"], float)
            row.update(n_true=ev["n_true"], tp=ev["tp"], false=ev["n_det"] - ev["tp"],
                       rms_mm=float(np.sqrt(np.mean(res_mm ** 2))) if len(res_mm) else np.nan)
        v = res.violations
        row.update(outcome="ok", stray=int((res.dots["line"] < 0).sum()), violations=len(v),
                   kinds=v["kind"].value_counts().to_dict() if len(v) else {},
                   d_med_mm=float(np.median(np.abs(derr))) if len(derr) else np.nan,
                   d_max_mm=float(np.max(np.abs(derr))) if len(derr) else np.nan,
                   weak_read=int(res.summary.get("detection", {}).get("weak_sites", {}).get("read_as_dots", 0) or 0),
                   passed=bool(res.summary.get("pass")),
                   warnings=res.summary.get("warnings", []))
    except BrailleCheckError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0])
    row["render_cpu_s"] = c1 - c0 if "c1" in locals() else np.nan
    row["inspect_cpu_s"] = time.process_time() - (c1 if "c1" in locals() else c0)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--papers", default="plain,recycled,recycled_dense,ruled,squared",
                    help=f"of {', '.join(PAPERS)}")
    ap.add_argument("--views", default="scan,camera")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("-v", "--verbose", action="store_true", help="each row's warnings")
    args = ap.parse_args(argv)
    papers = args.papers.split(",")
    unknown = [p for p in papers if p not in PAPERS]
    if unknown:
        print(f"paper_marks: unknown paper {', '.join(unknown)} (known: {', '.join(PAPERS)})", file=sys.stderr)
        return 2
    jobs = [(v, p, int(s)) for v in args.views.split(",") for p in papers for s in args.seeds.split(",")]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    print(f"{'view':<7}{'paper':<16}{'seed':>5}{'true':>6}{'found':>6}{'false':>6}{'stray':>6}{'viol':>6}"
          f"{'rms_mm':>8}{'d_med':>7}{'d_max':>7}{'weak':>5}{'cpu_s':>7}  kinds")
    for r in rows:
        if r["outcome"] != "ok":
            print(f"{r['view']:<7}{r['paper']:<16}{r['seed']:>5}  {r['outcome']}: {r['message'][:120]}")
            continue
        print(f"{r['view']:<7}{r['paper']:<16}{r['seed']:>5}{r['n_true']:>6}{r['tp']:>6}{r['false']:>6}{r['stray']:>6}"
              f"{r['violations']:>6}{r['rms_mm']:>8.4f}{r['d_med_mm']:>7.3f}{r['d_max_mm']:>7.3f}{r['weak_read']:>5}"
              f"{r['inspect_cpu_s']:>7.1f}  {r['kinds']}")
        if args.verbose:
            for w in r["warnings"]:
                print("      W:", w[:200])
    ok = [r for r in rows if r["outcome"] == "ok"]
    for p in papers:
        mine = [r for r in ok if r["paper"] == p]
        print(f"{p}: read {len(mine)} of {sum(r['paper'] == p for r in rows)}, found {sum(r['tp'] for r in mine)} of "
              f"{sum(r['n_true'] for r in mine)}, false dots {sum(r['false'] for r in mine)}, false violations "
              f"{sum(r['violations'] for r in mine)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

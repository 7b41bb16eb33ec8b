"""The capture-condition matrix (issues #15, #16): every condition of braillecheck.scenes rendered
with exact truth, inspected through the Python API, and scored.

    python benchmarks/capture_matrix.py [--conditions NAME,...] [--seeds 101,102] [--jobs 2]
                                        [--csv out.csv] [--save DIR] [--list]

Per condition (pooled over the seeds): recall and precision (a detection placed on the lattice
matches a true dot within 0.6 mm, one to one; dots cut by the frame's edge count neither way),
the share of cells read right (each dot found with its dot number in the right cell, at the
line / cell offset most dots share: a wrong turn reads none), position rms (mm, sheet frame,
after a rigid fit, or a similarity fit where only the scale was given: the sheet's origin is
arbitrary), pitch p95 (mm: each measured pitch against the true distance of the two true dots it
joins), stray detections (not placed on the lattice), violations on a clean sheet, injected
defects reported where they were put, time (render CPU; inspection wall, measured under load,
and CPU), and the outcome (ok, or refused with the message).

`meets` is #15's bar: recall and precision >= 99.5 %, rms <= 0.015 mm, pitch p95 <= 0.02 mm,
0 violations when clean, all defects found. Where only the scale was given, #16's bar instead:
recall and precision >= 99.5 % and >= 99 % of the cells read right. A condition whose right
answer is a refusal (flat light) meets it by refusing with a message that names the cause.

Camera scenes are inspected with the true camera model and the table plane as the calibration
(what a perfect calibration gives): the calibration's own accuracy is benchmarked in
bench_calibration.py. Conditions marked uncalibrated get only the scale at the paper's centre.

Seeds: tune on 1, 2, 3; report on 101 and up (the default).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError

COLUMNS = ["condition", "px_per_mm", "share", "outcome", "recall", "precision", "cells", "rms_mm", "pitch_p95_mm",
           "stray", "violations", "defects", "render_s", "inspect_s", "inspect_cpu_s", "meets", "message"]


def run_one(args) -> dict:
    cond, seed, save = args
    c0 = time.process_time()
    scene = SC.render_condition(cond, seed=seed)
    render_s = time.process_time() - c0
    if save:
        _save(scene, Path(save))
    t0, c0 = time.perf_counter(), time.process_time()
    row = dict(condition=cond.name, seed=seed, px_per_mm=scene.truth["px_per_mm"],
               share=scene.truth["paper_share"], render_s=render_s, message="")
    try:
        ins = SC.inspector_for(scene)
        res = ins.inspect(scene.image, name="sheet")  # not the condition's name: messages are matched
        row.update(outcome="ok", **SC.evaluate(scene, res))
        row["notes"] = res.summary.get("notes", [])
        row["warnings"] = res.summary.get("warnings", [])
        row["centre_lean"] = res.summary.get("detection", {}).get("centre_lean", {})
        row["centre_blend"] = res.summary.get("detection", {}).get("centre_blend", {})
    except BrailleCheckError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0])
    except Exception as exc:  # a crash is a result too: report it, don't lose the matrix
        row.update(outcome="error", message=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["inspect_s"] = time.perf_counter() - t0
    row["inspect_cpu_s"] = time.process_time() - c0
    return row


def _save(scene, folder: Path) -> None:
    import json

    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{scene.condition.name}_s{scene.truth['seed']}"
    cv2.imwrite(str(folder / f"{stem}.png"), scene.image)
    (folder / f"{stem}.truth.json").write_text(json.dumps(scene.truth, default=float))


def summarise(cond, rows: list[dict]) -> dict:
    ok = [r for r in rows if r["outcome"] == "ok"]
    n = len(rows)
    s = dict(condition=cond.name, px_per_mm=np.mean([r["px_per_mm"] for r in rows]),
             share=np.mean([r["share"] for r in rows]), render_s=np.mean([r["render_s"] for r in rows]),
             inspect_s=np.mean([r["inspect_s"] for r in rows]),
             inspect_cpu_s=np.mean([r["inspect_cpu_s"] for r in rows]))
    bad = [r for r in rows if r["outcome"] != "ok"]
    s["outcome"] = "ok" if not bad else f"{bad[0]['outcome']} {len(bad)}/{n}"
    s["message"] = bad[0]["message"] if bad else ""
    nan = float("nan")
    if ok:
        tp, nt, nd = (sum(r[k] for r in ok) for k in ("tp", "n_true", "n_det"))
        cells = sum(r["cells_ok"] for r in ok) / max(1, sum(r["n_cells"] for r in ok))
        res = np.concatenate([np.asarray(r["resid"], float) for r in ok])
        pe = np.concatenate([np.asarray(r["pitch_err"], float) for r in ok])
        s.update(recall=tp / nt if nt else nan, precision=tp / nd if nd else nan, cells=cells,
                 rms_mm=float(np.sqrt(np.mean(res**2))) if len(res) else nan,
                 pitch_p95_mm=float(np.percentile(pe, 95)) if len(pe) else nan,
                 stray=sum(r["stray"] for r in ok), violations=sum(r["violations"] for r in ok),
                 defects=(f"{sum(r['defects_found'] for r in ok)}/{sum(r['defects'] for r in ok)}"
                          if cond.defects else ""))
    else:
        s.update(recall=nan, precision=nan, cells=nan, rms_mm=nan, pitch_p95_mm=nan,
                 stray="", violations="", defects="")
    if cond.expect == "refuse":
        s["meets"] = not ok and all(cond.refusal_names.lower() in r["message"].lower() for r in rows)
    elif not cond.calibrated:  # #16: read the cells; absolute pitches cannot be measured
        s["meets"] = bool(len(ok) == n and s["recall"] >= 0.995 and s["precision"] >= 0.995 and s["cells"] >= 0.99)
    else:
        s["meets"] = bool(len(ok) == n and s["recall"] >= 0.995 and s["precision"] >= 0.995 and s["rms_mm"] <= 0.015
                          and s["pitch_p95_mm"] <= 0.02 and (not cond.clean or s["violations"] == 0)
                          and (not cond.defects or s["defects"].split("/")[0] == s["defects"].split("/")[1]))
    return s


def _fmt(v, col):
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if col in ("recall", "precision", "share", "cells"):
            return f"{100 * v:.1f} %"
        if col in ("rms_mm", "pitch_p95_mm"):
            return f"{v:.3f}"
        return f"{v:.1f}"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "**no**"
    return str(v).replace("|", "/")


def markdown(table: list[dict]) -> str:
    cols = [c for c in COLUMNS if c not in ("message",)]
    head = ["condition", "px/mm", "share", "outcome", "recall", "precision", "cells read", "rms mm", "pitch p95 mm",
            "stray", "viol.", "defects", "render s", "inspect s", "inspect CPU s", "meets"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in table:
        lines.append("| " + " | ".join(_fmt(s[c], c) for c in cols) + " |")
    msgs = [(s["condition"], s["message"]) for s in table if s["message"]]
    if msgs:
        lines.append("")
        lines += [f"- `{c}`: {m}" for c, m in msgs]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", default="", help="comma-separated names (default: all; --list shows them)")
    ap.add_argument("--seeds", default="101", help="comma-separated seeds (tune on 1,2,3; report on 101 and up)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", default=None, help="also write the per-condition table as CSV")
    ap.add_argument("--save", default=None, help="write every rendered image and its truth.json here")
    ap.add_argument("--list", action="store_true", help="list the conditions and exit")
    a = ap.parse_args(argv)
    matrix = SC.capture_matrix()
    if a.list:
        for c in matrix:
            diff = {k: v for k, v in c.as_dict().items() if k != "name" and v != SC.NOMINAL.as_dict()[k]}
            print(f"{c.name}: {diff or 'nominal'}")
        return 0
    try:
        conds = [SC.condition_by_name(n.strip()) for n in a.conditions.split(",") if n.strip()] or matrix
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except (BrailleCheckError, ValueError) as exc:
        print(f"capture_matrix: {exc}", file=sys.stderr)
        return 2
    tasks = [(c, s, a.save) for c in conds for s in seeds]
    t0 = time.perf_counter()
    if a.jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(a.jobs) as pool:
            rows = pool.map(run_one, tasks, chunksize=1)
    else:
        rows = []
        for task in tasks:
            rows.append(run_one(task))
            r = rows[-1]
            print(f"  {r['condition']} seed {r['seed']}: {r['outcome']} "
                  f"({r['render_s']:.1f} s render, {r['inspect_s']:.1f} s inspect)", file=sys.stderr)
    table = [summarise(c, [r for r in rows if r["condition"] == c.name]) for c in conds]
    print(markdown(table))
    met = sum(bool(s["meets"]) for s in table)
    print(f"\n{met} of {len(table)} conditions meet the bar; seeds {a.seeds}; "
          f"{time.perf_counter() - t0:.0f} s wall for {len(tasks)} scenes with --jobs {a.jobs}")
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            for s in table:
                w.writerow({k: s.get(k, "") for k in COLUMNS})
    return 0


if __name__ == "__main__":
    sys.exit(main())

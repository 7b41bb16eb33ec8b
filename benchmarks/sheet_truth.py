"""The sheet finder's share of a scene's error: each capture_random scene inspected three ways.

    python benchmarks/sheet_truth.py [--seeds 1-200] [--background sheet] [--jobs 2] [--control dark]
                                     [--scenes DIR]

For every seed of capture_random's draw whose background is `--background` (default: a second
sheet under the sheet), the scene is inspected

  found    as the tool runs (the sheet finder's mask, dots/sheet.py);
  truth    with the sheet finder's mask replaced by the rendered paper's exact mask
           (``Scene.paper_mask`` through the inspection's rectification, shrunk by the same
           2.5-mm margin from the paper's edges; not from the image data's border);
  control  (with ``--control KIND``) the same scene rendered on another background, every other
           parameter and random draw the same (the background's texture takes the same draws).

Printed per scene and way: the sheet mask's IoU with the truth, recall, precision, rms, pitch p95,
violations and why it fails the bar (capture_random's classes). What differs between `found` and
`truth` is the sheet finder's share; what still fails on `truth` and on `control` is not the
background's. ``--scenes DIR`` keeps the rendered scenes there (a pickle each, read back next time).
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import capture_random as CR  # noqa: E402
import sheet_find as SF  # noqa: E402

from braillecheck import scenes as SC  # noqa: E402
from braillecheck.dots import detect as D  # noqa: E402
from braillecheck.dots.sheet import find_sheet  # noqa: E402

MARGIN_MM = 2.5


def _truth_finder(truth: np.ndarray):
    """find_sheet with its mask replaced by `truth` (rectified paper mask) shrunk by the margin."""

    def finder(rect, valid, px_per_mm, margin_mm=MARGIN_MM):
        found = find_sheet(rect, valid, px_per_mm, margin_mm)
        if truth.shape != valid.shape:
            raise RuntimeError("the truth mask is not on the inspection's grid")
        m = max(1, int(round(margin_mm * px_per_mm)))
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * m + 1,) * 2)
        mask = cv2.erode((truth | ~valid).astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=1) > 0
        found.mask = mask & valid
        return found

    return finder


def score(scene, way: str, truth=None) -> dict:
    ins = SC.inspector_for(scene)
    orig = D.find_sheet
    if truth is not None:
        D.find_sheet = _truth_finder(truth)
    try:
        res = ins.inspect(scene.image, name="sheet")
        ev = SC.evaluate(scene, res)
        resid, pe = np.asarray(ev["resid"], float), np.asarray(ev["pitch_err"], float)
        row = dict(outcome="ok", recall=ev["recall"], precision=ev["precision"], violations=ev["violations"],
                   rms_mm=float(np.sqrt(np.mean(resid ** 2))) if len(resid) else float("nan"),
                   pitch_p95_mm=float(np.percentile(pe, 95)) if len(pe) else float("nan"),
                   kinds=",".join(sorted(set(res.violations["kind"]))) if len(res.violations) else "")
    except Exception as exc:  # noqa: BLE001 (refused or crashed: a result too)
        row = dict(outcome="refused", recall=float("nan"), precision=float("nan"), violations=0,
                   rms_mm=float("nan"), pitch_p95_mm=float("nan"), kinds=str(exc).splitlines()[0][:60])
    finally:
        D.find_sheet = orig
    row["way"] = way
    row["why"] = ",".join(CR.classify(row)) or "-"
    return row


def render(cond, seed: int, keep: str | None):
    """The scene of `cond` and `seed`, kept in the folder `keep` when given."""
    path = Path(keep) / f"{cond.name}_{cond.background}.pkl" if keep else None
    if path is not None and path.exists():
        with open(path, "rb") as fh:
            return pickle.load(fh)
    scene = SC.render_condition(cond, seed=seed)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            pickle.dump(scene, fh)
    return scene


def run_one(args) -> list[dict]:
    seed, control, keep = args
    cond = CR.random_condition(seed)
    scene = render(cond, seed, keep)
    view = SF.rect_view(scene)
    sf = SF.score("x", cond, view, repeat=1)
    rect, valid, s, truth, _ = view
    rows = [dict(score(scene, "found"), iou=sf["iou"]), dict(score(scene, "truth", truth), iou=1.0)]
    if control:
        other = render(cond.replace(background=control), seed, keep)
        iou = SF.score("x", other.condition, SF.rect_view(other), repeat=1)["iou"]
        rows.append(dict(score(other, f"on {control}"), iou=iou))
    for r in rows:
        r.update(seed=seed, px_per_mm=s, desc=CR.describe(cond))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-200", help="capture_random seeds to draw from (tune below 1000)")
    ap.add_argument("--background", default="sheet", help="keep the seeds whose background is this")
    ap.add_argument("--control", default="", help="also render each scene on this background (e.g. dark)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--scenes", default=None, help="keep the rendered scenes in this folder (read back next time)")
    a = ap.parse_args(argv)
    seeds = [s for s in SF.parse_seeds(a.seeds) if CR.random_condition(s).background == a.background]
    tasks = [(s, a.control, a.scenes) for s in seeds]
    print("| seed | px/mm | way | sheet IoU | recall | precision | rms mm | p95 mm | viol. | fails | condition |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    per = []
    pool = None
    if a.jobs > 1:
        from multiprocessing import get_context

        pool = get_context("fork").Pool(a.jobs)
    for rows in (pool.imap(run_one, tasks, chunksize=1) if pool else map(run_one, tasks)):
        per.append(rows)
        for r in rows:
            print(f"| {r['seed']} | {r['px_per_mm']:.1f} | {r['way']} | {r['iou']:.3f} | {CR._f(r['recall'], True)} | "
                  f"{CR._f(r['precision'], True)} | {CR._f(r['rms_mm'])} | {CR._f(r['pitch_p95_mm'])} | "
                  f"{r['violations']}{' ' + r['kinds'] if r['kinds'] else ''} | {r['why']} | "
                  f"{r['desc'] if r['way'] == 'found' else ''} |", flush=True)
    if pool:
        pool.close()
    ways = [r["way"] for r in per[0]] if per else []
    print(f"\n{len(per)} scenes with background={a.background} (seeds {a.seeds}):")
    for i, w in enumerate(ways):
        rows = [p[i] for p in per]
        fails = sum(r["why"] != "-" for r in rows)
        kinds: dict[str, int] = {}
        for r in rows:
            for k in r["why"].split(","):
                if k != "-":
                    kinds[k] = kinds.get(k, 0) + 1
        print(f"  {w:<10} fail {fails} of {len(rows)} ({', '.join(f'{k} {v}' for k, v in sorted(kinds.items()))}); "
              f"sheet IoU >= 0.9 on {sum(r['iou'] >= 0.9 for r in rows)}; median rms "
              f"{np.nanmedian([r['rms_mm'] for r in rows]):.4f} mm, median p95 "
              f"{np.nanmedian([r['pitch_p95_mm'] for r in rows]):.4f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())

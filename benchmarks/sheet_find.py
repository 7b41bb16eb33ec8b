"""The sheet finder alone (dots/sheet.py, issue #15 point 2) against the rendered paper's exact mask.

    python benchmarks/sheet_find.py [--seeds 1-40] [--lighter-table 1-8] [--desks 1-40] [--grey] [--matrix]
                                    [--background sheet] [--cache DIR]

Each scene (capture_random's draw for a seed, the lighter-table draw of capture_random, or the
capture matrix's conditions) is rendered, rectified as the inspection rectifies it, and the sheet
finder is run on the rectified view without its margin. The truth is the frame's paper mask
(``Scene.paper_mask``) taken through the same rectification. Printed per scene: the truth's share of
the valid view, the share found, the IoU of the found mask with the truth, the share of the found
mask that is not paper (off), whether a sheet was found, and the finder's CPU time (ms, the mean of
a few runs). A scene fails when its IoU is under 0.9. ``--desks`` adds capture_random's draw in colour
on the desks users have (``desk_condition``), the finder given the view's colour as the inspection gives
it (``--grey``: without it, as for a grey photo); a view the finder is unsure of (``Sheet.warning``) is
marked, and so is one where it says a second sheet (``Sheet.second``). ``--background KIND`` keeps the
capture_random seeds whose background is KIND; ``--cache DIR`` keeps each rectified view and its truth there (an
.npz per scene, read back on the next run: before/after comparisons of the finder without rendering).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import capture_random as CR  # noqa: E402

from braillecheck import scenes as SC  # noqa: E402
from braillecheck.dots.sheet import find_sheet  # noqa: E402

MIN_IOU = 0.9


def rect_view(scene):
    """The rectified view the inspection sees, its valid mask, its scale and the truth paper mask on it; and
    for a colour scene its colour as the inspection reduces it for the finder (else None)."""
    import cv2

    from braillecheck.pipeline import sheet_colour

    ins = SC.inspector_for(scene)
    h, w = scene.image.shape[:2]
    rectifier, _ = ins.rectifier_for(w, h)
    colour = scene.image.ndim == 3
    grey = cv2.cvtColor(scene.image, cv2.COLOR_BGR2GRAY) if colour else scene.image
    rect, valid = rectifier.rectify(grey.astype(np.float32) / 255.0)
    truth = rectifier.rectify(scene.paper_mask.astype(np.float32))[0] > 0.5
    small = sheet_colour(rectifier, scene.image) if colour else None
    return rect, valid, rectifier.px_per_mm, truth & valid, small


def cached_view(name: str, cond, seed: int, cache: str | None):
    """rect_view of the scene rendered from `cond` and `seed`, kept in `cache` (a folder) when given."""
    path = Path(cache) / f"{name}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path)
        return z["rect"], z["valid"], float(z["px_per_mm"]), z["truth"], (z["colour"] if "colour" in z else None)
    scene = SC.render_condition(cond, seed=seed)
    view = rect_view(scene)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        extra = {} if view[4] is None else {"colour": view[4]}
        np.savez_compressed(path, rect=view[0].astype(np.float32), valid=view[1], px_per_mm=view[2], truth=view[3],
                            **extra)
    return view


def score(name: str, cond, view, repeat: int = 3, grey: bool = False) -> dict:
    """The finder on `view` (:func:`rect_view`'s) of the scene rendered from `cond`, against its truth (`grey`:
    without the view's colour)."""
    rect, valid, s, truth, colour = view
    colour = None if grey else colour
    c0 = time.process_time()
    for _ in range(repeat):
        sheet = find_sheet(rect, valid, s, margin_mm=0.0, colour=colour)
    cpu_ms = (time.process_time() - c0) / repeat * 1000
    m = sheet.mask & valid
    inter, union = int((m & truth).sum()), int((m | truth).sum())
    return dict(name=name, px_per_mm=s, mpx=rect.size / 1e6, truth_share=truth.sum() / valid.sum(),
                found=sheet.found, share=sheet.share, iou=inter / max(union, 1),
                off=int((m & ~truth).sum()) / max(int(m.sum()), 1), cpu_ms=cpu_ms,
                bg=cond.background, tint=cond.tint, place=cond.place, warning=sheet.warning, second=sheet.second)


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="", help="capture_random seeds, e.g. 1-40")
    ap.add_argument("--lighter-table", default="", help="seeds of capture_random's lighter-table draw, e.g. 1-8")
    ap.add_argument("--matrix", action="store_true", help="also the capture matrix's conditions (seed 101)")
    ap.add_argument("--background", default="", help="only the capture_random seeds with this background")
    ap.add_argument("--desks", default="", help="seeds of capture_random's desks draw (colour), e.g. 1-40")
    ap.add_argument("--grey", action="store_true", help="the finder without the colour of colour views")
    ap.add_argument("--cache", default=None, help="keep the rectified views in this folder (read back next time)")
    args = ap.parse_args(argv)
    jobs = [(f"random_{s}", CR.random_condition(s), s) for s in parse_seeds(args.seeds)] if args.seeds else []
    if args.background:
        jobs = [j for j in jobs if j[1].background == args.background]
    if args.lighter_table:
        jobs += [(f"lighter_{s}", CR.lighter_table_condition(s), s) for s in parse_seeds(args.lighter_table)]
    if args.desks:
        jobs += [(f"desk_{s}", CR.desk_condition(s), s) for s in parse_seeds(args.desks)]
    if args.matrix:
        jobs += [(c.name, c, 101) for c in SC.capture_matrix() if not c.ink]
    rows = []
    print(f"{'scene':<22} {'bg':<6} {'tint':<6} {'place':<6} {'px/mm':>5} {'MP':>4} {'truth':>6} {'found':>6} "
          f"{'IoU':>6} {'off':>6} {'ms':>6}")
    for name, cond, seed in jobs:
        view = cached_view(name, cond, seed, args.cache)
        r = score(name, cond, view, grey=args.grey)
        rows.append(r)
        flag = "" if r["iou"] >= MIN_IOU else "  FAIL" + ("" if r["found"] else " (not found)")
        flag += "  (unsure: warned)" if r["warning"] else ""
        flag += "  (a second sheet said)" if r["second"] else ""
        print(f"{name:<22} {r['bg']:<6} {r['tint']:<6} {r['place']:<6} {r['px_per_mm']:5.2f} {r['mpx']:4.1f} "
              f"{r['truth_share']:6.3f} {r['share']:6.3f} {r['iou']:6.3f} {r['off']:6.3f} {r['cpu_ms']:6.1f}{flag}",
              flush=True)
    if rows:
        iou = np.array([r["iou"] for r in rows])
        print(f"\n{len(rows)} scenes: IoU >= {MIN_IOU}: {int((iou >= MIN_IOU).sum())}/{len(rows)}, median IoU "
              f"{np.median(iou):.3f}, min {iou.min():.3f}; finder CPU median "
              f"{np.median([r['cpu_ms'] for r in rows]):.1f} ms; unsure (warned) "
              f"{sum(bool(r['warning']) for r in rows)}, "
              f"of those under {MIN_IOU}: {sum(bool(r['warning']) and r['iou'] < MIN_IOU for r in rows)}; "
              f"under {MIN_IOU} without a warning: {sum(not r['warning'] and r['iou'] < MIN_IOU for r in rows)}; "
              f"a second sheet said: {sum(bool(r['second']) for r in rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

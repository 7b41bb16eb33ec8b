"""The light's sign on one-kind scans from the glass: the library's colour cue, held out book by book.

    python benchmarks/glass_sign.py [DSBI_FOLDER] [--csv sets.csv] [--from-csv sets.csv] [--grey]

Per DSBI page, the page is inspected with ``--light top --side both`` (the annotations' sides need the
right light), and :func:`braillecheck.dots.light.glass_sign` is computed on each kind's detections
alone (all the inspection found of that sign, placed or not, as the pipeline sees them on a sheet of
one kind) where that kind has 40 or more annotated dots: 25 sets of bumps, 25 of pits, each a stand-in
for a one-kind sheet. The two one-kind pages (M+1 bumps, M+2 pits) are inspected with default options
too (their dots under the guessed light, the centres the pipeline's cue gets).

The thresholds are chosen by leave-one-book-out: for each of DSBI's four books (Massage, Math, OPD,
SYF), on the other three books' sets, per cue (``br_even_c``, ``br_disk``), the gap between the largest
pit and the smallest bump is split in three: pits below its lower third, bumps above its upper third,
weak between (a call needs both cues); the held-out book's sets are called with them. The library's
constants (``GLASS_EVEN_C``, ``GLASS_DISK``) are the same rule on all four books, rounded outwards (a wider weak
band).
With --grey the same sets are measured on a grey copy of the scan (every channel the grey): every
call must be weak.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from dsbi import DEFAULT, DPI, PX_PER_MM, load_annotation, pages  # noqa: E402

MIN_DOTS = 40
CUES = ("br_even_c", "br_disk")


def book(img: Path) -> str:
    return {"Ordinary Printed Document": "OPD", "Shaver Yang Fengting": "SYF"}.get(img.parent.name, img.parent.name)


def set_rows(folder: Path, grey: bool = False):
    """One row per (page, kind, options): the cue's numbers and its call under the library's thresholds."""
    import cv2

    from braillecheck.dots import DotOptions
    from braillecheck.dots.light import glass_sign
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    top = Inspector(dpi=DPI, side="both", dot_options=DotOptions(light="top", mode="embossed"))
    default = Inspector(dpi=DPI, side="recto", dot_options=DotOptions(mode="embossed"))
    for img, recto_txt, verso_txt in pages(folder):
        bgr = cv2.imread(str(img), cv2.IMREAD_COLOR)
        if grey:
            bgr = cv2.cvtColor(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
        size = (bgr.shape[1], bgr.shape[0])
        counts = {k: len(load_annotation(t, size)["xy"]) if t.exists() else 0
                  for k, t in (("bump", recto_txt), ("pit", verso_txt))}
        runs = [("top, both", top)]
        if min(counts.values()) < MIN_DOTS and not grey:  # a one-kind page: also as the pipeline meets it
            runs.append(("default", default))
        for how, ins in runs:
            detection = None
            try:
                res = ins.inspect(img)
                detection = res.summary["detection"]
            except BrailleCheckError as exc:
                print(f"{img.stem} {how}: {exc}", file=sys.stderr)
                detection = getattr(exc, "detection", None)
                if how != "default" or not detection:
                    continue
            for kind, side in (("bump", "recto"), ("pit", "verso")):
                if counts[kind] < MIN_DOTS:
                    continue
                t = time.process_time()
                if how == "default":  # the pipeline's own cue (on the guess's dots; a page it turned fails after)
                    cue = dict(detection.get("glass_sign") or {"call": "none", "dots": 0})
                else:
                    d = res.all_dots
                    sel = d[d["side"] == side]
                    cue = glass_sign(bgr, sel[["x_rect_px", "y_rect_px"]].to_numpy(), PX_PER_MM,
                                     sel["response"].abs().to_numpy())
                cpu = time.process_time() - t
                yield {"page": img.stem, "book": book(img), "kind": kind, "options": how, "dots": cue["dots"],
                       "br_even_c": cue.get("br_even_c", np.nan), "br_disk": cue.get("br_disk", np.nan),
                       "paper_blue_over_red": cue.get("paper_blue_over_red", np.nan),
                       "shading_white": cue.get("shading_white", np.nan), "call": cue["call"],
                       "why": cue.get("why", ""), "cpu_s": round(cpu, 4)}


def thresholds(rows: list[dict]) -> dict | None:
    """Per cue (lower, upper): the gap between the largest pit and the smallest bump split in three;
    None where a cue's two kinds overlap."""
    out = {}
    for cue in CUES:
        b = [r[cue] for r in rows if r["kind"] == "bump"]
        p = [r[cue] for r in rows if r["kind"] == "pit"]
        lo, hi = max(p), min(b)
        if hi <= lo:
            return None
        out[cue] = (lo + (hi - lo) / 3, hi - (hi - lo) / 3)
    return out


def call(row: dict, th: dict) -> str:
    if all(row[c] < th[c][0] for c in CUES):
        return "pits"
    if all(row[c] > th[c][1] for c in CUES):
        return "bumps"
    return "weak"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(DEFAULT))
    ap.add_argument("--csv", help="write the sets' rows here")
    ap.add_argument("--from-csv", help="read the sets' rows from a --csv file instead of inspecting")
    ap.add_argument("--grey", action="store_true", help="measure a grey copy of every scan")
    a = ap.parse_args()
    if a.from_csv:
        with open(a.from_csv) as f:
            rows = [dict(r, br_even_c=float(r["br_even_c"]), br_disk=float(r["br_disk"])) for r in csv.DictReader(f)]
    else:
        rows = list(set_rows(Path(a.folder), a.grey))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print("| page | book | kind | options | dots | br_even_c | br_disk | paper blue/red | call (library) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['page']} | {r['book']} | {r['kind']} | {r['options']} | {r['dots']} | "
              f"{float(r['br_even_c']):+.3f} | {float(r['br_disk']):+.3f} | {float(r['paper_blue_over_red']):.3f} | "
              f"{r['call']} "
              f"{('(' + r['why'] + ')') if r['why'] else ''} |")
    sets = [r for r in rows if r["options"] == "top, both" and np.isfinite(r["br_even_c"])]
    if len(sets) < len([r for r in rows if r["options"] == "top, both"]):
        print("\nsome sets have no cue (grey?): no leave-one-book-out")
        return
    print("\nleave-one-book-out (tuned on the other books; the held-out book's sets and, in it, the one-kind pages "
          "under default options):\n")
    print("| held out | sets (bump / pit) | br_even_c pits < / bumps > | br_disk pits < / bumps > | right | weak | "
          "wrong | one-kind pages, default options |")
    print("|---|---|---|---|---|---|---|---|")
    for held in sorted({r["book"] for r in sets}):
        th = thresholds([r for r in sets if r["book"] != held])
        test = [r for r in sets if r["book"] == held]
        nb, npit = sum(r["kind"] == "bump" for r in test), sum(r["kind"] == "pit" for r in test)
        if th is None:
            print(f"| {held} | {nb} / {npit} | overlap | overlap | | | | |")
            continue
        calls = [(r, call(r, th)) for r in test]
        right = sum(c == {"bump": "bumps", "pit": "pits"}[r["kind"]] for r, c in calls)
        weak = sum(c == "weak" for _, c in calls)
        wrong = len(calls) - right - weak
        one = [f"{r['page']} ({r['kind']}s): {call(r, th)}" for r in rows
               if r["book"] == held and r["options"] == "default"]
        print(f"| {held} | {nb} / {npit} | {th['br_even_c'][0]:+.3f} / {th['br_even_c'][1]:+.3f} | "
              f"{th['br_disk'][0]:+.3f} / {th['br_disk'][1]:+.3f} | {right} | {weak} | {wrong} | "
              f"{'; '.join(one) or '-'} |")
    th = thresholds(sets)
    for cue in CUES:
        b = [r[cue] for r in sets if r["kind"] == "bump"]
        p = [r[cue] for r in sets if r["kind"] == "pit"]
        print(f"\nall books, {cue}: bumps {min(b):+.3f}..{max(b):+.3f}, pits {min(p):+.3f}..{max(p):+.3f}, "
              f"margin {min(b) - max(p):+.3f}; thirds of the gap: {th[cue][0]:+.3f} / {th[cue][1]:+.3f}"
              if th else f"\nall books, {cue}: the kinds overlap")
    cpu = [float(r["cpu_s"]) for r in rows]
    print(f"\nthe cue's CPU per set: median {np.median(cpu) * 1000:.0f} ms, max {max(cpu) * 1000:.0f} ms")


if __name__ == "__main__":
    main()

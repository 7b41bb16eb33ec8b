"""The per-sheet scale check's threshold, from measurement.

    python benchmarks/bench_scale_check.py [--dsbi ../shared/datasets/dsbi-train] [--scenes DIR ...]

Prints, per sheet, the median pitches against the standard's nominal and the across /
down dot pitch ratio (per cent):

* correct set-ups: DSBI's real 200 dpi scans (`--dpi 200`, recto, light from the top)
  and synthetic scenes inspected with their own calibration;
* the wrong-camera case: each synthetic scene's sheet inspected with the other scenes'
  calibrations (another camera at the same resolution).

Scenes: folders written by `braillecheck synth` (calibrated here); default: two rendered
into a temporary folder (bench seed 3, wide seed 5).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from braillecheck.sanity import SCALE_CHECK_PCT, scale_check

REPO = Path(__file__).resolve().parents[1]


def row(label, res, profile):
    sc = scale_check(res.measurements, profile)
    d = sc["deviation_pct"]
    worst = max([abs(v) for v in d.values()] + [abs(sc["across_down_pct"] or 0)])
    print(f"| {label} | {d.get('dot_horizontal', np.nan):+.2f} | {d.get('dot_vertical', np.nan):+.2f} | "
          f"{d.get('cell', np.nan):+.2f} | {d.get('line', np.nan):+.2f} | {sc['across_down_pct'] or np.nan:+.2f} | "
          f"{worst:.2f} | {'warn' if not sc['ok'] else 'ok'} |")
    return worst


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dsbi", type=Path, default=REPO.parent / "shared" / "datasets" / "dsbi-train")
    ap.add_argument("--scenes", type=Path, nargs="*")
    ap.add_argument("--pages", type=int, default=None)
    a = ap.parse_args()
    sys.path.insert(0, str(REPO / "benchmarks"))
    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    print(f"threshold now: {SCALE_CHECK_PCT} %\n")
    print("| sheet | dot across % | dot down % | cell % | line % | across/down % | worst % | check |")
    print("|---|---|---|---|---|---|---|---|")
    correct = []
    if a.dsbi.is_dir():
        from dsbi import pages

        ins = Inspector(dpi=200.0, dot_options=DotOptions(light="top", mode="embossed"))
        for i, (img, _, _) in enumerate(pages(a.dsbi)):
            if a.pages and i >= a.pages:
                break
            try:
                res = ins.inspect(img)
            except BrailleCheckError as exc:
                print(f"| DSBI {img.parent.name}/{img.name} | skipped: {exc} |")
                continue
            correct.append(row(f"DSBI {img.parent.name}/{img.name}", res, ins.profile))
    with tempfile.TemporaryDirectory() as tmp:
        scenes = a.scenes
        if not scenes:
            from braillecheck import synth as S

            scenes = []
            for preset, seed in (("bench", 3), ("wide", 5)):
                root = Path(tmp) / preset
                S.generate(root, seed=seed, preset=preset, n_views=12)
                scenes.append(root)
        from braillecheck.calibration import calibrate

        cams = {}
        for root in scenes:
            r = calibrate([root / "views"], (9, 6), 12.0, reference=root / "reference.png")
            cams[root] = r.camera
        wrong = []
        for root in scenes:
            sheet = root / "sheet.png"
            for croot, cam in cams.items():
                try:
                    res = Inspector(calibration=cam).inspect(sheet)
                except BrailleCheckError as exc:
                    print(f"| synth {root.name} sheet, calibration of {croot.name} | failed: {exc} |")
                    continue
                w = row(f"synth {root.name} sheet, calibration of {croot.name}", res, res and Inspector(
                    calibration=cam).profile)
                (correct if croot == root else wrong).append(w)
    print(f"\ncorrect set-ups: worst deviation {max(correct):.2f} % over {len(correct)} sheets"
          + (f"; wrong camera: smallest worst deviation {min(wrong):.2f} % over {len(wrong)}" if wrong else ""))


if __name__ == "__main__":
    main()

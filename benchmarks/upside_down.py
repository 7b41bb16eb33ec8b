"""Upside down on real scans: DSBI's pages as scanned and turned by 180 deg, read with orientation auto.

    python benchmarks/upside_down.py [--dsbi ../shared/datasets/dsbi-train]

Prints per page the turn applied to the page as scanned and to the page turned by 180 deg (180 is right
for the turned page), with the cues `lattice.orientation.upside_down` read (its top and bottom rows' dot
counts, where the lines start and end together), and the counts of pages read the right way up.
"""

import argparse
import sys
from pathlib import Path

import cv2

from braillecheck.pipeline import Inspector


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dsbi", default=str(Path(__file__).resolve().parents[2] / "shared/datasets/dsbi-train"))
    args = ap.parse_args(argv)
    pages = sorted(p for p in Path(args.dsbi).rglob("*.jpg"))
    if not pages:
        sys.exit(f"no DSBI pages under {args.dsbi}")
    ins = Inspector(dpi=200)
    right = {"as scanned": 0, "turned 180": 0}
    for page in pages:
        img = cv2.imread(str(page))
        for how, view, want in (("as scanned", img, 0), ("turned 180", cv2.rotate(img, cv2.ROTATE_180), 180)):
            try:
                o = ins.inspect(view, name=page.stem).summary["orientation"]["recto"]
            except Exception as exc:  # noqa: BLE001 (a page that fails is said and counted wrong)
                print(f"{page.name:14s} {how:10s} failed: {str(exc)[:90]}", flush=True)
                continue
            right[how] += o["rotation_deg"] == want
            print(f"{page.name:14s} {how:10s} turned {o['rotation_deg']:3d}  ({o['how']})", flush=True)
    print(f"{len(pages)} pages: as scanned read upright {right['as scanned']}, turned by 180 deg turned back "
          f"{right['turned 180']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

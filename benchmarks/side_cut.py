"""Text cut down the side of a scan (a page wider than the scanner's bed), on DSBI's real 200 dpi scans.

    python benchmarks/side_cut.py [DSBI_FOLDER] [--pages N]

Two counts, `--light top` as the DSBI benchmark's default: (1) the whole pages, recto and verso: how many are said
cut (``detection.edge_cut``: none should be; the text ends 5-8 mm from the scan's edge); (2) each page's recto cut
through its text at 60 % of its width, the left part kept and the right part kept (the text runs beyond the image's
side on most lines): how many are said cut, and the lines said. Session 21: whole pages 0 of 50 said (M+2 recto and
M+1 verso refused), crops 34 of 50 (19 before the side check); session 22: 0 and 39; session 23: 0 and 50 (6 by
their dots within the scan's margin alone: said cut []); session 24: 0 and 50, the cut seen (cut dots or margin dots,
the sheet incomplete, cause edge) on 46, the other 4 lines that may continue; no whole page incomplete."""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dsbi import DEFAULT  # noqa: E402
from dsbi import pages as dsbi_pages

from braillecheck.dots import DotOptions  # noqa: E402
from braillecheck.errors import InspectionFailed  # noqa: E402
from braillecheck.pipeline import Inspector  # noqa: E402


def _inspected(ins: Inspector, path: Path, label: str):
    """The inspection of `path`, or None with the refusal printed."""
    try:
        return ins.inspect(path)
    except InspectionFailed as exc:
        print(f"{label}: refused ({str(exc)[:80]})")
        return None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", nargs="?", default=None)
    ap.add_argument("--pages", type=int, default=None)
    a = ap.parse_args()
    folder = Path(a.folder) if a.folder else DEFAULT
    if not folder.is_dir():
        sys.exit(f"side_cut.py: {folder}: no DSBI folder (give its path)")
    pages = [img for img, _, _ in dsbi_pages(folder)][: a.pages]
    opts = DotOptions(light="top")
    whole = said_whole = incomplete_whole = 0
    for side in ("recto", "verso"):
        ins = Inspector(dpi=200, side=side, dot_options=opts)
        for p in pages:
            r = _inspected(ins, p, f"{side} {p.stem}")
            if r is None:
                continue
            whole += 1
            cut = r.summary["detection"].get("edge_cut")
            said_whole += bool(cut)
            incomplete_whole += r.summary.get("verdict") == "incomplete"
            if cut or r.summary.get("verdict") == "incomplete":
                print(f"{side} {p.stem}: whole page said cut {json.dumps(cut)}, verdict {r.summary.get('verdict')}")
    print(f"whole pages said cut: {said_whole} of {whole}; incomplete: {incomplete_whole}")
    ins = Inspector(dpi=200, side="recto", dot_options=opts)
    crops = said = certain = incomplete = 0
    with tempfile.TemporaryDirectory() as tmp:
        for p in pages:
            img = cv2.imread(str(p))
            w = img.shape[1]
            for name, part in (("left part", img[:, : int(0.6 * w)]), ("right part", img[:, int(0.4 * w):])):
                path = Path(tmp) / f"{p.stem}-{name.split()[0]}.png"
                cv2.imwrite(str(path), part)
                r = _inspected(ins, path, f"{p.stem} {name}")
                if r is None:
                    continue
                crops += 1
                cut = (r.summary["detection"].get("edge_cut") or {}).get("recto", {})
                lines = cut.get("lines")
                said += lines is not None
                seen = bool(lines or cut.get("before") or cut.get("after") or cut.get("margin"))
                certain += seen
                edge = "edge" in ((r.summary.get("incomplete") or {}).get("causes") or [])
                incomplete += edge
                print(f"{p.stem} {name}: {r.dots.loc[r.dots['line'] >= 0, 'line'].nunique()} lines read, said cut: "
                      f"{lines}, may continue: {cut.get('may_continue')} (lines from 0), margin dots: "
                      f"{(cut.get('margin') or {}).get('dots', 0)}, verdict {r.summary.get('verdict')}"
                      f"{' (edge)' if edge else ''}", flush=True)
    print(f"half-page crops said cut: {said} of {crops}; the cut seen (cut dots or margin dots): {certain}; "
          f"incomplete for the edge: {incomplete} (the others fail on their violations or only may continue)")


if __name__ == "__main__":
    main()

"""Reading-direction cues for the light's sign on one-kind sheets, on DSBI's annotations and synth's texts.

    python benchmarks/sign_cues.py [DSBI_FOLDER]

A sheet seen from its back shows its cells mirrored (left and right columns swapped, lines
starting together at the right). Per side of every DSBI train page (cells as annotated, in the
scan's own frame: the recto's as read, the verso's mirrored) and for synth's front and back
texts (as read, and mirrored), this prints the cues :func:`braillecheck.dots.sign.reading_cues`
computes from assigned cells: the left column's share against the right's as a binomial z
(dots 1-3 against 4-6), the same for dot 1 against dot 4, and the lines' alignment (share of
lines starting at the most common first cell minus the share ending at the most common last cell),
and whether each says "read as printed" (> 0) or "mirrored" (< 0). No model is fitted: the
numbers are what the cues are on real braille (Chinese, DSBI) and on synth's English texts.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
DEFAULT = REPO.parent / "shared" / "datasets" / "dsbi-train"


def dsbi_cells(path: Path) -> pd.DataFrame:
    """One row per raised dot: line, cell, dot (1-6) of a DSBI annotation file (its own frame)."""
    rows = []
    lines = path.read_text().splitlines() if path.exists() else []
    for row in lines[3:]:
        if row.strip():
            a = list(map(int, row.split()))
            rows += [(a[0] - 1, a[1] - 1, k + 1) for k in range(6) if a[2 + k]]
    return pd.DataFrame(rows, columns=["line", "cell", "dot"])


def text_cells(brf: str) -> pd.DataFrame:
    from braillecheck.braille import cell_dots, parse_brf

    page = parse_brf(brf)[0]
    return pd.DataFrame([(li, ci, d) for li, line in enumerate(page) for ci, c in enumerate(line)
                         for d in cell_dots(c)], columns=["line", "cell", "dot"])


def main():
    from braillecheck import synth as S
    from braillecheck.dots.sign import mirror_cells, reading_cues

    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    out = []
    for jpg in sorted(folder.glob("*/*.jpg")):
        for side, truth in (("recto", "as printed"), ("verso", "mirrored")):
            cells = dsbi_cells(jpg.with_name(f"{jpg.stem}+{side}.txt"))
            if len(cells):
                out.append(dict(source="DSBI", page=jpg.stem, side=side, truth=truth, **reading_cues(cells)))
    for name, text in (("DEFAULT_TEXT", S.DEFAULT_TEXT), ("DEFAULT_BACK_TEXT", S.DEFAULT_BACK_TEXT)):
        cells = text_cells(text)
        out.append(dict(source="synth", page=name, side="front", truth="as printed", **reading_cues(cells)))
        out.append(dict(source="synth", page=name, side="mirrored", truth="mirrored",
                        **reading_cues(mirror_cells(cells))))
    df = pd.DataFrame(out)
    pd.set_option("display.width", 200)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    for cue in ("column_z", "dot14_z", "alignment", "score"):
        right = np.sign(df[cue]) == np.where(df["truth"] == "as printed", 1, -1)
        d = df[df.source == "DSBI"]
        r = right[df.source == "DSBI"]
        printed, mirrored = d[d.truth == "as printed"][cue], d[d.truth == "mirrored"][cue]
        print(f"{cue}: DSBI sides right {int(r.sum())}/{len(d)}; as printed {printed.min():.2f}..{printed.max():.2f}, "
              f"mirrored {mirrored.min():.2f}..{mirrored.max():.2f}; margin {printed.min() - mirrored.max():+.2f}; "
              f"wrong: {', '.join(d[~r].page + ' ' + d[~r].side)}")


if __name__ == "__main__":
    main()

"""Make the printable calibration target: a 9x6-inner-corner checkerboard, 25 mm squares,
on A4 landscape at exact scale. Run: python calibration/make_target.py"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle

COLS, ROWS, SQUARE_MM = 9, 6, 25.0  # inner corners; squares are (COLS+1) x (ROWS+1)
PAGE_W_MM, PAGE_H_MM = 297.0, 210.0


def main(out=Path(__file__).with_name("target-9x6-25mm.pdf")):
    fig = plt.figure(figsize=(PAGE_W_MM / 25.4, PAGE_H_MM / 25.4))
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_xlim(0, PAGE_W_MM)
    ax.set_ylim(PAGE_H_MM, 0)
    ax.axis("off")
    bw, bh = (COLS + 1) * SQUARE_MM, (ROWS + 1) * SQUARE_MM
    x0, y0 = (PAGE_W_MM - bw) / 2, (PAGE_H_MM - bh) / 2 - 5
    for i in range(COLS + 1):
        for j in range(ROWS + 1):
            if (i + j) % 2 == 0:
                ax.add_patch(Rectangle((x0 + i * SQUARE_MM, y0 + j * SQUARE_MM), SQUARE_MM, SQUARE_MM,
                                       color="black", lw=0))
    ax.plot([x0, x0 + 100], [y0 + bh + 8, y0 + bh + 8], color="black", lw=0.8)
    ax.text(x0, y0 + bh + 14, f"braillecheck target: {COLS}x{ROWS} inner corners, {SQUARE_MM:g} mm squares. "
            "Print at 100 % (no 'fit to page'); the bar above is 100 mm: measure it and pass the measured square size "
            "to --square.", fontsize=7, va="top")
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

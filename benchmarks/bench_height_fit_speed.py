"""CPU time of the tall-dot model fit (height_fit.fit_dot_heights) per dot, and its error.

A row of spherical caps 0.3-0.9 mm high (base radius 0.725 mm) drawn by synth's renderer
(synth_lit.render_cap_row: four lights at 35 deg, ambient 0.3, 3x3 sub-pixel samples, 0.6 px
blur, 1 % noise, centres 0.3 px off) at 10 px/mm (the camera bench) and 7.87 px/mm (200 dpi);
the fit starts from h = 0.5 mm, a = 0.8 mm, as from a poor integrated height. Only the
fit's public API is used, so the same script times an older release (PYTHONPATH=its tree).

    python benchmarks/bench_height_fit_speed.py [--seed 1]

Prints per scale: dots, process CPU seconds per dot, and the fitted heights' bias and rms
against the truth (mm).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from braillecheck.height_fit import fit_dot_heights
from braillecheck.synth_lit import render_cap_row

HEIGHTS_MM = np.round(np.linspace(0.3, 0.9, 13), 3)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    for s in (10.0, 200 / 25.4):
        obs, L, cen = render_cap_row(HEIGHTS_MM, np.random.default_rng(a.seed), px_per_mm=s)
        n = len(HEIGHTS_MM)
        t = time.process_time()
        got = fit_dot_heights(obs, L, 0.3, cen, s, np.full(n, 0.8), np.full(n, 0.5))
        cpu = time.process_time() - t
        e = got["height_mm"].to_numpy() - HEIGHTS_MM
        print(f"{s:5.2f} px/mm: {n} dots, {cpu / n:.3f} CPU s per dot, bias {e.mean():+.4f} mm, "
              f"rms {np.sqrt(np.mean(e ** 2)):.4f} mm, max |e| {np.abs(e).max():.4f} mm")


if __name__ == "__main__":
    main()

"""--check-elevation on tall caps: the elevation error measured from the dots themselves.

A strip of six caps (base 1.45 mm, heights 0.5-0.9 mm) drawn by synth's renderer
(synth._shade_dot: Lambert shading, ambient 0.3, cast shadows) at 10 px/mm with 3x3
sub-pixel samples, a 0.6 px blur and 1 % noise, under four lights (top, left, bottom,
right) at 35 deg; height_fit.estimate_elevation_offset is given the lights at 35 deg plus
each error in turn.

    python benchmarks/bench_height_elevation.py [--seed 21]

Prints per given error the offset measured (the right answer is minus the error).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from braillecheck.height_fit import estimate_elevation_offset
from braillecheck.synth_lit import render_cap_row


def scene(rng, heights):
    return render_cap_row(heights, rng)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=21)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    heights = np.linspace(0.5, 0.9, 6)
    obs, L, cen = scene(rng, heights)
    az = np.arctan2(L[:, 1], L[:, 0])
    for err in (-5.0, 0.0, 5.0):
        e = np.radians(35.0 + err)
        given = np.column_stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.full(len(L), np.sin(e))])
        t = time.process_time()
        off, _ = estimate_elevation_offset(obs, given, 0.3, cen, 10.0, np.full(len(heights), 0.75),
                                           np.full(len(heights), 0.6), n_dots=6)
        print(f"elevation error {err:+.0f} deg: measured offset {off:+.2f} deg (right: {-err:+.0f}), "
              f"{time.process_time() - t:.0f} CPU s")


if __name__ == "__main__":
    main()

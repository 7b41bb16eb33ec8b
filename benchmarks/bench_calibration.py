"""Calibration speed: board detection in views/s at 2 MP and 12 MP, and the total time
to calibrate 20 views of 12 MP (target: under 30 s on a 2-core machine).

    python benchmarks/bench_calibration.py [--views 20] [--quick] [--methods symmetry,subpix]

--methods: the CPU time (``time.process_time``, all threads) of `calibrate` with each corner
refinement on the board plane (``calib_refine.REFINE_METHOD``), the same views.

Views are rendered with `synth` (1 sample per pixel: only timing matters here) into a
temporary folder first; rendering is not timed.
"""

import argparse
import tempfile
import time
from pathlib import Path

from braillecheck import synth as S
from braillecheck.calibration import calibrate, detect_board, to_u8
from braillecheck.fileio import read_gray


def bench(size, n_views, tmp, methods=()):
    w, h = size
    root = Path(tmp) / f"{w}x{h}"
    S.generate(root, seed=1, width_px=w, height_px=h, n_views=n_views, sheets=[], ss=1)
    views = sorted((root / "views").glob("*.png"))
    t = time.perf_counter()
    for v in views:
        detect_board(to_u8(read_gray(v)), (9, 6))
    det = time.perf_counter() - t
    t = time.perf_counter()
    calibrate([root / "views"], (9, 6), 12.0, reference=root / "reference.png")
    total = time.perf_counter() - t
    print(f"{w}x{h} ({w * h / 1e6:.1f} MP): detection {len(views) / det:.2f} views/s; "
          f"calibrate {len(views)} views + reference: {total:.1f} s")
    from braillecheck import calib_refine as R

    saved = R.REFINE_METHOD
    try:
        for m in methods:
            R.REFINE_METHOD = m
            c = time.process_time()
            r = calibrate([root / "views"], (9, 6), 12.0, reference=root / "reference.png")
            print(f"  refinement {m}: calibrate {len(views)} views + reference: {time.process_time() - c:.1f} s CPU, "
                  f"RMS {r.camera.rms_px:.3f} px")
    finally:
        R.REFINE_METHOD = saved
    return total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--views", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="2 MP only")
    ap.add_argument("--methods", default="", help="corner refinements to time by CPU (symmetry,subpix)")
    a = ap.parse_args()
    methods = [m for m in a.methods.split(",") if m]
    with tempfile.TemporaryDirectory() as tmp:
        bench((1632, 1224), a.views, tmp, methods)
        if not a.quick:
            total = bench((4000, 3000), a.views, tmp, methods)
            print(f"target 20 views of 12 MP under 30 s: {'met' if total < 30 else 'NOT met'} ({total:.1f} s)")


if __name__ == "__main__":
    main()

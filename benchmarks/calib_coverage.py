"""Coverage of the calibration's stated uncertainty against synthetic truth: over many synthetic
calibrations (``synth.generate``, the bench and wide cameras alternating), how often does the true
intrinsic parameter lie within k x its stated standard deviation (``std_deviations_intrinsics``)?
And on OpenCV's real views (``../shared/datasets/opencv-left``), where do OpenCV's published values
lie in units of the stated U?

    python benchmarks/calib_coverage.py [--seeds 1-40] [--views 12] [--size 800x600] [--renders DIR] [--real]

--renders keeps the rendered views in DIR (seed folders), so that two versions of the code can be
compared on the same renders; without it they go to a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from braillecheck import synth as S
from braillecheck.calibration import calibrate
from braillecheck.uncertainty import K_COVERAGE

NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
#: OpenCV's published calibration of its left*.jpg views (samples/data/left_intrinsics.yml)
OPENCV_LEFT = (532.810, 532.933, 342.495, 233.888, -0.28133, 0.02911, 0.001212, -0.000141, 0.15487)


def params(K, D):
    D = np.asarray(D, float).ravel()
    return np.r_[K[0][0], K[1][1], K[0][2], K[1][2], np.pad(D, (0, max(0, 5 - D.size)))[:5]]


def seeds_of(spec: str) -> list[int]:
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def one(root: Path, seed: int, views: int, size: tuple[int, int]):
    d = root / f"seed{seed}"
    if not (d / "truth.json").exists():
        S.generate(d, seed=seed, preset=("bench", "wide")[seed % 2], width_px=size[0], height_px=size[1],
                   n_views=views, sheets=[], ss=2)
    truth = json.loads((d / "truth.json").read_text())
    t = params(truth["camera"]["camera_matrix"], truth["camera"]["distortion_coefficients"])
    cam = calibrate([d / "views"], (truth["board"]["cols"], truth["board"]["rows"]), truth["board"]["square_mm"]).camera
    sd = np.asarray(cam.meta["std_deviations_intrinsics"], float).ravel()[:9]
    return (params(cam.camera_matrix, cam.dist_coeffs) - t) / sd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1-40")
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--size", default="800x600")
    ap.add_argument("--renders", default="")
    ap.add_argument("--real", action="store_true", help="also OpenCV's real views")
    a = ap.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(a.renders or tmp)
        z = np.array([one(root, s, a.views, size) for s in seeds_of(a.seeds)])
    inside = np.abs(z) <= K_COVERAGE
    print(f"{len(z)} synthetic calibrations ({a.views} views, {a.size} px, bench and wide): truth within "
          f"{K_COVERAGE:g} sd (stated 95 %):")
    print("  " + ", ".join(f"{n} {c * 100:.0f} %" for n, c in zip(NAMES, inside.mean(0))))
    print(f"  all parameters {inside.mean() * 100:.1f} %; error / sd: std {z.std():.2f} (1.0 if the sd is right), "
          f"per parameter {', '.join(f'{v:.2f}' for v in z.std(0))}")
    if a.real:
        real = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "opencv-left"
        cam = calibrate([real], (9, 6), 25.0).camera
        sd = np.asarray(cam.meta["std_deviations_intrinsics"], float).ravel()[:9]
        zr = (np.asarray(OPENCV_LEFT) - params(cam.camera_matrix, cam.dist_coeffs)) / (K_COVERAGE * sd)
        print(f"OpenCV's left views ({cam.meta['n_views']} used): published - braillecheck, in U = {K_COVERAGE:g} sd: "
              + ", ".join(f"{n} {v:+.2f}" for n, v in zip(NAMES, zr))
              + f"; outside U: {int((np.abs(zr) > 1).sum())} of 9")


if __name__ == "__main__":
    main()

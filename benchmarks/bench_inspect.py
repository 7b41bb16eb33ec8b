"""Inspection speed, stage by stage, at 2 MP and 12 MP (targets on 2 cores: a 12 MP sheet
in under 1.5 s of processing; the whole `braillecheck inspect` process on a 2 MP sheet
in under 2 s including start-up), and sheets per second for 1 and 2 jobs.

    python benchmarks/bench_inspect.py [--quick]
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from braillecheck import synth as S
from braillecheck.calibration import calibrate
from braillecheck.pipeline import Inspector


def scene(tmp, w, h, n_sheets=1):
    root = Path(tmp) / f"{w}x{h}"
    sheets = [(f"sheet{i}", S.SheetSpec(pages_text=S.DEFAULT_TEXT)) for i in range(n_sheets)]
    S.generate(root, seed=2, width_px=w, height_px=h, n_views=12, sheets=sheets, ss=1)
    cal = calibrate([root / "views"], (9, 6), 12.0, reference=root / "reference.png")
    cal.camera.save(root / "camera.yaml")
    return root


def stages(root, w, h, repeats=3):
    ins = Inspector(calibration=root / "camera.yaml")
    ins.inspect(root / "sheet0.png")  # builds the rectification maps once (cached per image size)
    best = None
    for _ in range(repeats):
        r = ins.inspect(root / "sheet0.png")
        if best is None or r.summary["timings_s"]["total"] < best["total"]:
            best = r.summary["timings_s"]
    mp = w * h / 1e6
    parts = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in best.items() if k != "total")
    print(f"{w}x{h} ({mp:.1f} MP): {best['total'] * 1000:.0f} ms per sheet ({mp / best['total']:.1f} MP/s): {parts}")
    return best["total"]


def process_time(root):
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "braillecheck.cli", "inspect", str(root / "sheet0.png"), "--calibration",
                    str(root / "camera.yaml"), "--out", str(root / "out")], check=False, capture_output=True)
    return time.perf_counter() - t


def batch(root, jobs):
    sheets = sorted(root.glob("sheet*.png"))
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "braillecheck.cli", "inspect", *map(str, sheets), "--calibration",
                    str(root / "camera.yaml"), "--out", str(root / f"out{jobs}"), "--jobs", str(jobs)],
                   check=False, capture_output=True)
    dt = time.perf_counter() - t
    print(f"batch of {len(sheets)} sheets, --jobs {jobs}: {len(sheets) / dt:.2f} sheets/s")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="2 MP only")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = scene(tmp, 1600, 1200, n_sheets=6)
        stages(root, 1600, 1200)
        print(f"whole `braillecheck inspect` process, 2 MP: {process_time(root):.2f} s (target < 2 s)")
        batch(root, 1)
        batch(root, 2)
        if not a.quick:
            root = scene(tmp, 4000, 3000)
            t = stages(root, 4000, 3000, repeats=2)
            print(f"target 12 MP under 1.5 s: {'met' if t < 1.5 else 'NOT met'}")


if __name__ == "__main__":
    main()

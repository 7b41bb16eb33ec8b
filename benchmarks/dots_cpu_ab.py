"""In-process CPU of a whole inspection, per image: the 3 MP camera view (bench_inspect's textured scene, 3 runs)
and 5 DSBI pages (--light top, 200 dpi), after one warm-up of each.

    python benchmarks/dots_cpu_ab.py LABEL

Prints one line: LABEL, the 1-min load, and per case ms a page of wall, process CPU (all threads), the main
thread's CPU (time.thread_time) and the main thread's CPU in detect_dots. Run it alternately for A and B (another
checkout by PYTHONPATH, or an environment such as MALLOC_MMAP_THRESHOLD_) on a loaded machine: the CPU columns
are what compare (session 24, benchmarks/README.md).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DSBI = HERE.parents[0].parent / "shared" / "datasets" / "dsbi-train"


def main() -> None:
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        print(__doc__)
        raise SystemExit(0 if sys.argv[1:] in (["-h"], ["--help"]) else 2)
    sys.path.insert(0, str(HERE))
    import bench_inspect

    import braillecheck.pipeline as pipeline
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    in_dots = [0.0]
    detect = pipeline.detect_dots

    def timed(*a, **k):
        t = time.thread_time()
        try:
            return detect(*a, **k)
        finally:
            in_dots[0] += time.thread_time() - t

    pipeline.detect_dots = timed
    res = {}

    def run(label, ins, pages):
        ins.inspect(pages[0])  # warm-up: not counted
        in_dots[0] = 0.0
        t, c, th = time.perf_counter(), time.process_time(), time.thread_time()
        for p in pages:
            ins.inspect(p)
        n = len(pages)
        res[label] = dict(wall=(time.perf_counter() - t) / n, cpu=(time.process_time() - c) / n,
                          main=(time.thread_time() - th) / n, dots=in_dots[0] / n)

    tmp = Path(tempfile.mkdtemp())
    try:
        root, _ = bench_inspect.render(tmp, "3 MP", "textured")
        run("cam", Inspector(calibration=root / "camera.yaml"), [root / "sheet.png"] * 3)
    finally:
        shutil.rmtree(tmp)
    names = [x.strip() for x in (DSBI / "train.txt").read_text().splitlines() if x.strip()]
    run("dsbi", Inspector(dpi=200.0, dot_options=DotOptions(light="top", mode="embossed")),
        [DSBI / names[i] for i in (0, 5, 10, 15, 20)])
    print(sys.argv[1], f"load {os.getloadavg()[0]:.1f}", " ".join(
        f"{k}: " + " ".join(f"{kk} {vv * 1000:.0f}" for kk, vv in v.items()) for k, v in res.items()))


if __name__ == "__main__":
    main()

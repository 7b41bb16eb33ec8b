"""How much of an inspection holds the interpreter's lock (GIL), and the plain script's imports against its work:
the two numbers that bound the whole ``braillecheck inspect`` process against ``plain_threshold.py`` (issue #17).

    python benchmarks/gil_share.py [--runs 8] [--work-ms 300]

On bench_inspect's 3 MP textured camera view (rendered here), it prints:

* the processing (``Inspector.inspect``, warmed, one BLAS thread as the command runs) alone; a fixed amount of
  pure-Python work (`--work-ms` of CPU, the stand-in for the imports the command's preload thread runs beside the
  processing) alone; and both at once, the work in a thread with the preload's switch interval: the medians of
  `--runs` alternated runs. What the pair takes less than the two one after the other is the processing's time
  without the lock (OpenCV, numpy's large loops), the most that imports beside it can hide; the rest of the
  processing holds the lock, and imports beside it add their own CPU to its wall;
* the plain script in this process: its imports (numpy, cv2, scikit-image, which imports scipy.ndimage, spatial,
  sparse, linalg and special) and its work (``plain_threshold.main``), wall and CPU, once each (a module is
  imported once per process: run the script again for another sample; one BLAS thread here, as the processing).

Everything here is wall time against wall time: on a loaded machine run it under ``chrt -f 1`` (and read the shares,
not the walls); with both cores taken by other processes nothing is hidden (session 19: -13 ms at load 19 once,
81-96 ms at 18-19 under SCHED_FIFO otherwise, 98 at 12).

The whole process is then about: start + the main thread's imports + the processing's locked share + the preload's
import CPU beyond the unlocked share + the outputs + the exit (``benchmarks/trace_inspect.py`` gives those parts).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _spin(n: int) -> int:
    x = 0
    for i in range(n):
        x += i * i % 7
    return x


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--work-ms", type=float, default=300.0, help="the pure-Python work beside the processing (CPU ms)")
    args = ap.parse_args()
    import os

    from braillecheck.cli import blas_one_thread

    blas_one_thread()
    t, c = time.perf_counter(), time.process_time()
    import cv2  # noqa: F401
    import numpy  # noqa: F401
    from skimage.measure import label, regionprops  # noqa: F401

    plain_imports = time.perf_counter() - t, time.process_time() - c
    import bench_inspect
    import plain_threshold

    from braillecheck.lazy_scipy import SWITCH_S
    from braillecheck.pipeline import Inspector

    print(f"load average {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        root, _ = bench_inspect.render(Path(tmp), "3 MP", "textured")
        t, c = time.perf_counter(), time.process_time()
        plain_threshold.main(str(root / "sheet.png"), str(root / "camera.yaml"), str(Path(tmp) / "plain.csv"))
        plain_work = time.perf_counter() - t, time.process_time() - c
        ins = Inspector(calibration=root / "camera.yaml")
        for _ in range(2):
            ins.inspect(root / "sheet.png")  # warmed: the rectification maps, the lazy imports
        c = time.thread_time()
        _spin(200_000)
        n = int(args.work_ms / 1000 / ((time.thread_time() - c) / 200_000))
        sys.setswitchinterval(SWITCH_S)  # (as the preload sets it while it imports)
        alone, work, both = [], [], []
        for _ in range(args.runs):
            t = time.perf_counter()
            ins.inspect(root / "sheet.png")
            alone.append(time.perf_counter() - t)
            t = time.perf_counter()
            _spin(n)
            work.append(time.perf_counter() - t)
            th = threading.Thread(target=_spin, args=(n,))
            t = time.perf_counter()
            th.start()
            ins.inspect(root / "sheet.png")
            th.join()
            both.append(time.perf_counter() - t)
    a, w, b = (statistics.median(x) * 1000 for x in (alone, work, both))
    print(f"processing alone {a:.0f} ms wall; {args.work_ms:.0f} ms of Python work alone {w:.0f} ms; both at once "
          f"{b:.0f} ms (medians of {args.runs}): {a + w - b:.0f} ms of the processing without the lock "
          f"({(a + w - b) / a:.0%}), {b - w:.0f} ms ({(b - w) / a:.0%}) holding it")
    print(f"plain script in-process: imports {plain_imports[0] * 1000:.0f} ms wall ({plain_imports[1] * 1000:.0f} ms "
          f"CPU), work {plain_work[0] * 1000:.0f} ms ({plain_work[1] * 1000:.0f} ms CPU)")


if __name__ == "__main__":
    main()

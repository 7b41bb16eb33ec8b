"""How much of each stage of a DSBI page runs in calls that let go of the interpreter's lock (GIL), from a
main-thread profile: the bound on what threads can overlap (issue #17; benchmarks/README.md, "Session 22, a DSBI
page").

    python benchmarks/gil_free_calls.py [--pages 0,5,10,15,20] [STAGE ...]

cProfile with the main thread's clock (``time.thread_time``, so the load of other processes counts less than in
wall time) over the pages (`--light top`, after a warm-up page), then, for each stage function, the time of the
OpenCV image calls under it (filter2D, remap, dilate, connected components, resize, ...: they let go of the lock,
and split their rows over OpenCV's own threads) and of numpy's sorts, partitions, reductions and copies (called as
functions; large ones let go of the lock too), apportioned down the call graph by each call's share of its
callee's time. Elementwise numpy operators are not calls to cProfile and count as their caller's own time: the
shares are lower bounds. The profiler makes the Python parts about twice as slow (a page's main thread ~1.0 s
without it, ~2.0 s with it), not the C calls: the unprofiled shares are up to about twice these.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import pstats
import re
import time
from pathlib import Path

DSBI = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "dsbi-train"
#: C calls that let go of the lock for their whole work (OpenCV's image functions)
OPENCV = {"filter2D", "remap", "dilate", "erode", "connectedComponentsWithStats", "resize", "medianBlur", "imdecode",
          "GaussianBlur", "warpAffine", "HoughLinesP", "copyMakeBorder", "boxFilter", "blur", "threshold", "circle",
          "line", "boundingRect", "morphologyEx", "bitwise_and", "integral", "sepFilter2D", "distanceTransform",
          "cvtColor", "findNonZero", "countNonZero", "compare", "minMaxLoc", "Sobel", "pyrDown"}
#: numpy calls that let go of it on large arrays
NUMPY = {"partition", "sort", "argsort", "argpartition", "reduce", "astype", "c_einsum", "copyto", "where", "take",
         "matmul", "dot", "flatnonzero", "nonzero", "concatenate"}
STAGES = ("inspect detect_dots find_sheet local_contrast light_direction matched_candidates half_responses "
          "residual_candidates fit_templates template_positions refine_dots _said_print fit_oriented follow "
          "find_findings look_again read_gray").split()


def _kind(func) -> str | None:
    m = re.match(r"\{method '(\w+)' of", func[2]) or re.match(r"\{built-in method (\S+)\}", func[2])
    name = (m.group(1) if m else func[2]).split(".")[-1].strip("{}<>")
    return "opencv" if name in OPENCV else "numpy" if name in NUMPY else None


def shares(stats: dict) -> dict:
    """{function: (OpenCV s, numpy s)} inside one whole cumulative time of it."""
    children = collections.defaultdict(list)
    for func, (_, _, _, _, callers) in stats.items():
        for caller, edge in callers.items():
            children[caller].append((func, edge))
    memo: dict = {}
    stack: set = set()

    def free_in(f):
        if f in memo:
            return memo[f]
        if f in stack:  # (recursion: counted once, on the way in)
            return 0.0, 0.0
        stack.add(f)
        a = b = 0.0
        for c, (_, _, tt, ct) in children.get(f, []):
            kind = _kind(c)
            if kind == "opencv":
                a += tt
            elif kind == "numpy":
                b += tt
            elif ct > 0 and stats[c][3] > 0:
                fa, fb = free_in(c)
                w = ct / stats[c][3]
                a, b = a + fa * w, b + fb * w
        stack.discard(f)
        memo[f] = (a, b)
        return memo[f]

    return {f: free_in(f) for f in stats}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("stages", nargs="*", default=list(STAGES), help="stage functions (default: the page's main ones)")
    ap.add_argument("--pages", default="0,5,10,15,20", help="the DSBI train list's page numbers, from 0")
    ap.add_argument("--dsbi", default=str(DSBI))
    a = ap.parse_args()
    from braillecheck.cli import blas_one_thread
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    blas_one_thread()
    folder = Path(a.dsbi)
    names = [x.strip() for x in (folder / "train.txt").read_text().splitlines() if x.strip()]
    pages = [names[int(i)] for i in a.pages.split(",")]
    ins = Inspector(dpi=200.0, dot_options=DotOptions(light="top", mode="embossed"))
    ins.inspect(folder / pages[0])  # warm-up
    prof = cProfile.Profile(time.thread_time)
    t = time.thread_time()
    prof.enable()
    for n in pages:
        try:
            ins.inspect(folder / n)
        except Exception as exc:  # a refused page still took its time; say so
            print(f"  {n}: {type(exc).__name__}: {exc}")
    prof.disable()
    n = len(pages)
    print(f"{n} pages ({', '.join(pages)}): main thread {(time.thread_time() - t) / n * 1000:.0f} ms a page, profiled")
    stats = pstats.Stats(prof).stats
    free = shares(stats)
    print(f"{'stage':22s} {'ms a page':>9s} {'OpenCV ms':>9s} {'%':>5s} {'numpy ms':>8s} {'%':>5s}")
    for stage in a.stages:
        found = [f for f in stats if f[2] == stage]
        if not found:
            print(f"{stage:22s} not called")
            continue
        f = max(found, key=lambda g: stats[g][3])
        ct = stats[f][3]
        cv, npy = free[f]
        print(f"{stage:22s} {ct / n * 1000:9.0f} {cv / n * 1000:9.0f} {100 * cv / ct:5.1f} {npy / n * 1000:8.0f} "
              f"{100 * npy / ct:5.1f}")


if __name__ == "__main__":
    main()

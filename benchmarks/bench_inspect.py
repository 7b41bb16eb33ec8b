"""Inspection speed: braillecheck against the original method's plain script, on the same images.

    python benchmarks/bench_inspect.py [--quick] [--repeats N] [--dsbi DIR] [--dsbi-pages N] [--no-dsbi] [--dsbi-only]
                                       [--cached-bytecode]

For camera views of 2, 3 and 12 MP (braillecheck.scenes, the nominal capture condition at the
size, the true camera as calibration) on textured paper (albedo fibres of 1.5 %) and smooth
paper, it prints:

* processing: ``Inspector.inspect`` in this process (after one warm-up call that builds the
  rectification maps), the best wall time of the repeats, its CPU time (all threads), stage
  by stage, and the detections against the scene's truth (recall, precision, rms);
* the whole ``braillecheck inspect`` process (start-up, imports, reading, all outputs with the
  overlay) next to the whole process of ``benchmarks/plain_threshold.py`` (undistort, threshold,
  label, regionprops), wall and CPU (resource usage of the child), best of the repeats, and
  the ratio;
* the split of one whole process (``benchmarks/trace_inspect.py``, which prints the whole timeline):
  CPU ms of the interpreter's start, the imports (by package), reading the calibration, the
  inspection, the outputs, the rest and the exit;
* the share of the run spent writing the outputs;
* the DSBI scans (200 dpi, ``--light top``): the median and slowest time per page.

The in-process parts (processing, DSBI pages) run with one BLAS thread, as ``braillecheck`` sets it for
its own process (``cli.blas_one_thread``, before numpy loads; a user's own setting wins): numpy's and
scipy's OpenBLAS otherwise start a thread per further core that spins through the lattice's many small
solves (session 15: the same lattice calls 3.52 s of CPU with one thread, 4.25 s with two).

The machine (CPU, cores, load average) is printed first: wall times on a loaded machine are
not the machine's speed, CPU times are closer to it. Then whether the processes find braillecheck's
modules compiled: in a checkout with PYTHONDONTWRITEBYTECODE set (as on the sessions' machines) every
process compiles them again, about 0.1 s of CPU an installed package does not spend;
``--cached-bytecode`` gives the processes a bytecode cache of their own, as installed. Targets:
3 MP textured whole process <= 1.0 s and <= 1.5x the plain script; 12 MP <= 1.0 s of processing;
DSBI median <= 0.5 s.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from braillecheck.cli import blas_one_thread

#: the environment as given: the child processes (braillecheck's and the plain script's) get it, not this one's BLAS
USER_ENV = dict(os.environ)
blas_one_thread()  # (before numpy: as the command line runs)
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import trace_inspect  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DSBI = REPO.parent / "shared" / "datasets" / "dsbi-train"
SIZES = {"2 MP": (1600, 1200), "3 MP": (2000, 1500), "12 MP": (4000, 3000)}
PAPERS = {"textured": dict(fibres=0.015), "smooth": dict(fibres=0.0)}


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    try:
        commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True).stdout.strip() or "unknown"
    except OSError:
        commit = "unknown"
    return f"{model}, {cores} cores, load average {load}; Python {platform.python_version()}; commit {commit}"


def render(tmp: Path, size: str, paper: str):
    """One camera view: the image, its true camera as camera.yaml, and the scene (for the truth)."""
    import cv2

    from braillecheck import scenes

    w, h = SIZES[size]
    cond = scenes.NOMINAL.replace(name=f"{size} {paper}", width_px=w, height_px=h, **PAPERS[paper])
    scene = scenes.render_condition(cond, seed=1)
    root = tmp / f"{w}x{h}_{paper}"
    root.mkdir()
    cv2.imwrite(str(root / "sheet.png"), scene.image)
    scene.camera_model().save(root / "camera.yaml")
    return root, scene


#: the children's environment (--cached-bytecode sets a bytecode cache of their own)
CHILD_ENV = USER_ENV


def bytecode_note() -> str:
    """Whether a child process finds braillecheck's modules compiled: with PYTHONDONTWRITEBYTECODE set and no
    __pycache__ (a checkout, not an installation) every process compiles them again, about 0.1 s of CPU."""
    import importlib.util

    env = CHILD_ENV
    if env.get("PYTHONPYCACHEPREFIX") and not env.get("PYTHONDONTWRITEBYTECODE"):
        return f"cached in {env['PYTHONPYCACHEPREFIX']} (--cached-bytecode; the first run of each command fills it)"
    cached = Path(importlib.util.cache_from_source(str(REPO / "braillecheck" / "pipeline.py"))).exists()
    if cached:
        return "cached (__pycache__)"
    if env.get("PYTHONDONTWRITEBYTECODE"):
        return ("not cached: PYTHONDONTWRITEBYTECODE is set and there is no __pycache__, so every process compiles "
                "braillecheck's modules (--cached-bytecode measures as an installed package runs)")
    return "not cached before the first run (it writes __pycache__)"


def child(cmd) -> tuple[float, float, int, str]:
    """Wall and CPU seconds (user + system of the child and its threads) of one process, its exit code
    and the end of its stderr."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, env=CHILD_ENV)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    err = done.stderr.decode("utf-8", "replace")[-2000:]
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), done.returncode, err


def best(cmd, repeats: int) -> tuple[float, float]:
    if CHILD_ENV is not USER_ENV:  # (--cached-bytecode)
        child(cmd)  # fills the bytecode cache: not counted
    runs = [child(cmd) for _ in range(repeats)]
    bad = [(rc, err) for _, _, rc, err in runs if rc not in (0, 1)]
    if bad:
        raise SystemExit(f"{' '.join(map(str, cmd))} exited with {bad[0][0]}:\n{bad[0][1]}")
    return min(r[0] for r in runs), min(r[1] for r in runs)


def processing(root: Path, scene, repeats: int):
    from braillecheck import scenes
    from braillecheck.pipeline import Inspector

    ins = Inspector(calibration=root / "camera.yaml")
    ins.inspect(root / "sheet.png")  # the rectification maps are built once per image size
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        c = time.process_time()
        result = ins.inspect(root / "sheet.png")
        cpus.append(time.process_time() - c)
        walls.append(result.summary["timings_s"])
    stages = min(walls, key=lambda s: s["total"])
    ev = scenes.evaluate(scene, result)
    rms = float(np.sqrt(np.mean(np.square(ev["resid"])))) if ev["resid"] else float("nan")
    det = result.summary.get("detection", {})
    return stages, min(cpus), ev, rms, det, result


def output_share(root: Path, result) -> tuple[float, float, float, float]:
    """CPU seconds of writing one result's outputs (CSV, JSON, overlay PNG) and their wall seconds, and the CPU
    and wall seconds of the overlay's encoding and writing (deflated in bands on threads, as write_result
    writes it)."""
    from braillecheck import fileio, output

    c, t = time.process_time(), time.perf_counter()
    output.write_result(result, root / "out_share")
    total, total_wall = time.process_time() - c, time.perf_counter() - t
    overlay = output.overlay_image(result)
    c, t = time.process_time(), time.perf_counter()
    fileio.write_image(root / "overlay_again.png", overlay, banded=True)
    return total, total_wall, time.process_time() - c, time.perf_counter() - t


def dsbi(folder: Path, n_pages: int | None):
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    listing = folder / "train.txt"
    names = [x.strip() for x in listing.read_text().splitlines() if x.strip()]
    if n_pages:
        names = names[:n_pages]
    ins = Inspector(dpi=200.0, dot_options=DotOptions(light="top", mode="embossed"))
    ins.inspect(folder / names[0])  # warm-up, not counted
    walls, cpus = [], []
    for n in names:
        c, t = time.process_time(), time.perf_counter()
        try:
            ins.inspect(folder / n)
        except Exception as e:  # a page that fails still took its time; say so
            print(f"  {n}: {type(e).__name__}: {e}")
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return walls, cpus


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="3 MP only, no DSBI")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dsbi", default=str(DSBI), help="the DSBI folder (default: ../shared/datasets/dsbi-train)")
    ap.add_argument("--dsbi-pages", type=int, default=None)
    ap.add_argument("--no-dsbi", action="store_true")
    ap.add_argument("--dsbi-only", action="store_true", help="only the DSBI pages (no camera views)")
    ap.add_argument("--cached-bytecode", action="store_true",
                    help="the whole processes with a bytecode cache of their own (PYTHONPYCACHEPREFIX, filled by a "
                    "first run not counted), as an installed package runs; by default they run in this environment")
    a = ap.parse_args()
    global CHILD_ENV
    cache = tempfile.TemporaryDirectory() if a.cached_bytecode else None
    if cache is not None:
        CHILD_ENV = {k: v for k, v in USER_ENV.items() if k != "PYTHONDONTWRITEBYTECODE"}
        CHILD_ENV["PYTHONPYCACHEPREFIX"] = cache.name
    print(f"machine: {machine()}")
    print(f"bytecode of the processes: {bytecode_note()}")
    print("times: wall (CPU, all threads); whole processes best of", a.repeats)
    sizes = [] if a.dsbi_only else ["3 MP"] if a.quick else list(SIZES)
    ratios = {}
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            for paper in PAPERS:
                root, scene = render(Path(tmp), size, paper)
                stages, cpu, ev, rms, det, result = processing(root, scene, a.repeats)
                parts = ", ".join(f"{k} {v * 1000:.0f}" for k, v in stages.items() if k != "total")
                print(f"\n{size} ({SIZES[size][0]}x{SIZES[size][1]}), {paper} paper: {len(scene.truth['dots'])} dots; "
                      f"{det.get('candidates')} candidates + {det.get('candidates_from_residual')} from the residual")
                print(f"  processing   {stages['total']:.2f} s ({cpu:.2f} s CPU); ms: {parts}")
                print(f"  accuracy     recall {ev['recall']:.4f}, precision {ev['precision']:.4f}, rms {rms:.4f} mm")
                cmd = [sys.executable, "-m", "braillecheck.cli", "inspect", str(root / "sheet.png"),
                       "--calibration", str(root / "camera.yaml"), "--out", str(root / "out")]
                bc = best(cmd, a.repeats)
                plain = best([sys.executable, str(REPO / "benchmarks" / "plain_threshold.py"), str(root / "sheet.png"),
                              str(root / "camera.yaml"), str(root / "plain.csv")], a.repeats)
                ratios[(size, paper)] = bc[0] / plain[0]
                print(f"  process      braillecheck inspect {bc[0]:.2f} s ({bc[1]:.2f} s CPU); "
                      f"plain threshold-and-label "
                      f"script {plain[0]:.2f} s ({plain[1]:.2f} s CPU); ratio {bc[0] / plain[0]:.2f} "
                      f"(CPU {bc[1] / plain[1]:.2f})")
                tr = trace_inspect.run_once(cmd[3:], env=CHILD_ENV)
                print(f"  split        CPU ms of one traced whole process (benchmarks/trace_inspect.py): "
                      f"{trace_inspect.split_line(tr)}")
                out_cpu, out_wall, png_cpu, png_wall = output_share(root, result)
                print(f"  outputs      {out_cpu:.3f} s CPU, {out_wall:.3f} s wall to write (overlay PNG "
                      f"{png_cpu:.3f} s CPU, {png_wall:.3f} s wall): {100 * out_cpu / bc[1]:.0f} % of the process's "
                      "CPU")
        if not a.quick and not a.no_dsbi:
            if (Path(a.dsbi) / "train.txt").exists():
                walls, cpus = dsbi(Path(a.dsbi), a.dsbi_pages)
                print(f"\nDSBI, {len(walls)} pages (200 dpi, --light top): median {statistics.median(walls):.2f} s "
                      f"({statistics.median(cpus):.2f} s CPU) per page, slowest {max(walls):.2f} s "
                      f"({max(cpus):.2f} s CPU)")
            else:
                print(f"\nDSBI: not found at {a.dsbi}, skipped")


if __name__ == "__main__":
    main()

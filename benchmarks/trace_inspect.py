"""Where the whole ``braillecheck inspect`` process spends its wall and CPU time: a timeline from the
process's start to its exit.

    python benchmarks/trace_inspect.py [--repeats N] [--depth D] -- inspect SHEET --calibration CAMERA.yaml --out OUT

runs the command line in a child process (as ``python -m braillecheck.cli`` does, with a tracer installed
first) and prints, for the run with the least CPU of the repeats:

* the timeline: every import of a top-level package (numpy, pandas, scipy, cv2, typer, yaml, the standard
  library as ``stdlib``, braillecheck's own modules), every call of the pipeline's and the outputs' main
  functions (reading the calibration and the image, rectifying, the dots, the lattice, measuring, the
  findings, each output file, batch.json), garbage collections, the interpreter's start (before the first
  line of Python runs) and its shutdown (after the last atexit handler: module teardown, freeing the
  arrays), each as wall and CPU milliseconds (all threads), from the process's start;
* the CPU by package imported (self time: a package's own module code, not the packages it imports).

Spans nest (an import inside a stage is shown under it, indented; ``--depth`` limits how deep). The
tracer costs a few ms of CPU itself (its own lines: ``tracer``). CPU is time.process_time() in the child
(every thread of the process); the end (interpreter shutdown) is the child's resource usage.
"""

from __future__ import annotations

import json
import os
import sys
import time

# the child imports only these (its start is the command's): the parent's modules are imported where used

#: the functions timed: module -> names (``Class.method`` for methods); patched when the module is imported,
#: before the importing module binds them
WRAP = {
    "braillecheck.camera": ["load_camera"],
    "braillecheck.standards": ["load_profile"],
    "braillecheck.options": ["InspectSettings.inspector"],
    "braillecheck.fileio": ["read_gray", "write_csv", "write_image", "write_text", "write_bytes", "collect_images"],
    "braillecheck.pipeline": ["Inspector.inspect", "Inspector.__init__", "Inspector.rectifier_for",
                              "Inspector._summary"],
    "braillecheck.rectify": ["Rectifier.rectify"],
    "braillecheck.dots": ["detect_dots"],
    "braillecheck.lattice": ["fit_oriented"],
    "braillecheck.measure": ["measure"],
    "braillecheck.uncertainty": ["centre_noise", "add_uncertainty"],
    "braillecheck.check": ["apply_profile"],
    "braillecheck.findings": ["find_findings"],
    "braillecheck.output": ["write_result", "overlay_image", "finding_crops"],
    "braillecheck.batch": ["run_batch", "_inspect_one", "_identity", "_commit", "combined_violations"],
    "braillecheck.sheet_id": ["sheet_ids", "sheet_folders"],
}


# ----------------------------------------------------------------------------------------------- child

def _child(argv) -> None:
    import builtins
    import functools
    import gc
    import threading

    clock, cpu = time.perf_counter, time.process_time
    main_thread = threading.get_ident()  # spans are the main thread's; other threads' imports are listed apart
    side = []  # imports in other threads, each outermost one: [package, what, wall0, thread cpu0, wall1, cpu1]
    side_depth = threading.local()
    t_spawn = float(os.environ["TRACE_T0"])  # the parent's perf_counter (CLOCK_MONOTONIC) just before the spawn
    spans = []  # [label, depth, wall0, cpu0, wall1, cpu1]
    stack = []  # open spans: (index, package or None)
    start = [clock(), cpu()]
    std = set(sys.stdlib_module_names)

    def open_span(label, pkg=None):
        spans.append([label, len(stack), clock(), cpu(), None, None])
        stack.append((len(spans) - 1, pkg))

    def close_span():
        i, _ = stack.pop()
        spans[i][4], spans[i][5] = clock(), cpu()

    pending = {m: list(names) for m, names in WRAP.items()}

    def wrap(fn, label):
        @functools.wraps(fn)
        def timed(*a, **k):
            if threading.get_ident() != main_thread:  # (another thread's call: inside the main thread's spans)
                return fn(*a, **k)
            open_span(label)
            try:
                return fn(*a, **k)
            finally:
                close_span()
        return timed

    def patch():
        """Wrap the WRAP functions of the modules imported so far (those not defined yet stay pending)."""
        for mod in [m for m in pending if m in sys.modules]:
            m, left = sys.modules[mod], []
            for name in pending[mod]:
                owner, _, attr = name.rpartition(".")
                obj = getattr(m, owner, None) if owner else m
                if obj is None or attr not in vars(obj):
                    left.append(name)
                    continue
                setattr(obj, attr, wrap(getattr(obj, attr), f"{mod.removeprefix('braillecheck.')}.{name}"))
            if left:
                pending[mod] = left
            else:
                del pending[mod]

    real_import = builtins.__import__

    def side_import(pkg, name, globals, locals, fromlist, level):
        """An import in another thread (braillecheck.lazy_scipy's preload): its outermost ones, with the
        thread's own CPU (time.thread_time), apart from the main thread's spans."""
        depth = getattr(side_depth, "n", 0)
        side_depth.n = depth + 1
        n0, w0, c0 = len(sys.modules), clock(), time.thread_time()
        try:
            return real_import(name, globals, locals, fromlist, level)
        finally:
            side_depth.n = depth
            if depth == 0 and len(sys.modules) > n0:
                side.append([pkg, "." * level + name, w0, c0, clock(), time.thread_time()])

    def traced_import(name, globals=None, locals=None, fromlist=(), level=0):
        if level:
            pkg = ((globals or {}).get("__package__") or "").partition(".")[0]
        else:
            pkg = name.partition(".")[0]
        if pkg in std:
            pkg = "stdlib"
        if threading.get_ident() != main_thread:
            return side_import(pkg, name, globals, locals, fromlist, level)
        here = stack[-1][1] if stack else None
        if pkg == here or (not level and name in sys.modules and not fromlist):
            try:
                return real_import(name, globals, locals, fromlist, level)
            finally:
                if pending:
                    patch()
        n0, i0 = len(sys.modules), len(spans)
        what = "." * level + name + (f" ({', '.join(fromlist)})" if fromlist else "")
        caller = (globals or {}).get("__name__", "?")
        open_span(f"import {pkg}: {what} (from {caller})", pkg)
        try:
            return real_import(name, globals, locals, fromlist, level)
        finally:
            close_span()
            if len(sys.modules) == n0 and len(spans) == i0 + 1:  # nothing loaded: not an import's work
                spans.pop()
            if pending:
                patch()

    gc_open = []

    def on_gc(phase, info):
        if phase == "start":
            gc_open.append((clock(), cpu()))
        elif gc_open:
            w, c = gc_open.pop()
            spans.append([f"gc (generation {info['generation']})", len(stack), w, c, clock(), cpu()])

    def at_exit():
        t, c = clock(), cpu()
        out = {"t_spawn": t_spawn, "start": start, "spans": spans, "side": side, "atexit": [t, c],
               "cpu_before_dump": cpu()}
        with open(os.environ["TRACE_OUT"], "w") as f:
            json.dump(out, f)

    import atexit

    atexit.register(at_exit)  # registered first: runs last
    gc.callbacks.append(on_gc)
    builtins.__import__ = traced_import
    open_span("tracer: set up")
    close_span()
    sys.argv = ["braillecheck", *argv]
    import runpy

    runpy.run_module("braillecheck.cli", run_name="__main__", alter_sys=True)


# ---------------------------------------------------------------------------------------------- parent

def run_once(cmd_args, env=None) -> dict:
    """One traced run of ``braillecheck CMD_ARGS...`` in a child process: its spans, start, atexit and end."""
    import resource
    import subprocess
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "trace.json"
        env = dict(env or os.environ, TRACE_OUT=str(out))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        env["TRACE_T0"] = repr(t0)
        done = subprocess.run([sys.executable, __file__, "--child", "--", *cmd_args], env=env, capture_output=True)
        t1 = time.perf_counter()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode not in (0, 1) or not out.exists():
            raise SystemExit(f"the command exited with {done.returncode}:\n{done.stderr.decode()[-2000:]}")
        tr = json.loads(out.read_text())
    tr["end"] = [t1, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)]
    return tr


def timeline(tr: dict, depth: int, min_ms: float) -> list[str]:
    t_spawn = tr["t_spawn"]
    cpu_end = tr["end"][1]

    def row(label, d, w0, c0, w1, c1):
        return (f"{(w0 - t_spawn) * 1000:8.0f} {(w1 - w0) * 1000:8.0f} {c0 * 1000:8.0f} {(c1 - c0) * 1000:8.0f}  "
                f"{'  ' * d}{label}")

    lines = [f"{'at ms':>8} {'wall ms':>8} {'CPU at':>8} {'CPU ms':>8}  what (wall from the spawn; CPU of the process)"]
    w_start, c_start = tr["start"]
    lines.append(row("interpreter start (site, encodings, the tracer's own imports)", 0, t_spawn, 0.0, w_start,
                     c_start))
    last_w, last_c = w_start, c_start
    for label, d, w0, c0, w1, c1 in tr["spans"]:
        if d > depth or w1 is None or label.startswith("gc "):
            continue
        if d > 0 and (c1 - c0) * 1000 < min_ms and (w1 - w0) * 1000 < 5 * min_ms:
            continue
        if d == 0 and (w0 - last_w) * 1000 >= 1:
            lines.append(row("(other Python: argument parsing, checks, code between the spans)", 0, last_w, last_c,
                             w0, c0))
        lines.append(row(label, d, w0, c0, w1, c1))
        if d == 0:
            last_w, last_c = w1, c1
    side = tr.get("side", [])
    if side:  # one row: another thread's imports (braillecheck.lazy_scipy's preload), its own CPU
        pk: dict = {}
        for pkg, _, _, c0, _, c1 in side:
            pk[pkg] = pk.get(pkg, 0.0) + (c1 - c0) * 1000
        w0, w1, c = side[0][2], side[-1][4], sum(pk.values())
        lines.append(f"{(w0 - t_spawn) * 1000:8.0f} {(w1 - w0) * 1000:8.0f} {'':>8} {c:8.0f}  imports in a thread "
                     f"beside the main one ({', '.join(f'{k} {v:.0f}' for k, v in pk.items() if v >= 1)}; its own "
                     f"CPU, inside the main thread's rows' CPU above)")
    aw, ac = tr["atexit"]
    if (aw - last_w) * 1000 >= 1:
        lines.append(row("(other Python up to the last atexit handler)", 0, last_w, last_c, aw, ac))
    lines.append(row("interpreter shutdown (module teardown, freeing, after the last atexit handler)", 0, aw, ac,
                     tr["end"][0], cpu_end))
    lines.append(row("whole process", 0, t_spawn, 0.0, tr["end"][0], cpu_end))
    return lines


def by_package(tr: dict) -> dict:
    """Self CPU and wall (ms) of the import spans, by package: a span's time minus its child spans'."""
    spans = tr["spans"]
    selfs: dict = {}
    for i, (label, d, w0, c0, w1, c1) in enumerate(spans):
        if w1 is None:
            continue
        cw = cc = 0.0
        for _, d2, v0, k0, v1, k1 in spans[i + 1:]:
            if v0 >= w1:
                break
            if d2 == d + 1 and v1 is not None:
                cw += v1 - v0
                cc += k1 - k0
        key = label.split(":")[0] if label.startswith("import ") else (
            "garbage collections" if label.startswith("gc ") else "calls: " + label)
        w, c = selfs.get(key, (0.0, 0.0))
        selfs[key] = (w + (w1 - w0 - cw) * 1000, c + (c1 - c0 - cc) * 1000)
    for pkg, _, w0, c0, w1, c1 in tr.get("side", []):  # another thread's imports: each outermost one whole
        key = f"import {pkg} (in a thread)"
        w, c = selfs.get(key, (0.0, 0.0))
        selfs[key] = (w + (w1 - w0) * 1000, c + (c1 - c0) * 1000)
    return selfs


#: the split's categories, by the outermost traced function a moment of the run is in
CATEGORY = {"options.InspectSettings.inspector": "Inspector", "pipeline.Inspector.__init__": "Inspector",
            "pipeline.Inspector.inspect": "inspect", "output.write_result": "outputs", "batch._commit": "outputs",
            "batch.combined_violations": "outputs", "fileio.write_text": "outputs", "fileio.write_csv": "outputs",
            "batch._identity": "outputs"}
#: the split's order and what each part holds
SPLIT = {"start": "the interpreter's start", "imports": "every import (by package below)",
         "Inspector": "the calibration and the profile read", "inspect": "Inspector.inspect: read, rectify, dots, "
         "lattice, measure, findings", "outputs": "the sheet's files (CSV, overlay PNG, crops, summary.json), "
         "batch.json, violations.csv", "other": "argument parsing, the checks, the batch's bookkeeping",
         "exit": "after the last atexit handler"}


def split(tr: dict) -> dict:
    """The whole process's wall and CPU seconds by part (SPLIT): each moment counted once, in the innermost
    import it is in, else in the outermost traced function's category (CATEGORY), else "other"."""
    spans = [s for s in tr["spans"] if s[4] is not None]
    out = {k: [0.0, 0.0] for k in SPLIT}
    out["start"] = [tr["start"][0] - tr["t_spawn"], tr["start"][1]]
    out["exit"] = [tr["end"][0] - tr["atexit"][0], tr["end"][1] - tr["atexit"][1]]
    selfs, cats, stack = [], [], []
    for i, (label, d, w0, c0, w1, c1) in enumerate(spans):
        while stack and spans[stack[-1]][1] >= d:
            stack.pop()
        parent = stack[-1] if stack else None
        if label.startswith("import "):
            cat = "imports"
        elif parent is not None and cats[parent] == "imports":
            cat = "imports"
        elif parent is not None and cats[parent] != "other":
            cat = cats[parent]
        else:
            cat = CATEGORY.get(label, "other")
        cats.append(cat)
        selfs.append([w1 - w0, c1 - c0])
        if parent is not None:
            selfs[parent][0] -= w1 - w0
            selfs[parent][1] -= c1 - c0
        stack.append(i)
    covered = [0.0, 0.0]
    for (w, c), cat in zip(selfs, cats):
        out[cat][0] += w
        out[cat][1] += c
        covered[0] += w
        covered[1] += c
    top = [s for s in spans if s[1] == 0]
    # the moments in no span at all (between the top-level spans) are "other"
    out["other"][0] += (tr["atexit"][0] - tr["start"][0]) - sum(s[4] - s[2] for s in top)
    out["other"][1] += (tr["atexit"][1] - tr["start"][1]) - sum(s[5] - s[3] for s in top)
    # imports in another thread: their own CPU counted as imports, taken off the part the main thread was in
    # at their middle (the process's CPU there held both); no wall (it ran beside)
    for _, _, w0, c0, w1, c1 in tr.get("side", []):
        mid = (w0 + w1) / 2
        inside = [cats[i] for i, sp in enumerate(spans) if sp[2] <= mid < sp[4]]  # the innermost last
        cat = inside[-1] if inside else "other"
        out[cat][1] -= c1 - c0
        out["imports"][1] += c1 - c0
    return {k: tuple(v) for k, v in out.items()}


def split_line(tr: dict) -> str:
    """One line: the split's CPU ms by part, the imports' by package (self CPU, the largest)."""
    parts = split(tr)
    pk = {k.removeprefix("import "): c for k, (w, c) in by_package(tr).items() if k.startswith("import ")}
    big = ", ".join(f"{k} {c:.0f}" for k, c in sorted(pk.items(), key=lambda kv: -kv[1])[:7] if c >= 5)
    return ", ".join(f"{k} {c * 1000:.0f}" + (f" ({big})" if k == "imports" else "") for k, (w, c) in parts.items())


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        return _child(sys.argv[3:])
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--depth", type=int, default=3)
    ap.add_argument("--min-ms", type=float, default=3.0, help="nested spans under this CPU (and 5x it wall) not shown")
    ap.add_argument("--json", help="also write the chosen run's trace here")
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    runs = [run_once(args) for _ in range(a.repeats)]
    tr = min(runs, key=lambda r: r["end"][1])
    print(f"load average {', '.join(f'{x:.1f}' for x in os.getloadavg())}; {a.repeats} run(s), the one with the "
          f"least CPU: {tr['end'][1]:.3f} s CPU, {tr['end'][0] - tr['t_spawn']:.3f} s wall; every run's CPU: "
          + ", ".join(f"{r['end'][1]:.3f}" for r in runs))
    print("\n".join(timeline(tr, a.depth, a.min_ms)))
    print("\nthe split (ms; wall, CPU):")
    for k, (w, c) in split(tr).items():
        print(f"  {w * 1000:8.0f} {c * 1000:8.0f}  {k}: {SPLIT[k]}")
    print("\nself time by package imported and by function (ms; the median of the runs; wall, CPU):")
    keys = sorted({k for r in runs for k in by_package(r)})
    tabs = [by_package(r) for r in runs]
    import statistics

    med = {k: (statistics.median(t.get(k, (0, 0))[0] for t in tabs), statistics.median(t.get(k, (0, 0))[1]
                                                                                        for t in tabs)) for k in keys}
    for k, (w, c) in sorted(med.items(), key=lambda kv: -kv[1][1]):
        if c >= 1 or w >= 5:
            print(f"  {w:8.0f} {c:8.0f}  {k}")
    if a.json:
        Path(a.json).write_text(json.dumps(tr))


if __name__ == "__main__":
    main()

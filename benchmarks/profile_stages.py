"""CPU time (time.process_time, all threads) per pipeline stage, inclusive, over five DSBI pages.

    python benchmarks/profile_stages.py [OUT.json]

The stages' functions are wrapped by a timer where the pipeline calls them (no profiler, whose
overhead distorts the many small calls); one warm-up page first. Prints the CPU per page and
per stage; OUT.json gets the same numbers. Run it with PYTHONPATH set to another checkout to
compare two versions on the same pages.
"""

from __future__ import annotations

import collections
import functools
import importlib
import json
import sys
import time
from pathlib import Path

DSBI = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "dsbi-train"
#: module:function, as the caller imports it (a function imported by name is wrapped in its caller)
FUNCS = """braillecheck.pipeline:detect_dots braillecheck.dots.detect:local_contrast
braillecheck.dots.detect:light_direction braillecheck.dots.detect:matched_candidates
braillecheck.dots.matched:half_responses braillecheck.dots.matched:signed_maxima
braillecheck.dots.matched:fit_templates braillecheck.dots.matched:residual_candidates
braillecheck.dots.matched:template_positions braillecheck.dots.templates:render_model
braillecheck.dots.matched:pits_without_shadow braillecheck.dots.detect:refine_dots
braillecheck.dots.detect:edge_rows braillecheck.dots.detect:merge_close braillecheck.dots.detect:dot_table
braillecheck.pipeline:fit_oriented braillecheck.pipeline:centre_noise braillecheck.pipeline:measure
braillecheck.pipeline:read_gray braillecheck.lattice.orientation:turned_cannot_win braillecheck.lattice.fit:follow
braillecheck.lattice.fit:rigid_labels braillecheck.lattice.orientation:rigid_labels braillecheck.lattice.fit:robust_fit
braillecheck.lattice.fit:fit_bent braillecheck.lattice.fit:line_geometry braillecheck.lattice.fit:add_blocks""".split()
cpu_s: collections.Counter = collections.Counter()
calls: collections.Counter = collections.Counter()


def wrap(module: str, name: str) -> None:
    m = importlib.import_module(module)
    if not hasattr(m, name):
        print(f"not found: {module}.{name}")
        return
    f = getattr(m, name)

    @functools.wraps(f)
    def timed(*a, **k):
        t = time.process_time()
        try:
            return f(*a, **k)
        finally:
            cpu_s[name] += time.process_time() - t
            calls[name] += 1

    setattr(m, name, timed)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1].startswith("-"):  # no option: OUT.json only (a "--help" file was written)
        print(__doc__)
        raise SystemExit(0 if sys.argv[1] in ("-h", "--help") else 2)
    for spec in FUNCS:
        wrap(*spec.split(":"))
    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    names = [x.strip() for x in (DSBI / "train.txt").read_text().splitlines() if x.strip()]
    pages = [names[i] for i in (0, 5, 10, 15, 20)]
    ins = Inspector(dpi=200.0, dot_options=DotOptions(light="top", mode="embossed"))
    ins.inspect(DSBI / pages[0])
    cpu_s.clear()
    calls.clear()
    c = time.process_time()
    for n in pages:
        try:
            ins.inspect(DSBI / n)
        except BrailleCheckError as exc:
            print(f"{n}: {exc}")
    total = (time.process_time() - c) / len(pages)
    print(f"{len(pages)} pages ({', '.join(pages)}): CPU per page {total:.3f} s")
    for k, v in sorted(cpu_s.items(), key=lambda kv: -kv[1]):
        print(f"  {k:22s} {v / len(pages) * 1000:7.0f} ms/page  ({calls[k] // len(pages)} calls)")
    if len(sys.argv) > 1:  # (-h and --help were answered before any work)
        Path(sys.argv[1]).write_text(json.dumps({k: v / len(pages) for k, v in cpu_s.items()} | {"total": total}))


if __name__ == "__main__":
    main()

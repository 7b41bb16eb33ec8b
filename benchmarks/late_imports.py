"""What each module the command imports beside the processing (``lazy_scipy.LATE_MODULES``) costs on top of the
others: the import set's price of leaving one out (issue #17).

    python benchmarks/late_imports.py [--repeats N] [--instructions] [--modules a,b,c]

For each module it runs fresh processes that import numpy and cv2 (the command's main thread has them), then
every other module of the set (with the collector paused, as ``lazy_scipy.preload`` imports them), and times the
module's own import last: CPU ms (``time.process_time``), the median and the least of the repeats, processes of the
modules alternated, and the scipy subpackages in which it loads modules the others did not. A module that another
one imports anyway costs 0 here (scipy.optimize imports scipy.spatial, scipy.sparse, scipy.linalg and scipy.special).

``--instructions`` counts the instructions instead (valgrind's callgrind, one process a set: the whole set against
the set without the module; ~2 minutes a process): on a shared, loaded machine CPU times of the same import move by
tens of ms, instruction counts do not.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys

#: the child: numpy and cv2 first, the others with the collector paused, then the module timed
CHILD = """
import gc, sys, time
import numpy, cv2  # noqa
gc.disable()
others, last = sys.argv[1].split(",") if sys.argv[1] else [], sys.argv[2]
for m in others:
    __import__(m)
before = set(sys.modules)
c = time.process_time()
if last:
    __import__(last)
cpu = time.process_time() - c
new = sorted({".".join(m.split(".")[:2]) for m in set(sys.modules) - before if m.startswith("scipy")})
print(f"{cpu * 1000:.1f} {','.join(new)}")
"""


def late_modules() -> list[str]:
    from braillecheck.lazy_scipy import LATE_MODULES

    return list(LATE_MODULES)


def cpu_ms(others: list[str], last: str) -> tuple[float, str]:
    out = subprocess.run([sys.executable, "-c", CHILD, ",".join(others), last], capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[0]), (out[1] if len(out) > 1 else "")


def instructions(modules: list[str]) -> int:
    """Instructions of a process that imports numpy, cv2 and `modules` (callgrind's "I refs")."""
    done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c",
                           CHILD, ",".join(modules), ""], capture_output=True, text=True)
    m = re.search(r"I\s+refs:\s+([\d,]+)", done.stderr)
    if not m:
        raise SystemExit(f"valgrind printed no instruction count:\n{done.stderr[-1000:]}")
    return int(m.group(1).replace(",", ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--modules", help="comma-separated (default: lazy_scipy.LATE_MODULES)")
    ap.add_argument("--instructions", action="store_true", help="count instructions with valgrind instead")
    a = ap.parse_args()
    mods = a.modules.split(",") if a.modules else late_modules()
    if a.instructions:
        base, whole = instructions([]), instructions(mods)
        print(f"numpy and cv2: {base:,} instructions; + {', '.join(mods)}: {whole - base:,}")
        for m in mods:
            without = instructions([x for x in mods if x != m])
            print(f"  without {m}: {without - base:,} ({100 * (whole - without) / (whole - base):.1f} % of the set "
                  "is its own)")
        return
    runs: dict[str, list[float]] = {m: [] for m in mods}
    brings: dict[str, str] = {}
    for i in range(a.repeats):
        for m in (mods if i % 2 == 0 else mods[::-1]):
            ms, new = cpu_ms([x for x in mods if x != m], m)
            runs[m].append(ms)
            brings[m] = new
    print(f"CPU ms of each import on top of the others ({a.repeats} processes each, alternated):")
    for m in mods:
        print(f"  {m:16s} median {statistics.median(runs[m]):6.1f}  least {min(runs[m]):6.1f}  "
              f"new modules in {brings[m] or 'no scipy subpackage'}")


if __name__ == "__main__":
    main()

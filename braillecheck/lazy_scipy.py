"""The scipy functions an inspection needs only once its processing is under way, imported on their first call,
or in a thread beside the processing (:func:`preload`, issue #17).

scipy.ndimage (it loads scipy.special and rewrites its functions' docstrings), scipy.spatial (the KD-tree; it
loads scipy.linalg and scipy.spatial.transform), scipy.sparse.csgraph and scipy.optimize (``least_squares``;
it loads scipy.fft through its linear programming) are about a third of an inspection's imports; the
processing first needs scipy.ndimage some 0.1 s after it starts (the sheet's mask), the KD-tree at 0.25 s
(the dots' peaks), ``least_squares`` after the dots (the lattice fit). The command imports them in a thread
while the image is read, rectified and filtered (OpenCV and numpy, which release the GIL): on the sessions' 2-core
machine, 3 MP view, six alternated runs each under SCHED_FIFO, these imports and the processing took 930 ms
wall median (882 min) one after the other and 838 (806) with the imports in a thread, 816 (786) with the GIL's
switch interval shortened meanwhile; CPU 1150 -> 1197 / 1174 ms median (the threads' handovers of the GIL).
(These without scipy.ndimage, which was added after: the pipeline's modules' import 379-424 -> 174-191 ms wall.)

The names here call scipy's own functions (imported on the first call; a module that is being imported by the
preload thread is waited for by Python's import lock): the same results, bit for bit."""

from __future__ import annotations

import importlib
import sys

#: imported by :func:`preload`, in this order (the order the processing first needs them; pandas, which the
#: pipeline's modules import on first use (``lazy_pandas``), at the end of the dots stage: in the thread, not on
#: the main thread before the processing; 3 MP camera view, alternated runs under SCHED_FIFO, 8, 8 and 12 each:
#: 1.649 -> 1.621, 1.585 -> 1.526, 1.888 -> 1.695 s wall median, CPU the same within the spread, issue #17).
#: scipy.sparse.csgraph is not among them: a camera view and an interpoint scan never call it (a DSBI page does,
#: in the lattice's blocks and the edge rows: imported there on the first call, ~10-20 ms of CPU)
LATE_MODULES = ("scipy.ndimage", "scipy.spatial", "pandas", "scipy.optimize")

#: the GIL's switch interval while :func:`preload`'s thread imports (Python's default: 0.005 s)
SWITCH_S = 0.0005

_preload: dict = {}


def _late(module: str, name: str):
    """`module`'s function `name`, imported on its first call (a call after that finds the module loaded)."""

    def call(*args, **kwargs):
        return getattr(importlib.import_module(module), name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"scipy's ``{module}.{name}``, imported on the first call."
    return call


map_coordinates = _late("scipy.ndimage", "map_coordinates")
binary_fill_holes = _late("scipy.ndimage", "binary_fill_holes")
distance_transform_edt = _late("scipy.ndimage", "distance_transform_edt")
cKDTree = _late("scipy.spatial", "cKDTree")  # noqa: N816 (scipy's name)
coo_matrix = _late("scipy.sparse", "coo_matrix")
csr_matrix = _late("scipy.sparse", "csr_matrix")
connected_components = _late("scipy.sparse.csgraph", "connected_components")
least_squares = _late("scipy.optimize", "least_squares")


def csr_matvec():
    """scipy's CSR matrix-vector product, the routine ``csr_matrix @ vector`` calls (scipy >= 1.10), or None
    (another scipy: the public product gives the same numbers)."""
    try:
        from scipy.sparse._sparsetools import csr_matvec as product
    except ImportError:  # pragma: no cover - another scipy
        return None
    return product


def settled() -> None:
    """Wait for :func:`preload`'s imports to end, if they run. Called before importing, on the processing's thread,
    a package that imports scipy's modules in its own order (scikit-image, scipy.signal, scipy.fft): two threads
    importing overlapping modules in different orders are a cycle of import locks, which Python breaks by handing
    one of them a partially initialised module (session 20's sweep: a single cell on a 300 dpi scan, read by the
    threshold detector, failed 3 of 11 runs with "cannot import name 'euclidean' from partially initialized module
    'scipy.spatial.distance'"). A function-level import of one of :data:`LATE_MODULES` needs no wait (the
    processing's thread holds no other import lock then: it waits for the module's own)."""
    thread = _preload.get("thread")
    if thread is not None and thread.is_alive():
        thread.join()


def preload(collect_after: bool = True, freeze: bool = False, then=None) -> None:
    """Import :data:`LATE_MODULES` in a daemon thread (once per process); returns at once. An import that
    fails there fails again, with its message, where the processing imports it. The garbage collector is
    paused while they load (for the whole process: the collector is one), and enabled again after when it
    was (`collect_after`); `freeze`: what is tracked then is frozen first (``gc.freeze``, as the program does
    after its other imports, ``cli._loading``: the modules' ~20,000 objects were else traversed by the next
    collections of the young generations, 10-15 ms of CPU). `then`: a function called after, in the same
    thread (its errors ignored: it only warms what the processing looks up again)."""
    if _preload:
        return
    import threading

    def load():
        import gc
        import time

        t, c = time.perf_counter(), time.thread_time()
        # the collector paused while they load, as the command's other imports (cli._loading): their objects
        # would set off collections that free nothing, over the processing's objects too
        was = gc.isenabled() if collect_after else False
        gc.disable()
        try:
            for name in LATE_MODULES:
                try:
                    importlib.import_module(name)
                except Exception:  # noqa: BLE001 - said where the processing imports it
                    pass
            if then is not None:
                try:
                    then()
                except Exception:  # noqa: BLE001 - looked up again, where it is needed
                    pass
        finally:
            if was:
                if freeze:
                    gc.freeze()
                gc.enable()
            if sys.getswitchinterval() == SWITCH_S:
                sys.setswitchinterval(interval)
        _preload.update(wall_s=time.perf_counter() - t, thread_cpu_s=time.thread_time() - c)

    # the GIL handed over every 0.5 ms instead of 5 while they load: the processing's thread, back from OpenCV
    # or numpy, waits less for it (3 MP view, six alternated runs each under SCHED_FIFO: 838 -> 816 ms wall
    # median, 806 -> 786 min; CPU the same within the spread)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_S)
    _preload["thread"] = threading.Thread(target=load, name="preload", daemon=True)
    _preload["thread"].start()

"""One function run in a second thread while the caller goes on: independent parts of an inspection on two cores.

OpenCV and numpy's array operations let go of the interpreter's lock, so a stage made of them (the
straight lines of a page, the dots' centre noise) runs beside the caller's Python-heavy work (the
dot fit, the lattice) on a second core. A plain thread, joined by :meth:`Background.result`: no
pool whose idle thread outlives the inspection (the command's fast exit waits for none).
"""

from __future__ import annotations

import threading


class Background:
    """``fn(*args, **kwargs)`` started in a thread of its own; :meth:`result` waits for it and returns its value
    (or raises its exception)."""

    def __init__(self, fn, *args, **kwargs):
        self._value = self._error = None

        def run():
            try:
                self._value = fn(*args, **kwargs)
            except BaseException as exc:  # (handed to the caller by result)
                self._error = exc

        self._thread = threading.Thread(target=run, name=f"braillecheck-{getattr(fn, '__name__', 'job')}")
        self._thread.start()

    def result(self):
        """The function's value, once it has returned; its exception, raised here, if it raised one."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value


class Forked:
    """``fn(*args, **kwargs)`` run in a forked child process, its value (pickled) read back by :meth:`result`; the
    dicts in `filled` (which `fn` fills) get the child's contents there.

    For a stage whose per-dot numpy calls hold the interpreter's lock (the dots' centre noise): in a thread it runs
    no faster beside the lattice's Python than after it (the two take turns at the lock; benchmarks/README.md,
    "Session 20, a DSBI page"), in a process of its own it runs on the second core at its own speed ("Session 22, a
    DSBI page"). The child shares the parent's memory copy-on-write (nothing is copied to start it) and leaves by
    ``os._exit`` (no exit handlers, no buffers flushed twice). Use :func:`beside`, which forks only where it is safe.
    """

    def __init__(self, fn, *args, filled: tuple = (), **kwargs):
        import os

        import warnings

        self._filled = filled
        self._read, write = os.pipe()
        try:
            with warnings.catch_warnings():  # (Python 3.12's note on OpenCV's idle threads: they hold no lock here)
                warnings.simplefilter("ignore", DeprecationWarning)
                self._pid = os.fork()
        except OSError:
            os.close(self._read)
            os.close(write)
            raise
        if self._pid == 0:  # the child: run, send (value, filled dicts) or the exception, leave
            code = 0
            try:
                os.close(self._read)
                import pickle

                try:
                    out = pickle.dumps((True, fn(*args, **kwargs), [dict(d) for d in filled]), protocol=-1)
                except BaseException as exc:  # (handed to the parent by result)
                    out = pickle.dumps((False, exc, []), protocol=-1)
                with os.fdopen(write, "wb") as f:
                    f.write(out)
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        os.close(write)
        self._reaped = False

    def __del__(self):  # never asked (the inspection failed before the join): the child stopped and reaped, no zombie
        import os

        if getattr(self, "_pid", 0) and not self._reaped:
            self._reaped = True
            os.close(self._read)  # (a child still writing gets a broken pipe and leaves)
            os.waitpid(self._pid, 0)

    def result(self):
        """The function's value, once the child has sent it; its exception, raised here, if it raised one."""
        import os
        import pickle

        self._reaped = True
        with os.fdopen(self._read, "rb") as f:
            data = f.read()
        os.waitpid(self._pid, 0)
        if not data:  # the child died without a word (killed, out of memory): said, not hidden
            raise RuntimeError("the centre noise's child process ended without a result (killed, or out of memory?); "
                               "run again, or set BRAILLECHECK_NO_FORK=1 to measure it in a thread")
        ok, value, filled = pickle.loads(data)
        if not ok:
            raise value
        for d, new in zip(self._filled, filled):
            d.clear()
            d.update(new)
        return value


def can_fork() -> bool:
    """Whether :class:`Forked` may run now: Linux (fork is the default start there and OpenCV's thread pool starts
    again in the child), OpenCV on two threads or more (a batch's worker processes, set to one, are the parallelism
    already), no other Python thread alive (a lock it holds, an import under way, would stay held in the child), and
    not turned off by ``BRAILLECHECK_NO_FORK``."""
    import os
    import sys

    if not sys.platform.startswith("linux") or not hasattr(os, "fork") or os.environ.get("BRAILLECHECK_NO_FORK"):
        return False
    import cv2

    return cv2.getNumThreads() >= 2 and threading.active_count() == 1


def beside(fn, *args, filled: tuple = (), **kwargs):
    """``fn`` started beside the caller: in a forked process where :func:`can_fork`, else in a thread
    (:class:`Background`); either has ``result()``."""
    if can_fork():
        try:
            return Forked(fn, *args, filled=filled, **kwargs)
        except OSError:  # (no process to be had: the thread gives the same values)
            pass
    return Background(fn, *args, **kwargs)

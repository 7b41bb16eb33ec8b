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

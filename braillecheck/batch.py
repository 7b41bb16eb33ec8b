"""Inspecting many sheets: one sub-folder per sheet, a combined CSV, batch.json, progress.

Every input is accounted for. Each sheet gets a unique id derived from its path
(:mod:`braillecheck.sheet_id`) and ends in one of four states: ``pass``, ``fail``,
``error`` (could not be inspected; ``reason`` says why) or ``not_inspected`` (the
batch was interrupted first). ``batch.json``, the combined ``violations.csv`` and
the report list every input with its path and state; the exit code is the worst
sheet's (0 pass, 1 fail or a blank sheet, 2 unreadable input, 3 internal error).

A sheet's folder is complete or absent: its files are written into a hidden
temporary folder next to it (``.ID.partial-*``), which the main process renames to
``ID`` once everything is there. Ctrl-C (SIGINT) stops the batch at once: the sheet
being inspected is abandoned (its temporary folder removed), worker processes are
terminated, and nothing is renamed after the interrupt, so the folders that exist
are exactly the sheets batch.json lists as done.

Sheets run in this process (``jobs=1``), in worker processes (``jobs>1``) or on a
Dask distributed cluster (``dask=ADDRESS``; the workers must see the output folder).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import threading
import time
import traceback
import uuid
from pathlib import Path

import pandas as pd

from .errors import BrailleCheckError
from .options import InspectSettings
from .sheet_id import sheet_ids

STATES = ("pass", "fail", "error", "not_inspected")

_worker: dict = {}


def _init(settings: InspectSettings, worker: bool = False, inspector=None):
    """Set up this process's Inspector (`inspector`: one already built from `settings`)."""
    if worker:  # one OpenCV thread per worker process: the processes are the parallelism
        import cv2

        cv2.setNumThreads(1)
        # Ctrl-C in a terminal reaches the whole process group: the main process decides what to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker["inspector"] = inspector if inspector is not None else settings.inspector()
    _worker["settings"] = settings


def _partial_dir(out: Path, sheet_id: str) -> Path:
    return Path(out) / f".{sheet_id}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def _inspect_one(path: str, sheet_id: str, out: str, meta: dict | None = None, debug: bool = False) -> dict:
    """Inspect one sheet into a temporary folder; returns its record (``tmp``: the folder to rename)."""
    from .output import write_result

    ins = _worker["inspector"]
    t0 = time.perf_counter()
    rec = {"id": sheet_id, "path": path, "reason": ""}
    tmp = _partial_dir(Path(out), sheet_id)
    res = None
    try:
        res = ins.inspect(path, name=sheet_id)
        write_result(res, tmp, meta={**(meta or {}), "input": path, "sheet_id": sheet_id})
    except BrailleCheckError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        rec.update(state="error", exit_code=exc.exit_code, reason=_naming(str(exc), path, sheet_id),
                   seconds=time.perf_counter() - t0)
        if res is not None:  # inspected, but its results could not be written (a full disk): an earlier result
            rec["write_failed"] = True  # of this sheet stays, as the last one that was written whole
        if debug:
            rec["traceback"] = traceback.format_exc()
        return rec
    except Exception as exc:  # a bug: the batch goes on, the sheet is reported with what happened
        shutil.rmtree(tmp, ignore_errors=True)
        rec.update(state="error", exit_code=3, reason=f"internal error: {type(exc).__name__}: {exc}",
                   seconds=time.perf_counter() - t0, traceback=traceback.format_exc())
        return rec
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    rec.update(state="pass" if res.passed else "fail", exit_code=0 if res.passed else 1, tmp=str(tmp),
               dots=int(len(res.dots)), violations=int(len(res.violations)),
               findings=int(res.summary.get("counts", {}).get("findings", 0)), seconds=time.perf_counter() - t0,
               warnings=_user_warnings(res.summary))
    return rec


def _naming(reason: str, path: str, sheet_id: str) -> str:
    """A sheet's error as the user looks for it: led by the input's path (not its sheet id)."""
    if reason.startswith(f"{sheet_id}: "):
        reason = reason[len(sheet_id) + 2:]
    return reason if reason.startswith(str(path)) else f"{path}: {reason}"


def _user_warnings(summary):
    from .pipeline import user_warnings

    return user_warnings(summary)


def _dask_one(path, sheet_id, out, meta, debug, settings, stop_file):
    """A Dask task: the Inspector is built once per worker (per settings) and kept. A task that finishes
    after the batch was interrupted (`stop_file` exists) removes its own temporary folder."""
    key = repr(settings)
    if _worker.get("key") != key:
        _init(settings)
        _worker["key"] = key
    rec = _inspect_one(path, sheet_id, out, meta, debug)
    if rec.get("tmp") and Path(stop_file).exists():
        shutil.rmtree(rec.pop("tmp"), ignore_errors=True)
    return rec


def _commit(rec: dict, out: Path) -> None:
    """Rename a finished sheet's temporary folder to its final name (replacing an older result)."""
    tmp = rec.pop("tmp", None)
    final = out / rec["id"]
    if not tmp:
        if rec.get("state") == "error" and not rec.get("write_failed") and final.is_dir():
            # the sheet could not be inspected: an earlier run's result would pass for this one's
            stale = out / f".{rec['id']}.old-{uuid.uuid4().hex[:8]}"
            with contextlib.suppress(OSError):
                os.replace(final, stale)
                shutil.rmtree(stale, ignore_errors=True)
                rec["reason"] += f" (the earlier result in {final} was removed)"
        return
    old = None
    try:
        if final.exists():
            old = out / f".{rec['id']}.old-{uuid.uuid4().hex[:8]}"
            os.replace(final, old)
        os.replace(tmp, final)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and not final.exists():
            os.replace(old, final)
            old = None
        rec.update(state="error", exit_code=2, reason=f"{final}: cannot write ({exc.strerror or exc})")
        return
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    rec["outdir"] = str(final)


class _Sigint:
    """SIGINT raises KeyboardInterrupt, except inside `critical()` (a rename and its record), where it
    is held until the block ends."""

    def __init__(self):
        self.hit = False
        self.depth = 0
        self.old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False

    def _handler(self, signum, frame):
        self.hit = True
        if not self.depth:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if self.hit:
            raise KeyboardInterrupt


def _remove_partials(out: Path, ids) -> None:
    if not out.is_dir():
        return
    ids = set(ids)
    for p in out.iterdir():
        if p.name.startswith(".") and ".partial-" in p.name and p.name[1:].split(".partial-")[0] in ids:
            shutil.rmtree(p, ignore_errors=True)


def _fmt_line(rec: dict) -> str:
    t = f"{rec.get('seconds', 0):.1f} s"
    if rec["state"] == "error":
        return f"ERROR {rec['path']}: {rec['reason']} ({t})"
    return (f"{rec['state'].upper()}  {rec['path']}  {t}  ({rec['dots']} dots, {rec['violations']} violations, "
            f"{rec['findings']} findings) -> {rec['outdir']}")


def run_batch(paths, settings: InspectSettings, out: Path, *, jobs: int = 1, report=None, progress=None, echo=print,
              err=None, debug: bool = False, meta: dict | None = None, dask: str | None = None,
              pdf=None) -> int:
    """Inspect every sheet and write the per-sheet folders, batch.json, the combined CSV and the report.

    Parameters
    ----------
    paths : list of Path
        Sheet images.
    settings : InspectSettings
        The Inspector's settings (validated once, before any work: bad calibration or profile raise).
    out : Path
        Output folder: one sub-folder per sheet, named by its id.
    jobs : int
        Worker processes (1: inspect in this process).
    report, pdf : Path, optional
        HTML (and PDF) report to write at the end (also after an interrupt).
    progress : callable, optional
        Returns a rich Progress (a context manager); None for no bar.
    echo, err : callable
        Where a finished sheet's line (stdout) and a failed sheet's message (stderr) go.
    debug : bool
        Also print the traceback of a sheet that could not be inspected.
    meta : dict, optional
        Job, operator and the like: written into every summary.json and the report.
    dask : str, optional
        Address of a Dask distributed scheduler to run the sheets on.

    Returns
    -------
    int
        The exit code of the worst sheet (0 all pass). Raises KeyboardInterrupt after writing
        batch.json and the report when interrupted.
    """
    err = err or echo
    # validate the shared settings once, before any work (bad calibration or profile: exit 2); in this
    # process the same Inspector inspects (its calibration read once, its rectification maps kept)
    inspector = settings.inspector()
    out = Path(out)
    paths = [Path(p) for p in paths]
    ids = sheet_ids(paths)
    meta = dict(meta or {})
    records = [{"id": i, "path": str(p), "state": "not_inspected", "exit_code": None, "reason": "batch interrupted"}
               for i, p in zip(ids, paths)]
    interrupted = False
    t_start = time.perf_counter()
    created = [q for q in [out, *out.parents] if not q.exists()]  # the folders this run makes, deepest first
    with contextlib.suppress(OSError):
        out.mkdir(parents=True, exist_ok=True)
    ctx = progress() if progress else None
    task = None
    sig = _Sigint()

    def finished(i, rec):
        with sig.critical():
            _commit(rec, out)
            records[i] = rec
            if rec["state"] == "error":
                err(f"braillecheck: error: {rec['reason']}")
                if rec.get("traceback") and debug:
                    err(rec["traceback"].rstrip())
            else:
                echo(_fmt_line(rec))
                for w in rec.get("warnings", []):
                    err(f"braillecheck: warning: {rec['path']}: {w}")
            if ctx is not None:
                ctx.update(task, advance=1, item=Path(rec["path"]).name)

    try:
        with sig:
            if ctx is not None:
                ctx.__enter__()
                task = ctx.add_task("inspecting", total=len(paths), item="")
            try:
                if dask:
                    _run_dask(dask, paths, ids, out, meta, debug, settings, finished)
                elif jobs == 1 or len(paths) == 1:
                    _init(settings, inspector=inspector)
                    for i, (p, sid) in enumerate(zip(paths, ids)):
                        finished(i, _inspect_one(str(p), sid, str(out), meta, debug))
                else:
                    _run_pool(jobs, paths, ids, out, meta, debug, settings, finished)
            except KeyboardInterrupt:
                interrupted = True
                _remove_partials(out, ids)
                n_done = sum(r["state"] != "not_inspected" for r in records)
                echo(f"stopped: {n_done} of {len(paths)} sheet(s) done, {len(paths) - n_done} not inspected "
                     f"(interrupted after {time.perf_counter() - t_start:.1f} s)")
    finally:
        if ctx is not None:
            ctx.__exit__(None, None, None)
    _remove_partials(out, ids)
    counts = {s: sum(r["state"] == s for r in records) for s in STATES}
    if len(paths) > 1 or interrupted:
        echo(f"{len(paths)} sheet(s): {counts['pass']} pass, {counts['fail']} fail, {counts['error']} could not be "
             f"inspected" + (f", {counts['not_inspected']} not inspected (interrupted)" if interrupted else ""))
    batch = {"interrupted": interrupted, "counts": counts, "meta": meta, "settings": _settings_json(settings),
             "sheets": records}
    # batch.json and the combined CSV for every run (one left by an earlier run would describe another run),
    # except a single input that could not be inspected into an --out folder this run made: that writes nothing
    if (len(paths) > 1 or interrupted or any(r["state"] in ("pass", "fail") for r in records)
            or not (created or records[0].get("write_failed"))):
        from .fileio import json_text, write_csv, write_text

        write_text(out / "batch.json", json_text(batch) + "\n")
        write_csv(out / "violations.csv", combined_violations(records))
    from .sheet_id import sheet_folders

    others = [q.name for q in sheet_folders(out) if q.name not in ids] if out.is_dir() else []
    if others:  # said: `report OUT` shows them beside this run's sheets
        err(f"braillecheck: note: {out} also holds {len(others)} sheet folder(s) of earlier runs, not part of this "
            f"one: {', '.join(others[:5])}{' ...' if len(others) > 5 else ''}; `braillecheck report {out}` includes "
            f"them")
    for q in created:  # the folders this run made and left empty: removed, not left behind
        try:
            q.rmdir()
        except OSError:
            break
    if report or pdf:
        from .report import write_report

        write_report(records, report, None, meta=meta, interrupted=interrupted, pdf_path=pdf)
        if report:
            echo(f"report: {report}")
        if pdf:
            echo(f"PDF: {pdf}")
    if interrupted:
        raise KeyboardInterrupt
    return max(int(r["exit_code"] or 0) for r in records) if records else 2


def _settings_json(settings: InspectSettings) -> dict:
    import dataclasses

    out = {}
    for f in dataclasses.fields(settings):
        v = getattr(settings, f.name)
        out[f.name] = dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v
    return out


def _run_pool(jobs, paths, ids, out, meta, debug, settings, finished):
    import multiprocessing as mp

    pool = mp.get_context("spawn").Pool(min(jobs, len(paths)), initializer=_init, initargs=(settings, True))
    index = {sid: i for i, sid in enumerate(ids)}
    try:
        results = [pool.apply_async(_inspect_one, (str(p), sid, str(out), meta, debug)) for p, sid in zip(paths, ids)]
        pending = set(range(len(results)))
        while pending:
            for i in sorted(pending):
                if results[i].ready():
                    pending.discard(i)
                    rec = results[i].get()
                    finished(index[rec["id"]], rec)
            if pending:
                results[min(pending)].wait(0.05)
        pool.close()
    except BaseException:
        pool.terminate()  # SIGTERM to every worker: nothing they were writing gets renamed
        raise
    finally:
        pool.join()


def _run_dask(address, paths, ids, out, meta, debug, settings, finished):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise BrailleCheckError("--dask needs the dask extra: pip install 'braillecheck[dask]'") from None
    index = {sid: i for i, sid in enumerate(ids)}
    try:
        client = address if hasattr(address, "submit") else Client(address, timeout="5s")
    except (OSError, TimeoutError) as exc:
        raise BrailleCheckError(f"--dask {address}: cannot reach the scheduler ({exc})") from None
    own = client is not address
    stop = out.absolute() / f".interrupted-{uuid.uuid4().hex[:8]}"
    futures = [client.submit(_dask_one, str(p), sid, str(out.absolute()), meta, debug, settings, str(stop),
                             pure=False, key=f"braillecheck-{sid}-{uuid.uuid4().hex[:8]}")
               for p, sid in zip(paths, ids)]
    try:
        for fut in as_completed(futures):
            rec = fut.result()
            finished(index[rec["id"]], rec)
    except BaseException:
        # tasks not started are cancelled; one already running cannot be stopped from here, and removes
        # its own temporary folder when it sees the stop file (nothing of it is ever renamed)
        stop.touch()
        client.cancel(futures)
        raise
    finally:
        if own:
            client.close()


def combined_violations(records) -> pd.DataFrame:
    """One table of every input: each violation with its sheet id, path and state, and one row (no
    kind) for a sheet with no violations, one that could not be inspected, or one not inspected."""
    frames = []
    for r in records:
        head = {"sheet": r["id"], "path": r["path"], "state": r["state"],
                "reason": r.get("reason", "") if r["state"] in ("error", "not_inspected") else ""}
        v = None
        if r.get("outdir") and (Path(r["outdir"]) / "violations.csv").is_file():
            v = pd.read_csv(Path(r["outdir"]) / "violations.csv")
        if v is None or v.empty:
            frames.append(pd.DataFrame([head]))
        else:
            for i, (k, val) in enumerate(head.items()):
                v.insert(i, k, val)
            frames.append(v)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["sheet", "path", "state"])

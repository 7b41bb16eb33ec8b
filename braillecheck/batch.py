"""Inspecting many sheets: one sub-folder per sheet, a combined CSV, batch.json, progress.

Every input is accounted for. Each sheet gets a unique id derived from its path
(:mod:`braillecheck.sheet_id`) and ends in one of five states: ``pass``, ``fail``,
``incomplete`` (no violation in what was read, lattice sites not read: :mod:`braillecheck.unread`),
``error`` (could not be inspected; ``reason`` says why) or ``not_inspected`` (the
batch was interrupted first). ``batch.json``, the combined ``violations.csv`` and
the report list every input with its path and state; the exit code is the worst
sheet's (0 pass, 1 fail, incomplete or a blank sheet, 2 unreadable input, 3 internal error).

A sheet's folder is complete or absent: its files are written into a hidden
temporary folder next to it (``.ID.partial-*``), which the main process renames to
``ID`` once everything is there. Ctrl-C (SIGINT) stops the batch at once: the sheet
being inspected is abandoned (its temporary folder removed), worker processes are
terminated, and nothing is renamed after the interrupt, so the folders that exist
are exactly the sheets batch.json lists as done.

Sheets run in this process (``jobs=1``), in worker processes (``jobs>1``) or on a
Dask distributed cluster (``dask=ADDRESS``; the workers must see the output folder).

With the light auto, a sheet with one kind of dot has its light's sign guessed; on a fixed rig
(a scanner, a camera on a stand: the light on the same side of every image) the batch's sheets
that decided theirs lend their light, and such a sheet is inspected a second time with it, its
folder replaced the same way (:mod:`braillecheck.shared_light`). Its lines are said once that is
settled, after the first pass.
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

from .errors import BrailleCheckError
from .lazy_pandas import pd
from .options import InspectSettings
from .sheet_id import sheet_ids
from .words import counted  # ("1 violation", "2 violations": review 9)

STATES = ("pass", "fail", "incomplete", "error", "not_inspected")
#: the states of a sheet inspected (its folder holds its results): `incomplete`, no violation in what was read but
#: lattice sites that could not be read (summary.json `incomplete`, braillecheck.unread)
INSPECTED = ("pass", "fail", "incomplete")

_worker: dict = {}


def _init(settings: InspectSettings, worker: bool = False, inspector=None):
    """Set up this process's Inspector (`inspector`: one already built from `settings`)."""
    if worker:  # one OpenCV thread per worker process: the processes are the parallelism
        import cv2

        cv2.setNumThreads(1)
        # Ctrl-C in a terminal reaches the whole process group: the main process decides what to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # (ignored from the start already: _new_pool)
    _worker["inspector"] = inspector if inspector is not None else settings.inspector()
    _worker["settings"] = settings


def _new_pool(n: int, settings: InspectSettings):
    """`n` worker processes (spawned), each set up by :func:`_init`, with SIGINT ignored from their start.

    Ctrl-C in a terminal reaches the whole process group. A worker still importing (pandas, the pipeline:
    a second or more) died of it, and the pool then hung in join() (a new user, 1 of 6 tries: 11 min,
    nothing written). An ignored signal stays ignored across exec, and Python starts with it so; the
    main process decides what to do."""
    import multiprocessing as mp

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return mp.get_context("spawn").Pool(n, initializer=_init, initargs=(settings, True))
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


#: how the detector's warning about a guessed light sign starts (braillecheck.dots.detect, .sign)
WEAK_SIGN = "the light's sign is a guess"


def _partial_dir(out: Path, sheet_id: str) -> Path:
    return Path(out) / f".{sheet_id}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def _inspect_one(path: str, sheet_id: str, out: str, meta: dict | None = None, debug: bool = False,
                 light: str | None = None, borrowed: dict | None = None) -> dict:
    """Inspect one sheet into a temporary folder; returns its record (``tmp``: the folder to rename).

    `light`: inspect with this light instead of the settings' (a light `borrowed` from the batch:
    its ``shared_light`` entry, written into the summary, :mod:`braillecheck.shared_light`)."""
    from .output import write_result
    from .shared_light import light_record, mark_borrowed

    ins = _worker["inspector"]
    if light is not None:
        ins = ins.with_light(light)
    t0 = time.perf_counter()
    rec = {"id": sheet_id, "path": path, "reason": ""}
    tmp = _partial_dir(Path(out), sheet_id)
    res = None
    try:
        res = ins.inspect(path, name=sheet_id)
        if borrowed is not None:
            mark_borrowed(res.summary, borrowed)
        if _cli_words():
            from .flags import summary_as_flags

            summary_as_flags(res.summary)
        identity = _identity(path, res.summary.get("input_sha256"))  # the bytes inspected, where the read said
        write_result(res, tmp, meta={**(meta or {}), "input": path, "sheet_id": sheet_id, **identity})
    except BrailleCheckError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        rec.update(state="error", exit_code=exc.exit_code, reason=_naming(str(exc), path, sheet_id),
                   seconds=time.perf_counter() - t0, light=light_record(getattr(exc, "detection", None)))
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
    state = res.summary.get("verdict") or ("pass" if res.passed else "fail")
    rec.update(state=state, exit_code=0 if res.passed else 1, tmp=str(tmp),
               dots=int(len(res.dots)), violations=int(len(res.violations)),
               findings=int(res.summary.get("counts", {}).get("findings", 0)), seconds=time.perf_counter() - t0,
               warnings=_user_warnings(res.summary), light=light_record(res.summary.get("detection")),
               # --px-per-mm auto: pitches relative to the standard's lattice, sizes not measured (said on the line)
               sizes_measured=(res.summary.get("scale") or {}).get("mode") != "auto",
               # --expect: the job's dots beyond the view's edge, not checked (said on the line)
               unchecked_dots=int(((res.summary.get("content") or {}).get("outside_view") or {}).get("dots", 0)),
               # without --expect: the braille runs to the image's edge, the rest of the page not inspected (said too)
               edge_lines=_edge_lines(res.summary),
               # dots whose base diameter could not be measured (a clipped glare): not checked, said on the line too
               # (new user 24: a PASS with 43 of them said it on stderr and summary.json only)
               unmeasured_diameters=int((res.summary.get("counts") or {}).get("diameters_not_measured", 0) or 0),
               # lattice sites not read (a clipped glare, paper at black): said on the line, state `incomplete`
               unread_sites=int((res.summary.get("incomplete") or {}).get("unread_sites", 0)),
               # a scan's scale given as a number that the scale check doubts: the violations measured at it (said)
               scale_doubtful=bool((res.summary.get("scale_check") or {}).get("doubtful")),
               identity=identity)  # for _commit's other-image check (not kept in the record)
    return rec


def _cli_words() -> bool:
    """Whether this process's messages are written in the command line's words (InspectSettings.messages)."""
    settings = _worker.get("settings")
    return getattr(settings, "messages", "library") == "cli"


def _naming(reason: str, path: str, sheet_id: str) -> str:
    """A sheet's error as the user looks for it: led by the input's path (not its sheet id)."""
    if reason.startswith(f"{sheet_id}: "):
        reason = reason[len(sheet_id) + 2:]
    if _cli_words():
        from .flags import as_flags

        reason = as_flags(reason)
    return reason if reason.startswith(str(path)) else f"{path}: {reason}"


def _user_warnings(summary):
    from .pipeline import user_warnings

    return user_warnings(summary)


def _dask_one(path, sheet_id, out, meta, debug, settings, stop_file, light=None, borrowed=None):
    """A Dask task: the Inspector is built once per worker (per settings) and kept. A task that finishes
    after the batch was interrupted (`stop_file` exists) removes its own temporary folder."""
    key = repr(settings)
    if _worker.get("key") != key:
        _init(settings)
        _worker["key"] = key
    rec = _inspect_one(path, sheet_id, out, meta, debug, light, borrowed)
    if rec.get("tmp") and Path(stop_file).exists():
        shutil.rmtree(rec.pop("tmp"), ignore_errors=True)
    return rec


def _identity(path, sha256: str | None = None) -> dict:
    """What tells an input image from another of the same name: its absolute path and its content's
    SHA-256 (summary.json ``input_path``, ``input_sha256``); {} where the file cannot be read.

    `sha256`: the digest of the bytes the inspection decoded (``summary["input_sha256"]``), so that a
    scanner rewriting the file meanwhile does not give the result another image's identity; without
    it (several images of one sheet, an image given as an array) the file is hashed now."""
    import hashlib

    try:
        p = Path(path)
        digest = sha256 or hashlib.sha256(p.read_bytes()).hexdigest()
        return {"input_path": str(p.resolve()), "input_sha256": digest}
    except OSError:
        return {}


def _other_input(folder: Path, path: str | None, now: dict | None = None) -> str:
    """The input of the result in `folder` when it is another image than `path` ('' when the same, or none).

    The same content is the same image, wherever it lies; other content is another image, also at the
    same path (a scanner that writes scan001.png every day). A result written before the content was
    kept is compared by its absolute path (``input_path``), or else its input as typed."""
    import json

    if not path:
        return ""
    try:
        prev = json.loads((Path(folder) / "summary.json").read_text())
        typed = prev.get("input")
    except (OSError, ValueError, AttributeError):
        return ""
    if not typed:
        return ""
    now = _identity(path) if now is None else now  # the input's identity as inspected, where known
    if prev.get("input_sha256") and now.get("input_sha256"):
        if prev["input_sha256"] == now["input_sha256"]:
            return ""
        return f"{typed}, since changed" if prev.get("input_path") == now.get("input_path") else str(typed)
    try:
        same = Path(prev.get("input_path") or typed).resolve() == Path(path).resolve()
    except OSError:
        same = str(typed) == str(path)
    return "" if same else str(typed)


def _commit(rec: dict, out: Path, earlier: str | None = None) -> None:
    """Rename a finished sheet's temporary folder to its final name (replacing an older result).

    `earlier`: what an older result in the folder was, for the note when it is removed ('' says
    nothing: this run's own first reading, which the record replaces)."""
    tmp = rec.pop("tmp", None)
    identity = rec.pop("identity", None)
    final = out / rec["id"]
    if not tmp:
        if rec.get("state") != "error" or rec.get("write_failed") or not final.is_dir():
            return
        if earlier is None:
            # the sheet could not be inspected: an earlier run's result is kept as it was (new user 23: a failed
            # re-run, a wrong option, removed it), named as not this run's (batch.json lists the error, so the
            # report shows this run's failure, not the earlier result)
            if (final / "summary.json").is_file():
                other = _other_input(final, rec.get("path"))
                rec["earlier_outdir"] = str(final)
                rec["reason"] += (f" ({final} holds an earlier run's result "
                                  + (f"of another image ({other})" if other else "of this image")
                                  + f", kept as it was (not this run's): `braillecheck report {final}` shows it)")
        elif earlier:  # (this run's own first reading, which the error record replaces)
            stale = out / f".{rec['id']}.old-{uuid.uuid4().hex[:8]}"
            with contextlib.suppress(OSError):
                os.replace(final, stale)
                shutil.rmtree(stale, ignore_errors=True)
                rec["reason"] += f" ({earlier} in {final} was removed)"
        return
    old = None
    other = _other_input(final, rec.get("path"), identity) if earlier is None else None
    if other:  # scanners name their files scan001.png every day: one folder's result of another image
        replaced = (f"{final} held the result of another image ({other}), now replaced by this one's: give --out "
                    "another folder to keep both")
        rec.setdefault("warnings", []).append(replaced)
        # in the sheet's summary.json too, written into the folder before it replaces the old one
        _edit_summary(Path(tmp) / "summary.json", lambda s: s.setdefault("warnings", []).append(replaced))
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


def _edge_lines(summary: dict) -> str:
    """The PASS/FAIL line's words for braille that runs to the image's edge (``detection.edge_cut``), '' if none: the
    lines seen cut (the verdict is then incomplete), whole dots within a scan's margin (at least that many), or the
    lines that only end near a side (they may continue beyond it: a warning)."""
    cut = (summary.get("detection") or {}).get("edge_cut") or {}
    if not cut:
        return ""
    from .pipeline import _from_1, _lines_word

    def lines_(numbers):  # (summary.json's lines from 0, the line's from 1)
        return _lines_word(_from_1(numbers))

    lines = sorted({n for c in cut.values() for n in c["lines"]})
    if lines or any(c.get("before") or c.get("after") for c in cut.values()):
        return "text runs beyond the image's edge" + (f" ({lines_(lines)})" if lines else "")
    n = sum(c["margin"]["dots"] for c in cut.values() if c.get("margin"))
    if n:  # only dots in a scan's margin: the text may go on beyond the edge (a crop through it: review 23)
        return (f"at least {n} dot{'s' if n > 1 else ''} within the scan's margin not read (the text may continue "
                "beyond it)")
    may = sorted({n for c in cut.values() for n in c.get("may_continue", ())})
    said = [f"{lines_(may)} may continue beyond the image's edge"] if may else []
    follow = sorted({(f["at"], f["edge"]) for c in cut.values() for f in c.get("may_follow", ())})
    if follow:  # (the text cut in a gap between lines: said in summary.json and the warning, not here: cut26's note)
        said.append(" and ".join(f"more lines may lie {'before the first' if at == 'before' else 'after the last'} "
                                 f"line, beyond the image's {edge} edge" for at, edge in follow))
    return "; ".join(said)


def _fmt_line(rec: dict) -> str:
    t = f"{rec.get('seconds', 0):.1f} s"
    if rec["state"] == "error":
        return f"ERROR {rec['path']}: {rec['reason'].removeprefix(str(rec['path']) + ': ')} ({t})"
    # a PASS without absolute sizes is no conformance: the line says so (a new user read it as one)
    relative = ", relative: sizes not measured" if rec.get("sizes_measured") is False else ""
    if rec.get("unchecked_dots"):  # nor a PASS of the part of the job the view did not hold
        relative += f", {rec['unchecked_dots']} of the job's dots not inspected (see the warning): not checked"
    elif rec.get("edge_lines"):  # nor of the text beyond the image's edge (no --expect to count it)
        relative += f", {rec['edge_lines']} (see the warning): not inspected"
    if rec.get("unmeasured_diameters"):  # nor of the diameters not measured (braillecheck.measure: too little edge)
        n = rec["unmeasured_diameters"]
        relative += f", {n} diameter{'s' if n != 1 else ''} not measured (see the warning): not checked"
    if rec.get("unread_sites"):  # nor of the lattice sites a glare (or black paper) hid (braillecheck.unread)
        relative += (f", {counted(rec['unread_sites'], 'lattice site')} could not be read (see the warning): not "
                     "inspected")
    doubt = (" measured at a doubtful scale (see the scale check's warning)" if rec.get("scale_doubtful")
             and rec["violations"] else "")
    return (f"{rec['state'].upper()}  {rec['path']}  {t}  ({counted(rec['dots'], 'dot')}, "
            f"{counted(rec['violations'], 'violation')}{doubt}, {counted(rec['findings'], 'finding')}{relative}) -> "
            f"{rec['outdir']}")


def run_batch(paths, settings: InspectSettings, out: Path, *, jobs: int = 1, report=None, progress=None, echo=print,
              err=None, debug: bool = False, meta: dict | None = None, dask: str | None = None,
              pdf=None, shared_light: bool = True, phase: dict | None = None, input_notes: list | None = None) -> int:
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
    shared_light : bool
        With the light auto on a fixed rig (a given scale or a calibration, not ``--px-per-mm
        auto``): the sheets whose light's sign was a guess (one kind of dot) are inspected again
        with the light of the batch's sheets that decided it, when at least two did and agree
        (:mod:`braillecheck.shared_light`); batch.json's ``shared_light`` says what was lent, or
        why not. False: ``--no-shared-light``.
    phase : dict, optional
        Filled with how far the batch got (``phase["at"]``: ``"sheets"`` once an interrupt is recorded in
        batch.json, ``"report"`` while the report is written after it, ``"written"`` at the end), so that a
        caller told of an interrupt can say what it left.
    input_notes : list of str, optional
        What the inputs' expansion left out or took once (hidden files skipped, subfolders' images not used, an image
        given twice, an earlier run's overlays): said on stderr already, kept in batch.json's ``input_notes``.

    Returns
    -------
    int
        The exit code of the worst sheet (0 all pass). Raises KeyboardInterrupt after writing
        batch.json and the report when interrupted.
    """
    err = err or echo
    phase = {} if phase is None else phase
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

    # index -> the warnings of a sheet whose light's sign was a guess, said once the batch's light is known
    held: dict = {}
    lending: dict = {}
    pool = None

    def say(rec, notes=(), hold=None):
        """A finished sheet's line and warnings (`hold`: its index; its guessed sign's warning is kept in
        `held` until the batch's light is known)."""
        if rec["state"] == "error":
            err(f"braillecheck: error: {rec['reason']}")
            if rec.get("traceback") and debug:
                err(rec["traceback"].rstrip())
            if len(paths) > 1 or report or pdf or rec.get("earlier_outdir"):  # its line on stdout too, as every
                # other input's (new user 24: a batch's log of 2 lines ended "3 sheets: ..., 1 could not be
                # inspected"), and a single input's where stdout says more of its run (new user 27: a failed re-run
                # printed only "report: qa2.html", its error on stderr alone)
                echo(_fmt_line(rec))
        else:
            echo(_fmt_line(rec))
        for w in rec.get("warnings", []):
            if hold is not None and w.startswith(WEAK_SIGN):
                held[hold].append(w)
            else:
                err(f"braillecheck: warning: {rec['path']}: {w}")
        for n in notes:
            err(f"braillecheck: note: {rec['path']}: {n}")

    def finished(i, rec):
        with sig.critical():
            _commit(rec, out)
            records[i] = rec
            weak = (rec.get("light") or {}).get("sign") == "weak"
            if weak:
                held[i] = []
            say(rec, hold=i if weak else None)
            if ctx is not None:
                ctx.update(task, advance=1, item=Path(rec["path"]).name)

    def relit(i, rec):
        """A sheet inspected again with the batch's light: replaces its first reading."""
        with sig.critical():
            shared = borrow[i]
            if rec["state"] == "error":
                side = str(getattr(settings.side, "value", settings.side))
                hint = ""
                from .dots.sign import WEAK_SCORE
                from .flags import as_flags
                from .pipeline import BUMPS_ONLY_HINT, PITS_ONLY_HINT

                def words(message):  # the batch's settings (this is the main process: no worker's _init with --jobs)
                    return as_flags(message) if getattr(settings, "messages", "library") == "cli" else message

                if shared.get("turned") and side == "recto":  # the guess's bumps are pits in the batch's light
                    hint = words("its dots are the other side's pits then (a one-sided sheet seen from its back): "
                                 "inspect it with side='verso' (or side='both'); ")
                elif shared.get("turned") and side == "verso":
                    hint = words("its dots are this side's bumps then (a sheet seen from its front): inspect it with "
                                 "side='recto' (or side='both'); ")
                why = rec["reason"].removeprefix(f"{rec['path']}: ")
                if hint:  # the pipeline's own guess at the cause, said better above
                    for guess in (PITS_ONLY_HINT, BUMPS_ONLY_HINT):
                        why = why.replace("; " + words(guess), "")
                own = (records[i].get("light") or {}).get("cells_read") or {}
                if (records[i]["state"] in INSPECTED and own.get("reading") == "as printed"
                        and own.get("score") is not None and (own.get("row_z") or 0.0) > -WEAK_SCORE):
                    # the batch's light reads nothing on it where its own reading read its cells as printed, its
                    # rows upright (a sweep: a one-sided sheet from a second scanner, its lamp at the other end; a
                    # back view laid upside down reads as printed too, but its rows flipped): the first reading
                    # stands, said (its line on stdout was its only one)
                    _own_reading_stands(records, i, rec, shared, own, why, words, held, err, lending)
                    relit_done.add(i)
                    if ctx is not None:
                        ctx.update(task, advance=1, item=Path(rec["path"]).name)
                    return
                if own.get("reading") == "as printed" and own.get("score") is not None:
                    # its own reading contradicts the batch's light (a sweep: the lamp moved for one sheet)
                    hint += words(f"its own reading, with the light guessed, read its cells as printed (score "
                                  f"{own['score']:+.1f}): if the lamp was moved for this sheet, inspect it on its own "
                                  f"with its light given (light=...), or the batch with shared_light=False; ")
                rec["reason"] = (f"{rec['path']}: with the light borrowed from the batch (--light {shared['light']}): "
                                 + hint + why)
            _commit(rec, out, earlier="its first reading (with the guessed light)")
            first = records[i].get("light") or {}
            rec["first_pass_seconds"] = records[i].get("seconds")  # the sheet's cost is both inspections
            rec["light"] = dict(rec.get("light") or first, sign="borrowed", guess_deg=first.get("direction_deg"))
            rec["shared_light"] = dict(shared, borrowed=True)
            records[i] = rec
            held.pop(i, None)
            relit_done.add(i)
            say(rec, [shared["note"]])  # (an error's line on stdout too: its first reading's line is void now)
            if ctx is not None:
                ctx.update(task, advance=1, item=Path(rec["path"]).name)

    def run(tasks, done):
        """Inspect `tasks` ((index, path, id, light, borrowed) each) where the batch runs; `done` takes each record."""
        nonlocal pool
        if dask:
            _run_dask(dask, tasks, out, meta, debug, settings, done)
        elif jobs == 1 or len(paths) == 1:
            _init(settings, inspector=inspector)
            for i, p, sid, light, shared in tasks:
                done(i, _inspect_one(str(p), sid, str(out), meta, debug, light, shared))
        else:
            if pool is None:
                pool = _new_pool(min(jobs, len(paths)), settings)
            _run_pool(pool, tasks, out, meta, debug, done)

    borrow: dict = {}
    relit_done: set = set()
    try:
        with sig:
            if ctx is not None:
                ctx.__enter__()
                task = ctx.add_task("inspecting", total=len(paths), item="")
            try:
                phase["at"] = "sheets"  # from here an interrupt is caught below and recorded in batch.json
                try:
                    run([(i, p, sid, None, None) for i, (p, sid) in enumerate(zip(paths, ids))], finished)
                    # the sheets whose light's sign was a guess: the light of the batch's sheets that decided it
                    lending = _lend(records, settings, shared_light, held, borrow, err)
                    if borrow:
                        if ctx is not None:
                            ctx.update(task, total=len(paths) + len(borrow))
                        err(f"braillecheck: note: {counted(len(borrow), 'sheet')} with one kind of dot "
                            f"{'is' if len(borrow) == 1 else 'are'} inspected again with "
                            f"the light of {len(lending['lenders'])} sheets of this batch that decided it (from "
                            f"{lending['direction_deg']:.0f} deg in the image)")
                        run([(i, paths[i], ids[i], b["light"], b) for i, b in sorted(borrow.items())], relit)
                    if pool is not None:
                        pool.close()
                except BaseException:
                    if pool is not None:
                        pool.terminate()  # SIGTERM to every worker: nothing they were writing gets renamed
                    raise
                finally:
                    if pool is not None:
                        pool.join()
            except KeyboardInterrupt:
                interrupted = True
                _remove_partials(out, ids)
                for i in sorted(held):  # the first readings stand, with their warnings
                    for w in held[i]:
                        err(f"braillecheck: warning: {records[i]['path']}: {w}")
                held.clear()
                # the sheets still waiting for the batch's light keep their first (guessed) reading: said so
                unlit = [i for i in sorted(borrow) if i not in relit_done and records[i]["state"] != "not_inspected"]
                _first_reading_stands(records, unlit, "interrupted before its inspection with the batch's light", err,
                                      "run it again")
                if lending:
                    lending["interrupted"] = [records[i]["id"] for i in unlit]
                else:  # stopped in the first pass: the weak sheets never had the batch's light decided for them
                    lending = _interrupted_first_pass(records, settings, shared_light, err)
                n_done = sum(r["state"] != "not_inspected" for r in records)
                echo(f"stopped: {n_done} of {counted(len(paths), 'sheet')} done, {len(paths) - n_done} not inspected"
                     + (f", {len(unlit)} not inspected again with the batch's light (first readings kept)"
                        if unlit else "")
                     + f" (interrupted after {time.perf_counter() - t_start:.1f} s)")
    finally:
        if ctx is not None:
            ctx.__exit__(None, None, None)
    _remove_partials(out, ids)
    for rec in records:  # a sheet this run did not reach whose folder holds an earlier run's complete result
        earlier = out / rec["id"]
        if rec["state"] == "not_inspected" and (earlier / "summary.json").is_file():
            # (a new user's interrupted re-run: the report said "not inspected" and hid the complete result kept)
            rec["earlier_outdir"] = str(earlier)
            other = _other_input(earlier, rec["path"])  # (hashing the file: only for the sheets not reached)
            of = f"of another image ({other})" if other else "of this image"
            rec["reason"] = (f"batch interrupted; {earlier} holds an earlier run's complete result {of}, kept (not "
                             f"this run's): `braillecheck report {earlier}` shows it")
    counts = {s: sum(r["state"] == s for r in records) for s in STATES}
    if len(paths) > 1 or interrupted:
        echo(f"{counted(len(paths), 'sheet')}: {counts['pass']} pass, {counts['fail']} fail"
             + (f", {counts['incomplete']} incomplete" if counts["incomplete"] else "")
             + f", {counts['error']} could not be inspected"
             + (f", {counts['not_inspected']} not inspected (interrupted)" if interrupted else ""))
    # the batch's record: an earlier batch.json's sheets that this run did not inspect again kept, each marked with
    # the run it came from (new user 25: a failed re-run of one sheet left batch.json listing that one alone)
    run_no, kept = _earlier_runs(out, ids, records, err)
    for rec in records:
        rec["run"] = run_no
    listed = kept + records
    # `counts`: this run's sheets (as before session 26: a gate on counts.fail sees this run's failures alone, review 26
    # F4); `counts_all`: every sheet listed, earlier runs' too; `settings`: this run's (a kept sheet has its run's own)
    batch = {"interrupted": interrupted, "counts": counts,
             "counts_all": {s: sum(r["state"] == s for r in listed) for s in STATES},
             "run": run_no, "this_run": {"run": run_no, "counts": counts, "sheets": [r["id"] for r in records]},
             "meta": meta, "settings": _settings_json(settings),
             "shared_light": {k: v for k, v in lending.items() if k != "to"} if lending else None,
             "input_notes": list(input_notes or []), "sheets": listed}
    # batch.json and the combined CSV for every run (one left by an earlier run would describe another run),
    # except a single input that could not be inspected into an --out folder this run made: that writes nothing
    shown = records  # the report's sheets: every sheet batch.json lists, earlier runs' marked with theirs
    if (len(paths) > 1 or interrupted or any(r["state"] in INSPECTED for r in records)
            or not (created or records[0].get("write_failed"))):
        from .fileio import json_text, write_csv, write_text, written_together

        with written_together():  # the two flushed to the disk together
            write_text(out / "batch.json", json_text(batch) + "\n")
            write_csv(out / "violations.csv", combined_violations(listed))
        if (report or pdf) and kept:  # (as `braillecheck report OUT` shows them, and counts_all counts them)
            from .report import find_records, left_out_unreadable

            # an earlier run's damaged folder is left out, said, not a refusal of the report after inspecting
            # (review 27 M4: exit 2, no report, this run's own FAIL lost)
            unreadable = []
            shown, _ = left_out_unreadable(find_records([out], unreadable), set(ids))
            shown += [{"id": f.name, "path": str(f), "state": "error", "left_out": True,
                       "reason": f"an earlier run's folder, left out of this report: {why.split(': ', 1)[-1]}; "
                                 f"inspect its image again into this folder, or remove {f}"} for f, why in unreadable]
            for r in shown:
                if r.get("left_out"):
                    err(f"braillecheck: warning: {out / r['id']}: {r['reason']}")
    from .sheet_id import sheet_folders

    others = [q.name for q in sheet_folders(out) if q.name not in ids] if out.is_dir() else []
    others += [r["id"] for r in kept if r["id"] not in others]  # (an earlier run's error too: listed, no folder)
    if others and any(r["state"] in INSPECTED for r in records):  # said: `report OUT` shows them beside
        err(f"braillecheck: note: {out} also holds {counted(len(others), 'sheet')} of earlier runs, not part of "
            f"this one: {', '.join(others[:5])}{' ...' if len(others) > 5 else ''}; batch.json keeps them (each "
            f"with its run; this is run {run_no}) and `braillecheck report {out}` includes them")
    for q in created:  # the folders this run made and left empty: removed, not left behind
        try:
            q.rmdir()
        except OSError:
            break
    if report or pdf:
        from .report import write_report

        phase["at"] = "report"
        write_report(shown, report, None, meta=meta, interrupted=interrupted, pdf_path=pdf)
        if report:
            echo(f"report: {report}")
        if pdf:
            echo(f"PDF: {pdf}")
    phase["at"] = "written"
    if interrupted:
        raise KeyboardInterrupt
    return max(int(r["exit_code"] or 0) for r in records) if records else 2


def _own_reading_stands(records, i, rec, shared, own, why, words, held, err, lending) -> None:
    """Sheet `i`, whose inspection with the batch's light failed (`rec`, its message `why`), keeps its first
    reading: it read its cells as printed under its own guessed light (`own`), and the batch's light turned round
    reads none of it. Said on stderr (its held warnings, a note), in its record, batch.json's ``shared_light``
    ``refused`` and its summary.json."""
    tmp = rec.get("tmp")
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)
    first = records[i]
    reason = words(f"inspected with the batch's light (light={shared['light']}, its own guess turned round) it could "
                   f"not be read ({why.split('; ')[0]}), and its own reading, with the light guessed, read its cells "
                   f"as printed (score {own['score']:+.1f}): that reading stands (the lamp may be at the other end "
                   f"for this sheet; give light=... to be sure)")
    first["shared_light"] = dict(shared, borrowed=False, refused=True, reason=reason)
    first["light"] = dict(first.get("light") or {}, refused_deg=shared.get("direction_deg"))
    _note_in_summary(first, reason)
    for w in held.pop(i, []):
        err(f"braillecheck: warning: {first['path']}: {w}")
    from .shared_light import not_borrowed_note

    err(f"braillecheck: note: {first['path']}: {not_borrowed_note(reason)}")
    if lending is not None:
        lending.setdefault("refused", {})[first["id"]] = reason


def _first_reading_stands(records, indices, when: str, err, again: str) -> None:
    """The sheets `indices`, interrupted `when`, keep their first (guessed) reading: said on stderr, in their
    record and in their summary.json."""
    why = f"{when}: its first reading (a guess) stands"
    for i in indices:
        records[i]["shared_light"] = {"borrowed": False, "reason": why}
        _note_in_summary(records[i], why)
        err(f"braillecheck: warning: {records[i]['path']}: {why}; {again} to read it with the batch's light")


def _interrupted_first_pass(records, settings, enabled, err) -> dict:
    """batch.json's ``shared_light`` for a batch interrupted before the batch's light was decided: the sheets
    read so far whose light's sign was a guess keep it, said on stderr and in their summary.json (a new user:
    nothing said so, ``shared_light`` was null). Empty where no light would have been lent."""
    from .shared_light import rig

    light = getattr(settings.dot_options, "light", "auto") if settings.dot_options is not None else "auto"
    weak = [i for i, r in enumerate(records)
            if r["state"] in INSPECTED and (r.get("light") or {}).get("sign") == "weak"]
    if len(records) < 2 or not weak or not enabled or str(light) != "auto" or not rig(settings)[0]:
        return {}
    _first_reading_stands(records, weak, "interrupted before the batch's light was decided", err, "run the batch again")
    return {"enabled": True, "lent": False, "reason": "interrupted before the batch's light was decided",
            "interrupted": [records[i]["id"] for i in weak]}


def _settings_json(settings: InspectSettings) -> dict:
    import dataclasses

    out = {}
    for f in dataclasses.fields(settings):
        v = getattr(settings, f.name)
        out[f.name] = dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v
    return out


def _lend(records, settings, enabled, held, borrow, err) -> dict:
    """After the first pass: the batch's light for its weak-sign sheets (:func:`shared_light.plan`).

    Fills `borrow` (index -> the borrower's ``shared_light`` entry, with its note). The weak sheets
    not lent to get their held warning now, and a line saying why no light could be borrowed (one
    for all of them when the reason is the batch's; also in their summary.json).
    """
    from .shared_light import borrowed_note, confirmed_note, mark_confirmed, not_borrowed_note, plan, rig

    lending = plan(records, settings, enabled)
    how = rig(settings)[1]
    lending["confirmed"] = []
    for to in lending["to"]:
        shared = {"from": lending["lenders"], "direction_deg": lending["direction_deg"], "named": lending["from"],
                  "agreement_deg": lending["agreement_deg"], "light": to["light"], "own_axis_deg": to["own_axis_deg"],
                  "turned": to["turned"]}
        if to["turned"]:
            shared["note"] = borrowed_note(lending, to, how)
            borrow[to["index"]] = shared
            continue
        # the guess already lies on the batch's side: inspecting again would read the same sign (its positions
        # within 1e-6 mm; diameters within 0.015 mm, from the batch's mean angle instead of its own axis)
        rec = records[to["index"]]
        shared["note"] = confirmed_note(lending, how)
        rec["shared_light"] = dict(shared, borrowed=False, confirmed=True)
        rec["light"] = dict(rec.get("light") or {}, sign="confirmed")
        rec["warnings"] = [w for w in rec.get("warnings", []) if not w.startswith(WEAK_SIGN)]  # settled now
        held.pop(to["index"], None)

        def confirm(summary, sh=shared):
            mark_confirmed(summary, sh, WEAK_SIGN)

        _in_summary(rec, confirm)
        lending["confirmed"].append(rec["id"])
        err(f"braillecheck: note: {rec['path']}: {shared['note']}")
    common = []
    for i in sorted(held):
        if i in borrow:
            continue
        rec = records[i]
        for w in held.pop(i):
            err(f"braillecheck: warning: {rec['path']}: {w}")
        reason = lending["refused"].get(rec["id"]) or lending["reason"]
        rec["shared_light"] = {"borrowed": False, "reason": reason}
        _note_in_summary(rec, reason)
        if rec["id"] in lending["refused"]:
            err(f"braillecheck: note: {rec['path']}: {not_borrowed_note(reason)}")
        else:
            common.append(rec)
    if len(records) == 1:
        pass  # a lone sheet: its warning (or error) says what to try; why (summary.json shared_light) is no news
    elif len(common) == 1:
        err(f"braillecheck: note: {common[0]['path']}: {not_borrowed_note(lending['reason'])}")
    elif common:
        err(f"braillecheck: note: {len(common)} sheets whose light's sign is a guess: "
            f"{not_borrowed_note(lending['reason'])}")
    return lending


def _note_in_summary(rec: dict, reason: str) -> None:
    """Why no light was borrowed, into a committed sheet folder's summary.json (replaced whole)."""
    from .shared_light import mark_not_borrowed

    _in_summary(rec, lambda s: mark_not_borrowed(s, reason))


def _in_summary(rec: dict, mark) -> None:
    """`mark` (a function of the summary dict, in place) applied to a committed sheet folder's
    summary.json (replaced whole)."""
    if rec.get("outdir"):
        _edit_summary(Path(rec["outdir"]) / "summary.json", mark)


def _edit_summary(path: Path, mark) -> None:
    """`mark` applied to the summary.json at `path` (replaced whole; nothing when it is not there)."""
    import json

    from .fileio import json_text, write_text

    if not path.is_file():
        return
    with contextlib.suppress(OSError, ValueError):
        summary = json.loads(path.read_text(encoding="utf-8"))
        mark(summary)
        write_text(path, json_text(summary) + "\n")


def _run_pool(pool, tasks, out, meta, debug, finished):
    results = [(i, pool.apply_async(_inspect_one, (str(p), sid, str(out), meta, debug, light, shared)))
               for i, p, sid, light, shared in tasks]
    pending = set(range(len(results)))
    while pending:
        for k in sorted(pending):
            if results[k][1].ready():
                pending.discard(k)
                finished(results[k][0], results[k][1].get())
        if pending:
            results[min(pending)][1].wait(0.05)


def _run_dask(address, tasks, out, meta, debug, settings, finished):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise BrailleCheckError("--dask needs the dask extra: pip install -e \".[dask]\" in braillecheck's "
                                "clone") from None
    try:
        client = address if hasattr(address, "submit") else Client(address, timeout="5s")
    except (OSError, TimeoutError) as exc:
        raise BrailleCheckError(f"--dask {address}: cannot reach the scheduler ({exc})") from None
    own = client is not address
    stop = out.absolute() / f".interrupted-{uuid.uuid4().hex[:8]}"
    futures = {client.submit(_dask_one, str(p), sid, str(out.absolute()), meta, debug, settings, str(stop), light,
                             shared, pure=False, key=f"braillecheck-{sid}-{uuid.uuid4().hex[:8]}"): i
               for i, p, sid, light, shared in tasks}
    try:
        for fut in as_completed(list(futures)):
            finished(futures[fut], fut.result())
    except BaseException:
        # tasks not started are cancelled; one already running cannot be stopped from here, and removes
        # its own temporary folder when it sees the stop file (nothing of it is ever renamed)
        stop.touch()
        client.cancel(list(futures))
        raise
    finally:
        if own:
            client.close()


def _earlier_runs(out: Path, ids, records=(), err=None) -> tuple[int, list]:
    """This run's number in `out` and the sheets an earlier batch.json there lists that this run's `ids` do not (each
    with the run it came from: ``run``, 1 where that batch.json had none, and that run's ``settings``; an inspected
    one only while its folder holds its result); (1, []) without a readable one.

    An earlier sheet of one of this run's inputs (`records`) under another id (run 1 gave d1/s.jpg and d2/s.jpg, ids
    d1-s and d2-s; run 2 d1/s.jpg alone, id s: review 26 F3, batch.json listed and counted that image twice) is not
    kept: the same resolved path is the same image, unless both contents are known and differ (a scanner that wrote
    another page to the same file since: that earlier entry stays); a copy elsewhere is another input. Its
    folder is removed where this run inspected the image (its result replaces it); where this run could not
    (``error``, ``not_inspected``), the folder stays and is this run's record's kept earlier result
    (``earlier_outdir``: the report shows it, named as such). Said on `err`."""
    import json

    try:
        before = json.loads((Path(out) / "batch.json").read_text())
        sheets = [dict(r) for r in before.get("sheets", []) if isinstance(r, dict) and "id" in r]
    except (OSError, ValueError, AttributeError):
        return 1, []
    last = int(before.get("run") or 1) if isinstance(before.get("run", 1), int) else 1
    mine = {}  # this run's inputs: resolved path -> (the record, its content's SHA-256)
    for rec in records:
        ident = _identity(rec["path"]) if rec.get("path") else {}
        if ident.get("input_path"):
            mine.setdefault(ident["input_path"], (rec, ident.get("input_sha256")))
    kept = []
    for r in sheets:  # (an inspected sheet whose folder was removed since: no longer the batch's)
        folder = Path(out) / str(r["id"])
        if r["id"] in ids or (r.get("state") in INSPECTED and not (folder / "summary.json").is_file()):
            _earlier_kept_dropped(r, Path(out), ids, mine, err)
            continue
        rec = _same_input(r, folder, mine)
        if rec is not None:
            _superseded(r, rec, folder, err)
            _earlier_kept_dropped(r, Path(out), ids, mine, err)
            continue
        r.setdefault("run", last)
        r.setdefault("settings", before.get("settings"))  # (the run's own; batch.json's `settings`: this run's)
        kept.append(r)
    return last + 1, kept


def _earlier_kept_dropped(r: dict, out: Path, ids, mine: dict, err) -> None:
    """Earlier sheet `r`, no longer listed (this run's record replaces it), kept an older run's result of its image
    in another folder (``earlier_outdir``: a failed re-run's): that folder is the image's as `r`'s was, superseded by
    this run's record of the same image as `r` would be (removed where this run inspected it, else kept as its
    earlier result). Late review 26 L1: three runs into one --out, the second failing under other ids, left run 1's
    folder listed by no record."""
    if not r.get("earlier_outdir"):
        return
    folder = out / Path(r["earlier_outdir"]).name
    if folder.name == str(r["id"]) or folder.name in ids or not (folder / "summary.json").is_file():
        return  # (a folder of this run's: its own record's)
    older = {"id": folder.name, "run": None}
    rec = _same_input(older, folder, mine)
    if rec is not None:
        _superseded(older, rec, folder, err)


def _same_input(r: dict, folder: Path, mine: dict) -> dict | None:
    """This run's record of the image that an earlier run's sheet `r` (its folder `folder`) inspected, or None."""
    import json

    keys, sha = [], None
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sm = json.loads((folder / "summary.json").read_text())
        keys.append(sm.get("input_path"))
        sha = sm.get("input_sha256")
    if not any(keys) and r.get("path") and Path(r["path"]).is_absolute():
        # (batch.json's path as typed: a relative one names another file from another folder, so only an absolute
        # one stands in for summary.json's: late review 26, a re-run from B/ removed A/s.jpg's result for B/s.jpg)
        with contextlib.suppress(OSError, ValueError):
            keys.append(str(Path(r["path"]).resolve()))
    for k in keys:
        if k and k in mine:
            rec, now = mine[k]
            return None if sha and now and sha != now else rec
    return None


def _superseded(r: dict, rec: dict, folder: Path, err) -> None:
    """Earlier sheet `r`, the image this run's `rec` is of: its folder removed where `rec` was inspected, else kept
    as `rec`'s earlier result; said."""
    say = err or (lambda _m: None)
    if not (folder / "summary.json").is_file() or folder == Path(rec.get("outdir") or ""):
        say(f"braillecheck: note: {rec['path']}: batch.json's sheet {r['id']} of run {r.get('run', 1)} is the same "
            f"image, now sheet {rec['id']}: listed once, as this run's")
        return
    if rec["state"] in INSPECTED:
        stale = folder.parent / f".{r['id']}.old-{uuid.uuid4().hex[:8]}"
        with contextlib.suppress(OSError):
            os.replace(folder, stale)
            shutil.rmtree(stale, ignore_errors=True)
        say(f"braillecheck: note: {rec['path']}: {folder} held an earlier run's result of the same image (sheet "
            f"{r['id']}{_of_run(r)}), removed: this run's, {rec.get('outdir')}, replaces it (batch.json "
            "lists the image once)")
        return
    if not rec.get("earlier_outdir"):
        say(f"braillecheck: note: {rec['path']}: {folder} holds an earlier run's result of the same image (sheet "
            f"{r['id']}{_of_run(r)}), kept as this sheet's earlier result (this run could not inspect it)")
        rec["earlier_outdir"] = str(folder)
        rec["reason"] = (rec.get("reason") or "") + (
            f" ({folder} holds an earlier run's result of this image, as sheet {r['id']}, kept as it was (not this "
            f"run's): `braillecheck report {folder}` shows it)")


def _of_run(r: dict) -> str:
    """', run 2' for an earlier sheet's run (1 where its batch.json had none), '' where not known (a folder an
    earlier record kept)."""
    return "" if "run" in r and r["run"] is None else f", run {r.get('run', 1)}"


def kept_earlier(r: dict) -> Path | None:
    """The folder of an earlier run's complete result that a record of this run not inspected (a re-run that failed:
    ``error``, or one interrupted first) kept (``earlier_outdir``), or None. The report shows that result, marked as
    an earlier run's (new user 24: it was left out of the HTML and the CSV, the sheet listed as error alone)."""
    if r.get("state") not in ("error", "not_inspected") or r.get("outdir") or not r.get("earlier_outdir"):
        return None
    folder = Path(r["earlier_outdir"])
    return folder if (folder / "summary.json").is_file() else None


def rerun_said(r: dict) -> str:
    """The words for a kept earlier result's sheet: what this run did with it."""
    this = ("could not be inspected" if r["state"] == "error" else "was not reached (batch interrupted)")
    return f"an earlier run's result, kept: this run's re-run {this}"


def combined_violations(records) -> pd.DataFrame:
    """One table of every input: each violation with its sheet id, path and state, and one row (no
    kind) for a sheet with no violations, one that could not be inspected, or one not inspected."""
    from .measure import COLUMNS

    head_cols = ["sheet", "path", "state", "reason"]
    # The columns are fixed whatever the sheets found: a sheet's own violations.csv (written with its header
    # when empty) gives them; a run in which nothing failed, or nothing was inspected, still has every column of
    # a violations.csv (a new user's all-pass day had only the four columns above: a spreadsheet template or
    # `df.kind` broke on it).
    cols = []
    frames = []
    for r in records:
        head = {"sheet": r["id"], "path": r["path"], "state": r["state"],
                "reason": r.get("reason", "") if r["state"] in ("error", "not_inspected") else ""}
        v = None
        folder = Path(r["outdir"]) if r.get("outdir") else kept_earlier(r)
        if folder is not None and folder != (Path(r["outdir"]) if r.get("outdir") else None):
            # a failed re-run's kept earlier result: its rows, in its state, the reason saying whose they are
            import json

            sm = json.loads((folder / "summary.json").read_text())
            # (the state this run's, as batch.json counts it: new user 26; the earlier verdict said in the reason)
            verdict = sm.get("verdict") or ("pass" if sm.get("pass") else "fail")
            head.update(reason=f"{rerun_said(r)} ({head['reason']}); these rows: the earlier run's result "
                        f"({verdict}) in {folder}")
        if folder is not None and (folder / "violations.csv").is_file():
            v = pd.read_csv(folder / "violations.csv")
            cols += [c for c in v.columns if c not in cols]
        if v is None or v.empty:
            frames.append(pd.DataFrame([head]))
        else:
            for i, (k, val) in enumerate(head.items()):
                v.insert(i, k, val)
            frames.append(v)
    cols += [c for c in list(COLUMNS) + ["uncertainty_mm", "status"] if c not in cols]
    if not frames:
        return pd.DataFrame(columns=head_cols + cols)
    out = pd.concat(frames, ignore_index=True)
    return out.reindex(columns=head_cols + [c for c in cols if c not in head_cols] +
                       [c for c in out.columns if c not in head_cols and c not in cols])

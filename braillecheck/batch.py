"""Inspecting many sheets: one sub-folder per sheet, a combined CSV, one progress bar.

A sheet that cannot be read or inspected is reported and the batch goes on. With
jobs > 1 sheets are inspected in worker processes (each builds its own
rectification maps once)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .errors import BrailleCheckError

_worker = {}


def _init(settings, worker: bool = False):
    from .pipeline import Inspector

    if worker:  # one OpenCV thread per worker process: the processes are the parallelism
        import cv2

        cv2.setNumThreads(1)
    _worker["inspector"] = Inspector(**settings)


def _inspect_one(path: str, outdir: str) -> dict:
    from .output import write_result

    ins = _worker["inspector"]
    try:
        res = ins.inspect(path)
    except BrailleCheckError as exc:
        return {"sheet": Path(path).stem, "file": path, "status": "error", "exit_code": exc.exit_code, "error": str(exc)}
    write_result(res, outdir)
    return {"sheet": res.sheet, "file": path, "status": "pass" if res.passed else "fail", "exit_code": 0 if res.passed else 1,
            "outdir": outdir, "violations": int(len(res.violations)), "dots": int(len(res.dots)),
            "seconds": res.summary["timings_s"]["total"], "warnings": res.summary["detection"].get("warnings", [])}


def _sheet_dirs(paths, out: Path) -> list[Path]:
    names, dirs = {}, []
    for p in paths:
        stem = p.stem
        names[stem] = names.get(stem, 0) + 1
        dirs.append(out / (stem if names[stem] == 1 else f"{stem}-{names[stem]}"))
    return dirs


def run_batch(paths, settings: dict, out: Path, *, jobs: int = 1, report=None, progress=None, echo=print,
              err=None) -> int:
    """Inspect every sheet; returns the exit code (0 all pass, 1 any violation or failed sheet, 2 all unreadable)."""
    from .fileio import write_csv, write_text
    from .pipeline import Inspector

    # validate the shared settings once, before any work (bad calibration or profile: exit 2)
    Inspector(**settings)
    out = Path(out)
    dirs = _sheet_dirs(paths, out)
    results: list[dict] = []
    interrupted = False
    ctx = progress() if progress else None
    try:
        if ctx:
            ctx.__enter__()
            task = ctx.add_task("inspecting", total=len(paths), item="")
        if jobs == 1 or len(paths) == 1:
            _init(settings)
            for p, d in zip(paths, dirs):
                results.append(_inspect_one(str(p), str(d)))
                if ctx:
                    ctx.update(task, advance=1, item=p.name)
        else:
            from concurrent.futures import ProcessPoolExecutor, as_completed
            import multiprocessing as mp

            with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=_init,
                                     initargs=(settings, True)) as ex:
                futs = {ex.submit(_inspect_one, str(p), str(d)): p for p, d in zip(paths, dirs)}
                try:
                    for f in as_completed(futs):
                        results.append(f.result())
                        if ctx:
                            ctx.update(task, advance=1, item=futs[f].name)
                except KeyboardInterrupt:
                    for f in futs:
                        f.cancel()
                    raise
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if ctx:
            ctx.__exit__(None, None, None)
    order = {str(p): i for i, p in enumerate(paths)}
    results.sort(key=lambda r: order.get(r["file"], 0))
    for r in results:
        if r["status"] == "error":
            (err or echo)(f"braillecheck: error: {r['error']}")
        else:
            echo(f"{r['file']}: {r['status'].upper()} ({r['dots']} dots, {r['violations']} violations) -> {r['outdir']}")
            for w in r.get("warnings", []):
                (err or echo)(f"braillecheck: warning: {r['sheet']}: {w}")
    done = [r for r in results if r["status"] != "error"]
    if len(paths) > 1 and done:
        frames = []
        for r in done:
            v = pd.read_csv(Path(r["outdir"]) / "violations.csv")
            v.insert(0, "sheet", r["sheet"])
            frames.append(v)
        write_csv(out / "violations.csv", pd.concat(frames, ignore_index=True))
        write_text(out / "batch.json", json.dumps({"sheets": results, "interrupted": interrupted}, indent=2) + "\n")
    if report and done:
        from .report import write_report

        write_report([Path(r["outdir"]) for r in done], report)
        echo(f"report: {report}")
    if interrupted:
        raise KeyboardInterrupt
    if not done:
        return max(r["exit_code"] for r in results) if results else 2
    return 0 if all(r["status"] == "pass" for r in results) else 1

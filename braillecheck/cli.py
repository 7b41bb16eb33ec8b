"""Command line: a thin layer over the Python API.

Exit codes: 0 ok, 1 the inspection found violations (or a sheet failed, or was
inspected only in part: incomplete, or a calibration failed its checks), 2 bad input or usage, 3 an internal error, 130
interrupted. User errors are one line on stderr; --debug
shows the traceback.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer

from . import __version__
from .cli_types import PlainCommand, PlainGroup
from .errors import BrailleCheckError
from .flags import FLAG_VALUES, FLAGS, as_flags  # noqa: F401 (the CLI's words for the library's)
from .words import counted

# rich_markup_mode=None: click's plain help. typer's rich help imports typer.rich_utils, which loads rich's
# console, tables, markdown (markdown_it) and syntax highlighting (pygments) for every --help: 0.10-0.13 s
# of CPU, more than the rest of `braillecheck --help` (issue #17: --help <= 0.2 s)
app = typer.Typer(cls=PlainGroup, add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  context_settings={"max_content_width": 120},
                  help="Braille print quality inspection: calibrate a camera, inspect sheets in millimetres, "
                       "report tolerance violations.\n\nExit codes: 0 every sheet passed; 1 a sheet has violations, is "
                       "incomplete (part of its braille could not be read: a glare, or cut at the image's edge) or "
                       "could not be read as braille, "
                       "or a calibration failed its checks; 2 bad input; 3 an "
                       "internal error (a bug: run with braillecheck --debug COMMAND ... and report it); 130 "
                       "interrupted.")

_state = {"debug": False}
#: --min-strength's default (DotOptions.min_strength)
MIN_STRENGTH_DEFAULT = 0.4


def _version(value: bool):
    if value:
        _echo(f"braillecheck {__version__}")
        raise typer.Exit(0)


@app.callback()
def _main(version: bool = typer.Option(False, "--version", metavar="",
                                       callback=_version, is_eager=True, help="Show the version."),
          debug: bool = typer.Option(False, "--debug", metavar="",
                                     help="Show tracebacks for errors (before the command, or anywhere: "
                                          "braillecheck --debug inspect ...).")):
    _state["debug"] = debug


def _progress():
    """A rich bar with the time left on a terminal; nothing when stderr is piped (the per-item lines say it)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TextColumn("ETA"), TimeRemainingColumn(), TextColumn("{task.fields[item]}"),
                    console=Console(stderr=True), transient=False,
                    # a line printed while the bar runs goes above it on the terminal, but stays on stdout
                    # when stdout is piped (| tee log)
                    redirect_stdout=_tty(sys.stdout),
                    disable=_piped())


@contextlib.contextmanager
def _loading():
    """The garbage collector paused while a command's libraries load: importing numpy, pandas, scipy and cv2
    makes some 300,000 objects, which set off ~200 collections that find nothing to free (0.05-0.07 s of
    CPU per inspect, issue #17). The program (:func:`run`) then freezes what the imports made (the
    collections after skip those objects, as they skip nothing that could be freed); called through
    `main` the collector is only paused."""
    import gc

    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            if _state.get("program"):
                gc.freeze()
            gc.enable()


def _tty(stream) -> bool:
    """Whether `stream` is a terminal (not when the process was started with it closed: Python's is None)."""
    try:
        return stream is not None and stream.isatty()
    except (OSError, ValueError):
        return False


def _piped() -> bool:
    return not _tty(sys.stderr) and not os.environ.get("BRAILLECHECK_PROGRESS")


def _err_line(message: str) -> None:
    """One unwrapped line on stderr (none when the process has no stderr: started with it closed)."""
    if sys.stderr is not None:
        sys.stderr.write(message.rstrip("\n") + "\n")


def _echo(message=None, **kw) -> None:
    """typer.echo, except that a closed stdout (its reader ended: ``| head -1``), or one that cannot be written
    (a full disk), does not end the command.

    click ends a command whose output pipe is closed with exit code 1 and no word: a batch then stopped
    after the sheet whose line failed, with no batch.json, violations.csv or report. Here the rest of the
    output goes to /dev/null, stderr says so once, and the command runs to its end and exits with its own
    code."""
    if _state.get("stdout_closed") and not kw.get("err"):
        return
    try:
        typer.echo(message, **kw)
    except OSError as exc:  # a closed pipe, or a stdout that cannot take more (a full disk, /dev/full)
        if kw.get("err"):
            raise
        _state["stdout_closed"] = True
        try:  # the unwritten rest in stdout's buffer goes there too, and the exit's flush cannot fail
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (OSError, ValueError):
            pass
        why = ("was closed (the program reading it ended)" if isinstance(exc, BrokenPipeError)
               else f"could not be written ({exc.strerror or exc})")
        _err_line(f"braillecheck: note: the standard output {why}; the command goes on to its end without "
                  "printing more")


def _error_line(message: str) -> None:
    """An error on stderr, in one line, the library's parameter names given as this command's flags."""
    _err_line(as_flags(message))


# ------------------------------------------------------------------------------------- synth

def _parse_size(spec: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in spec.lower().split("x"))
    except ValueError:
        raise BrailleCheckError(f"--size '{spec}': expected WIDTHxHEIGHT, e.g. 1600x1200") from None
    if w < 64 or h < 48 or w * h > 60_000_000:
        raise BrailleCheckError(f"--size '{spec}': choose between 64x48 and 60 MP")
    return w, h


@app.command(cls=PlainCommand)
def synth(ctx: typer.Context,
          outdir: Path = typer.Argument(..., help="Folder to write the scene into."),
          seed: int = typer.Option(0, help="Random seed: everything is deterministic for a seed."),
          camera: str = typer.Option("bench", help="Camera preset: bench (moderate barrel) or wide (strong)."),
          size: str = typer.Option("1600x1200", help="Image size WIDTHxHEIGHT in px."),
          views: int = typer.Option(12, help="Number of checkerboard views."),
          board: str = typer.Option("9x6", help="Inner corners COLSxROWS."),
          square: float = typer.Option(12.0, help="Square size in mm."),
          text: Optional[Path] = typer.Option(None, help="BRF, PEF or Unicode-braille file of the front side."),
          back: Optional[Path] = typer.Option(None, help="Back side text: its dots show as interpoint pits."),
          ink: bool = typer.Option(False, "--ink", metavar="", help="Ink-printed dots instead of embossed ones."),
          defect: List[str] = typer.Option([], help="Inject a defect into a second sheet 'defects' "
                                           "(repeatable): displaced_dot, shifted_line, shifted_cells, missing_dot, "
                                           "undersized_dot, extra_dot; parameters as KIND:line=1,cell=3,dot=1."),
          standard_defects: bool = typer.Option(False, "--all-defects", metavar="",
                                                help="Add a 'defects' sheet with one defect of "
                                                "every geometric kind."),
          jpeg: Optional[int] = typer.Option(None, help="Write JPEG at this quality instead of PNG."),
          light: str = typer.Option("top", help="Where the raking light comes from: top, bottom, left, right."),
          tilt: float = typer.Option(4.0, help="Tilt of the inspection plane about the image's x axis, deg "
                                   "(and -0.75 of it about y: 4 gives 5.0 deg in all, as calibrate reports it)."),
          supersample: int = typer.Option(3, help="Samples per pixel along each axis (>= 3 recommended)."),
          lights: Optional[str] = typer.Option(None, help="Render the sheet once per light instead (for inspect "
                                               "--lights): DIRECTION[:ELEVATION_DEG],... in the plane frame."),
          condition: Optional[str] = typer.Option(None, help="Render one capture condition of the capture matrix "
                                                  "instead (e.g. handheld, hard_handheld_curl, curl_150, "
                                                  "perspective_uncal, bg_wood, elevation_15; a wrong name lists "
                                                  "them): sheet.png, camera.yaml where calibrated, truth.json."),
          height_defects: bool = typer.Option(False, "--height-defects", metavar="",
                                              help="With --lights: add a low, a flattened, "
                                              "a burst and a barely raised dot."),
          ):
    """Render synthetic views, a reference view and braille sheets with exact truth (truth.json)."""
    import dataclasses

    from . import braille
    from . import synth as S

    if seed < 0:
        raise BrailleCheckError(f"--seed {seed}: must be 0 or more")
    if not (math.isfinite(tilt) and abs(tilt) <= 30):
        raise BrailleCheckError(f"--tilt {tilt}: choose -30 to 30 deg")
    if condition is not None:
        from . import scenes as SC

        SC.condition_by_name(condition)  # a wrong name fails before anything is written
        given = {p.name: getattr(ctx.get_parameter_source(p.name), "name", "DEFAULT") for p in ctx.command.params}
        clash = [p.opts[0] for p in ctx.command.params if p.name not in ("outdir", "seed", "condition")
                 and given[p.name] not in ("DEFAULT", "DEFAULT_MAP")]
        if clash:
            raise BrailleCheckError(f"--condition {condition}: renders the condition as the capture matrix defines "
                                    f"it; {', '.join(clash)} {'does' if len(clash) == 1 else 'do'} not apply")
        _check_creatable(outdir, "OUTDIR", folder=True)
        _said_replaced(outdir, _remove_earlier_scene(outdir))
        w = SC.write_scene(outdir, condition, seed=seed)
        cond = SC.condition_by_name(condition)
        side = " --side both" if cond.interpoint else " --side verso" if cond.face == "back" else ""  # as a user would
        how = (f"--calibration {w['calibration']}{side}" if w["calibration"] else  # an uncalibrated photo
               f"--px-per-mm auto{side} (its scale at the paper's centre is {w['px_per_mm']:.3f} px/mm)")
        _echo(f"wrote {condition} (seed {seed}, {w['dots']} dots) to {outdir}; inspect it with: braillecheck "
              f"inspect {w['image']} {how}; truth in {outdir / 'truth.json'}")
        return
    if views < 0 or views > 200:
        raise BrailleCheckError(f"--views {views}: choose 0-200")
    if supersample < 1 or supersample > 8:
        raise BrailleCheckError(f"--supersample {supersample}: choose 1-8")
    if jpeg is not None and not 1 <= jpeg <= 100:
        raise BrailleCheckError(f"--jpeg {jpeg}: quality is 1-100")
    if light not in S.LIGHT_DIRECTIONS:
        raise BrailleCheckError(f"--light {light}: use top, bottom, left or right")
    if camera not in S.CAMERA_PRESETS:
        raise BrailleCheckError(f"--camera {camera}: unknown preset (known: {', '.join(S.CAMERA_PRESETS)})")
    _check_creatable(outdir, "OUTDIR", folder=True)
    from .calibration import parse_board

    cols, rows = parse_board(board)
    if not square > 0:
        raise BrailleCheckError(f"--square {square}: must be positive")
    w, h = _parse_size(size)
    front = braille.page_to_brf(braille.load_pages(text)[0]) if text else S.DEFAULT_TEXT
    back_text = braille.page_to_brf(braille.load_pages(back)[0]) if back else ""
    base = S.SheetSpec(pages_text=front, back_text=back_text, ink=ink, light=light)
    if lights is not None and ink:
        raise BrailleCheckError("--lights renders embossed dots (heights); --ink has none")
    if lights is not None:
        from .lights import parse_lights
        from .synth_lit import render_lit_camera

        extra = [S.parse_defect(k) for k in S.HEIGHT_DEFECTS] if height_defects else []
        spec = dataclasses.replace(base, defects=[S.parse_defect(d) for d in defect] + extra)
        S.check_sheet(spec)  # a defect the text has no place for fails before anything is written
        _said_replaced(outdir, _remove_earlier_scene(outdir))
        t = render_lit_camera(outdir, spec, parse_lights(lights), seed=seed, preset=camera, width_px=w, height_px=h,
                              n_views=views, plane_tilt_deg=(tilt, -0.75 * tilt), ss=supersample)
        _echo(f"wrote {views} views, a reference view and the sheet under {len(t['lit']['files'])} lights "
              f"({', '.join(t['lit']['files'])}) to {outdir}; truth (heights) in {outdir / 'truth.json'}")
        return
    sheets = [("sheet", base)]
    defects = [S.parse_defect(d) for d in defect]
    lit_only = sorted({d["kind"] for d in defects if d["kind"] in S.HEIGHT_DEFECTS})
    if lit_only:
        raise BrailleCheckError(f"--defect {', '.join(lit_only)}: a height defect shows only under several "
                                "lights; give --lights too (e.g. --lights top,left,bottom,right)")
    if standard_defects:
        defects += [S.parse_defect(k) for k in ("displaced_dot", "shifted_line", "shifted_cells", "undersized_dot")]
    if defects:
        sheets.append(("defects", dataclasses.replace(base, defects=defects)))
    if height_defects:
        raise BrailleCheckError("--height-defects needs --lights: heights show only under several lights")
    for _name, sp in sheets:
        S.check_sheet(sp)  # a defect the text has no place for fails before anything is written
    _said_replaced(outdir, _remove_earlier_scene(outdir))
    piped = _piped()

    def said(i, n, label, prog=None, task=None):
        if prog is not None:
            prog.update(task, completed=i, item=label)
        if piped:  # no bar: one line per item, so a log shows what is going on
            _err_line(f"rendering: {i}/{n} done ({label})")

    if piped:
        _err_line(f"rendering {views} calibration views, a reference view and {counted(len(sheets), 'sheet')} into "
                  f"{outdir}")
    with _progress() as prog:
        task = prog.add_task("rendering", total=views + 1 + len(sheets), item="")
        truth = S.generate(outdir, seed=seed, preset=camera, width_px=w, height_px=h, n_views=views,
                           board=S.Board(cols, rows, square), sheets=sheets, plane_tilt_deg=(tilt, -0.75 * tilt),
                           sensor=S.SensorModel(jpeg_quality=jpeg), ss=supersample,
                           progress=lambda i, n, label: said(i, n, label, prog, task))
    n = sum(len(s["dots"]) for s in truth["sheets"])
    _echo(f"wrote {views} views, a reference view and {counted(len(sheets), 'sheet')} ({n} dots) to {outdir}; "
          f"truth in {outdir / 'truth.json'}")
    if views:
        cal = outdir / "camera.yaml"
        _echo(f"next: braillecheck calibrate {outdir / 'views'} --board {cols}x{rows} --square {square:g} "
              f"--reference {outdir / truth['reference']['file']} -o {cal}; then braillecheck inspect "
              f"{outdir / truth['sheets'][0]['file']} --calibration {cal}"
              + (f" --light {light}" if not ink else " --ink"))


# --------------------------------------------------------------------------------- calibrate

@app.command(cls=PlainCommand)
def calibrate(views: Optional[List[str]] = typer.Argument(None, help="View images: files, folders or globs."),
              board: str = typer.Option(..., help="Inner corners COLSxROWS, as OpenCV's patternSize (e.g. 9x6)."),
              square: float = typer.Option(..., help="Square size in mm."),
              output: Path = typer.Option(Path("camera.yaml"), "--output", "-o", help="Calibration file to write."),
              reference: Optional[Path] = typer.Option(None, help="A view of the board lying flat where the sheets "
                                                       "will lie: defines the inspection plane."),
              pattern: str = typer.Option("chessboard", help="Calibration pattern (chessboard)."),
              intrinsics: Optional[Path] = typer.Option(None, help="An existing calibration (braillecheck, OpenCV "
                                                        "FileStorage or ROS camera_info YAML): with --reference, "
                                                        "compute the inspection plane only."),
              plane_offset_mm: float = typer.Option(0.0, "--plane-offset-mm", help="The sheet's surface above the "
                                                    "reference board's surface, mm (negative: below)."),
              radial: Optional[int] = typer.Option(None, help="Radial distortion terms: 1, 2 or 3 (default 3)."),
              no_tangential: bool = typer.Option(False, "--no-tangential", metavar="",
                                                 help="Assume no tangential distortion."),
              fix_aspect: bool = typer.Option(False, "--fix-aspect", metavar="", help="Fix fx/fy."),
              rational: bool = typer.Option(False, "--rational", metavar="", help="Rational distortion model (k4-k6)."),
              report: Optional[Path] = typer.Option(None, help="Write a self-contained HTML calibration report."),
              plots: Optional[Path] = typer.Option(None, help="Write the report's plots as PNGs into this folder."),
              ):
    """Calibrate the camera from checkerboard views (Zhang's method) and, with --reference, the inspection plane."""
    from .calibration import calibrate as run
    from .calibration import calibration_flags, parse_board

    if pattern != "chessboard":
        raise BrailleCheckError(f"--pattern {pattern}: only 'chessboard' is supported")
    size = parse_board(board)
    if not square > 0:
        raise BrailleCheckError(f"--square {square}: the square size must be a positive number of mm")
    # every output checked before any work, so that a bad --report leaves no calibration file behind
    _check_creatable(output, "--output")
    for opt, p in (("--report", report), ("--plots", plots)):
        if p is not None:
            _check_creatable(p, opt, folder=opt == "--plots")
    inputs = [("the --reference view", reference), ("the --intrinsics file", intrinsics)]
    if views:  # collected once: the same files are checked against the outputs and calibrated
        from .fileio import collect_images

        views = collect_images(views)
        inputs += [("a calibration view", v) for v in views]
    _check_distinct([("--output", output), ("--report", report)], inputs=inputs)
    if plots is not None:  # the plots' PNGs would replace a view of the same name, or be read as views next time
        root = Path(plots).resolve()
        for what, p in inputs:
            if p is not None and root in Path(p).resolve().parents:
                raise BrailleCheckError(f"--plots {plots}: holds {what} ({p}); the plots would go among the images "
                                        f"the command reads: give the plots a folder of their own")
    if not math.isfinite(plane_offset_mm):
        raise BrailleCheckError(f"--plane-offset-mm {plane_offset_mm}: must be a finite number of mm")
    if intrinsics is not None:
        from .calib_report import check_plane_only_options, run_plane_only

        check_plane_only_options(views, reference, radial, no_tangential, fix_aspect, rational, report, plots)
        raise typer.Exit(run_plane_only(intrinsics, reference, size, square, plane_offset_mm, output, _echo))
    if not views:
        raise BrailleCheckError("give the calibration views (files, folders or globs), or --intrinsics FILE "
                                "--reference REF.jpg for the plane only")
    if plane_offset_mm and reference is None:
        raise BrailleCheckError("--plane-offset-mm needs --reference: it moves the plane the reference view defines")
    flags = calibration_flags(3 if radial is None else radial, not no_tangential, fix_aspect, rational)
    with _progress() as prog:
        task = prog.add_task("detecting", total=None, item="")
        result = run(views, size, square, reference=reference, flags=flags, plane_offset_mm=plane_offset_mm,
                     progress=lambda i, n, name: prog.update(task, completed=i, total=n, item=name))
    if not result.ok:  # kept in the file: an inspection with it says so (a new user's `calibrate` FAILed, exit 1,
        # and `inspect --calibration` then PASSed sheets without a word)
        result.camera.meta["calibration_failed_checks"] = ", ".join(c for c, ok, _ in result.verdict if not ok)
    result.camera.save(output)
    s = result.summary()
    _echo(f"calibrated from {s['views_used']} of {s['views_total']} views: RMS {s['rms_px']:.3f} px, "
          f"fx {s['fx_px']:.2f} fy {s['fy_px']:.2f} cx {s['cx_px']:.2f} cy {s['cy_px']:.2f} px")
    for v in result.views:
        if not v.used:
            _err_line(f"  not used: {v.path}: {v.reason}")
    for _check, ok, detail in result.verdict:
        _err_line(f"  {'ok  ' if ok else 'FAIL'} {detail}")
    for w in result.warnings:
        _err_line(f"  warning: {w}")
    if not result.reference:
        from .calib_report import no_plane_note

        _err_line(f"  note: {no_plane_note(output)}")
    if result.reference:
        r = result.reference
        _echo(f"inspection plane: tilt {r['tilt_deg']:.2f} deg to the optical axis, "
              f"{r['px_per_mm_centre']:.3f} px/mm at the image centre (reference RMS {r['rms_px']:.3f} px)")
    if report or plots:
        from .calib_report import write_calibration_report

        write_calibration_report(result, report, plots, output=output)
        if report:
            _echo(f"report: {report}")
    if result.ok:
        _echo(f"wrote {output}")
        return
    failed = ", ".join(check for check, ok, _ in result.verdict if not ok)
    _echo(f"wrote {output}  (FAIL: the calibration did not pass every check: {failed}; see above)")
    # written, so that it can be looked at, but a script's `calibrate && inspect` stops here (exit 1, as a
    # sheet that fails): a calibration that fails a check measures sheets with an error it cannot state
    raise typer.Exit(1)


def _check_distinct(files, folders=(), inputs=(), read_folders=()):
    """Fail at once (exit 2) when two outputs are one file, an output is an input, or a file lies inside
    an output folder or a folder the command reads.

    Parameters
    ----------
    files : list of (str, Path or None)
        (option, path) of each output file; None: not asked for.
    folders : list of (str, Path or None)
        (option, path) of each output folder whose content the command writes or replaces.
    inputs : list of (str, Path)
        (what, path) of each file the command reads: no output may replace it.
    read_folders : list of (str, Path)
        (what, path) of each folder the command reads: no output may go into it.
    """
    read = {Path(p).resolve(): what for what, p in inputs if p is not None}
    for opt, p in files:
        if p is not None and Path(p).resolve() in read:
            raise BrailleCheckError(f"{opt} {p}: is {read[Path(p).resolve()]}, which the command reads; writing "
                                    f"there would destroy it: give the output another name")
    for what, folder in read_folders:
        root = Path(folder).resolve()
        for opt, p in files:
            if p is not None and root in Path(p).resolve().parents:
                raise BrailleCheckError(f"{opt} {p}: lies inside {what} {folder}, which the command reads; "
                                        f"give it a path outside that folder")
    seen: dict = {}
    for opt, p in files:
        if p is None:
            continue
        key = Path(p).resolve()
        if key in seen:
            raise BrailleCheckError(f"{opt} {p}: is the file {seen[key]} writes too; give each output its own name")
        seen[key] = opt
    for fopt, folder in folders:
        if folder is None:
            continue
        root = Path(folder).resolve()
        for key, opt in seen.items():
            if key == root or root in key.parents:
                raise BrailleCheckError(f"{opt} {key}: lies inside the {fopt} folder {folder}, which the command "
                                        f"writes over; give it a path outside that folder")


def _remove_earlier_scene(outdir: Path) -> int:
    """Remove the files of a scene an earlier ``synth`` wrote into `outdir` (named by its truth.json).

    A new scene with fewer views or other sheets would otherwise leave the earlier one's views
    beside its own, and calibrate would read them all. Only the files that truth.json names (and
    views/viewNN images, camera.yaml) are removed; anything else in the folder is kept.
    Returns the number of files removed.
    """
    import json

    outdir = Path(outdir)
    truth_path = outdir / "truth.json"
    if not truth_path.is_file():
        return 0
    try:
        truth = json.loads(truth_path.read_text())
    except (OSError, ValueError):
        truth = {}
    named = set()

    def walk(o, key=None):
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, k)
        elif isinstance(o, list):
            for v in o:
                walk(v, key)
        elif isinstance(o, str) and key in ("file", "files", "brf", "image"):
            named.add(o)

    walk(truth)
    root = outdir.resolve()
    files = {outdir / n for n in named} | set(outdir.glob("views/view[0-9][0-9]*.*"))
    files |= {outdir / "camera.yaml", truth_path}
    removed = 0
    for f in files:
        try:
            inside = f.resolve().is_relative_to(root)
        except OSError:
            inside = False
        if inside and f.is_file():
            f.unlink()
            removed += 1
    with contextlib.suppress(OSError):  # an emptied views/ of the earlier scene
        (outdir / "views").rmdir()
    return removed


def _said_replaced(outdir: Path, n_files: int) -> None:
    if n_files:
        _err_line(f"braillecheck: note: {outdir} held an earlier scene: its {counted(n_files, 'file')} "
                  f"{'was' if n_files == 1 else 'were'} removed first")


#: what each file option writes, by the suffixes that name it
_OUTPUT_KINDS = {"--pdf": ("a PDF", (".pdf",)), "--report": ("an HTML page", (".html", ".htm")),
                 "--html": ("an HTML page", (".html", ".htm")), "--csv": ("a CSV table", (".csv",))}
_KNOWN_SUFFIXES = {".pdf", ".html", ".htm", ".csv", ".json", ".png", ".jpg", ".jpeg", ".tif", ".tiff", ".txt"}


def _check_suffix(path: Path, option: str):
    """Refuse (exit 2) a file name whose suffix names another kind of file than `option` writes (`--pdf out.html`
    wrote a PDF under .html, which a browser then showed as garbage); a name without a suffix, or an unknown one, is
    taken as given."""
    kind = _OUTPUT_KINDS.get(option)
    suffix = Path(path).suffix.lower()
    if kind and suffix in _KNOWN_SUFFIXES and suffix not in kind[1]:
        raise BrailleCheckError(f"{option} {path}: writes {kind[0]}, but the name ends in {suffix}; give a name ending "
                                f"in {kind[1][0]} (e.g. {Path(path).with_suffix(kind[1][0])})")


def _check_creatable(path: Path, option: str, folder: bool = False):
    """Fail at once (exit 2) when `path` cannot be written: before any work is done."""
    path = Path(path)
    if not folder and path.is_dir():
        raise BrailleCheckError(f"{option} {path}: is a folder, expected a file name")
    if folder and path.exists() and not path.is_dir():
        raise BrailleCheckError(f"{option} {path}: cannot write there: it is a file, not a folder")
    probe = path if folder else path.parent
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise BrailleCheckError(f"{option} {path}: cannot write there: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise BrailleCheckError(f"{option} {path}: cannot write there: {probe} is not writable")
    import tempfile  # here: --help does not need it

    try:  # access() says yes to root everywhere, and file systems such as /proc refuse all the same
        tempfile.TemporaryFile(dir=probe).close()
    except OSError as exc:
        raise BrailleCheckError(f"{option} {path}: cannot write there: {probe} refuses new files "
                                f"({exc.strerror or exc})") from None


def _say_folder_made(path, option: str, out=None) -> None:
    """A file option's folder that does not exist is made when the file is written: said on stderr, unless it is the
    --out folder `out` (or inside it), which the run makes anyway (new user 25: --report /nonexist/dir/q.html made
    /nonexist/dir unsaid)."""
    folder = Path(path).parent
    if folder.exists():
        return
    if out is not None:
        root = Path(out).resolve()
        here = folder.resolve()
        if here == root or root in here.parents:
            return
    missing = folder
    while not missing.parent.exists() and missing.parent != missing:
        missing = missing.parent
    _err_line(f"braillecheck: note: {option} {path}: its folder {folder} does not exist: it is created"
              + (f" (from {missing})" if missing != folder else ""))


def _outside(items, paths, out, notes: list | None = None):
    """The inputs less the images of an earlier run's results inside the --out folder (a sheet folder's
    overlay and crops, which a folder or a '**' pattern would collect); an image named on the command
    line is always kept. Says how many were skipped."""
    root = Path(out).resolve()
    named = {Path(i).resolve() for i in items if Path(i).is_file()}

    def earlier_result(p: Path) -> bool:
        q = p.resolve()
        if q in named or root not in q.parents:
            return False
        return any((a / "summary.json").is_file() for a in q.parents if a == root or root in a.parents)

    keep = [p for p in paths if not earlier_result(Path(p))]
    if len(keep) < len(paths):
        if not keep:
            raise BrailleCheckError(f"every image given lies in an earlier run's results inside the --out folder "
                                    f"{out}; give the sheets, or another --out")
        said = f"skipped {counted(len(paths) - len(keep), 'image')} of earlier results inside the --out folder {out}"
        _err_line(f"braillecheck: note: {said}")
        if notes is not None:
            notes.append(said)

    def result_image(p: Path) -> bool:  # a sheet folder's overlay or crops, elsewhere than --out (new user 20: a
        # '**' over a scan folder holding an earlier run took its overlays for sheets, "4 pass" for 2 sheets)
        q = Path(p).resolve()
        return q not in named and any((a / "summary.json").is_file() and (a / "dots.csv").is_file()
                                      for a in list(q.parents)[:2])

    rest = [p for p in keep if not result_image(Path(p))]
    if len(rest) < len(keep):
        if not rest:
            raise BrailleCheckError("every image given lies in an earlier run's sheet folders (beside its "
                                    "summary.json and dots.csv); give the sheets")
        said = (f"skipped {counted(len(keep) - len(rest), 'image')} in earlier results' sheet folders (beside a "
                "summary.json and dots.csv: overlays, not sheets); name one to inspect it")
        _err_line(f"braillecheck: note: {said}")
        if notes is not None:
            notes.append(said)
    return rest


def _meaningless(detector: str, threshold: str, weighted: bool, min_strength: float, ink: bool, light: str) -> None:
    """Refuses (exit 2) the dot options that cannot apply to any sheet with the others given (new user 23: they were
    ignored unsaid). Those that may not apply to one sheet (--threshold on a sheet the auto detector reads as
    embossed) are said on its stderr and summary.json (pipeline.Inspector._options_not_used)."""
    given = [f"--threshold {threshold}"] * (threshold is not None) + ["--weighted-centroid"] * weighted
    if detector.strip().lower() == "matched" and given:
        raise BrailleCheckError(f"{' and '.join(given)}: the threshold detector's, and --detector matched does not "
                                "threshold; give --detector threshold (or leave them out)")
    strength = "" if min_strength == MIN_STRENGTH_DEFAULT else f"--min-strength {min_strength:g}"
    if strength and detector.strip().lower() == "threshold":
        raise BrailleCheckError(f"{strength}: the matched detector's (a share of the sheet's typical dot), and "
                                "--detector threshold does not use it; leave one of them out")
    if strength and ink:
        raise BrailleCheckError(f"{strength}: the matched detector's, and --ink dots are read by the threshold "
                                "detector; leave one of them out")
    if ink and light.strip().lower() != "auto":
        raise BrailleCheckError(f"--light {light}: ink dots have no highlight and shadow, and --ink reads them by "
                                "their darkness alone; leave --light out (or, for embossed dots, --ink)")


# ----------------------------------------------------------------------------------- inspect

@app.command(cls=PlainCommand)
def inspect(sheets: List[str] = typer.Argument(..., help="Sheet images: files, folders or globs."),
            calibration: Optional[Path] = typer.Option(None, help="Calibration file with an inspection plane."),
            dpi: Optional[float] = typer.Option(None, help="Scanner mode: the scan's resolution."),
            px_per_mm: Optional[str] = typer.Option(None, help="The scale in px/mm of a flat scan; auto: an "
                                                    "uncalibrated photo, the scale and plane from the standard's "
                                                    "nominal pitches (reads; absolute pitches not measured)."),
            standard: str = typer.Option("marburg-medium", help="Standard profile name or a YAML file."),
            out: Path = typer.Option(Path("braillecheck-out"), help="Output folder (one sub-folder per sheet)."),
            threshold: Optional[str] = typer.Option(None, help="Threshold detector (and ink): otsu (the default), "
                                                    "adaptive or a fixed grey level (e.g. 0.5451)."),
            min_strength: float = typer.Option(MIN_STRENGTH_DEFAULT, help="Matched detector: keep dots at least "
                                               "this strong, as a share of the sheet's typical dot (above 0, at "
                                               "most 0.9)."),
            min_dot_mm: float = typer.Option(0.5, help="Smallest dot diameter in mm; smaller objects are removed."),
            ink: bool = typer.Option(False, "--ink", metavar="", help="Ink-printed dots."),
            embossed: bool = typer.Option(False, "--embossed", metavar="",
                                          help="Embossed dots (default: decide from the image)."),
            detector: str = typer.Option("auto", help="auto, matched (light-and-shadow filter) or threshold."),
            light: str = typer.Option("auto", help="Where the light comes from: auto, top, bottom, left, right, "
                                      "or an angle in degrees (image x to the right, y down)."),
            side: str = typer.Option("recto", help="recto (this side), verso (the other side's pits) or both."),
            shared_light: bool = typer.Option(True, "--shared-light/--no-shared-light",
                                              help="With --light auto on a scanner or a calibrated camera: a sheet "
                                              "with one kind of dot (its light's sign a guess) borrows the light of "
                                              "the batch's sheets with both kinds, when two or more agree."),
            weighted: bool = typer.Option(False, "--weighted-centroid", metavar="",
                                          help="Intensity-weighted centroids."),
            expect: Optional[Path] = typer.Option(None, help="The job sent to the embosser (BRF, PEF or Unicode "
                                                  "braille): report missing and extra dots."),
            page: int = typer.Option(1, help="Page of the --expect job to compare with (1-based)."),
            orientation: str = typer.Option("auto", help="How the sheet lies in the image: auto, 0, 90, 180, 270."),
            jobs: int = typer.Option(1, help="Sheets inspected in parallel processes."),
            report: Optional[Path] = typer.Option(None, help="Also write the HTML QA report here."),
            pdf: Optional[Path] = typer.Option(None, help="Also write the report as an A4 PDF."),
            job: Optional[str] = typer.Option(None, help="Job (order) name, shown in summary.json and the report."),
            operator: Optional[str] = typer.Option(None, help="Who ran the inspection, shown in the report."),
            dask: Optional[str] = typer.Option(None, help="Run the sheets on a Dask distributed cluster at this "
                                               "scheduler ADDRESS (pip install -e \".[dask]\" in the clone); the "
                                               "workers must see the sheets and the --out folder."),
            lights: Optional[str] = typer.Option(None, help="The images are ONE sheet, one image per light: "
                                                 "DIRECTION[:ELEVATION_DEG] each, comma-separated (top, bottom, "
                                                 "left, right or an angle as --light, but on the rectified sheet: "
                                                 "the overlay's frame, the calibration's reference board's; "
                                                 "elevation above the sheet, default 35): measures every dot's "
                                                 "height."),
            check_elevation: bool = typer.Option(False, "--check-elevation", metavar="",
                                                 help="With --lights (experimental, "
                                                 "not reliable yet): also measure how far the lights' elevation is "
                                                 "off, from the tallest dots (summary.json "
                                                 "photometric.elevation_offset_deg; slower)."),
            ):
    """Inspect sheets: measure dots, cells and lines in mm and check them against a standard."""
    with _loading():  # pandas
        from .batch import run_batch
        from .fileio import collect_images
        from .options import (
            MAX_MIN_STRENGTH,
            MIN_STRENGTH_RANGE,
            DotOptions,
            DotSettings,
            InspectSettings,
            Orientation,
            Side,
            parse_scale,
        )
        from .standards import load_profile

    if ink and embossed:
        raise BrailleCheckError("give only one of --ink and --embossed")
    if jobs < 1:
        raise BrailleCheckError(f"--jobs {jobs}: must be 1 or more")
    if not 0 < min_strength <= MAX_MIN_STRENGTH:  # (options.MAX_MIN_STRENGTH: measured)
        raise BrailleCheckError(f"--min-strength {min_strength:g}: {MIN_STRENGTH_RANGE}")
    _meaningless(detector, threshold, weighted, min_strength, ink, light)
    for opt, p in (("--report", report), ("--pdf", pdf)):
        if p is not None:
            _check_creatable(p, opt)
            _say_folder_made(p, opt, out)
    _check_creatable(out, "--out", folder=True)
    for opt, p in (("--report", report), ("--pdf", pdf)):
        if p is not None and Path(p).resolve() == Path(out).resolve():
            raise BrailleCheckError(f"{opt} {p}: is the --out folder; give the report a file name, e.g. "
                                    f"{Path(out) / 'qa.html'}")
    outputs = [("the --out folder's batch.json", Path(out) / "batch.json"),
               ("the --out folder's violations.csv", Path(out) / "violations.csv"), ("--report", report),
               ("--pdf", pdf)]
    _check_distinct(outputs)
    if lights is not None and light.strip().lower() != "auto":  # (new user 24: the first light was used, unsaid)
        raise BrailleCheckError(f"--light {light}: with --lights each image's light is given there (the first "
                                f"image's light is its first entry); leave --light out")
    if lights is not None and ink:  # (new user 24: PASS, heights measured, --ink ignored)
        raise BrailleCheckError("--ink: --lights measures embossed dots' heights from their shading, and ink dots "
                                "have none; leave one of them out")
    if not shared_light and (lights is not None or light.strip().lower() != "auto"):  # nothing to turn off: said once
        # (new user 24: --no-shared-light with --light top was taken unsaid)
        _err_line("braillecheck: note: --no-shared-light: nothing to turn off, "
                  + ("--lights inspects one sheet" if lights is not None else
                     f"the light is given (--light {light}) and no sheet borrows one")
                  + " (the batch's light is lent only with --light auto)")
    if check_elevation and lights is None:
        raise BrailleCheckError("--check-elevation: measures the lights' elevation from the dots' heights; it "
                                "needs --lights (several images of one sheet)")
    opts = DotOptions(mode="ink" if ink else "embossed" if embossed else "auto", detector=detector,
                      threshold=threshold, min_dot_mm=min_dot_mm, light=light, weighted_centroid=weighted,
                      min_strength=min_strength)
    DotSettings.parse(opts)  # bad option values fail before the images are searched
    parse_scale(calibration, px_per_mm, dpi)  # and before the pipeline's modules load (a second of CPU)
    load_profile(standard)
    settings = InspectSettings(calibration=str(calibration) if calibration else None, dpi=dpi, px_per_mm=px_per_mm,
                               standard=standard, dot_options=opts, side=Side.parse(side, "side"),
                               expect=str(expect) if expect else None, page=page,
                               orientation=Orientation.parse(orientation), messages="cli")
    if page != 1 and expect is None:
        raise BrailleCheckError(f"--page {page}: picks a page of the --expect job; give --expect too")
    input_notes: list = []  # what the inputs' expansion left out or took once: stderr and batch.json
    paths = _outside(sheets, collect_images(sheets, "sheet", notes=input_notes), out, notes=input_notes)
    _check_distinct(outputs, inputs=[("a sheet", p) for p in paths] + [
        ("the --calibration file", calibration), ("the --expect file", expect)])
    for opt, p in (("--report", report), ("--pdf", pdf)):  # (after: an output over an input is said as that)
        if p is not None:
            _check_suffix(p, opt)
    from .sheet_id import sheet_ids

    if report or pdf:  # a report inside a sheet's folder would be deleted when the folder is renamed into place
        ids = sheet_ids(paths[:1] if lights is not None else paths)
        _check_distinct([("--report", report), ("--pdf", pdf)],
                        folders=[(f"sheet {i}'s", Path(out) / i) for i in ids])
    if lights is not None:
        from .photometric import run_lit

        if jobs != 1 or dask:
            raise BrailleCheckError("--lights: the images are one sheet, inspected in one process; --jobs and "
                                    "--dask do not apply")
        raise typer.Exit(run_lit(paths, settings, lights, out, report=report, pdf=pdf,
                                 meta={"job": job, "operator": operator}, echo=_echo, err=_error_line,
                                 check_elevation=check_elevation))
    phase: dict = {}  # how far run_batch got, for what an interrupt left
    one_process = jobs == 1 and not dask
    if one_process:  # the first sheet read (decoded) in a thread while the pipeline's modules load
        from .fileio import prefetch_gray

        prefetch_gray(str(paths[0]), "sheet image")
    try:
        with _loading():  # the pipeline's modules (scipy, cv2), loaded by run_batch else, after the checks above
            from . import output, pipeline  # noqa: F401
        if one_process:  # the scipy the processing needs later: in a thread beside its start (and the libraries'
            from .lazy_scipy import preload  # versions summary.json reads from their metadata)

            preload(freeze=bool(_state.get("program")), then=pipeline.versions_ahead)
        # piped, the bar is disabled: not built at all (rich's import is a tenth of a second of a sheet's run); nor
        # for one sheet, whose bar would say 0/1 until its own line says it is done (on a terminal, 3 MP camera
        # view, 8 alternated runs each under SCHED_FIFO: with the bar 1.760 s wall median, 2.493 s CPU, without
        # it 1.645 s, 2.301 s: rich's import and its refresh thread, issue #17)
        code = run_batch(paths, settings, out, jobs=jobs, report=report, pdf=pdf,
                         progress=None if _piped() or len(paths) < 2 else _progress,
                         echo=_echo, err=_error_line, debug=_state["debug"],
                         meta={"job": job, "operator": operator}, dask=dask, shared_light=shared_light,
                         phase=phase, input_notes=input_notes)
    except KeyboardInterrupt:  # typer would turn it into a silent exit 130
        _state["interrupt_said"] = True
        at = phase.get("at")
        if at == "report":  # (a second interrupt, after the first stopped the sheets: those words were said)
            again = f"--html '{report or Path(out) / 'report.html'}'" + (f" --pdf '{pdf}'" if pdf else "")
            _err_line(f"braillecheck: interrupted while writing the report: the sheets' folders, batch.json and "
                      f"violations.csv in {out} are complete; `braillecheck report '{out}' {again}` writes it")
        elif at is None:
            _err_line("braillecheck: interrupted before the batch began: nothing was written")
        else:
            _err_line("braillecheck: interrupted: finished sheets keep their complete folders; the sheets not "
                      "inspected are listed in batch.json" + (" and the report" if report or pdf else ""))
        raise typer.Exit(130) from None
    finally:
        if one_process:  # a first sheet not inspected (an error first): its image not kept for another call
            from .fileio import drop_prefetched

            drop_prefetched()
    raise typer.Exit(code)


# ------------------------------------------------------------------------------------ report

def _default_report_html(results: List[Path]) -> Path:
    """`braillecheck report RESULTS` without --html (new user 27: the re-run error's `braillecheck report
    out/scan_001_copy` failed "Missing option '--html'"): RESULTS/report.html for a batch's folder, and beside a
    sheet's folder (it holds a summary.json; the report writes nothing into a folder it reads) RESULTS-report.html;
    more than one RESULTS: refused, naming --html."""
    if len(results) != 1:
        raise BrailleCheckError(f"{len(results)} results folders given: name the report to write, --html FILE.html")
    folder = Path(results[0])
    if (folder / "summary.json").is_file():
        return folder.parent / f"{folder.resolve().name}-report.html"
    return folder / "report.html"


@app.command(cls=PlainCommand)
def report(results: List[Path] = typer.Argument(..., help="Inspection output folders, or their parent."),
           html_out: Optional[Path] = typer.Option(
               None, "--html", help="The self-contained HTML report to write [default: RESULTS/report.html for a "
               "batch's folder, RESULTS-report.html beside a sheet's folder]."),
           csv: Optional[Path] = typer.Option(None, help="One combined CSV of all violations, with the sheet name."),
           title: str = typer.Option("braillecheck QA report", help="Title of the report."),
           pdf: Optional[Path] = typer.Option(None, help="Also write the report as an A4 PDF."),
           job: Optional[str] = typer.Option(None, help="Job (order) name for the report."),
           operator: Optional[str] = typer.Option(None, help="Who ran the inspection."),
           ):
    """Write a self-contained HTML QA report (and a combined CSV) from inspection results."""
    from .report import find_records, write_report

    default_html = html_out is None
    if default_html:
        html_out = _default_report_html(results)
    for opt, p in (("--html", html_out), ("--csv", csv), ("--pdf", pdf)):
        if p is not None:
            _check_suffix(p, opt)
            _check_creatable(p, opt)
    records = find_records(results)
    earlier = [r["id"] for r in records if r.get("earlier_run")]
    if earlier:  # said: a second run into the same --out lists only its own sheets in batch.json
        _err_line(f"braillecheck: note: {counted(len(earlier), 'sheet folder')} of earlier runs, not in the last "
                  f"batch.json, {'is' if len(earlier) == 1 else 'are'} reported too: "
                  f"{', '.join(map(str, earlier[:5]))}{' ...' if len(earlier) > 5 else ''} "
                  f"(remove them, or give the sheet folders to report, to leave them out)")
    kept = [f"{r['id']} (run {r['kept_run']})" for r in records if r.get("kept_run")]
    if kept:  # (batch.json keeps an earlier run's sheets that a re-run did not inspect again: new user 25)
        _err_line(f"braillecheck: note: {counted(len(kept), 'sheet')} of earlier runs into the same folder, which "
                  f"batch.json keeps, {'is' if len(kept) == 1 else 'are'} reported too: {', '.join(kept[:5])}"
                  f"{' ...' if len(kept) > 5 else ''} (give the sheet folders to report to leave them out)")
    _check_distinct([("--html", html_out), ("--csv", csv), ("--pdf", pdf)],
                    inputs=[("a batch listing", Path(r) / "batch.json") for r in results],
                    read_folders=[("the sheet folder", Path(r["outdir"])) for r in records if r.get("outdir")])
    meta = {k: v for k, v in (("job", job), ("operator", operator)) if v}
    for opt, p in (("--html", html_out), ("--csv", csv), ("--pdf", pdf)):
        if p is not None:
            _say_folder_made(p, opt)
    write_report(records, html_out, csv, title, meta=meta or None, pdf_path=pdf)
    _echo(f"report of {counted(len(records), 'sheet')}: {html_out}" + (" (no --html given)" if default_html else "")
          + (f", violations: {csv}" if csv else "")
          + (f", PDF: {pdf}" if pdf else ""))


# -------------------------------------------------------------------------------------- demo

@app.command(cls=PlainCommand)
def demo(outdir: Path = typer.Argument(Path("demo-out"), help="Folder for the demo's results.")):
    """Run the whole job on the bundled data: calibrate, inspect the sample sheets, write the report."""
    from .demo import run_demo

    raise typer.Exit(run_demo(outdir, progress=_progress, echo=_echo, err=_error_line))


# -------------------------------------------------------------------------------------- main

#: the BLAS libraries' thread counts the command line sets, each unless one of the variables the library
#: reads is set already (OpenBLAS reads OPENBLAS_NUM_THREADS, then GOTO_NUM_THREADS, then OMP_NUM_THREADS; MKL
#: MKL_NUM_THREADS, then OMP_NUM_THREADS)
BLAS_THREADS = {"OPENBLAS_NUM_THREADS": ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS"),
                "MKL_NUM_THREADS": ("MKL_NUM_THREADS", "OMP_NUM_THREADS")}


def blas_one_thread(environ=os.environ) -> None:
    """One BLAS thread by default, before numpy is imported. numpy and scipy each load their own OpenBLAS,
    which starts a thread per further core that spins for CPU when the library loads (the inspection's
    imports 0.98 -> 0.69 s of CPU on a quiet machine, issue #17); the work does not use them: with and
    without them the main thread's CPU of an inspection is the same (0.85 s on the 3 MP camera view,
    1.15 s on a DSBI page; `braillecheck calibrate` likewise), so they take no work off it. A user's own
    setting wins; the --jobs workers inherit it (a Dask nanny sets the same for its workers by default).
    OpenCV's threads are not BLAS's and stay as they are."""
    for name, read in BLAS_THREADS.items():
        if not any(environ.get(k) for k in read):
            environ[name] = "1"


def main(argv=None):
    """Entry point: maps errors to exit codes and one-line messages."""
    if "numpy" not in sys.modules:  # the libraries read it when loaded; a host process's own numpy is left alone
        blas_one_thread()
    _state.pop("interrupt_said", None)
    _state.pop("stdout_closed", None)
    args = list(sys.argv[1:] if argv is None else argv)
    if "--debug" in args:  # `inspect ... --debug` (once or more): as if given once, before the command
        args = ["--debug"] + [a for a in args if a != "--debug"]
    argv = args
    try:
        rv = app(args=argv, standalone_mode=False)  # without standalone mode click returns Exit codes
        if rv == 130 and not _state.get("interrupt_said"):  # typer's KeyboardInterrupt, before a command said it
            _err_line("braillecheck: interrupted")
        if isinstance(rv, int) and rv:
            sys.exit(rv)
    except BrailleCheckError as exc:
        if _state["debug"]:  # the traceback, and still the exit code of bad input
            import traceback

            traceback.print_exc()
        _error_line(f"braillecheck: error: {exc}")
        sys.exit(exc.exit_code)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        _err_line("braillecheck: interrupted")
        sys.exit(130)
    except Exception as exc:  # usage errors (typer's click exceptions) and the unexpected
        if type(exc).__name__ == "Abort":
            _err_line("braillecheck: interrupted")
            sys.exit(130)
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):  # a usage error: click prints it
            exc.show()
            sys.exit(2)
        if _state["debug"]:
            raise
        _err_line(f"braillecheck: internal error: {type(exc).__name__}: {exc} (run with --debug for details)")
        sys.exit(3)
    sys.exit(0)


def _leave(code) -> None:
    """End the program with `code` (as sys.exit takes it) without the interpreter's teardown: the atexit
    handlers run and stdout and stderr are flushed, then os._exit. Freeing every module's objects one by one
    (numpy, pandas, scipy, cv2: about 30,000 objects) is 0.2 s of CPU at the end of every inspection, work
    whose only effect is on a process that is ending (issue #17). The normal exit instead when something
    could still need it: a thread other than the main one still running (the interpreter joins those), a
    profiler or tracer set (cProfile prints after the program returns), python -i, or an output that
    cannot be flushed (the interpreter's exit then tries once more; a stdout closed by its reader while a
    command ran was sent to /dev/null by :func:`_echo`, so its flush does not fail)."""
    if code is None:
        code = 0
    elif not isinstance(code, int):  # sys.exit("message"): printed, exit code 1
        _err_line(f"{code}")
        code = 1
    import threading

    others = [t for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon and t.is_alive()]
    if others or sys.flags.inspect or sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    import atexit

    atexit._run_exitfuncs()  # the handlers (multiprocessing's, coverage's, weakref finalizers), once: they are
    try:  # cleared after running
        for stream in (sys.stdout, sys.stderr, sys.__stdout__, sys.__stderr__):
            if stream is not None:
                stream.flush()
    except (OSError, ValueError):
        sys.exit(code)
    os._exit(code)


def run() -> None:
    """The program's entry point (the ``braillecheck`` script and ``python -m braillecheck`` through
    ``braillecheck.__main__``; also ``python -m braillecheck.cli``): `main`, then the exit without the
    interpreter's teardown (:func:`_leave`). Code that calls `main` itself (tests, a host program) gets its
    SystemExit as before."""
    _state["program"] = True
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code
    _leave(code)


if __name__ == "__main__":
    run()

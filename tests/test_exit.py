"""The program's exit (braillecheck.cli.run / _leave): no interpreter teardown, but nothing of the run lost:
the exit code, piped output, atexit handlers and running threads (issue #17)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

#: a module-level object whose finalizer prints: the interpreter's teardown runs it, os._exit does not
PROLOGUE = ("import atexit, os, sys, threading, time\n"
            "from braillecheck import cli\n"
            "class Noisy:\n"
            "    def __del__(self):\n"
            "        os.write(1, b'torn down\\n')\n"
            "noisy = Noisy()\n")


def _run(code: str):
    return subprocess.run([sys.executable, "-c", PROLOGUE + code], capture_output=True, text=True, timeout=60)


def test_exit_skips_the_teardown_but_keeps_the_code_output_and_atexit():
    """The exit code as given, the whole of a large unflushed piped stdout (no newline at its end) and of
    stderr, the atexit handlers run once; module teardown (the finalizer) skipped."""
    done = _run("atexit.register(lambda: print('atexit ran'))\n"
                "sys.stdout.write('x' * 300000)\n"
                "sys.stderr.write('e' * 100)\n"
                "cli._leave(3)\n")
    assert done.returncode == 3, done.stderr
    assert done.stdout.startswith("x" * 300000)
    assert done.stdout[300000:] == "atexit ran\n"  # once; no 'torn down'
    assert done.stderr == "e" * 100


@pytest.mark.parametrize("code, rc, err", [(None, 0, ""), (0, 0, ""), (2, 2, ""), ("'bad input'", 1, "bad input\n")])
def test_exit_codes_as_sys_exit_takes_them(code, rc, err):
    done = _run(f"cli._leave({code})\n")
    assert (done.returncode, done.stderr) == (rc, err)
    assert "torn down" not in done.stdout


def test_a_running_thread_is_waited_for():
    """A thread other than the main one still running: the normal exit (the interpreter joins it), so its
    work finishes."""
    done = _run("t = threading.Thread(target=lambda: (time.sleep(0.3), print('thread done', flush=True)))\n"
                "t.start()\n"
                "cli._leave(0)\n")
    assert done.returncode == 0
    assert "thread done" in done.stdout


def test_a_profiler_gets_its_normal_exit():
    """Under a profiler (cProfile prints when the program returns) the normal exit, teardown and all."""
    done = _run("import cProfile\ncProfile.Profile().enable()\ncli._leave(0)\n")
    assert done.returncode == 0
    assert "torn down" in done.stdout


def test_run_is_main_then_the_fast_exit():
    """run(): main's exit code (2: a usage error), without the teardown."""
    done = _run("sys.argv = ['braillecheck', 'inspect', '--jobs', '0', 'none.png']\ncli.run()\n")
    assert done.returncode == 2, done.stderr
    assert "--jobs 0" in done.stderr
    assert "torn down" not in done.stdout


def test_inspect_loads_its_libraries_without_collecting_garbage(tmp_path):
    """`inspect` pauses the collector while its libraries load (about 120 collections otherwise, 0.03-0.08 s of
    CPU, that free nothing) and enables it again after; a missing sheet is still the one-line error, said before
    pandas is imported (issue #17: the preload thread imports it beside the processing; its pause is
    test_written_together's)."""
    code = ("import gc, sys\n"
            "from braillecheck import cli\n"
            "n = [0]\n"
            "gc.callbacks.append(lambda phase, info: n.__setitem__(0, n[0] + (phase == 'start')))\n"
            "try:\n"
            f"    cli.main(['inspect', 'no-such.png', '--dpi', '200', '--out', {str(tmp_path / 'out')!r}])\n"
            "except SystemExit as e:\n"
            "    print(e.code, n[0], gc.isenabled(), 'pandas' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    rc, collections, enabled, pandas = done.stdout.split()
    assert (rc, enabled, pandas) == ("2", "True", "False"), done.stderr
    assert int(collections) < 20, collections
    assert done.stderr.strip() == "braillecheck: error: no-such.png: no such sheet file"


def test_a_ctrl_c_before_the_batch_says_it_wrote_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C while the libraries load (before the batch: seconds under load) exited 130 with no word (typer
    turns the KeyboardInterrupt into a bare exit code); now stderr says it, and that nothing was written."""
    from braillecheck import batch, cli

    image = tmp_path / "sheet.png"
    image.write_bytes(b"never read")

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch, "run_batch", interrupted)
    with pytest.raises(SystemExit) as exc:
        cli.main(["inspect", str(image), "--dpi", "200", "--out", str(tmp_path / "out")])
    assert exc.value.code == 130
    assert capsys.readouterr().err == "braillecheck: interrupted before the batch began: nothing was written\n"
    from braillecheck import fileio

    monkeypatch.setattr(fileio, "collect_images", interrupted)  # any other command's step: the plain word
    with pytest.raises(SystemExit) as exc:
        cli.main(["inspect", str(image), "--dpi", "200", "--out", str(tmp_path / "out")])
    assert exc.value.code == 130
    assert capsys.readouterr().err == "braillecheck: interrupted\n"


def test_python_m_braillecheck_and_bad_input_with_stderr_closed():
    """`python -m braillecheck` is the command line; with its stderr closed, bad input still exits 2 (the
    message had nowhere to go and the error about that made it 1)."""
    done = subprocess.run([sys.executable, "-m", "braillecheck", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.startswith("braillecheck "), done
    done = subprocess.run(["sh", "-c", f"'{sys.executable}' -m braillecheck inspect none.png --dpi 200 2>&-"],
                          capture_output=True, text=True)
    assert done.returncode == 2, done


def test_a_folder_whose_images_lie_in_subfolders_is_told_the_pattern_of_their_own_suffix(tmp_path, capsys):
    """The hint for images in subfolders names the suffix they have (it always said *.jpg: a user who pasted it
    for a folder of PNG scans got 'pattern matches no file')."""
    from braillecheck import fileio
    from braillecheck.errors import BrailleCheckError

    (tmp_path / "a" / "b").mkdir(parents=True)
    for name in ("p1.png", "p2.png", "p3.jpg"):
        (tmp_path / "a" / "b" / name).write_bytes(b"x")
    with pytest.raises(BrailleCheckError, match="holds no images \\(3 in its subfolders") as exc:
        fileio.collect_images([tmp_path / "a"])
    hints = re.findall(r"'([^']+)'", str(exc.value).split("give ")[1])
    # every suffix there, the commonest first (one pattern of the commonest took 2 of the 3)
    assert hints[0].endswith("*.png") and len(fileio.collect_images(hints)) == 3, hints
    (tmp_path / "a" / "top.png").write_bytes(b"x")
    assert fileio.collect_images([tmp_path / "a"]) == [tmp_path / "a" / "top.png"]
    assert "3 images in its subfolders are not used; give '" in capsys.readouterr().err
    # the folder and the pattern together take every image: no note (a new user was told to give the glob given)
    both = fileio.collect_images([tmp_path / "a", str(tmp_path / "a" / "**" / "*")])
    assert len(both) == 4 and "not used" not in capsys.readouterr().err
    fileio.collect_images([tmp_path / "a", str(tmp_path / "a" / "**" / "*.png")])  # the .jpg still not used
    assert "1 image in its subfolders is not used" in capsys.readouterr().err


def test_the_subfolder_hint_takes_the_folders_own_scans_of_every_suffix_spelling(tmp_path, capsys):
    """New user 23: the hint 'batch/**/*.jpg' left out the folder's own 'Scan (1).JPG' and 'scan 2.jpeg' (glob's
    suffixes are case-sensitive): the patterns it names take every image the folder and its subfolders hold."""
    from braillecheck import fileio

    (tmp_path / "batch" / "sub").mkdir(parents=True)
    for name in ("Scan (1).JPG", "scan 2.jpeg", "sub/deep.jpg", "notes.txt"):
        (tmp_path / "batch" / name).write_bytes(b"x")
    assert len(fileio.collect_images([tmp_path / "batch"])) == 2
    note = [x for x in capsys.readouterr().err.splitlines() if "in its subfolders is not used" in x]
    assert len(note) == 1, note
    hints = re.findall(r"'([^']+)'", note[0].split("give ")[1])
    assert sorted(p.name for p in fileio.collect_images(hints)) == ["Scan (1).JPG", "deep.jpg", "scan 2.jpeg"], hints


def test_a_scanner_share_every_input_accounted_for_once(tmp_path, capsys):
    """Session 20's sweep: a Mac's ._scan001.png beside each scan was read as a sheet (the batch exit 2, the real
    scan's id lengthened), a link whose target is gone was left out silently, and '**' over a folder linked inside
    itself found each file at every depth of the loop (ids hundreds of characters long, then an internal error)."""
    import os

    from braillecheck import fileio
    from braillecheck.errors import BrailleCheckError
    from braillecheck.sheet_id import sheet_ids

    d = tmp_path / "share"
    (d / "a").mkdir(parents=True)
    for name in ("scan001.png", "._scan001.png", "a/scan002.png"):
        (d / name).write_bytes(b"x")
    os.symlink(d / "gone.png", d / "broken.png")
    os.symlink(d, d / "a" / "loop")
    assert fileio.collect_images([d]) == [d / "broken.png", d / "scan001.png"]
    err = capsys.readouterr().err
    assert "1 hidden file skipped (._scan001.png" in err, err
    with pytest.raises(BrailleCheckError, match="a link to .*gone.png, which does not exist"):
        fileio.read_gray(d / "broken.png")
    found = fileio.collect_images([str(d / "**" / "*.png")])
    assert found == [d / "a" / "scan002.png", d / "broken.png", d / "scan001.png"], found
    # two links back up the tree: glob's 2^40 paths (new user 20: the command hung); each folder searched once
    os.symlink(d, d / "a" / "up")
    assert fileio.collect_images([str(d / "**" / "*.png")]) == found
    assert fileio.collect_images([str(d / "**")]) == found  # (the links themselves are no broken inputs)
    assert max(map(len, sheet_ids([Path("/" + "/".join(["loop-a"] * 60)) / "s.png", Path("/x/s.png")]))) <= 120


def test_a_ctrl_c_while_the_command_line_loads_is_one_line():
    """A review: Ctrl-C in the first tenths of a second (the script importing typer) printed a traceback. The
    script's entry point now catches it: one line, exit 130. (The interrupt is raised at typer's import.)"""
    import tomllib

    scripts = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["braillecheck"] == "braillecheck.__main__:run"
    code = ("import builtins\nreal = builtins.__import__\n"
            "def imp(name, *a, **kw):\n    if name == 'typer':\n        raise KeyboardInterrupt\n"
            "    return real(name, *a, **kw)\n"
            "builtins.__import__ = imp\nfrom braillecheck.__main__ import run\nrun()\n")
    done = subprocess.run([sys.executable, "-c", code, "inspect", "x.png"], capture_output=True, text=True)
    assert (done.returncode, done.stderr) == (130, "braillecheck: interrupted\n"), done


def test_an_earlier_runs_overlays_are_not_taken_for_sheets(tmp_path, capsys):
    """New user 20: '**' over a scan folder that held an earlier run's results took its overlays for sheets ("4 pass"
    for 2 sheets); only a --out folder's own results were skipped."""
    from braillecheck import cli, fileio

    (tmp_path / "scans" / "results" / "p1").mkdir(parents=True)
    for name in ("scans/p1.png", "scans/results/p1/overlay.png", "scans/results/p1/summary.json",
                 "scans/results/p1/dots.csv"):
        (tmp_path / name).write_bytes(b"x")
    pattern = str(tmp_path / "scans" / "**" / "*.png")
    paths = fileio.collect_images([pattern])
    assert len(paths) == 2
    assert cli._outside([pattern], paths, tmp_path / "out") == [tmp_path / "scans" / "p1.png"]
    assert "skipped 1 image in earlier results' sheet folders" in capsys.readouterr().err
    named = tmp_path / "scans" / "results" / "p1" / "overlay.png"  # named on the command line: kept
    assert cli._outside([named], [named], tmp_path / "out") == [named]

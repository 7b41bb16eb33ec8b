"""The command line's start-up: what `--help`, option parsing and `inspect` import (issue #17), and the
plain option conversion (braillecheck.cli_types) against typer's own, value by value."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from braillecheck import cli, cli_types

typer = pytest.importorskip("typer")
needs_adapters = pytest.mark.skipif(cli_types.RuntimeParam is None, reason="this typer converts with click")


def _modules(code: str) -> set:
    """The modules a fresh interpreter holds after running `code`."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    return set(json.loads(out.splitlines()[-1]))


HEAVY = ("numpy", "pandas", "scipy", "cv2", "matplotlib", "skimage", "yaml")


def _top(mods):
    return {m.split(".")[0] for m in mods}


def test_help_and_cli_import_stay_light():
    """`import braillecheck.cli` and `braillecheck --help` load none of the libraries an inspection needs
    (each is 0.05-0.4 s of CPU), nor pydantic (typer's converters, see braillecheck.cli_types), nor rich
    (typer's rich help: rich, markdown_it and pygments, about 0.13 s of CPU)."""
    mods = _top(_modules("import braillecheck.cli"))
    assert not mods & set(HEAVY + ("pydantic", "rich")), mods & set(HEAVY + ("pydantic", "rich"))
    mods = _top(_modules("import sys\nfrom braillecheck.cli import main\n"
                         "try:\n    main(['--help'])\nexcept SystemExit:\n    pass"))
    unwanted = set(HEAVY + ("pydantic", "rich", "markdown_it", "pygments"))
    assert not mods & unwanted, mods & unwanted


def test_plain_help_lists_every_command_whole(capsys):
    """The plain help lists each command with its whole first sentence (click's default cuts it at the
    terminal's width with '...'), and shows the option help as written (no rich markup escapes left in it)."""
    for args in (["--help"], ["inspect", "--help"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(args)
        assert exc.value.code == 0
        out = " ".join(capsys.readouterr().out.split())
        assert "\\[" not in out
        if args == ["--help"]:
            assert len(cli.app.registered_commands) == 5
            for command in cli.app.registered_commands:
                first = " ".join(command.callback.__doc__.split("\n\n")[0].split())
                assert f"{command.name or command.callback.__name__} {first}" in out, command
        else:
            assert 'pip install -e ".[dask]" in the clone' in out


@pytest.mark.parametrize("given, expect", [
    ({}, {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}),
    ({"OPENBLAS_NUM_THREADS": "3"}, {"OPENBLAS_NUM_THREADS": "3", "MKL_NUM_THREADS": "1"}),
    ({"MKL_NUM_THREADS": "2"}, {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "2"}),
    ({"GOTO_NUM_THREADS": "2"}, {"GOTO_NUM_THREADS": "2", "MKL_NUM_THREADS": "1"}),
    ({"OMP_NUM_THREADS": "4"}, {"OMP_NUM_THREADS": "4"}),  # both libraries read it: the user's choice
])
def test_blas_thread_default_leaves_the_users_setting(given, expect):
    environ = dict(given)
    cli.blas_one_thread(environ)
    assert environ == expect


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="counts threads in /proc")
def test_cli_process_loads_blas_with_one_thread():
    """A command-line process (main) sets the default before numpy and scipy load their OpenBLAS: no
    BLAS threads are started (without it, each library starts one per further core), and the --jobs
    workers, spawned with this environment, inherit it; a user's own OPENBLAS_NUM_THREADS is kept."""
    code = ("import os, sys\nfrom braillecheck.cli import main\ntry:\n    main(['--version'])\n"
            "except SystemExit:\n    pass\nimport numpy, scipy.linalg\n"
            "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))")
    env = {k: v for k, v in os.environ.items() if k not in cli.BLAS_THREADS["OPENBLAS_NUM_THREADS"]}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split()[-2:] == ["1", "1"], out.stdout
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split()[-2] == "2", out.stdout


@pytest.mark.parametrize("scale, said", [(["--dpi", "-5"], "--dpi -5: must be a positive number"),
                                         (["--dpi", "200", "--standard", "nope"], "unknown standard 'nope'")])
def test_a_bad_scale_or_standard_fails_before_the_pipeline_loads(tmp_path, scale, said):
    """A mistyped scale or standard is said at once (exit 2, one line), before scipy and OpenCV load for the
    pipeline: about half a second of CPU instead of a second."""
    image = tmp_path / "sheet.png"
    image.write_bytes(b"not looked at")
    args = ["inspect", str(image), "--out", str(tmp_path / "out"), *scale]
    code = (f"import sys\nfrom braillecheck.cli import main\ntry:\n    main({args!r})\n"
            f"except SystemExit as e:\n    print('exit', e.code, file=sys.stderr)")
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stderr.splitlines()[-1] == "exit 2", out.stderr
    assert said in out.stderr and "Traceback" not in out.stderr, out.stderr
    mods = set(json.loads(out.stdout.splitlines()[-1]))
    assert not {"scipy", "cv2"} & _top(mods) and "braillecheck.pipeline" not in mods
    assert not (tmp_path / "out").exists()


def test_inspect_loads_only_what_it_uses(tmp_path):
    """A whole `braillecheck inspect` process (a small 150 dpi scan, every output written) does not load
    pydantic (typer's converters: about 0.1 s of CPU), the calibration's, the HTML report's, the plots' or
    --px-per-mm auto's modules, matplotlib or scikit-image (the threshold detector's): none of them is used."""
    from braillecheck import synth as S

    scan = S.render_scanner_sheet(tmp_path, "scan", S.SheetSpec(pages_text=",A SAMPLE SHEET\n#ABC #DEF\n"),
                                  dpi=150, seed=1)
    args = ["inspect", str(tmp_path / scan["file"]), "--dpi", "150", "--out", str(tmp_path / "out"),
            "--min-strength", "0.4", "--light", "top", "--jobs", "1", "--embossed", "--page", "1"]
    mods = _modules(f"from braillecheck.cli import main\ntry:\n    main({args!r})\n"
                    f"except SystemExit as e:\n    assert e.code in (0, 1), e.code")
    assert (tmp_path / "out" / "scan" / "overlay.png").is_file()
    assert "pandas" in _top(mods) and "cv2" in _top(mods)  # it did inspect
    unused = {"braillecheck.calibration", "braillecheck.calib_refine", "braillecheck.report", "braillecheck.plots",
              "braillecheck.selfcal"}
    assert not unused & mods, unused & mods
    assert not {"matplotlib", "skimage"} & _top(mods)
    assert "rich" not in _top(mods)  # piped: no progress bar (and the help is plain)
    if cli_types.RuntimeParam is not None:
        assert "pydantic" not in _top(mods)


# values a command line (strings) or an option's default can give; most are plain, some only typer's adapter
# can judge (spaces, underscores, nan, hexadecimal, other scripts' digits, a lone surrogate of an undecodable argv)
STRINGS = ["0", "7", "-3", "+5", "007", "-0", "12345678901234567", "1.5", "-2.25", ".5", "5.", "+.5e-3", "1e3",
           "1E-3", "2.5e+2", "1e999", "1e400", "abc", "", " 1", "1 ", "1_000", "nan", "NaN", "inf", "-inf", "0x10",
           "\u0661\u0662", "x\udcff", "\u00fcn\u00efcode", "a b", "-", "9" * 30, "1,5", "true", "no"]
OTHERS = [3, 0, 2.5, -0.0, True, False, float("nan"), Path("a/b.png"), Path(""), ["a", "b"], ("a",), [],
          ["a", 1], ("x\udcff",), b"raw"]


def _outcome(runtime, value, param, ctx):
    try:
        out = runtime._coerce_value(value, param=param, ctx=ctx)
    except Exception as exc:  # typer's BadParameter, or a converter's own error
        return "error", type(exc).__name__, str(exc)
    return "ok", type(out), repr(out)


@needs_adapters
def test_plain_conversion_is_typers(tmp_path, monkeypatch):
    """Every option PlainParam converts, every value above: the same value and type as typer's own
    pydantic adapter, or the same error (the values PlainParam does not take go to that adapter)."""
    from typer._click import Context
    from typer._coercion import build_runtime_param

    monkeypatch.chdir(tmp_path)
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "b.png").write_bytes(b"x")
    group = typer.main.get_command(cli.app)
    commands = [group] + list(group.commands.values())
    compared = plain = 0
    for cmd in commands:
        ctx = Context(cmd)
        for param in cmd.get_params(ctx):
            runtime = param._runtime_param
            if not isinstance(runtime, cli_types.PlainParam):
                continue
            own = build_runtime_param(param.type_descriptor)
            for value in STRINGS + OTHERS + [[s] for s in STRINGS]:
                got, want = _outcome(runtime, value, param, ctx), _outcome(own, value, param, ctx)
                assert got == want, (cmd.name, param.name, value)
                compared += 1
                if runtime.annotation is not Path and cli_types.plain_value(runtime.annotation, value) \
                        is not cli_types.TYPER:
                    plain += 1
    # every command's options are covered, and most values here took the plain road
    assert {c.name for c in commands if any(isinstance(p._runtime_param, cli_types.PlainParam)
                                            for p in c.get_params(Context(c)))} >= {"inspect", "calibrate",
                                                                                   "synth", "report"}
    assert compared > 2000 and plain > 500, (compared, plain)

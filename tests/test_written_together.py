"""fileio.written_together: a block's files written, flushed and renamed in threads (issue #17), with the
same files, permissions and errors as one after the other."""

import os
import stat

import numpy as np
import pytest

from braillecheck import fileio
from braillecheck.errors import BrailleCheckError


def _write_all(root):
    img = (np.arange(60 * 80 * 3) % 251).astype(np.uint8).reshape(60, 80, 3)
    fileio.write_image(root / "a.png", img)
    fileio.write_text(root / "b.txt", "text\n")
    fileio.write_bytes(root / "sub" / "c.bin", b"\x00\x01" * 1000)
    return img


def test_the_same_files_and_modes_as_one_after_the_other(tmp_path):
    old = os.umask(0o027)
    try:
        _write_all(tmp_path / "plain")
        with fileio.written_together():
            _write_all(tmp_path / "together")
    finally:
        os.umask(old)
    for name in ("a.png", "b.txt", "sub/c.bin"):
        a, b = tmp_path / "plain" / name, tmp_path / "together" / name
        assert b.read_bytes() == a.read_bytes()
        assert stat.S_IMODE(b.stat().st_mode) == stat.S_IMODE(a.stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "together" / "sub").stat().st_mode) == 0o750
    assert not [p for p in (tmp_path / "together").rglob("*.tmp*")]  # no temporary file left


def test_the_first_failure_raised_at_the_end_and_the_others_written(tmp_path):
    (tmp_path / "blocker").write_text("a file where a folder should be")
    with pytest.raises(BrailleCheckError, match="cannot create output folder"):
        with fileio.written_together():
            fileio.write_text(tmp_path / "first.txt", "1")
            fileio.write_text(tmp_path / "blocker" / "x.txt", "2")
            fileio.write_text(tmp_path / "last.txt", "3")
    assert (tmp_path / "first.txt").read_text() == "1" and (tmp_path / "last.txt").read_text() == "3"


def test_an_error_in_the_block_waits_for_its_files(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with fileio.written_together():
            for i in range(20):
                fileio.write_bytes(tmp_path / f"f{i}.bin", bytes(100_000))
            raise KeyboardInterrupt
    # whatever was handed over is finished when the block has ended: nothing appears later
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"f{i}.bin" for i in range(20))
    assert fileio._together.pool is None  # and the next write is plain again
    fileio.write_text(tmp_path / "after.txt", "x")
    assert (tmp_path / "after.txt").read_text() == "x"


def test_a_prefetched_image_is_the_read_one_and_its_error_the_same(tmp_path):
    import cv2

    img = (np.arange(40 * 50) % 256).astype(np.uint8).reshape(40, 50)
    path = tmp_path / "sheet.png"
    cv2.imwrite(str(path), img)
    plain_digest, ahead_digest = {}, {}
    plain = fileio.read_gray(path, "sheet image", digest=plain_digest)
    fileio.prefetch_gray(str(path), "sheet image")
    ahead = fileio.read_gray(str(path), "sheet image", digest=ahead_digest)
    assert np.array_equal(ahead, plain) and ahead.dtype == plain.dtype == np.float32
    assert ahead_digest == plain_digest and len(plain_digest["sha256"]) == 64
    assert not fileio._ahead  # taken once: the next read reads the file again
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(BrailleCheckError) as plain_error:
        fileio.read_gray(bad, "sheet image")
    fileio.prefetch_gray(str(bad), "sheet image")
    with pytest.raises(BrailleCheckError) as ahead_error:
        fileio.read_gray(str(bad), "sheet image")
    assert str(ahead_error.value) == str(plain_error.value)
    fileio.prefetch_gray(str(path), "sheet image")  # the file rewritten after it was read ahead: read again
    fileio._ahead[(str(path), "sheet image")][0].join()
    cv2.imwrite(str(path), 255 - img)
    os.utime(path, ns=(1, 1))
    assert np.allclose(fileio.read_gray(str(path), "sheet image"), 1 - plain, atol=1e-6)  # (not the old image)


def test_the_late_scipy_names_are_scipys_and_preload_loads_them():
    """lazy_scipy's names give scipy's results; preload imports the modules in a thread (in a fresh process:
    here they may be loaded already) and leaves the collector as it was."""
    import subprocess
    import sys

    from scipy.optimize import least_squares
    from scipy.spatial import cKDTree

    from braillecheck import lazy_scipy

    pts = np.random.default_rng(1).random((50, 2))
    assert np.array_equal(lazy_scipy.cKDTree(pts).query(pts, k=2)[1], cKDTree(pts).query(pts, k=2)[1])
    fit = lazy_scipy.least_squares(lambda p: p - np.array([1.0, 2.0]), np.zeros(2)).x
    assert np.array_equal(fit, least_squares(lambda p: p - np.array([1.0, 2.0]), np.zeros(2)).x)
    code = ("import gc, sys\n"
            "import braillecheck.pipeline, braillecheck.output\n"
            "from braillecheck import lazy_scipy\n"
            "before = [m in sys.modules for m in lazy_scipy.LATE_MODULES]\n"
            "interval = sys.getswitchinterval()\n"
            "lazy_scipy.preload(); lazy_scipy._preload['thread'].join()\n"
            "print(before, [m in sys.modules for m in lazy_scipy.LATE_MODULES], gc.isenabled(),\n"
            "      sys.getswitchinterval() == interval)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    before, after = done.stdout.split("] [")
    assert (before, after) == ("[False, False, False, False", "True, True, True, True] True True\n"), done.stderr


def test_a_result_that_cannot_be_written_whole_gets_no_summary(inspected, tmp_path):
    # review 16: with the files written together, a failed dots.csv left summary.json beside the other files
    from braillecheck.output import write_result

    _, _, results = inspected
    out = tmp_path / "sheet"
    (out / "dots.csv").mkdir(parents=True)  # a folder where the file goes
    with pytest.raises(BrailleCheckError, match="dots.csv"):
        write_result(results["clean"], out)
    assert not (out / "summary.json").exists()
    write_result(results["clean"], tmp_path / "whole")
    assert (tmp_path / "whole" / "summary.json").is_file() and (tmp_path / "whole" / "dots.csv").is_file()
    # nor does an older result's summary stay beside a rewrite that failed (review 17: the old summary, 32 dots,
    # beside the new measurements)
    (tmp_path / "whole" / "dots.csv").unlink()
    (tmp_path / "whole" / "dots.csv").mkdir()
    with pytest.raises(BrailleCheckError, match="dots.csv"):
        write_result(results["defects"], tmp_path / "whole")
    assert not (tmp_path / "whole" / "summary.json").exists()

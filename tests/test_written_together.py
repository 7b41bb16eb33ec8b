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
    # the command's modules import neither scipy's late modules nor pandas (issue #17: pandas is imported by the
    # preload beside the processing); the tables are pandas' own DataFrames once it is loaded
    code = ("import gc, sys\n"
            "import braillecheck.cli, braillecheck.batch, braillecheck.pipeline, braillecheck.output\n"
            "from braillecheck import lazy_scipy\n"
            "from braillecheck.lazy_pandas import pd\n"
            "before = [m in sys.modules for m in lazy_scipy.LATE_MODULES]\n"
            "interval = sys.getswitchinterval()\n"
            "lazy_scipy.preload(); lazy_scipy._preload['thread'].join()\n"
            "print(before, [m in sys.modules for m in lazy_scipy.LATE_MODULES], gc.isenabled(),\n"
            "      sys.getswitchinterval() == interval, pd.DataFrame is sys.modules['pandas'].DataFrame)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "pandas" in lazy_scipy.LATE_MODULES
    n = len(lazy_scipy.LATE_MODULES)
    assert done.stdout == f"{[False] * n} {[True] * n} True True True\n", done.stderr


def test_packages_importing_scipy_in_their_own_order_wait_for_the_preload(monkeypatch):
    """Session 20's sweep: a single cell read by the threshold detector failed 3 of 11 runs (exit 3, "cannot import
    name 'euclidean' from partially initialized module 'scipy.spatial.distance'"): scikit-image was imported on the
    processing's thread while the preload thread imported scipy.spatial, a cycle of import locks. The threshold
    detector's imports now wait for the preload to end."""
    import threading
    import time

    import skimage.measure  # noqa: F401 (loaded: the call below takes milliseconds, the fake preload 0.3 s)
    import skimage.morphology  # noqa: F401

    from braillecheck import lazy_scipy
    from braillecheck.dots import threshold

    done = threading.Event()
    slow = threading.Thread(target=lambda: (time.sleep(0.3), done.set()), daemon=True)
    monkeypatch.setitem(lazy_scipy._preload, "thread", slow)
    slow.start()
    mask = np.zeros((40, 40), bool)
    mask[10:16, 10:16] = True
    out = threshold.components(mask, mask.astype(float), 10.0, 0.3, weighted=False)
    assert done.is_set() and not slow.is_alive()  # it waited for the preload before importing scikit-image
    assert out.shape == (1, 3) and np.allclose(out[0, :2], [12.5, 12.5])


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


def test_the_banded_png_has_opencvs_pixels_in_one_deflate_stream(tmp_path, monkeypatch):
    """fileio.png_banded (the overlay's PNG deflated in bands on threads, issue #17): every pixel as OpenCV
    decodes OpenCV's own PNG, grey and colour, in one band and in several (the bands' sync flushes and
    dictionaries make one stream: zlib checks its adler32), sizes down to one row and one column."""
    import zlib

    import cv2

    rng = np.random.default_rng(3)
    # smooth with noise and a few sharp strokes, as an overlay is: rows that repeat, and rows that do not
    base = (np.add.outer(np.arange(900), np.arange(1300)) // 7 % 256).astype(np.uint8)
    colour = np.dstack([base, base[::-1], rng.integers(0, 256, base.shape, dtype=np.uint8) // 64 * 64])
    cv2.circle(colour, (650, 450), 300, (0, 170, 0), 1, cv2.LINE_AA)
    monkeypatch.setattr(fileio, "PNG_BAND_MIN_BYTES", 1 << 16)  # several bands even on the small images
    for img in (colour, colour[:, :, 1].copy(), colour[:1].copy(), colour[:, :1].copy(), colour[:3, :2].copy()):
        ref = cv2.imdecode(cv2.imencode(".png", img)[1], cv2.IMREAD_UNCHANGED)
        for bands in (1, 3, 4):
            png = fileio.png_banded(img, bands)
            assert png.count(b"IDAT") == 1
            at = png.index(b"IDAT")
            zlib.decompress(png[at + 4:at + 4 + int.from_bytes(png[at - 4:at], "big")])  # raises if not whole
            got = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
            assert got.shape == ref.shape and np.array_equal(got, ref), (img.shape, bands)
    fileio.write_image(tmp_path / "o.png", colour, banded=True)
    assert np.array_equal(cv2.imread(str(tmp_path / "o.png"), cv2.IMREAD_UNCHANGED), colour)
    fileio.write_image(tmp_path / "f.png", colour.astype(np.float32), banded=True)  # not 8-bit: OpenCV's PNG
    assert (tmp_path / "f.png").read_bytes() == cv2.imencode(".png", colour.astype(np.float32))[1].tobytes()


def test_a_failed_band_fails_the_png(monkeypatch):
    import zlib

    real = zlib.compressobj
    calls = []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise MemoryError("no memory for the band")
        return real(*args, **kwargs)

    monkeypatch.setattr(zlib, "compressobj", failing)
    monkeypatch.setattr(fileio, "PNG_BAND_MIN_BYTES", 1 << 10)
    with pytest.raises(MemoryError, match="no memory for the band"):
        fileio.png_banded(np.zeros((200, 300, 3), np.uint8), 3)


def test_the_preload_freezes_its_imports_and_scipys_results_are_the_same():
    """The preload as the command runs it (issue #17): the collector on again with the imports frozen, the
    versions summary.json reads looked up in the thread, and scipy's functions give the numbers they give in
    this (plainly imported) process."""
    import json
    import subprocess
    import sys

    from scipy.ndimage import distance_transform_edt, map_coordinates
    from scipy.optimize import least_squares
    from scipy.sparse.csgraph import connected_components

    code = ("import gc, json, sys\n"
            "import braillecheck.pipeline, braillecheck.output, numpy\n"
            "from braillecheck import lazy_scipy\n"
            "frozen = gc.get_freeze_count()\n"
            "lazy_scipy.preload(freeze=True, then=braillecheck.pipeline.versions_ahead)\n"
            "lazy_scipy._preload['thread'].join()\n"
            "after = [gc.isenabled(), gc.get_freeze_count() > frozen + 10000, 'importlib.metadata' in sys.modules,\n"
            "         braillecheck.pipeline._v.cache_info().currsize]\n"
            "from scipy.ndimage import distance_transform_edt, map_coordinates\n"
            "from scipy.optimize import least_squares\n"
            "from scipy.sparse import coo_matrix\n"
            "from scipy.sparse.csgraph import connected_components\n"
            "a = numpy.arange(48.0).reshape(6, 8)\n"
            "out = dict(after=after,\n"
            "           mapped=map_coordinates(a, [[0.5, 2.25, 4.9], [1.5, 6.1, 0.3]], order=1).tolist(),\n"
            "           edt=distance_transform_edt(a % 5 > 0).tolist(),\n"
            "           fit=least_squares(lambda p: [p[0] - 1.5, p[1] * p[0] - 2.0], [0.0, 0.0]).x.tolist(),\n"
            "           parts=connected_components(coo_matrix(([1, 1], ([0, 2], [1, 3])), shape=(5, 5)))[1].tolist())\n"
            "print(json.dumps(out))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    got = json.loads(done.stdout.strip().splitlines()[-1]) if done.stdout.strip() else done.stderr
    from scipy.sparse import coo_matrix

    a = np.arange(48.0).reshape(6, 8)
    assert got == dict(after=[True, True, True, 3],
                       mapped=map_coordinates(a, [[0.5, 2.25, 4.9], [1.5, 6.1, 0.3]], order=1).tolist(),
                       edt=distance_transform_edt(a % 5 > 0).tolist(),
                       fit=least_squares(lambda p: [p[0] - 1.5, p[1] * p[0] - 2.0], [0.0, 0.0]).x.tolist(),
                       parts=connected_components(coo_matrix(([1, 1], ([0, 2], [1, 3])), shape=(5, 5)))[1].tolist())

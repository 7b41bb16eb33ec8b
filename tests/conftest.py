"""Shared fixtures: synthetic scenes with exact truth, rendered once per test session."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

from braillecheck.cli import blas_one_thread

# One BLAS thread in the test processes, as `braillecheck` sets for itself (cli.blas_one_thread), before numpy
# loads: pytest's processes (the controller here, before it starts the xdist workers, which inherit it; each
# worker; the scene processes and the subprocess tests they start) otherwise load OpenBLAS with a thread per
# further core, whose waits spin for CPU beside the other worker's tests (#17: test_lit_outputs' inspection,
# whose cap fit solves least squares by SVD, 13.8 -> 7.7 s of CPU at load 45). The tests then compute as the
# command line does; a user's own OPENBLAS_NUM_THREADS / OMP_NUM_THREADS is kept
blas_one_thread()

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import render_cache  # noqa: E402

from braillecheck import synth as S  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "datasets"
if not SHARED.exists():  # CI clones into another folder with shared/ beside it
    SHARED = Path(os.environ.get("BRAILLECHECK_SHARED", str(Path.cwd().parent / "shared"))) / "datasets"

DEFECTS = ["displaced_dot", "shifted_line", "shifted_cells", "undersized_dot"]


@pytest.fixture(scope="session")
def shared_datasets():
    return SHARED


def _render(root: Path, preset: str, seed: int) -> dict:
    base = S.SheetSpec(pages_text=S.DEFAULT_TEXT)
    sheets = [
        ("clean", base),
        ("defects", dataclasses.replace(base, defects=[S.parse_defect(k) for k in DEFECTS])),
        ("ink", dataclasses.replace(base, ink=True)),
    ]
    truth = S.generate(root, seed=seed, preset=preset, n_views=12, sheets=sheets, plane_tilt_deg=(4.0, -3.0))
    return truth


PRESETS = {"bench": 3, "wide": 5}  # camera preset -> seed


def _render_and_calibrate(root: Path, preset: str):
    """One preset's scene and its calibration (run in a process of its own: both presets render at once)."""
    from braillecheck.calibration import calibrate

    truth = _render(root, preset, PRESETS[preset])
    b = truth["board"]
    result = calibrate([root / "views"], (b["cols"], b["rows"]), b["square_mm"], reference=root / "reference.png")
    result.camera.save(root / "camera.yaml")
    return truth, result


_NEEDED: set = set()  # the presets the selected tests use (pytest_collection_finish)
_INSPECT: list = []  # [True] when a selected test uses `inspected`: the scene's process inspects its sheets too
_SCENES: dict = {}  # preset -> (root, truth, calibration result), once loaded in this process
_INSPECTED: dict = {}  # preset -> {sheet name: InspectionResult}, once loaded in this process
_PROCS: dict = {}  # preset -> the process this one started to render it
_CACHE: list = []  # [the render cache's folder] (tests/render_cache.py), for the scene processes


def _closure(item, name: str, seen: set) -> set:
    """The fixtures `name` depends on (itself included), as pytest resolved them for `item`."""
    if name in seen:
        return seen
    seen.add(name)
    for fixturedef in item._fixtureinfo.name2fixturedefs.get(name, ())[-1:]:
        for arg in fixturedef.argnames:
            _closure(item, arg, seen)
    return seen


#: module-scoped fixtures cheap enough to build on every worker that needs them (a folder's path, two
#: small text files, small 150-200 dpi scans of a few lines), by (module, fixture): their tests need not
#: share a worker. test_shared_light's `scans` (four whole sheets, 2.5 s of CPU) is not one of them: by
#: its name alone it was built three times in a session (on both workers, and again after another module)
_CHEAP_MODULE_FIXTURES = {("test_dsbi", "folder"), ("test_content", "job"), ("test_batch", "scans"),
                          ("test_robustness", "scan")}


def _module_fixtures(item) -> list:
    """The module-scoped fixtures `item` uses, each as (module, fixture, scene parameter if it depends on one)."""
    info = getattr(item, "_fixtureinfo", None)
    out = []
    for name in item.fixturenames if info is not None else ():
        defs = info.name2fixturedefs.get(name)
        if not defs or defs[-1].scope != "module" or (item.module.__name__, name) in _CHEAP_MODULE_FIXTURES:
            continue
        scene = item.callspec.params["scene"] if "scene" in _closure(item, name, set()) else None
        out.append((item.module.__name__, name, scene))
    return out


def _group_by_module_fixtures(items) -> None:
    """Mark the tests that share an instance of a module-scoped fixture (directly or through another
    test) with one xdist_group, so that `--dist loadgroup` builds each such fixture once, on one
    worker, instead of once on every worker that runs some of its tests."""
    parent: dict = {}

    def root(k):
        while parent.setdefault(k, k) != k:
            k = parent[k]
        return k

    uses = [(item, _module_fixtures(item)) for item in items]
    for _, fixtures in uses:
        for a in fixtures[1:]:
            parent[root(a)] = root(fixtures[0])
    for item, fixtures in uses:
        if fixtures and item.get_closest_marker("xdist_group") is None:
            module, name, scene = root(fixtures[0])
            item.add_marker(pytest.mark.xdist_group(f"{module}-{name}" + (f"-{scene}" if scene else "")))


def pytest_configure(config):
    # the renders, once a session (or, BRAILLECHECK_RENDER_CACHE=1, until the renderer's source changes:
    # tests/render_cache.py)
    if render_cache.folder(config) is not None:
        render_cache.install(render_cache.folder(config))
        _CACHE.append(render_cache.folder(config))


def pytest_runtest_setup(item):
    render_cache._CURRENT_MODULE[0] = item.module.__name__ if getattr(item, "module", None) else ""


def pytest_unconfigure(config):
    render_cache.session_end()  # (in the process that made the session's cache: after its workers)
    if os.environ.get("BRAILLECHECK_RENDER_CACHE_STATS"):
        with open(os.environ["BRAILLECHECK_RENDER_CACHE_STATS"], "a") as f:
            f.write(f"{os.environ.get('PYTEST_XDIST_WORKER', 'main')} {render_cache.stats()}\n")


def pytest_collection_modifyitems(config, items):
    # the slow tests first (in their order): the workers end together instead of one waiting for the
    # other's last long test
    items[:] = sorted(items, key=lambda item: item.get_closest_marker("slow") is None)
    _group_by_module_fixtures(items)


def pytest_collection_finish(session):
    # the scenes the selected tests use (after -k / -m have deselected the others): the camera presets of the
    # `scene` fixture only. test_pages parametrizes an argument of its own named `scene` ("dark_lid", "spread"): taken
    # for presets, the second worker's prerender process was started for "dark_lid" (and failed: no such preset), so
    # the wide scene was rendered, calibrated and inspected by the first test needing it, in that test's process
    # (~23 s of CPU at load 40), with the other worker waiting on it when its tests needed it too
    for item in session.items:
        callspec = getattr(item, "callspec", None)
        if callspec is not None and callspec.params.get("scene") in PRESETS:
            _NEEDED.add(callspec.params["scene"])
        if "inspected" in getattr(item, "fixturenames", ()) and not _INSPECT:
            _INSPECT.append(True)


def _xdist() -> bool:
    return bool(os.environ.get("PYTEST_XDIST_WORKER"))


def _scene_root(preset: str, tmp_path_factory) -> Path:
    """The preset's folder: in the session's temporary folder, which pytest-xdist's workers share."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if _xdist() else base) / f"scene_{preset}"


def _inspect_sheets(root: Path, truth: dict) -> dict:
    """Every sheet of the scene inspected with its calibration (root/camera.yaml)."""
    from braillecheck.pipeline import Inspector

    ins = Inspector(calibration=root / "camera.yaml")
    return {s["name"]: ins.inspect(root / s["file"]) for s in truth["sheets"]}


def _write_pickle(path: Path, obj) -> None:
    """`obj` pickled to `path`, written under a temporary name, then renamed (never seen half-written)."""
    import pickle

    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(obj))
    tmp.replace(path)


def _compute_scene(root: Path, preset: str, inspect: bool = False, cache: Path | None = None) -> None:
    """Render (from the render cache `cache`, when given) and calibrate one preset into `root`, ending with
    root/fixture.pickle, then (`inspect`) its sheets inspected in root/inspected.pickle; or root/failed
    holding the error."""
    import traceback

    if cache is not None:
        render_cache.install(cache)
    try:
        root.mkdir(parents=True, exist_ok=True)
        out = _render_and_calibrate(root, preset)
        _write_pickle(root / "fixture.pickle", out)
        if inspect:
            _write_pickle(root / "inspected.pickle", _inspect_sheets(root, out[0]))
    except BaseException:
        (root / "failed").write_text(traceback.format_exc())
        raise


def _claim(root: Path) -> bool:
    """Take the job of rendering `root` (True), unless another process of the session has (False)."""
    try:
        os.close(os.open(str(root) + ".claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _start(root: Path, preset: str) -> None:
    """Render and calibrate the preset in a new process, beside this one's tests."""
    import multiprocessing

    proc = multiprocessing.get_context("spawn").Process(target=_compute_scene,
                                                      args=(root, preset, bool(_INSPECT), *_CACHE[:1]))
    proc.start()
    _PROCS[preset] = proc
    Path(str(root) + ".claim").write_text(str(proc.pid))


def _running(root: Path, preset: str) -> bool:
    """Whether the process rendering the preset (this one's child or another worker's) still runs."""
    if preset in _PROCS:
        return _PROCS[preset].is_alive()
    pid = Path(str(root) + ".claim").read_text().strip()
    if not pid:
        return True  # claimed, the process being started
    if int(pid) == os.getpid():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    return True


@pytest.fixture(scope="session", autouse=True)
def _prerender(tmp_path_factory):
    """Start rendering and calibrating the scenes the selected tests need, each in a process of its
    own, when the session starts: on two cores both presets render at once, beside the tests that
    need neither. Under pytest-xdist the workers share the scenes: each worker starts at most one
    preset (the first worker the first preset, the next the next), and waits for the others'
    (:func:`_scene_and_calibration`)."""
    if _NEEDED and not os.environ.get("BRAILLECHECK_SERIAL_SCENES"):
        presets = sorted(_NEEDED)
        if _xdist():
            k = int(os.environ["PYTEST_XDIST_WORKER"].lstrip("gw") or 0)
            presets = presets[k:k + 1]
        for preset in presets:
            root = _scene_root(preset, tmp_path_factory)
            if _claim(root):
                _start(root, preset)
    yield
    for proc in _PROCS.values():
        proc.join()


def _scene_and_calibration(preset: str, tmp_path_factory):
    """The preset's scene and calibration: rendered here when no process of the session has started
    it, else loaded once the process that did has written it."""
    import pickle

    if preset not in _SCENES:
        root = _scene_root(preset, tmp_path_factory)
        if _claim(root):  # serial (BRAILLECHECK_SERIAL_SCENES) or not foreseen at collection
            Path(str(root) + ".claim").write_text(str(os.getpid()))
            _compute_scene(root, preset, bool(_INSPECT))
        _SCENES[preset] = (root, *pickle.loads(_wait_for(root, preset, "fixture.pickle").read_bytes()))
    return _SCENES[preset]


def _wait_for(root: Path, preset: str, name: str) -> Path:
    """root/name, once the process of the session that writes it has."""
    import time

    done, failed = root / name, root / "failed"
    while not done.exists():
        if failed.exists():
            raise RuntimeError(f"rendering the {preset} scene failed:\n{failed.read_text()}")
        if not _running(root, preset) and not done.exists():
            raise RuntimeError(f"the process rendering the {preset} scene ended without writing {done}")
        time.sleep(0.1)
    return done


def _inspections(preset: str, tmp_path_factory) -> dict:
    """The preset's sheets inspected: by the process that rendered the scene, when the collection
    foresaw it (every worker then loads the same results), else here."""
    import pickle

    if preset not in _INSPECTED:
        root, truth, _ = _scene_and_calibration(preset, tmp_path_factory)
        if _INSPECT:
            _INSPECTED[preset] = pickle.loads(_wait_for(root, preset, "inspected.pickle").read_bytes())
        else:
            _INSPECTED[preset] = _inspect_sheets(root, truth)
    return _INSPECTED[preset]


@pytest.fixture(scope="session", params=list(PRESETS))
def scene(request, tmp_path_factory):
    """A calibration set, a reference view and three sheets (clean, defects, ink) for one camera preset."""
    root, truth, _ = _scene_and_calibration(request.param, tmp_path_factory)
    return root, truth


@pytest.fixture(scope="session")
def calibrated(scene, tmp_path_factory):
    """The scene, calibrated from its views and reference view (camera.yaml written beside them)."""
    preset = next(k for k, v in _SCENES.items() if v[0] == scene[0])
    return _scene_and_calibration(preset, tmp_path_factory)


def truth_frame(sheet: dict, side: str = "recto") -> pd.DataFrame:
    t = pd.DataFrame(sheet["dots"])
    return t[t["side"] == side].reset_index(drop=True)


def rigid_fit(a: np.ndarray, b: np.ndarray):
    """Best rotation + translation (no scale) taking a onto b. Returns (residuals, scale of a similarity fit)."""
    ca, cb = a.mean(0), b.mean(0)
    A, B = a - ca, b - cb
    U, S_, Vt = np.linalg.svd(A.T @ B)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.diag([1, d])
    R = (U @ D @ Vt).T
    res = A @ R.T + cb - b
    scale = (S_ * np.diag(D)).sum() / (A**2).sum()
    return res, scale


def camera_truth(truth: dict):
    from braillecheck.camera import CameraModel

    c = truth["camera"]
    ref = truth["reference"]
    return CameraModel(c["image_width"], c["image_height"], np.array(c["camera_matrix"]),
                       np.array(c["distortion_coefficients"]), np.array(ref["rvec"]), np.array(ref["tvec"]))


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data))


@pytest.fixture(scope="session")
def inspected(calibrated, tmp_path_factory):
    """The scene's sheets inspected with its calibration: {sheet name: InspectionResult}. Inspected once
    in the session (by the process that rendered the scene), loaded by every worker that needs them."""
    root, truth, result = calibrated
    preset = next(k for k, v in _SCENES.items() if v[0] == root)
    return root, truth, _inspections(preset, tmp_path_factory)


def run(capsys, *args):
    """`braillecheck ARGS` in this process: its exit code, stdout and stderr (the CLI tests' one helper: seven test
    files had their own copy)."""
    from braillecheck.cli import main

    with pytest.raises(SystemExit) as exc:
        main(list(map(str, args)))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def inspect_cli(capsys, *args):
    """`braillecheck inspect ARGS` in this process (no second interpreter's start-up): its exit code and stderr."""
    from types import SimpleNamespace

    from braillecheck.cli import main

    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["inspect", *map(str, args)])
    return SimpleNamespace(returncode=exc.value.code, stderr=capsys.readouterr().err)


REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def bundled_camera(tmp_path_factory) -> Path:
    """The bundled sample camera (calibration/views: 9 x 6 inner corners of 12 mm; calibration/reference.jpg)
    calibrated, as a camera.yaml: once a session, in the folder pytest-xdist's workers share (a file lock: the
    second worker reads the first's), for the tests whose input it is (test_findings' bundled sheets,
    test_glare_diameters' glared sample: 4.6-4.9 s of CPU each, #17). test_calibration tests calibrate itself."""
    from filelock import FileLock

    from braillecheck.calibration import calibrate

    base = tmp_path_factory.getbasetemp()
    root = (base.parent if _xdist() else base) / "bundled_camera"
    with FileLock(str(root) + ".lock"):
        path = root / "camera.yaml"
        if not path.exists():
            root.mkdir(parents=True, exist_ok=True)
            cal = calibrate([REPO / "calibration" / "views"], (9, 6), 12.0,
                            reference=REPO / "calibration" / "reference.jpg")
            cal.camera.save(path)  # (written atomically)
    return path


def lattice_offset(res, scene) -> tuple[int, int]:
    """The inspected lattice's (line, cell) numbering offset to a rendered scene's truth, from the dots matched (the
    most common difference): what a test adds to the truth's line and cell to compare them with summary.json's."""
    from collections import Counter

    from braillecheck import scenes as SC

    t = pd.DataFrame(scene.truth["dots"])
    d = res.dots[res.dots["line"] >= 0]
    c = Counter()
    for i, j in SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                          SC.MATCH_MM * t["scale_px_per_mm"].to_numpy()):
        c[(int(d["line"].iloc[i]) - int(t["line"].iloc[j]), int(d["cell"].iloc[i]) - int(t["cell"].iloc[j]))] += 1
    return c.most_common(1)[0][0]


def unread_under(res, scene) -> pd.DataFrame:
    """The truth's dots under a scene's occluder that no detection matched (one under its rim may be read: no hidden
    site): test_covered26, test_hand27."""
    from braillecheck import scenes as SC

    t = pd.DataFrame(scene.truth["dots"])
    d = res.dots[res.dots["line"] >= 0]
    read = np.zeros(len(t), bool)
    read[[j for _, j in SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                                   SC.MATCH_MM * t["scale_px_per_mm"].to_numpy())]] = True
    return t[t["occluded"].to_numpy(bool) & ~read]


def lattice_4x8() -> pd.DataFrame:
    """covered_sites' unit cases' dots: 4 lines of 8 cells (dots 1, 2, 4), cells 60 px apart, lines 100 px, at 10
    px/mm (test_covered26, test_hand27)."""
    return pd.DataFrame([dict(side="recto", line=ln, cell=c, dot=d, x_rect_px=100 + 60 * c + 25 * ((d - 1) // 3),
                              y_rect_px=100 + 100 * ln + 25 * ((d - 1) % 3))
                         for ln in range(4) for c in range(8) for d in (1, 2, 4)])


def box_px(x0, y0, x1, y1) -> list:
    """A rectangle's outline (px), as the sheet finder gives a patch's ``outline_px``."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


@pytest.fixture(scope="session")
def scan200(tmp_path_factory):
    """Three lines of the default text, scanned at 200 dpi (test_cli_messages, test_cli_messages26)."""
    root = tmp_path_factory.mktemp("scan200")
    S.render_scanner_sheet(root, "page", S.SheetSpec(pages_text="\n".join(S.DEFAULT_TEXT.splitlines()[:3])), dpi=200,
                           seed=3)
    return root / "page.png"


@pytest.fixture(scope="module")
def scan200_and_crop(scan200, tmp_path_factory):
    """conftest's 200 dpi three-line scan copied as page.png, with the same sheet's left 60 % (its lines cut) beside
    it as crop.png (test_cli_messages27, test_review27c): page.png's path."""
    import shutil

    import cv2

    root = tmp_path_factory.mktemp("scan200_crop")
    shutil.copy(scan200, root / "page.png")
    im = cv2.imread(str(scan200))
    cv2.imwrite(str(root / "crop.png"), im[:, :int(im.shape[1] * 0.6)])
    return root / "page.png"


#: the four lines of the default text the lit camera views are of (test_height's CAMERA_TEXT)
LIT_CAMERA_TEXT = "".join(S.DEFAULT_TEXT.splitlines(keepends=True)[:4])


@pytest.fixture(scope="session")
def lit_camera_views(tmp_path_factory):
    """One sheet (:data:`LIT_CAMERA_TEXT`, 0.3 mm dots with 0.2 mm of jitter, a low dot, a dot that barely rose on
    line 1, a flat dot) in a bench camera's view under five lights, top, left, bottom, right, and right again with
    the sheet moved by 0.3 mm (``moved``): (folder, truth), the exact camera saved as folder/camera.yaml. Images 1-4
    are the same pixels as a render of the first four lights alone (each image draws from the scene's generator in
    turn: the fifth comes after them), so test_height (all five), test_glare_diameters and test_cli_messages25 (the
    first four) share one render a session instead of three (3.5-4.9 s of CPU each, #17): under pytest-xdist in the
    folder the workers share, under a file lock (the second worker loads the first's), as :func:`bundled_camera`."""
    import pickle

    from filelock import FileLock

    from braillecheck import synth_lit as SL
    from braillecheck.lights import parse_lights

    base = tmp_path_factory.getbasetemp()
    root = (base.parent if _xdist() else base) / "lit_camera_views"
    with FileLock(str(root) + ".lock"):
        done = root / "truth.pickle"
        if not done.exists():
            root.mkdir(parents=True, exist_ok=True)
            # the defects where synth puts them, but the missing height on line 1 (synth's is on line 5)
            defects = ("low_dot", "missing_height:line=1,cell=1,dot=1,height_mm=0.07", "flat_dot")
            spec = S.SheetSpec(pages_text=LIT_CAMERA_TEXT, dot_height_mm=0.3, height_jitter_mm=0.2,
                               defects=[S.parse_defect(k) for k in defects])
            truth = SL.render_lit_camera(root, spec, parse_lights("top,left,bottom,right,right"), seed=2,
                                         moved={4: (0.3, 0.0)})
            truth["camera_model"].save(root / "camera.yaml")
            _write_pickle(done, truth)
        return root, pickle.loads(done.read_bytes())

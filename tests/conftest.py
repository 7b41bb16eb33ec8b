"""Shared fixtures: synthetic scenes with exact truth, rendered once per test session."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S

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
    """One preset's scene and its calibration (run in a worker process: both presets render at once)."""
    from braillecheck.calibration import calibrate

    truth = _render(root, preset, PRESETS[preset])
    b = truth["board"]
    result = calibrate([root / "views"], (b["cols"], b["rows"]), b["square_mm"], reference=root / "reference.png")
    result.camera.save(root / "camera.yaml")
    return truth, result


_NEEDED: set = set()  # the presets the selected tests use (pytest_collection_modifyitems)
_FUTURES: dict = {}


def pytest_collection_modifyitems(config, items):
    for item in items:
        callspec = getattr(item, "callspec", None)
        if callspec is not None and "scene" in callspec.params:
            _NEEDED.add(callspec.params["scene"])


def _xdist() -> bool:
    return bool(os.environ.get("PYTEST_XDIST_WORKER"))


def _shared_scene(preset: str, tmp_path_factory):
    """Under pytest-xdist: one preset's scene rendered and calibrated once for all workers (the
    first to ask renders it into the session's shared temporary folder, under a file lock; the
    others load it), as pytest-xdist's documentation does it for session fixtures."""
    import pickle

    from filelock import FileLock

    root = tmp_path_factory.getbasetemp().parent / f"scene_{preset}"
    done = root / "fixture.pickle"
    with FileLock(str(root) + ".lock"):
        if not done.exists():
            root.mkdir(parents=True, exist_ok=True)
            out = _render_and_calibrate(root, preset)
            tmp = done.with_suffix(".tmp")
            tmp.write_bytes(pickle.dumps(out))
            tmp.replace(done)
    return root, pickle.loads(done.read_bytes())


@pytest.fixture(scope="session", autouse=True)
def _prerender(tmp_path_factory):
    """Start rendering and calibrating the scenes the selected tests need, in worker processes, when
    the session starts: on two cores both presets render at once, beside the tests that need neither.
    Under pytest-xdist the workers share the scenes instead (:func:`_shared_scene`)."""
    if not _NEEDED or os.environ.get("BRAILLECHECK_SERIAL_SCENES") or _xdist():
        yield
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(min(2, len(_NEEDED)), mp_context=multiprocessing.get_context("spawn"))
    for preset in sorted(_NEEDED):
        root = tmp_path_factory.mktemp(f"scene_{preset}")
        _FUTURES[preset] = (root, pool.submit(_render_and_calibrate, root, preset))
    yield
    pool.shutdown(cancel_futures=True)


def _scene_and_calibration(preset: str, tmp_path_factory):
    if preset not in _FUTURES and _xdist():
        root, out = _shared_scene(preset, tmp_path_factory)
        _FUTURES[preset] = (root, None, out)
    if preset not in _FUTURES:  # serial (BRAILLECHECK_SERIAL_SCENES) or not foreseen at collection
        root = tmp_path_factory.mktemp(f"scene_{preset}")
        _FUTURES[preset] = (root, None, _render_and_calibrate(root, preset))
    entry = _FUTURES[preset]
    if len(entry) == 2:
        entry = _FUTURES[preset] = (entry[0], None, entry[1].result())
    root, _, (truth, result) = entry
    return root, truth, result


@pytest.fixture(scope="session", params=list(PRESETS))
def scene(request, tmp_path_factory):
    """A calibration set, a reference view and three sheets (clean, defects, ink) for one camera preset."""
    root, truth, _ = _scene_and_calibration(request.param, tmp_path_factory)
    return root, truth


@pytest.fixture(scope="session")
def calibrated(scene, tmp_path_factory):
    """The scene, calibrated from its views and reference view (camera.yaml written beside them)."""
    preset = next(k for k, v in _FUTURES.items() if v[0] == scene[0])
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
def inspected(calibrated):
    from braillecheck.pipeline import Inspector

    root, truth, result = calibrated
    ins = Inspector(calibration=root / "camera.yaml")
    return root, truth, {s["name"]: ins.inspect(root / s["file"]) for s in truth["sheets"]}


def inspect_cli(capsys, *args):
    """`braillecheck inspect ARGS` in this process (no second interpreter's start-up): its exit code and stderr."""
    from types import SimpleNamespace

    from braillecheck.cli import main

    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["inspect", *map(str, args)])
    return SimpleNamespace(returncode=exc.value.code, stderr=capsys.readouterr().err)

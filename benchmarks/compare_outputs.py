"""Before/after check for refactors: the same outputs on the test scenes and the DSBI pages.

    python benchmarks/compare_outputs.py run OUT [--scenes DIR] [--dsbi DIR] [--jobs 2] [--no-dsbi]
    python benchmarks/compare_outputs.py diff BEFORE AFTER [--tol-mm 1e-9]

`run` renders the synthetic scenes the tests use into --scenes (once: an existing folder is
reused, so before and after see the same images), inspects them and every DSBI page, and
writes per case `dots.csv`, `measurements.csv` and `summary.json` (detection, lattice,
orientation, counts: no timings) into OUT/<case>/; a case that fails writes `error.txt`.
Cases: the bench and wide camera presets (calibrated from their views: `camera.yaml` is
compared too) with the clean, defects and ink sheets; a 200 dpi interpoint scanner sheet
(recto, verso, both); and the DSBI pages at 200 dpi with --light top and auto, recto and verso.

`diff` prints one line per case (identical, or what differs) and a closing count; numbers are
compared to --tol-mm (default 1e-9), everything else exactly. Exit code 1 when any case differs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
DSBI = REPO.parent / "shared" / "datasets" / "dsbi-train"
SUMMARY_KEYS = ("counts", "lattice", "measured", "detection", "orientation", "notes", "pass", "px_per_mm")
DEFECTS = ["displaced_dot", "shifted_line", "shifted_cells", "undersized_dot"]


def render_scenes(root: Path) -> None:
    """The scenes of tests/conftest.py (bench seed 3, wide seed 5) and an interpoint scan."""
    from braillecheck import synth as S

    base = S.SheetSpec(pages_text=S.DEFAULT_TEXT)
    sheets = [("clean", base),
              ("defects", dataclasses.replace(base, defects=[S.parse_defect(k) for k in DEFECTS])),
              ("ink", dataclasses.replace(base, ink=True))]
    for preset, seed in (("bench", 3), ("wide", 5)):
        d = root / preset
        if not (d / "truth.json").exists():
            S.generate(d, seed=seed, preset=preset, n_views=12, sheets=sheets, plane_tilt_deg=(4.0, -3.0))
    d = root / "scan"
    if not (d / "ip.png").exists():
        spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, back_text=S.DEFAULT_TEXT, back_height_mm=0.12,
                           rotation_deg=0.6)
        S.render_scanner_sheet(d, "ip", spec, dpi=200, seed=5)


def _write_result(out: Path, result) -> None:
    out.mkdir(parents=True, exist_ok=True)
    result.dots.to_csv(out / "dots.csv", index=False)
    result.measurements.to_csv(out / "measurements.csv", index=False)
    summary = {k: result.summary.get(k) for k in SUMMARY_KEYS}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True, default=str))


def _run_case(args) -> str:
    """Inspect one case; returns its name. args: (name, out_dir, inspector kwargs, image)."""
    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    name, out, kwargs, image = args
    out = Path(out)
    kwargs = dict(kwargs)
    if "dot_options" in kwargs:
        kwargs["dot_options"] = DotOptions(**kwargs["dot_options"])
    try:
        _write_result(out, Inspector(**kwargs).inspect(image))
    except BrailleCheckError as exc:
        out.mkdir(parents=True, exist_ok=True)
        (out / "error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
    return name


def _calibrate(root: Path, out: Path) -> Path:
    from braillecheck.calibration import calibrate

    truth = json.loads((root / "truth.json").read_text())
    b = truth["board"]
    result = calibrate([root / "views"], (b["cols"], b["rows"]), b["square_mm"], reference=root / "reference.png")
    out.mkdir(parents=True, exist_ok=True)
    result.camera.save(out / "camera.yaml")
    return out / "camera.yaml"


def cases(out: Path, scenes: Path, dsbi: Path | None) -> list:
    todo = []
    for preset in ("bench", "wide"):
        cam = _calibrate(scenes / preset, out / f"{preset}-calibration")
        truth = json.loads((scenes / preset / "truth.json").read_text())
        for sheet in truth["sheets"]:
            img = scenes / preset / sheet["file"]
            name = f"{preset}-{sheet['name']}"
            todo.append((name, str(out / name), {"calibration": str(cam)}, str(img)))
    for side in ("recto", "verso", "both"):
        todo.append((f"scan-ip-{side}", str(out / f"scan-ip-{side}"), {"dpi": 200.0, "side": side},
                     str(scenes / "scan" / "ip.png")))
    # the other option paths: the threshold detector on embossed dots (Otsu, adaptive, fixed), a
    # given light angle and a wrong named light, circle centres, a fixed threshold on ink
    variants = {"threshold-otsu": {"detector": "threshold"},
                "threshold-adaptive": {"detector": "threshold", "threshold": "adaptive"},
                "threshold-fixed": {"detector": "threshold", "threshold": "0.08"},
                "threshold-weighted": {"detector": "threshold", "weighted_centroid": True},
                "light-angle": {"light": "80"}, "light-bottom": {"light": "bottom"},
                "centre-circle": {"centre": "circle"}, "min-strength": {"min_strength": 0.7}}
    for name, opts in variants.items():
        todo.append((f"scan-ip-{name}", str(out / f"scan-ip-{name}"), {"dpi": 200.0, "side": "both",
                                                                      "dot_options": opts},
                     str(scenes / "scan" / "ip.png")))
    ink = next(s for s in json.loads((scenes / "bench" / "truth.json").read_text())["sheets"] if s["name"] == "ink")
    todo.append(("bench-ink-fixed", str(out / "bench-ink-fixed"),
                 {"calibration": str(out / "bench-calibration" / "camera.yaml"),
                  "dot_options": {"threshold": "0.5"}}, str(scenes / "bench" / ink["file"])))
    if dsbi is not None and dsbi.exists():
        sys.path.insert(0, str(REPO / "benchmarks"))
        from dsbi import pages

        for img, _, _ in pages(dsbi):
            for light in ("top", "auto"):
                for side in ("recto", "verso"):
                    name = f"dsbi-{img.parent.name.replace(' ', '_')}-{img.stem}-{light}-{side}"
                    todo.append((name, str(out / name),
                                 {"dpi": 200.0, "side": side, "dot_options": {"light": light, "mode": "embossed"}},
                                 str(img)))
    return todo


def run(out: Path, scenes: Path, dsbi: Path | None, jobs: int) -> None:
    scenes.mkdir(parents=True, exist_ok=True)
    render_scenes(scenes)
    todo = cases(out, scenes, dsbi)
    with ProcessPoolExecutor(jobs) as ex:
        for k, name in enumerate(ex.map(_run_case, todo), 1):
            print(f"[{k}/{len(todo)}] {name}", flush=True)


def _diff_table(a: Path, b: Path, tol: float) -> str:
    x, y = pd.read_csv(a), pd.read_csv(b)
    if list(x.columns) != list(y.columns):
        return f"{a.name}: columns {list(x.columns)} != {list(y.columns)}"
    if len(x) != len(y):
        return f"{a.name}: {len(x)} rows != {len(y)}"
    for c in x.columns:
        if pd.api.types.is_numeric_dtype(x[c]) and pd.api.types.is_numeric_dtype(y[c]):
            u, v = x[c].to_numpy(float), y[c].to_numpy(float)
            bad = ~((np.isnan(u) & np.isnan(v)) | (np.abs(u - v) <= tol))
            if bad.any():
                return f"{a.name}: {c} differs in {int(bad.sum())} rows (max {np.nanmax(np.abs(u - v)):.3g})"
        else:  # empty cells read back as NaN, which pandas' str columns keep (and NaN != NaN)
            u, v = x[c].astype(object).fillna("").astype(str), y[c].astype(object).fillna("").astype(str)
            if not (u == v).all():
                return f"{a.name}: {c} differs in {int((u != v).sum())} rows"
    return ""


def _diff_json(a, b, tol: float, where: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            d = _diff_json(a[k], b[k], tol, f"{where}.{k}")
            if d:
                return d
        return ""
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} != {len(b)}"
        for i, (p, q) in enumerate(zip(a, b, strict=True)):
            d = _diff_json(p, q, tol, f"{where}[{i}]")
            if d:
                return d
        return ""
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return "" if (a == b or abs(a - b) <= tol or (a != a and b != b)) else f"{where}: {a!r} != {b!r}"
    return "" if a == b else f"{where}: {a!r} != {b!r}"


def _diff_yaml(a: Path, b: Path, tol: float) -> str:
    """Camera files (OpenCV FileStorage YAML, all digits written) compared line by line, the
    calibration time left out."""
    def lines(p):
        return [ln for ln in p.read_text().splitlines() if not ln.startswith("calibration_time:")]

    x, y = lines(a), lines(b)
    bad = [i for i, (p, q) in enumerate(zip(x, y, strict=False)) if p != q]
    if len(x) != len(y) or bad:
        return f"{a.name}: differs from line {bad[0] + 1 if bad else min(len(x), len(y))}"
    return ""


def diff(before: Path, after: Path, tol: float) -> int:
    names = sorted({p.name for p in before.iterdir() if p.is_dir()} | {p.name for p in after.iterdir() if p.is_dir()})
    same = 0
    for name in names:
        a, b = before / name, after / name
        both = a.exists() and b.exists()
        files = sorted({p.name for p in a.glob("*")} | {p.name for p in b.glob("*")}) if both else []
        problems = [] if files else ["missing on one side"]
        for f in files:
            if not (a / f).exists() or not (b / f).exists():
                problems.append(f"{f} only on one side")
            elif f.endswith(".csv"):
                problems.append(_diff_table(a / f, b / f, tol))
            elif f.endswith(".json"):
                problems.append(_diff_json(json.loads((a / f).read_text()), json.loads((b / f).read_text()), tol, f))
            elif f.endswith(".yaml"):
                problems.append(_diff_yaml(a / f, b / f, tol))
            elif (a / f).read_bytes() != (b / f).read_bytes():
                problems.append(f"{f} differs")
        problems = [p for p in problems if p]
        same += not problems
        print(f"{name:60s} {'identical' if not problems else '; '.join(problems)}")
    print(f"before/after identical on {same} of {len(names)} cases (tolerance {tol:g} mm)")
    return 0 if same == len(names) else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out")
    r.add_argument("--scenes", default="/tmp/h14-base/scenes")
    r.add_argument("--dsbi", default=str(DSBI))
    r.add_argument("--no-dsbi", action="store_true")
    r.add_argument("--jobs", type=int, default=2)
    d = sub.add_parser("diff")
    d.add_argument("before")
    d.add_argument("after")
    d.add_argument("--tol-mm", type=float, default=1e-9)
    args = ap.parse_args()
    if args.cmd == "run":
        run(Path(args.out), Path(args.scenes), None if args.no_dsbi else Path(args.dsbi), args.jobs)
        return 0
    return diff(Path(args.before), Path(args.after), args.tol_mm)


if __name__ == "__main__":
    sys.exit(main())

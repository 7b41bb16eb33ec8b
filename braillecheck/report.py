"""`braillecheck report`: one self-contained HTML QA report (and a combined CSV, and a PDF)
of a batch. Images are embedded as data URIs (overlays and crops as JPEG, plots as
PNG); the page loads nothing from the network and prints on A4.

Every input of the batch is listed with its path and state (pass, fail, could not
be inspected and why, not inspected because the batch was interrupted). Lines,
cells and dots are counted from 1 everywhere in the report, as people count them
(the CSV files keep their 0-based ``line`` and ``cell`` columns)."""

from __future__ import annotations

import datetime as _dt
import functools
import html
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from .errors import BrailleCheckError
from .fileio import write_csv, write_text
from .plots import data_uri, figure, png_bytes, sheet_map_png
from .sanity import report_html, report_notes
from .sheet_id import sheet_folders
from .words import counted

_HIST = [("dot_horizontal", "dot pitch, horizontal"), ("dot_vertical", "dot pitch, vertical"),
         ("cell", "cell pitch"), ("line", "line pitch"), ("dot_diameter", "dot diameter")]
STATE_TEXT = {"pass": "PASS", "fail": "FAIL", "incomplete": "INCOMPLETE (part of the braille not read)",
              "error": "could not be inspected",
              "not_inspected": "not inspected (batch interrupted)"}
#: Rows of a sheet's violations table shown in the report (the rest: "and N more", in violations.csv).
MAX_VIOLATION_ROWS = 100
#: Overlays are embedded as JPEG at most this wide.
OVERLAY_WIDTH_PX = 1400

CSS = """
body{font-family:sans-serif;margin:1.5em;max-width:1100px;font-size:14px}
table.t{border-collapse:collapse;font-size:12px;max-width:100%}
table.t td,table.t th{border:1px solid #ccc;padding:2px 5px;vertical-align:top}
td.path,span.path{word-break:break-all;font-family:monospace;font-size:11px}
.pass{color:#080;font-weight:bold}.fail{color:#c00;font-weight:bold}.error,.not_inspected{color:#a60;font-weight:bold}
img{max-width:100%}img.crop{width:160px;image-rendering:auto}
section{margin-top:2em;border-top:2px solid #ddd}
.banner{background:#fee;border:2px solid #c00;padding:.5em;font-weight:bold}
dl.meta{display:grid;grid-template-columns:max-content auto;gap:2px 12px}dl.meta dt{font-weight:bold}
dl.meta dd{margin:0;word-break:break-all}
@media print, (max-width: 800px){
 @page{size:A4;margin:12mm}
 body{margin:0;max-width:none;font-size:10pt}
 table.t{font-size:8pt;width:100%;table-layout:auto}
 table.t td,table.t th{padding:1px 3px;word-break:break-word}
 img.crop{width:110px}
 section{page-break-before:always;break-before:page}
 h2,h3{break-after:avoid}
 tr{break-inside:avoid}
}
"""


def find_results(items) -> list[Path]:
    """Inspection folders (holding summary.json) among the given folders or their children."""
    out = []
    for it in items:
        p = Path(it)
        if not p.exists():
            raise BrailleCheckError(f"{p}: no such folder")
        if not p.is_dir():
            raise BrailleCheckError(f"{p}: not a folder of inspection results")
        if (p / "summary.json").is_file():
            out.append(p)
        else:
            kids = sheet_folders(p)
            if not kids and not (p / "batch.json").is_file():
                raise BrailleCheckError(f"{p}: holds no inspection results (no summary.json)")
            out.extend(kids)
    return out


def find_records(items, unreadable: list | None = None) -> list[dict]:
    """Sheet records of the given result folders: from a batch's batch.json where there is one (so sheets
    that could not be inspected or were not inspected are listed too), else one per folder. `unreadable`: a list
    that a batch's earlier-run folder whose summary.json cannot be read is added to (its folder and why) instead of
    refusing the whole report (review 27 M4)."""
    records = []
    for it in items:
        p = Path(it)
        if p.is_dir() and (p / "batch.json").is_file():
            try:
                batch = json.loads((p / "batch.json").read_text())
            except (OSError, ValueError) as exc:
                raise BrailleCheckError(f"{p / 'batch.json'}: unreadable ({exc})") from None
            listed = set()
            for r in batch.get("sheets", []):
                r = dict(r)
                if isinstance(r.get("run"), int) and isinstance(batch.get("run"), int) and r["run"] < batch["run"]:
                    r["kept_run"] = r["run"]  # an earlier run's sheet, which batch.json keeps (new user 25)
                if r.get("state") in ("pass", "fail", "incomplete"):
                    r["outdir"] = str(p / r["id"])
                if r.get("earlier_outdir"):  # (a failed re-run's kept earlier result: that folder, in this one;
                    # under another id where an earlier run named the same image otherwise: review 26 F3)
                    r["earlier_outdir"] = str(p / Path(r["earlier_outdir"]).name)
                    listed.add(Path(r["earlier_outdir"]).name)
                listed.add(str(r.get("id")))
                records.append(r)
            # sheet folders of earlier runs into the same --out, which the last batch.json does not list
            for f in find_results([p]):
                if Path(f).name in listed:
                    continue
                try:
                    records.append(dict(_record_of(f), earlier_run=True))
                except BrailleCheckError as exc:
                    if unreadable is None:
                        raise
                    unreadable.append((Path(f), str(exc)))
            continue
        for f in find_results([p]):
            records.append(_record_of(f))
    return records


def _verdict(summary: dict) -> str:
    """PASS, FAIL or INCOMPLETE (no violation in what was read, but lattice sites not read: braillecheck.unread), with
    braille cut at the image's edge named (summary.json ``incomplete.causes``: ``edge``)."""
    if summary.get("verdict") != "incomplete":  # (a FAIL measured at a scale the scale check doubts: said, new user 25)
        doubt = " (at a doubtful scale: see the scale check's warning)" if (summary.get("counts") or {}).get(
            "violations_scale_doubtful") else ""
        return "PASS" if summary["pass"] else "FAIL" + doubt
    causes = (summary.get("incomplete") or {}).get("causes") or []
    hid = (summary.get("incomplete") or {}).get("hidden") or {}  # (a dark area's, an object's on the text: session 26)
    objects = hid.get("covered") or []
    # (a dark object, a coin: the dark area's sites are the object's, said as one object, as stderr says: review 26 F5)
    dark_own = "dark_level_pct" in hid and int(hid.get("sites") or 0) > sum(int(o.get("sites") or 0) for o in objects)
    by = " and ".join((["a dark area"] if dark_own or not objects else [])
                      + (["an object on the sheet"] if objects else []))
    named = [w for c, w in (("edge", "braille cut at the image's edge"),
                            ("hidden", f"braille hidden by {by}"),
                            ("shadow_edge", "braille crossed by a shadow's edge"),
                            ("outside_view", "the job's dots not inspected"),
                            ("min_strength", "dots --min-strength dropped")) if c in causes]
    if named and "light" in causes:  # (with another cause named, the light's too: review 24)
        named.append("sites the light hid")
    return "INCOMPLETE" + (f" ({'; '.join(named)})" if named else "")


def _state_said(r: dict, loaded: dict | None) -> str:
    """A summary row's state: an inspected sheet's verdict as its section says it (:func:`_verdict`: INCOMPLETE with
    its cause, new user 26: the table said "part of the braille not read" of a sheet its section said "braille cut at
    the image's edge"), else the state's words."""
    if loaded is not None and r.get("state") in ("pass", "fail", "incomplete") and r.get("outdir"):
        return _verdict(loaded["summary"])
    return STATE_TEXT[r["state"]]


def _kept_said(r: dict, loaded: dict | None) -> str:
    """'; the dots, findings and violations shown: an earlier run's result (FAIL, of IMAGE), kept' for a failed (or
    interrupted) re-run's record whose earlier result the report shows, else ''."""
    from .batch import kept_earlier

    if loaded is None or r.get("state") not in ("error", "not_inspected") or not kept_earlier(r):
        return ""
    sm = loaded["summary"]
    typed = sm.get("input") or (sm.get("meta") or {}).get("input")
    of = f", of {typed}" if typed and str(typed) != str(r.get("path")) else ""
    return f"; the numbers shown: an earlier run's result ({_verdict(sm)}{of}), kept"


def _incomplete_causes(records, loaded: dict) -> str:
    """The incomplete sheets' causes as their sections say them (:func:`_verdict`), for the headline's count: 'braille
    cut at the image's edge' where every one has that cause, '2 braille cut at the image's edge; 1 braille hidden by an
    object on the sheet' where they differ; 'part of the braille not read' where none is named (new user 26 item 11:
    the count said that of sheets whose sections said "braille cut at the image's edge")."""
    from collections import Counter

    said = Counter()
    for r in records:
        if r.get("state") == "incomplete":
            s = loaded.get(r["id"])
            v = _verdict(s["summary"]) if s is not None else ""
            said[v[len("INCOMPLETE ("):-1] if v.startswith("INCOMPLETE (") else "part of the braille not read"] += 1
    if len(said) == 1:
        return next(iter(said))
    return "; ".join(f"{n} {cause}" for cause, n in said.most_common())


def _earlier_runs_said(records) -> str:
    """'; of earlier runs into this folder (batch.json keeps them): 2, each marked with its run' ('' where none)."""
    kept = sum(bool(r.get("kept_run")) for r in records)
    orphans = sum(bool(r.get("earlier_run")) for r in records)
    said = ([f"{kept} of earlier runs into this folder (batch.json keeps them), each marked with its run"] * bool(kept)
            + [f"{orphans} from folders of earlier runs that batch.json does not list"] * bool(orphans))
    return f"; {', and '.join(said)}" if said else ""


def _run_said(r: dict, escape=str) -> str:
    """' (run 1, an earlier run into this folder)' for a sheet batch.json keeps from an earlier run, else ''."""
    return escape(f" (run {r['kept_run']}, an earlier run into this folder)") if r.get("kept_run") else ""


def _record_of(folder: Path) -> dict:
    folder = Path(folder)
    try:
        s = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise BrailleCheckError(f"{folder}: incomplete or unreadable inspection results ({exc})") from None
    return {"id": s.get("sheet", folder.name), "path": s.get("input", str(folder)),
            "state": s.get("verdict") or ("pass" if s["pass"] else "fail"), "outdir": str(folder),
            "exit_code": 0 if s["pass"] else 1}


def left_out_unreadable(records: list[dict], own: set) -> tuple[list[dict], list[tuple[str, str]]]:
    """`records` (:func:`find_records` of a batch's --out) with every sheet of an earlier run (id not in `own`, or a
    re-run's kept earlier result) whose folder's results cannot be read made an ``error`` record that says it, and
    the (id, why) of each: ``inspect --report`` reports this run's sheets and says the damaged earlier one left out,
    instead of refusing the report after inspecting (review 27 M4). (Each earlier folder is read here once more.)"""
    from .batch import kept_earlier

    kept, left = [], []
    for r in records:
        inspected = r.get("state") in ("pass", "fail", "incomplete") and r.get("outdir")
        folder = Path(r["outdir"]) if inspected else kept_earlier(r)
        if folder is None or (inspected and r.get("id") in own):
            kept.append(r)
            continue
        try:
            _load(folder)
        except BrailleCheckError as exc:
            why = (f"an earlier run's result, left out of this report: {str(exc).split(': ', 1)[-1]}; inspect "
                   f"its image again into this folder, or remove {folder}")
            left.append((str(r.get("id")), why))
            r = dict(r, reason=why, outdir=None, earlier_outdir=None, left_out=True)
            if inspected:
                r["state"] = "error"
        kept.append(r)
    return kept, left


def _load(folder: Path) -> dict:
    try:
        summary = json.loads((folder / "summary.json").read_text())
        meas = pd.read_csv(folder / "measurements.csv")
        viol = pd.read_csv(folder / "violations.csv")
        dots = pd.read_csv(folder / "dots.csv")
        findings = pd.read_csv(folder / "findings.csv", keep_default_na=False, na_values=[""]) \
            if (folder / "findings.csv").is_file() else None
    except (OSError, ValueError) as exc:
        raise BrailleCheckError(f"{folder}: incomplete or unreadable inspection results ({exc})") from None
    if findings is None:  # results of an older braillecheck
        from .findings import find_findings

        findings, _ = find_findings(dots, meas, viol, summary)
    overlay = (folder / "overlay.png").read_bytes() if (folder / "overlay.png").is_file() else None
    crops = {}
    for c in sorted((folder / "crops").glob("finding-*.jpg")) if (folder / "crops").is_dir() else []:
        crops[int(c.stem.split("-")[1])] = c.read_bytes()
    return {"folder": folder, "summary": summary, "measurements": meas, "violations": viol, "dots": dots,
            "findings": findings, "overlay": overlay, "crops": crops}


def _jpeg_uri(png: bytes, width_px: int = OVERLAY_WIDTH_PX, quality: int = 72) -> str:
    import base64

    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        return data_uri(png)
    if img.shape[1] > width_px:
        img = cv2.resize(img, None, fx=width_px / img.shape[1], fy=width_px / img.shape[1],
                         interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def _b64(data: bytes, mime: str) -> str:
    import base64

    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


def _hists(meas: pd.DataFrame) -> bytes | None:
    """One figure with a histogram per measured kind against its tolerance band (one savefig: fast)."""
    kinds = [(k, t) for k, t in _HIST if (meas["kind"] == k).any()]
    if not kinds:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9.0, 2.3 * ((len(kinds) + 2) // 3)), dpi=90)
    for i, (kind, title) in enumerate(kinds):
        ax = fig.add_subplot((len(kinds) + 2) // 3, 3, i + 1)
        v = meas[meas["kind"] == kind]
        lo, hi, nom = v["min_mm"].iloc[0], v["max_mm"].iloc[0], v["nominal_mm"].iloc[0]
        span = max(hi - lo, 1e-3)
        vals = v["value_mm"].to_numpy()
        left, right = min(vals.min(), lo - 0.5 * span), max(vals.max(), hi + 0.5 * span)
        ax.axvspan(lo, hi, color="tab:green", alpha=0.15, label="tolerance")
        ax.axvline(nom, color="tab:green", lw=1)
        bins = np.linspace(left, right, 50)
        ax.stairs(np.histogram(vals, bins)[0], bins, fill=True, color="tab:blue")  # one artist, not 50 bars
        # ok NA (withheld, not measured): out of the band but no violation
        bad = vals[((vals < lo) | (vals > hi)) & v["ok"].notna().to_numpy()]
        if len(bad):
            ax.stairs(np.histogram(bad, bins)[0], bins, fill=True, color="tab:red", label="violations")
        ax.set_title(f"{title} (n={len(vals)})", fontsize=8)
        ax.set_xlabel("mm", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6)
    return png_bytes(fig)


def _deviation_map(dots: pd.DataFrame, limit_mm: float) -> bytes | None:
    d = dots[dots["line"] >= 0]
    if d.empty:
        return None
    fig, ax = figure(6.0, 3.4)
    sc = ax.scatter(d["x_mm"], d["y_mm"], c=d["deviation_mm"], s=10, cmap="viridis", vmin=0, vmax=max(limit_mm, 1e-3))
    return sheet_map_png(fig, ax, sc, "deviation from ideal lattice (mm)")


def _pitch_chart(summary: dict, profile_rows: list) -> bytes | None:
    rows = [(k, summary["measured"].get(k)) for k, _ in _HIST if summary["measured"].get(k)]
    if not rows:
        return None
    fig, ax = figure(6.0, 2.4)
    for i, (k, st) in enumerate(rows):
        tol = next((r for r in profile_rows if r[0] == k), None)
        if tol:
            _, nom, lo, hi = tol
            ax.plot([(lo - nom) / nom * 100, (hi - nom) / nom * 100], [i, i], color="tab:green", lw=8, alpha=0.3,
                    solid_capstyle="butt")
            ax.errorbar([(st["median_mm"] - nom) / nom * 100], [i], xerr=[[st["std_mm"] / nom * 100]],
                        fmt="o", color="tab:blue", capsize=3)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([k for k, _ in rows], fontsize=8)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("measured median +- std, relative to nominal (%); green: tolerance band", fontsize=8)
    ax.tick_params(labelsize=7)
    return png_bytes(fig)


def people_numbering(v: pd.DataFrame) -> pd.DataFrame:
    """A violations table with line and cell counted from 1 (for people); -1 (none) stays blank."""
    v = v.copy()
    for c in ("line", "cell"):
        if c in v.columns:
            v[c] = [int(x) + 1 if pd.notna(x) and int(x) >= 0 else "" for x in v[c]]
    for c in ("value_mm", "nominal_mm", "min_mm", "max_mm"):  # content rows have no measured value
        if c in v.columns:
            v[c] = [f"{x:.3f}" if pd.notna(x) else "" for x in v[c]]
    return v


def _violation_table(v: pd.DataFrame, max_rows: int = MAX_VIOLATION_ROWS) -> str:
    if v.empty:
        return "<p>none</p>"
    cols = [c for c in ("side", "kind", "line", "cell", "dot_a", "dot_b", "value_mm", "nominal_mm", "min_mm", "max_mm")
            if c in v.columns]
    shown = people_numbering(v[cols].head(max_rows)).rename(columns={"dot_a": "dot", "dot_b": "to dot"})
    more = (f"<p><b>and {len(v) - max_rows} more</b> ({len(v)} violations in all; every row is in the sheet's "
            "violations.csv)</p>") if len(v) > max_rows else ""
    return shown.to_html(index=False, classes="t", border=0, escape=True) + more


def _where(f) -> str:
    parts = []
    if f.line:
        parts.append(f"line {f.line}")
    if f.cell:
        parts.append(f"cell {f.cell}" + (f"-{f.cell_last}" if f.cell_last and f.cell_last != f.cell else ""))
    if f.dot:
        parts.append(f"dot {f.dot}")
    return ", ".join(parts) or "whole sheet"


def _findings_table(s: dict) -> str:
    f = s["findings"]
    if f is None or f.empty:
        return "<p>no findings</p>" if s["violations"].empty else "<p>(findings not available)</p>"
    rows = ["<table class='t findings'><tr><th>#</th><th>cause</th><th>where</th><th>size (mm)</th>"
            "<th>what</th><th>violations</th><th>place</th></tr>"]
    from .findings import CAUSE_TITLES

    for r in f.itertuples():
        crop = s["crops"].get(int(r.finding))
        img = (f"<img class='crop' alt='finding {r.finding}' src='{_b64(crop, 'image/jpeg')}'>" if crop else "")
        size = f"{r.size_mm:+.2f}" if pd.notna(r.size_mm) else ""
        rows.append(f"<tr><td>{r.finding}</td><td>{html.escape(CAUSE_TITLES.get(r.cause, r.cause))}</td>"
                    f"<td>{html.escape(_where(r))}</td><td>{size}</td><td>{html.escape(str(r.description))}</td>"
                    f"<td>{r.violations}</td><td>{img}</td></tr>")
    rows.append("</table>")
    return "".join(rows)


def _meta_block(sheets, records, meta, generated) -> list[str]:
    first = sheets[0]["summary"] if sheets else {}
    items = [("date", generated), ("braillecheck", __version__)]
    for k in ("job", "operator"):
        items.append((k, (meta or {}).get(k) or first.get("meta", {}).get(k) or "(not given)"))
    if first:
        items.append(("standard", f"{first['standard']}: {first.get('standard_title', '')}"))
        if first.get("mode") == "camera":
            rms = first.get("calibration_rms_px")
            items.append(("calibration", f"{first.get('calibration')} (RMS {rms:.3f} px, made "
                                         f"{first.get('calibration_time') or 'n/a'})" if rms is not None
                          else str(first.get("calibration"))))
        elif first.get("mode") == "auto":
            items.append(("calibration", "none: scale and plane from the lattice (absolute pitches NOT measured)"))
        else:
            items.append(("calibration", f"scanner mode, {first['px_per_mm']:.3f} px/mm (no lens model)"))
        exp = (first.get("content") or {}).get("expect")
        if exp:
            items.append(("expected content", f"{exp}, page {(first.get('content') or {}).get('page', 1)}"))
    items.append(("inputs", counted(len(records), "file")))
    return ["<dl class='meta'>"] + [f"<dt>{html.escape(k)}</dt><dd>{html.escape(str(v))}</dd>" for k, v in items] + \
        ["</dl>"]


def build_report(records, title: str = "braillecheck QA report", *, meta: dict | None = None,
                 interrupted: bool | None = None) -> tuple[str, pd.DataFrame]:
    """The report's HTML and the combined violations table.

    Parameters
    ----------
    records : list of dict or list of Path
        Sheet records of a batch (id, path, state, reason, outdir), or result folders.
    title : str
    meta : dict, optional
        ``job`` and ``operator`` (and anything else worth a line).
    interrupted : bool, optional
        The batch was interrupted (default: any record is not_inspected).
    """
    from .batch import combined_violations, kept_earlier, rerun_said

    records = [r if isinstance(r, dict) else _record_of(Path(r)) for r in records]
    if not records:
        raise BrailleCheckError("no inspection results to report")
    loaded = {}
    for r in records:
        if r.get("state") in ("pass", "fail", "incomplete") and r.get("outdir"):
            loaded[r["id"]] = _load(Path(r["outdir"]))
        elif (earlier := kept_earlier(r)):  # a failed re-run's kept earlier result: shown, marked as an earlier run's
            loaded[r["id"]] = _load(earlier)
    sheets = list(loaded.values())
    if interrupted is None:
        interrupted = any(r["state"] == "not_inspected" for r in records)
    generated = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{CSS}</style></head><body>", f"<h1>{html.escape(title)}</h1>"]
    # (each sheet counted in its own state, as batch.json counts it and the exit code says: a failed re-run's kept
    # earlier result is named beside it, _kept_said; new user 26)
    counts = {k: sum(r["state"] == k for r in records) for k in STATE_TEXT}
    if interrupted:
        parts.append(f"<p class='banner'>The batch was interrupted: {counts['not_inspected']} of "
                     f"{counted(len(records), 'sheet')} {'was' if counts['not_inspected'] == 1 else 'were'} not "
                     "inspected. This report is incomplete.</p>")
    text = [f"<span class='pass'>{counts['pass']} pass</span>", f"<span class='fail'>{counts['fail']} fail</span>"]
    if counts["incomplete"]:  # (review 23: the headline counted 1 pass, 0 fail of 2 sheets, one incomplete)
        text.append(f"<span class='fail'>{counts['incomplete']} incomplete "
                    f"({html.escape(_incomplete_causes(records, loaded))})</span>")
    if counts["error"]:
        text.append(f"<span class='error'>{counts['error']} could not be inspected</span>")
    if counts["not_inspected"]:
        text.append(f"<span class='not_inspected'>{counts['not_inspected']} not inspected</span>")
    kept = [r["id"] for r in records if _kept_said(r, loaded.get(r["id"]))]
    parts.append(f"<p>{counted(len(records), 'sheet')}: " + ", ".join(text)
                 + (f"; shown with an earlier run's result, kept (this run's re-run could not be inspected or was not "
                    f"reached), counted as this run's: {html.escape(', '.join(kept[:5]))}"
                    f"{' ...' if len(kept) > 5 else ''}" if kept else "")
                 + html.escape(_earlier_runs_said(records)) + ".</p>")
    parts += _meta_block(sheets, records, meta, generated)
    rows = ["<table class='t summary'><tr><th>sheet</th><th>input</th><th>state</th><th>dots</th><th>findings</th>"
            "<th>violations</th></tr>"]
    for r in records:
        s = loaded.get(r["id"])
        st = r["state"]
        cell = html.escape(_state_said(r, s)) + (f": {html.escape(str(r.get('reason', '')))}"
                                              if r["state"] in ("error", "not_inspected") or r.get("earlier_outdir")
                                              else "") + html.escape(_kept_said(r, s)) + _run_said(r, html.escape)
        link = f"<a href='#sheet-{html.escape(r['id'])}'>{html.escape(r['id'])}</a>" if s else html.escape(r["id"])
        n = (s["summary"]["counts"]["dots"], len(s["findings"]) if s["findings"] is not None else "",
             s["summary"]["counts"]["violations"]) if s else ("", "", "")
        rows.append(f"<tr><td>{link}</td><td class='path'>{html.escape(r['path'])}</td><td class='{st}'>{cell}</td>"
                    f"<td>{n[0]}</td><td>{n[1]}</td><td>{n[2]}</td></tr>")
    rows.append("</table>")
    parts.append("<h2>Summary</h2>" + "".join(rows))
    profile_rows = []
    if sheets:
        first = sheets[0]["summary"]
        parts.append("<h2>Calibration and standard</h2><ul>")
        if first.get("mode") == "camera":
            rms = first.get("calibration_rms_px")
            parts.append(f"<li>calibration file: <span class='path'>{html.escape(str(first.get('calibration')))}"
                         f"</span>, RMS {rms if rms is not None else float('nan'):.3f} px, made "
                         f"{html.escape(str(first.get('calibration_time')))}</li>")
        elif first.get("mode") == "auto":
            parts.append("<li>no calibration and no scale: the scale and the plane from the lattice itself</li>")
        else:
            parts.append("<li>scanner mode (no lens model)</li>")
        parts.append(f"<li>scale: {first['px_per_mm']:.3f} px/mm (rectified)</li>")
        parts += [f"<li><b>{html.escape(n)}</b></li>" for n in first.get("notes", [])
                  if n.startswith("--px-per-mm auto")]
        parts.append(f"<li>standard: {html.escape(first['standard'])}: "
                     f"{html.escape(first.get('standard_title', ''))}</li></ul>")
        m0 = sheets[0]["measurements"]
        for k in ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position"):
            r = m0[m0["kind"] == k]
            if not r.empty:
                profile_rows.append((k, float(r["nominal_mm"].iloc[0]), float(r["min_mm"].iloc[0]),
                                     float(r["max_mm"].iloc[0])))
        prof = pd.DataFrame(profile_rows, columns=["kind", "nominal_mm", "min_mm", "max_mm"])
        parts.append(prof.to_html(index=False, classes="t", border=0))
        src = first.get("standard_sources") or []
        if src:
            parts.append("<p>sources: " + "; ".join(html.escape(x) for x in src) + "</p>")
    parts.append("<p>Lines, cells and dots are counted from 1 in this report (line 1 is the top line, cell 1 the "
                 "first of a line); the CSV files count line and cell from 0.</p>")
    for r in records:
        s = loaded.get(r["id"])
        if s is None:
            continue
        sm = s["summary"]
        cls = "pass" if sm["pass"] else "fail"
        kept_now = (f"<span class='{r['state']}'>{html.escape(STATE_TEXT[r['state']])}</span>; an earlier run's "
                    "result, kept: " if kept_earlier(r) else "")  # (this run's state first, as the header counts it)
        parts.append(f"<section id='sheet-{html.escape(r['id'])}'><h2>{html.escape(r['id'])} {kept_now}"
                     f"<span class='{cls}'>{_verdict(sm)}</span></h2>"
                     f"<p>input: <span class='path'>{html.escape(r['path'])}</span></p>")
        if (earlier := kept_earlier(r)):
            parts.append(f"<p class='error'>{html.escape(rerun_said(r))} ({html.escape(str(r.get('reason', '')))}); "
                         f"what follows is the earlier run's result in <span class='path'>"
                         f"{html.escape(str(earlier))}</span></p>")
        parts.append(f"<h3>Findings ({len(s['findings']) if s['findings'] is not None else 0}), "
                     f"explaining {counted(len(s['violations']), 'violation')}</h3>" + _findings_table(s))
        parts += _content_block(sm)
        if s["overlay"]:
            parts.append(f"<p>Overlay (numbers: findings above):</p><img alt='overlay of {html.escape(r['id'])}' "
                         f"src='{_jpeg_uri(s['overlay'])}'>")
        lat = next(iter(sm["lattice"].values()), {})

        def mm(key, lat=lat):  # a pitch no pair of dots spans (one line, say) is null in summary.json
            v = lat.get(key)
            return f"{v:.3f}" if isinstance(v, (int, float)) else "n/a"

        parts.append(f"<p>fitted lattice: rotation {mm('rotation_deg')} deg, dot pitch "
                     f"{mm('dot_pitch_h_mm')} / {mm('dot_pitch_v_mm')} mm, "
                     f"cell pitch {mm('cell_pitch_mm')} mm, line pitch {mm('line_pitch_mm')} mm</p>")
        parts += report_html(sm)  # the sheet's warnings (scale check) and its uncertain count
        det = sm.get("detection", {})
        how = [f"{det.get('mode', '?')} dots, {det.get('detector', '?')} detector"]
        if det.get("light"):
            how.append(f"light: {det['light']}")
        stray = sm["counts"].get("unassigned_dots", 0)
        how.append(f"{counted(stray, 'detection')} off the lattice (not measured; dots.csv: line -1, a reason)")
        parts.append("<p>" + html.escape("; ".join(how)) + "</p>")
        for note in sm.get("notes", []):
            parts.append(f"<p>note: {html.escape(str(note))}</p>")
        chart = _pitch_chart(sm, profile_rows)
        if chart:
            parts.append(f"<img alt='pitches against tolerance' src='{data_uri(chart)}'>")
        png = _hists(s["measurements"])
        if png:
            parts.append(f"<img alt='histograms of the measurements against their tolerance' src='{data_uri(png)}'>")
        limit = float(profile_rows[-1][3]) if profile_rows and profile_rows[-1][0] == "position" else 0.2
        dm = _deviation_map(s["dots"], limit)
        if dm:
            parts.append(f"<p>Deviation of each dot from its ideal lattice position:</p>"
                         f"<img alt='deviation map' src='{data_uri(dm)}'>")
        from .height_plots import report_section  # heights (--lights): map and histogram

        parts.append(report_section(s))
        parts.append(f"<h3>Violations ({len(s['violations'])})</h3>" + _violation_table(s["violations"]))
        parts.append("</section>")
    parts.append(f"<footer><p>made by braillecheck {html.escape(__version__)} on {html.escape(generated)}</p></footer>"
                 "</body></html>")
    return "\n".join(parts), combined_violations(records)


def _lines_said(c: dict) -> str:
    """The content check's lines out of step with the job (``missing_lines``, ``extra_lines``), for the report."""
    from .content import lines_out_of_step

    return "".join(", " + html.escape(t) for t in lines_out_of_step(c))


def _content_block(sm: dict) -> list[str]:
    c = sm.get("content")
    if not c:
        return []
    out = [f"<h3>Content against {html.escape(str(c.get('expect')))} page {c.get('page', 1)}</h3>"]
    if not c.get("match", True):
        out.append(f"<p class='fail'>Wrong job: only {100 * c.get('agreement', 0):.0f} % of the dots agree with the "
                   "job at the best line and cell offset (60 % needed). This sheet is probably another job's, or "
                   "--expect / --page name the wrong file or page; no per-dot comparison is made.</p>")
        return out
    out.append(f"<p>{100 * c.get('agreement', 0):.1f} % of the dots agree; offset {c.get('line_offset', 0)} line(s), "
               f"{c.get('cell_offset', 0)} cell(s){', sheet upside down' if c.get('rotated_180') else ''}"
               f"{', cells read mirrored (compared un-mirrored)' if c.get('mirrored') else ''}"
               f"{_lines_said(c)}; "
               f"{c.get('wrong_cells', 0)} wrong cell(s).</p>")
    cells = c.get("cells") or []
    if cells:
        rows = [{"line": w["line"] + 1, "cell": w["cell"] + 1,
                 "expected": f"{w['expected_unicode']} ({w['expected_brf']})",
                 "printed": f"{w['detected_unicode']} ({w['detected_brf']})",
                 "missing dots": " ".join(map(str, w["missing_dots"])),
                 "extra dots": " ".join(map(str, w["extra_dots"]))}
                for w in cells[:MAX_VIOLATION_ROWS]]
        out.append(pd.DataFrame(rows).to_html(index=False, classes="t", border=0))
        if len(cells) > MAX_VIOLATION_ROWS:
            out.append(f"<p><b>and {len(cells) - MAX_VIOLATION_ROWS} more</b> wrong cells (summary.json)</p>")
    return out


def write_report(records, html_path=None, csv_path=None, title: str = "braillecheck QA report", *,
                 meta: dict | None = None, interrupted: bool | None = None, pdf_path=None) -> None:
    """Write the HTML report (and the combined CSV, and the PDF) of sheet records or result folders.

    Parameters
    ----------
    records : list of dict or pathlib.Path
        Sheet records as :func:`~braillecheck.batch.run_batch` keeps them (id, path, state,
        reason, outdir), or inspection output folders written by
        :func:`~braillecheck.output.write_result`.
    html_path, csv_path, pdf_path : str or pathlib.Path, optional
        Where to write the HTML report, one CSV of every sheet's violations (with its id, path
        and state, failed sheets included) and the A4 PDF.
    title : str
        The report's title.
    meta : dict, optional
        Job, operator and the like, shown in the report's header.
    interrupted : bool, optional
        The batch was interrupted: the report says it is incomplete.
    """
    records = [r if isinstance(r, dict) else _record_of(Path(r)) for r in records]
    page, combined = build_report(records, title, meta=meta, interrupted=interrupted)
    if html_path:
        write_text(html_path, page)
    if csv_path:
        write_csv(csv_path, combined)
    if pdf_path:
        write_pdf(records, pdf_path, title, meta=meta)


def pdf_pages(records, title: str = "braillecheck QA report", meta: dict | None = None, lines_per_page: int = 70):
    """The PDF's pages as (heading, text lines, overlay PNG or None): what write_pdf draws."""
    from .batch import kept_earlier, rerun_said

    records = [r if isinstance(r, dict) else _record_of(Path(r)) for r in records]
    folders = {r["id"]: Path(r["outdir"]) if r.get("state") in ("pass", "fail", "incomplete") and r.get("outdir")
               else kept_earlier(r) for r in records}
    sheets = {k: _load(f) for k, f in folders.items() if f is not None}
    if not records:
        raise BrailleCheckError("no inspection results to report")
    generated = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    first = next(iter(sheets.values()))["summary"] if sheets else {}
    lines = [f"date: {generated}", f"braillecheck {__version__}",
             f"job: {(meta or {}).get('job') or first.get('meta', {}).get('job') or '(not given)'}",
             f"operator: {(meta or {}).get('operator') or first.get('meta', {}).get('operator') or '(not given)'}", ""]
    counts = {k: sum(r["state"] == k for r in records) for k in STATE_TEXT}
    lines.append(f"{counted(len(records), 'sheet')}: {counts['pass']} pass, {counts['fail']} fail, "
                 + (f"{counts['incomplete']} incomplete ({_incomplete_causes(records, sheets)}), "
                    if counts["incomplete"] else "")
                 + f"{counts['error']} could not "
                 f"be inspected, {counts['not_inspected']} not inspected" + (" (BATCH INTERRUPTED: incomplete)"
                                                                             if counts["not_inspected"] else ""))
    lines.append("")
    for r in records:
        s = sheets.get(r["id"])
        extra = (f"{s['summary']['counts']['violations']} violations, {len(s['findings'])} findings" if s
                 else str(r.get("reason", "")) if r["state"] == "error" else "")
        if s and kept_earlier(r):
            extra = f"{r.get('reason', '')}{_kept_said(r, s)}: its {extra}"
        lines.append(f"{_state_said(r, s):<12} {r['id']}: {r['path']}  {extra}{_run_said(r)}")
    lines.append("")
    lines.append("Calibration")
    if first:
        if first.get("mode") == "camera":
            lines.append(f"  calibration file {first.get('calibration')}, "
                         f"RMS {first.get('calibration_rms_px') or 0:.3f} px, "
                         f"made {first.get('calibration_time')}")
        else:
            lines.append("  scanner mode (no lens model)")
        lines.append(f"  scale {first['px_per_mm']:.3f} px/mm (rectified)")
        lines.append("Standard")
        lines.append(f"  {first['standard']}: {first.get('standard_title', '')}")
        m0 = next(iter(sheets.values()))["measurements"]
        for k in ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position"):
            rr = m0[m0["kind"] == k]
            if not rr.empty:
                lines.append(f"  {k:<15} nominal {rr['nominal_mm'].iloc[0]:.2f} mm, {rr['min_mm'].iloc[0]:.2f}-"
                             f"{rr['max_mm'].iloc[0]:.2f} mm")
        for src in first.get("standard_sources") or []:
            lines.append(f"  source: {src}")
    lines.append("")
    lines.append("Lines, cells and dots are counted from 1 (the CSV files count line and cell from 0).")
    pages = _paginate(title, lines, lines_per_page)
    for r in records:
        s = sheets.get(r["id"])
        if s is None:
            continue
        sm = s["summary"]
        now = STATE_TEXT[r["state"]] + "; an earlier run's result, kept: " if kept_earlier(r) else ""
        head = (f"{r['id']}: {now}{_verdict(sm)} "
                f"({sm['counts']['violations']} violations, standard {sm['standard']})")
        earlier = kept_earlier(r)
        body = [f"input: {r['path']}"] + ([f"{rerun_said(r)} ({r.get('reason', '')}); below: the earlier run's "
                                          f"result in {earlier}"] if earlier else [])
        body += [f"{kind}: {text}" if kind == "warning" else text for kind, text in report_notes(sm)]
        body.append(f"findings ({len(s['findings'])}):")
        for f in s["findings"].itertuples():
            body.append(f"  {f.finding:>3}. {f.description}  [{counted(f.violations, 'violation')}]")
        v = s["violations"]
        body.append("")
        body.append(f"violations ({len(v)}):")
        shown = people_numbering(v.head(MAX_VIOLATION_ROWS))
        for row in shown.itertuples():
            body.append(f"  {row.kind} line {row.line} cell {row.cell} dot {row.dot_a}-{row.dot_b}: {row.value_mm} mm")
        if len(v) > MAX_VIOLATION_ROWS:
            body.append(f"  and {len(v) - MAX_VIOLATION_ROWS} more (every row is in violations.csv)")
        sheet_pages = _paginate(head, body, lines_per_page - 30)
        sheet_pages[0] = (sheet_pages[0][0], sheet_pages[0][1], s["overlay"])
        pages += sheet_pages
    return pages


#: characters of a PDF text line (monospace at 6.5 pt across A4's text width); longer lines wrap
PDF_LINE_CHARS = 125


def _paginate(head, lines, n):
    import textwrap

    # wrapped here, by characters (the font is monospace), not by matplotlib's wrap=True, which measures the
    # text word by word with the font: 18 of a page's 30 s under load, for one DSBI page
    lines = [part for ln in lines for part in (textwrap.wrap(ln, PDF_LINE_CHARS, subsequent_indent="      ",
                                                             drop_whitespace=False) or [""])]
    pages = []
    for i in range(0, max(len(lines), 1), n):
        pages.append((head if i == 0 else f"{head} (continued)", lines[i:i + n], None))
    return pages


def write_pdf(records, pdf_path, title: str = "braillecheck QA report", meta: dict | None = None) -> None:
    """The report as an A4 PDF (matplotlib only): the batch with every input and its state, calibration and
    standard, then per sheet its overlay, every finding and its violations (the first rows, "and N more")."""
    import io as _io
    import logging

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    from .fileio import write_bytes

    pages = pdf_pages(records, title, meta)
    buf = _io.BytesIO()
    texts = [title] + [t for head, lines, _ in pages for t in (head, *lines)]
    # the PDF's 14 standard fonts (Helvetica, Courier): no glyph of a TrueType font laid out and embedded one
    # by one (3.5 -> 1 s of CPU for one DSBI page's 30 000 characters); they draw Latin-1 only, so a text
    # with other characters (a job "Łódź", a folder "作業") is drawn in matplotlib's TrueType fonts instead
    core = all(_latin1(t) for t in texts)
    rc = ({"pdf.use14corefonts": True, "font.family": "sans-serif", "font.sans-serif": ["Helvetica"],
           "font.monospace": ["Courier"]} if core else {})
    fonts_log = logging.getLogger("matplotlib.font_manager")  # the core fonts' weights: "normal" is "medium"
    level = fonts_log.level
    fonts_log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(record=True) as caught, matplotlib.rc_context(rc), \
                PdfPages(buf, metadata={"Title": title, "Creator": f"braillecheck {__version__}"}) as pdf:
            warnings.simplefilter("always")
            _draw_pages(pdf, pages, plt, mpimg)
    finally:
        fonts_log.setLevel(level)
    write_bytes(pdf_path, buf.getvalue())
    missing = sorted({ch for t in texts for ch in t if not _drawable(ch)}) if not core and any(
        "missing from" in str(w.message) for w in caught) else []
    if missing:  # said, not silently boxes: the HTML report draws them (the browser's fonts)
        sys.stderr.write(f"braillecheck: warning: {pdf_path}: {len(missing)} characters have no glyph in the PDF's "
                         f"fonts and show as boxes ({''.join(missing[:12])}); the HTML report shows them\n")


def _latin1(text: str) -> bool:
    try:
        text.encode("latin-1")
        return True
    except UnicodeEncodeError:
        return False


def _drawable(ch: str) -> bool:
    """Whether matplotlib's default TrueType font (DejaVu) has a glyph for `ch`."""
    return ch.isspace() or _dejavu().get_char_index(ord(ch)) != 0


@functools.lru_cache(maxsize=1)
def _dejavu():
    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font

    return FT2Font(font_manager.findfont("DejaVu Sans"))


def _draw_pages(pdf, pages, plt, mpimg) -> None:
    """Each page of :func:`pdf_pages` as an A4 figure: heading, the overlay where there is one, the text."""
    import io as _io

    for head, lines, overlay in pages:
        fig = plt.figure(figsize=(8.27, 11.69))
        fig.text(0.06, 0.965, head, fontsize=11, weight="bold")
        top = 0.94
        if overlay is not None:
            ax = fig.add_axes([0.05, 0.55, 0.9, 0.38])
            ax.imshow(mpimg.imread(_io.BytesIO(overlay), format="png"))
            ax.axis("off")
            top = 0.53
        fig.text(0.06, top, "\n".join(lines), fontsize=6.5, va="top", family="monospace")
        pdf.savefig(fig)
        plt.close(fig)

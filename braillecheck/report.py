"""`braillecheck report`: one self-contained HTML QA report (and a combined CSV) from
inspection output folders. Images and plots are embedded as data URIs; the page
loads nothing from the network."""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import BrailleCheckError
from .fileio import write_csv, write_text
from .plots import data_uri, figure, png_bytes

_HIST = [("dot_horizontal", "dot pitch, horizontal"), ("dot_vertical", "dot pitch, vertical"),
         ("cell", "cell pitch"), ("line", "line pitch"), ("dot_diameter", "dot diameter")]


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
            kids = sorted(q for q in p.iterdir() if (q / "summary.json").is_file())
            if not kids:
                raise BrailleCheckError(f"{p}: holds no inspection results (no summary.json)")
            out.extend(kids)
    return out


def _load(folder: Path) -> dict:
    try:
        summary = json.loads((folder / "summary.json").read_text())
        meas = pd.read_csv(folder / "measurements.csv")
        viol = pd.read_csv(folder / "violations.csv")
        dots = pd.read_csv(folder / "dots.csv")
    except (OSError, ValueError) as exc:
        raise BrailleCheckError(f"{folder}: incomplete or unreadable inspection results ({exc})")
    overlay = (folder / "overlay.png").read_bytes() if (folder / "overlay.png").is_file() else None
    return {"folder": folder, "summary": summary, "measurements": meas, "violations": viol, "dots": dots,
            "overlay": overlay}


def _hist(meas: pd.DataFrame, kind: str, title: str) -> bytes | None:
    v = meas[meas["kind"] == kind]
    if v.empty:
        return None
    fig, ax = figure(4.2, 2.6)
    lo, hi, nom = v["min_mm"].iloc[0], v["max_mm"].iloc[0], v["nominal_mm"].iloc[0]
    span = max(hi - lo, 1e-3)
    vals = v["value_mm"].to_numpy()
    left, right = min(vals.min(), lo - 0.5 * span), max(vals.max(), hi + 0.5 * span)
    ax.axvspan(lo, hi, color="tab:green", alpha=0.15, label="tolerance")
    ax.axvline(nom, color="tab:green", lw=1)
    ax.hist(vals, bins=np.linspace(left, right, 50), color="tab:blue")
    bad = vals[(vals < lo) | (vals > hi)]
    if len(bad):
        ax.hist(bad, bins=np.linspace(left, right, 50), color="tab:red", label="violations")
    ax.set_title(f"{title} (n={len(vals)})", fontsize=9)
    ax.set_xlabel("mm", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7)
    return png_bytes(fig)


def _deviation_map(dots: pd.DataFrame, limit_mm: float) -> bytes | None:
    d = dots[dots["line"] >= 0]
    if d.empty:
        return None
    fig, ax = figure(6.0, 3.4)
    sc = ax.scatter(d["x_mm"], d["y_mm"], c=d["deviation_mm"], s=10, cmap="viridis", vmin=0, vmax=max(limit_mm, 1e-3))
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, along the lines)", fontsize=8)
    ax.set_ylabel("y (mm)", fontsize=8)
    ax.tick_params(labelsize=7)
    cb = fig.colorbar(sc, ax=ax)
    cb.set_label("deviation from ideal lattice (mm)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return png_bytes(fig)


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


def _table(df: pd.DataFrame, max_rows: int = 500) -> str:
    if df.empty:
        return "<p>none</p>"
    shown = df.head(max_rows)
    more = f"<p>{len(df) - max_rows} more rows in violations.csv</p>" if len(df) > max_rows else ""
    return shown.to_html(index=False, float_format=lambda v: f"{v:.3f}", classes="t", border=0) + more


def build_report(folders, title: str = "braillecheck QA report") -> tuple[str, pd.DataFrame]:
    sheets = [_load(Path(f)) for f in folders]
    if not sheets:
        raise BrailleCheckError("no inspection results to report")
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;margin:2em;max-width:1200px}table.t{border-collapse:collapse;"
             "font-size:12px}table.t td,table.t th{border:1px solid #ccc;padding:2px 6px}.pass{color:#080;"
             "font-weight:bold}.fail{color:#c00;font-weight:bold}img{max-width:100%}section{margin-top:2em;"
             "border-top:2px solid #ddd}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    kinds = ["dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position", "missing_dot", "extra_dot"]
    rows = []
    combined = []
    for s in sheets:
        sm = s["summary"]
        vk = sm["counts"]["violations_by_kind"]
        rows.append([sm["sheet"], "PASS" if sm["pass"] else "FAIL", sm["counts"]["dots"], sm["counts"]["cells"],
                     sm["counts"]["lines"]] + [vk.get(k, 0) for k in kinds])
        v = s["violations"].copy()
        v.insert(0, "sheet", sm["sheet"])
        combined.append(v)
    summ = pd.DataFrame(rows, columns=["sheet", "verdict", "dots", "cells", "lines"] + kinds)
    n_fail = int((summ["verdict"] == "FAIL").sum())
    parts.append(f"<p>{len(sheets)} sheet(s): <span class='pass'>{len(sheets) - n_fail} pass</span>, "
                 f"<span class='fail'>{n_fail} fail</span>.</p>")
    parts.append("<h2>Summary</h2>" + summ.to_html(index=False, classes="t", border=0))
    first = sheets[0]["summary"]
    parts.append("<h2>Calibration and standard</h2><ul>")
    if first.get("mode") == "camera":
        parts.append(f"<li>calibration file: {html.escape(str(first.get('calibration')))}, RMS "
                     f"{first.get('calibration_rms_px') or float('nan'):.3f} px, made "
                     f"{html.escape(str(first.get('calibration_time')))}</li>")
    else:
        parts.append("<li>scanner mode (no lens model)</li>")
    parts.append(f"<li>scale: {first['px_per_mm']:.3f} px/mm (rectified)</li>")
    parts += [f"<li><b>{html.escape(n)}</b></li>" for n in first.get("notes", []) if n.startswith("--px-per-mm auto")]
    parts.append(f"<li>standard: {html.escape(first['standard'])} — {html.escape(first.get('standard_title', ''))}</li>")
    parts.append("</ul>")
    profile_rows = []
    m0 = sheets[0]["measurements"]
    for k in ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position"):
        r = m0[m0["kind"] == k]
        if not r.empty:
            profile_rows.append((k, float(r["nominal_mm"].iloc[0]), float(r["min_mm"].iloc[0]), float(r["max_mm"].iloc[0])))
    prof = pd.DataFrame(profile_rows, columns=["kind", "nominal_mm", "min_mm", "max_mm"])
    parts.append(prof.to_html(index=False, classes="t", border=0))
    src = first.get("standard_sources") or []
    if src:
        parts.append("<p>sources: " + "; ".join(html.escape(x) for x in src) + "</p>")
    for s in sheets:
        sm = s["summary"]
        cls = "pass" if sm["pass"] else "fail"
        parts.append(f"<section id='sheet-{html.escape(sm['sheet'])}'><h2>{html.escape(sm['sheet'])} "
                     f"<span class='{cls}'>{'PASS' if sm['pass'] else 'FAIL'}</span></h2>")
        if s["overlay"]:
            parts.append(f"<p>Overlay (violations in red):</p><img alt='overlay of {html.escape(sm['sheet'])}' "
                         f"src='{data_uri(s['overlay'])}'>")
        lat = next(iter(sm["lattice"].values()), {})

        def mm(key, lat=lat):  # a pitch no pair of dots spans (one line, say) is null in summary.json
            v = lat.get(key)
            return f"{v:.3f}" if isinstance(v, (int, float)) else "n/a"

        parts.append(f"<p>fitted lattice: rotation {mm('rotation_deg')} deg, dot pitch "
                     f"{mm('dot_pitch_h_mm')} / {mm('dot_pitch_v_mm')} mm, "
                     f"cell pitch {mm('cell_pitch_mm')} mm, line pitch {mm('line_pitch_mm')} mm</p>")
        det = sm.get("detection", {})
        how = [f"{det.get('mode', '?')} dots, {det.get('detector', '?')} detector"]
        if det.get("light"):
            how.append(f"light: {det['light']}")
        stray = sm["counts"].get("unassigned_dots", 0)
        how.append(f"{stray} detection(s) off the lattice (stray marks; in dots.csv with line -1)")
        parts.append("<p>" + html.escape("; ".join(how)) + "</p>")
        chart = _pitch_chart(sm, profile_rows)
        if chart:
            parts.append(f"<img alt='pitches against tolerance' src='{data_uri(chart)}'>")
        parts.append("<div>")
        for kind, label in _HIST:
            png = _hist(s["measurements"], kind, label)
            if png:
                parts.append(f"<img style='width:32%' alt='histogram {kind}' src='{data_uri(png)}'>")
        parts.append("</div>")
        limit = float(profile_rows[-1][3]) if profile_rows and profile_rows[-1][0] == "position" else 0.2
        dm = _deviation_map(s["dots"], limit)
        if dm:
            parts.append(f"<p>Deviation of each dot from its ideal lattice position:</p>"
                         f"<img alt='deviation map' src='{data_uri(dm)}'>")
        parts.append(f"<h3>Violations ({len(s['violations'])})</h3>" + _table(s["violations"]))
        parts.append("</section>")
    parts.append("<footer><p>made by braillecheck</p></footer></body></html>")
    return "\n".join(parts), pd.concat(combined, ignore_index=True)


def write_report(folders, html_path, csv_path=None, title: str = "braillecheck QA report") -> None:
    page, combined = build_report(folders, title)
    write_text(html_path, page)
    if csv_path:
        write_csv(csv_path, combined)


def write_pdf(folders, pdf_path, title: str = "braillecheck QA report") -> None:
    """The same report as a PDF (matplotlib only): a summary page, then one page per sheet with
    its overlay, pitch histograms against the tolerance band, and its first violations."""
    import io as _io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    from .fileio import write_bytes

    sheets = [_load(Path(f)) for f in folders]
    if not sheets:
        raise BrailleCheckError("no inspection results to report")
    buf = _io.BytesIO()
    with PdfPages(buf) as pdf:
        fig = plt.figure(figsize=(8.27, 11.69))
        fig.text(0.08, 0.95, title, fontsize=16, weight="bold")
        rows = [[s["summary"]["sheet"], "PASS" if s["summary"]["pass"] else "FAIL", s["summary"]["counts"]["dots"],
                 s["summary"]["counts"]["violations"]] for s in sheets]
        ax = fig.add_axes([0.08, 0.1, 0.84, 0.8])
        ax.axis("off")
        table = ax.table(cellText=rows[:60], colLabels=["sheet", "verdict", "dots", "violations"], loc="upper left")
        table.auto_set_font_size(False)
        table.set_fontsize(8)
        pdf.savefig(fig)
        plt.close(fig)
        for s in sheets:
            sm = s["summary"]
            fig = plt.figure(figsize=(8.27, 11.69))
            fig.text(0.08, 0.96, f"{sm['sheet']}: {'PASS' if sm['pass'] else 'FAIL'} ({sm['counts']['violations']} violations,"
                     f" standard {sm['standard']})", fontsize=12, weight="bold")
            if s["overlay"]:
                ax = fig.add_axes([0.05, 0.55, 0.9, 0.38])
                ax.imshow(mpimg.imread(_io.BytesIO(s["overlay"]), format="png"))
                ax.axis("off")
            for i, (kind, label) in enumerate(_HIST[:4]):
                v = s["measurements"][s["measurements"]["kind"] == kind]
                ax = fig.add_axes([0.08 + (i % 2) * 0.47, 0.38 - (i // 2) * 0.17, 0.38, 0.11])
                if not v.empty:
                    lo, hi = v["min_mm"].iloc[0], v["max_mm"].iloc[0]
                    ax.axvspan(lo, hi, color="tab:green", alpha=0.15)
                    ax.hist(v["value_mm"], bins=40, color="tab:blue")
                ax.set_title(label, fontsize=8)
                ax.tick_params(labelsize=6)
            lines = [f"{r.kind} line {r.line} cell {r.cell} dot {r.dot_a}-{r.dot_b}: {r.value_mm:.3f} mm"
                     for r in s["violations"].head(12).itertuples()]
            fig.text(0.08, 0.02, "\n".join(lines) or "no violations", fontsize=6, va="bottom", family="monospace")
            pdf.savefig(fig)
            plt.close(fig)
    write_bytes(pdf_path, buf.getvalue())

"""Findings: a sheet's tolerance violations grouped into their likely causes.

A shifted line makes every pitch to its neighbours and every dot's position fail:
dozens of rows in ``violations.csv`` for one fault. This module explains them. It
looks at each assigned dot's offset from its ideal lattice site (sheet frame, mm)
and, in this order, finds

* ``dot_displaced``: one dot away from where its line and cells put it (a quarter of the
  sheet's dots or more: one finding for them all, the placement scatters; more than 20 under that
  share: the 10 farthest on their own, one finding for the rest);
* ``cells_shifted``: cells k..m of a line moved together along the line;
* ``line_shifted``, ``line_skewed``, ``line_bent``: a whole line moved across, tilted
  against the others, or curved (the simplest of the three models that fits);
* ``sheet_scale`` (looked at first): the median of a pitch itself out of tolerance (a wrong scale or
  pitch setting of the embosser), which makes that pitch fail everywhere;
* ``small_dot`` / ``large_dot``: a dot diameter out of tolerance;
* ``dot_missing`` / ``dot_extra`` / ``wrong_job``: the content check (``--expect``); ``line_missing`` /
  ``line_extra`` a job's line left out or a line more (embossed twice), ``mirrored`` cells that read as the job's
  mirrored (a mirrored image, a sheet's back side).

A violation is explained by at most one finding; what no cause explains stays an
``other`` finding per kind and line. A finding that explains no violation is not
reported.

Numbering: findings count lines, cells and dots as people do, from 1 (line 1 is the
top line, cell 1 the first cell of a line; dot numbers are braille's 1-6). The
data files (``dots.csv``, ``measurements.csv``, ``violations.csv``) keep their
0-based ``line`` and ``cell`` columns.
"""

from __future__ import annotations

import numpy as np

from .lazy_pandas import pd
from .measure import CONTENT_KINDS, CONTENT_LINE_KINDS

COLUMNS = ["finding", "cause", "side", "line", "cell", "cell_last", "dot", "size_mm", "dx_mm", "dy_mm", "value_mm",
           "nominal_mm", "violations", "x_mm", "y_mm", "x0_mm", "y0_mm", "x1_mm", "y1_mm", "dot_ids", "description"]

CAUSE_TITLES = {
    "dot_displaced": "dot displaced", "cells_shifted": "cells shifted", "line_shifted": "line shifted",
    "line_skewed": "line skewed", "line_bent": "line bent", "sheet_scale": "sheet scale off",
    "small_dot": "small dot", "large_dot": "large dot", "dot_missing": "dot missing", "dot_extra": "extra dot",
    "wrong_job": "wrong job", "line_missing": "line missing", "line_extra": "line more", "mirrored": "mirrored",
    "other": "other",
    # height (height_check.py, with --lights)
    "low_dot": "dot too low", "high_dot": "dot too high", "height_rule": "too many low dots",
    "burst_dot": "burst dot", "flat_dot": "flat-topped dot",
}

#: a sheet with this share of its dots displaced (10 at the least) gets one finding for them all, as dot
#: sizes across the sheet do: a scattering placement (DSBI's hand-embossed Massage pages: 27-33 %), not
#: hundreds of single displaced dots
SCATTERED_SHARE = 0.25
#: more single displaced dots than this (under SCATTERED_SHARE of the sheet) are one finding for all but the
#: DISPLACED_SHOWN farthest, which keep findings of their own: a list of hundreds of dots, each a little past
#: half the position tolerance, is not read (DSBI OPD+1: 210 of 253 findings, 20 % of its dots)
MAX_DISPLACED_FINDINGS = 20
DISPLACED_SHOWN = 10

#: the content check's causes: reported whether or not they explain a violation
CONTENT_CAUSES = ("dot_missing", "dot_extra", "wrong_job", "line_missing", "line_extra", "mirrored")

_PITCH_LABEL = {"dot_horizontal": "dot pitch across (1-4)", "dot_vertical": "dot pitch down (1-2)",
                "cell": "cell pitch", "line": "line pitch", "dot_diameter": "dot diameter", "position": "dot position"}



def places_outside(value: float, lo: float, hi: float) -> int:
    """Decimals (3 to 6) with which `value`, outside [lo, hi], prints outside it too (a new user read "median line
    pitch 10.000 mm ... (tolerance 10.00-10.20)" for 9.9996 mm)."""
    return next((d for d in (3, 4, 5) if not lo <= round(value, d) <= hi), 6)

def _tol(meas: pd.DataFrame, kind: str):
    """(nominal, min, max) mm of the first measurement of `kind`, None for none or no nominal (the columns read
    as arrays: a filtered frame per call cost more than the rest)."""
    at = np.flatnonzero(meas["kind"].to_numpy() == kind)
    if not len(at) or not np.isfinite(meas["nominal_mm"].to_numpy()[at[0]]):
        return None
    return tuple(float(meas[c].to_numpy()[at[0]]) for c in ("nominal_mm", "min_mm", "max_mm"))


def _dir(v: float, pos: str, neg: str) -> str:
    return pos if v >= 0 else neg


def find_findings(dots: pd.DataFrame, measurements: pd.DataFrame, violations: pd.DataFrame, summary: dict
                  ) -> tuple[pd.DataFrame, pd.Series]:
    """Group the violations of one sheet into findings.

    Parameters
    ----------
    dots : DataFrame
        ``dots.csv`` (0-based line/cell, dot 1-6, sheet frame x_mm/y_mm, diameter_mm; optional side).
    measurements, violations : DataFrame
        ``measurements.csv`` (for the tolerances) and ``violations.csv``.
    summary : dict
        The sheet's summary (``lattice``: fitted pitches per side; ``content``: the --expect check).

    Returns
    -------
    findings : DataFrame
        Columns :data:`COLUMNS`; line, cell, cell_last and dot 1-based (0 where it does not apply);
        sizes in mm; x_mm/y_mm the place (sheet frame), x0..y1 its extent; dot_ids of the dots involved.
    explained_by : Series
        For every row of `violations` (same index), the finding number explaining it.
    """
    # bookkeeping by position: the violations' own index is put back on `explained` at the end
    index = violations.index
    violations = violations.reset_index(drop=True)
    explained = np.zeros(len(violations), np.int64)
    found: list[dict] = []
    sides = sorted(dots["side"].unique()) if "side" in dots.columns else [None]
    for side in sides:
        d = dots if side is None else dots[dots["side"] == side]
        v = violations if side is None or "side" not in violations.columns else violations[violations["side"] == side]
        m = measurements if side is None or "side" not in measurements.columns else \
            measurements[measurements["side"] == side]
        lat = (summary.get("lattice") or {}).get(side or "recto") or next(iter((summary.get("lattice") or {}).values()),
                                                                          {})
        _side_findings(d, m, v, lat, side, summary, found, explained)
    out = pd.DataFrame(found, columns=[c for c in COLUMNS if c != "finding"])
    used = set(np.unique(explained).tolist())
    keep = [i for i, f in enumerate(found)
            if f["_n"] in used or f["cause"] in CONTENT_CAUSES]
    # in reading order: sheet-wide findings first, then by line, cell and dot
    keep.sort(key=lambda i: (found[i]["side"], found[i]["line"] or 0, found[i]["cell"] or 0, found[i]["dot"] or 0))
    out = out.iloc[keep].reset_index(drop=True) if len(out) else out
    new_of = np.zeros(len(found) + 1, np.int64)
    new_of[[found[i]["_n"] for i in keep]] = np.arange(1, len(keep) + 1)
    explained = new_of[explained]
    counts = np.bincount(explained, minlength=len(keep) + 1)
    out.insert(0, "finding", np.arange(1, len(out) + 1))
    out["violations"] = [int(counts[k]) for k in out["finding"]]
    for c in ("line", "cell", "cell_last", "dot"):
        out[c] = out[c].fillna(0).astype(int)
    return out[COLUMNS], pd.Series(explained, index=index, dtype=int)


def _side_findings(d, meas, viol, lat, side, summary, found, explained):
    """Findings of one side, appended to `found`; `explained` (by position in all violations, of
    which `viol`'s index gives the positions) gets the number of the finding of each claimed one."""
    counter = [len(found)]
    d_id, d_x, d_y = d["dot_id"].to_numpy(), d["x_mm"].to_numpy(float), d["y_mm"].to_numpy(float)

    def extent(values):
        values = values[~np.isnan(values)]
        return (values.min(), values.max()) if len(values) else (np.nan, np.nan)

    def add(cause, description, ids=(), claims=(), **kw):
        counter[0] += 1
        n = counter[0]
        listed = list(ids)
        sel = (d_id == listed[0]) if len(listed) == 1 else np.isin(d_id, listed)  # (isin's overhead for one id)
        if sel.any():
            (x0, x1), (y0, y1) = extent(d_x[sel]), extent(d_y[sel])
        else:
            x0 = y0 = x1 = y1 = np.nan
        row = {"cause": cause, "side": side or "recto", "line": 0, "cell": 0, "cell_last": 0, "dot": 0,
               "size_mm": np.nan, "dx_mm": np.nan, "dy_mm": np.nan, "value_mm": np.nan, "nominal_mm": np.nan,
               "violations": 0, "x_mm": kw.pop("x_mm", (x0 + x1) / 2), "y_mm": kw.pop("y_mm", (y0 + y1) / 2),
               "x0_mm": x0, "y0_mm": y0, "x1_mm": x1, "y1_mm": y1,
               "dot_ids": " ".join(str(int(i)) for i in sorted(ids)), "description": description, "_n": n}
        row.update(kw)
        found.append(row)
        c = np.asarray(list(claims), np.int64)
        explained[c[explained[c] == 0]] = n
        return n

    v_pos = viol.index.to_numpy()
    v_kind = viol["kind"].to_numpy()
    v_a, v_b = viol["id_a"].to_numpy(), viol["id_b"].to_numpy()
    v_line, v_cell = viol["line"].to_numpy(), viol["cell"].to_numpy()

    def unclaimed(mask):
        idx = v_pos[np.asarray(mask, bool)]
        return idx[explained[idx] == 0].tolist()

    a = d[d["line"] >= 0].copy()
    pos_t = _tol(meas, "position")
    thr = 0.5 * (pos_t[2] if pos_t else 0.2)  # an offset worth a finding: half the position tolerance
    # ---- content check: per dot, or the whole sheet being another job
    content = summary.get("content") or {}
    # (the kinds absent from the table are skipped: a filtered frame and its itertuples cost ~1 ms each)
    def rows_of(kind):
        return viol[v_kind == kind].itertuples() if (v_kind == kind).any() else ()

    for r in rows_of("wrong_job"):
        add("wrong_job", f"wrong job: only {100 * content.get('agreement', 0):.0f} % of the dots agree with "
            f"{content.get('expect', 'the job')} page {content.get('page', 1)} (60 % needed): another job's sheet, "
            "or the wrong --expect / --page", claims=[r.Index], x_mm=np.nan, y_mm=np.nan)
    for r in rows_of("mirrored"):
        from .content import MIRRORED_ADVICE

        add("mirrored", f"mirrored: the sheet's cells read as the job's mirrored (compared un-mirrored, "
            f"{100 * content.get('agreement', 0):.0f} % of the dots agree): {MIRRORED_ADVICE}", claims=[r.Index],
            x_mm=np.nan, y_mm=np.nan)
    twice = {e["line"]: e.get("duplicate_of") for e in content.get("extra_lines") or []}
    after = {e["expected_line"]: e.get("after_line") for e in content.get("missing_lines") or []}
    for r in rows_of("missing_line"):  # (its line is the job's: the sheet has none)
        where = "" if after.get(r.line) is None else f", after the sheet's line {after[r.line] + 1}"
        add("line_missing", f"line missing: the job's line {r.line + 1} is not on the sheet{where}",
            claims=[r.Index], line=r.line + 1, x_mm=np.nan, y_mm=np.nan)
    for r in rows_of("extra_line"):
        j = twice.get(r.line)
        what = (f"the job's line {j + 1} embossed twice (the line beside it is the same)" if j is not None
                else "not in the job")
        add("line_extra", f"line more: the sheet's line {r.line + 1} is {what}", claims=[r.Index], line=r.line + 1,
            x_mm=np.nan, y_mm=np.nan)
    ideal = _Ideal(lat, meas)
    dot_content = np.isin(v_kind, ["missing_dot", "extra_dot"])
    for r in (viol[dot_content].itertuples() if dot_content.any() else ()):
        where = f"line {r.line + 1}, cell {r.cell + 1}, dot {r.dot_a}"
        x, y = ideal(r.line, r.cell, r.dot_a)
        if r.kind == "missing_dot":
            add("dot_missing", f"dot missing: {where} (the job has it, the sheet does not)", claims=[r.Index],
                line=r.line + 1, cell=r.cell + 1, dot=r.dot_a, x_mm=x, y_mm=y, x0_mm=x, x1_mm=x, y0_mm=y, y1_mm=y)
        else:
            add("dot_extra", f"extra dot: {where} (printed, not in the job)", ids=[r.id_a] if r.id_a >= 0 else [],
                claims=[r.Index], line=r.line + 1, cell=r.cell + 1, dot=r.dot_a)
    # ---- weak dots read on empty sites (braillecheck.worn): one finding per dot number of 3 or more (a worn pin)
    low = viol[v_kind == "low_dot"] if (v_kind == "low_dot").any() else viol.iloc[:0]
    for dot, g in (low.groupby("dot_a") if len(low) else ()):
        rows = [g] if len(g) >= 3 else [g.loc[[i]] for i in g.index]
        for r in rows:
            lo, hi = float(r["value_mm"].min()), float(r["value_mm"].max())
            first = r.iloc[0]
            what = (f"dot {dot} of {len(r)} cells" if len(r) > 1 else
                    f"line {first.line + 1}, cell {first.cell + 1}, dot {dot}")
            add("low_dot", f"dot too low: {what}, about {lo:.2f}{f'-{hi:.2f}' if hi > lo + 0.005 else ''} mm by "
                f"{'their' if len(r) > 1 else 'its'} shading (minimum {first.min_mm:.2f} mm)"
                + (": a worn or broken embosser pin?" if len(r) > 1 else ""), ids=r["id_a"].tolist(),
                claims=r.index.tolist(), dot=int(dot), value_mm=lo, nominal_mm=float(first.nominal_mm),
                **({} if len(r) > 1 else {"line": int(first.line) + 1, "cell": int(first.cell) + 1,
                                                           "cell_last": int(first.cell) + 1}))
    if a.empty:
        _leftovers(viol, explained, add)
        return
    col, row = (a["dot"] - 1) // 3, (a["dot"] - 1) % 3
    a["rx"] = a["x_mm"] - (a["cell"] * ideal.cp + col * ideal.dph)
    a["ry"] = a["y_mm"] - (a["line"] * ideal.lp + row * ideal.dpv)
    by_cell = a.groupby(["line", "cell"])["rx"]  # (three reductions: agg of a list built frames it concatenated)
    per_cell = pd.DataFrame({"median": by_cell.median(), "max": by_cell.max(), "min": by_cell.min()})
    ref_x = float(per_cell["median"].median())
    ref_y = float(a.groupby("line")["ry"].median().median())
    a_line, a_cell, a_id = a["line"].to_numpy(), a["cell"].to_numpy(), a["dot_id"].to_numpy()
    a_x, a_rx, a_ry = a["x_mm"].to_numpy(float), a["rx"].to_numpy(float), a["ry"].to_numpy(float)
    ex, ey = np.zeros(len(a)), np.zeros(len(a))
    line_models, runs = {}, []
    # the cells' table by line as numpy slices (it is sorted by line and cell): pandas per line cost more than
    # the arithmetic
    pc_line = per_cell.index.get_level_values("line").to_numpy()
    pc_cell = per_cell.index.get_level_values("cell").to_numpy()
    pc_med, pc_spread = per_cell["median"].to_numpy() - ref_x, (per_cell["max"] - per_cell["min"]).to_numpy()
    starts = np.flatnonzero(np.r_[True, pc_line[1:] != pc_line[:-1]])
    for s, e in zip(starts.tolist(), np.r_[starts[1:], len(pc_line)].tolist()):
        line = int(pc_line[s])
        on = a_line == line
        # ---- along the line: runs of cells moved together
        # (a cell whose own dots disagree, as one displaced dot among two, says nothing about its cell)
        steady = pc_spread[s:e] <= thr
        segs = _segments(pc_cell[s:e][steady], pc_med[s:e][steady], thr)
        first, last = int(a_cell[on].min()), int(a_cell[on].max())
        for k, (lo, hi, off) in enumerate(segs):  # runs reach to the next run (and the line's ends)
            lo = first if k == 0 else lo
            hi = last if k == len(segs) - 1 else segs[k + 1][0] - 1
            ex[on & (a_cell >= lo) & (a_cell <= hi)] = off
            if abs(off) > thr:
                runs.append((line, lo, hi, off, len(segs) == 1))
        # ---- across: shift, skew or bend of the whole line
        line_models[line] = _line_model(a_x[on], a_ry[on] - ref_y, thr)
        ey[on] = line_models[line]["pred"]
    res = np.hypot(a_rx - ref_x - ex, a_ry - ref_y - ey)
    # ---- a pitch off everywhere: scale (first: on a sheet made to another spacing, or scanned at another dpi,
    # the pitches fail by the scale, and the dots a little off their sites do not each claim their share)
    v_value = viol["value_mm"].to_numpy(float)
    m_kind, m_value = meas["kind"].to_numpy(), meas["value_mm"].to_numpy(float)
    for kind in ("cell", "line", "dot_horizontal", "dot_vertical"):
        t = _tol(meas, kind)
        vals = m_value[m_kind == kind]
        if t is None or len(vals) < 3:
            continue
        nom, lo, hi = t
        vals = vals[~np.isnan(vals)]  # (as pandas' median: NaN skipped, NaN for none)
        med = float(np.median(vals)) if len(vals) else float("nan")
        if lo <= med <= hi:
            continue
        high = med > hi
        claims = unclaimed((v_kind == kind) & ((v_value > hi) if high else (v_value < lo)))
        places = places_outside(med, lo, hi)
        add("sheet_scale", f"sheet scale off: median {_PITCH_LABEL[kind]} {med:.{places}f} mm, "
            f"{100 * (med / nom - 1):+.{places - 2}f} % "
            f"from the nominal {nom:.2f} mm (tolerance {lo:.2f}-{hi:.2f}): check the embosser's pitch setting or the "
            "scale (calibration, --dpi)", ids=a_id.tolist(), claims=claims, size_mm=med - nom, value_mm=med,
            nominal_mm=nom)
    # ---- dot sizes: per dot, or the whole sheet
    t = _tol(meas, "dot_diameter")
    dv = viol[v_kind == "dot_diameter"]
    n_meas = int((m_kind == "dot_diameter").sum())
    pitch_kinds = np.isin(v_kind, ["dot_horizontal", "dot_vertical", "cell", "line"])
    v_position = v_kind == "position"
    if t is not None and len(dv) >= max(10, 0.25 * n_meas):
        nom, lo, hi = t
        small = dv[dv["value_mm"] < lo]
        for sub, cause, word in ((small, "small_dot", "small"), (dv[dv["value_mm"] > hi], "large_dot", "large")):
            if len(sub):
                med = float(sub["value_mm"].median())
                add(cause, f"{len(sub)} dots too {word} across the sheet (median {med:.2f} mm, tolerance {lo:.2f}-"
                    f"{hi:.2f}): check the embosser's dot force or the paper", ids=sub["id_a"].tolist(),
                    claims=list(sub.index), size_mm=med - nom, value_mm=med, nominal_mm=nom)
    elif t is not None:
        nom, lo, hi = t
        for r in (dv.itertuples() if len(dv) else ()):
            cause, word = ("small_dot", "small") if r.value_mm < lo else ("large_dot", "large")
            mine = ((v_a == r.id_a) | (v_b == r.id_a)) & pitch_kinds
            off_site = (v_position & (v_a == r.id_a)).any()
            add(cause, f"{word} dot: dot {r.dot_a} of line {r.line + 1}, cell {r.cell + 1}: {r.value_mm:.2f} mm "
                f"({r.value_mm - nom:+.2f} mm from {nom:.2f}; tolerance {lo:.2f}-{hi:.2f})", ids=[r.id_a],
                claims=[r.Index] + ([] if off_site else unclaimed(mine)), line=r.line + 1, cell=r.cell + 1,
                dot=r.dot_a, size_mm=r.value_mm - nom, value_mm=r.value_mm, nominal_mm=nom)
    # ---- single dots away from where their line and cells put them
    placing = np.isin(v_kind, ["position", "dot_horizontal", "dot_vertical", "cell", "line"])
    displaced, taken = [], set()
    off_site = np.nonzero(res > thr)[0]
    for k in off_site[np.argsort(-res[off_site], kind="stable")].tolist():
        dot_id = int(a_id[k])
        # (a pitch between two displaced dots is claimed by the farther: the nearer counts only with claims left;
        # in table order a review found the second-farthest dot of a sheet in no finding, its pitch taken by a
        # nearer neighbour)
        claims = [c for c in unclaimed(((v_a == dot_id) | (v_b == dot_id)) & placing) if c not in taken]
        if claims:
            taken.update(claims)
            displaced.append((k, dot_id, claims))
    displaced.sort(key=lambda t: t[0])  # (the findings in the table's order)
    scatters = len(displaced) >= max(10, SCATTERED_SHARE * len(a))
    if scatters or len(displaced) > MAX_DISPLACED_FINDINGS:  # one finding, not hundreds
        displaced.sort(key=lambda t: -res[t[0]])
        shown = [] if scatters else displaced[:DISPLACED_SHOWN]
        rest = displaced[len(shown):]
        ks = [k for k, _, _ in rest]
        off = res[ks]
        w = ks[int(np.argmax(off))]
        why = ("the embosser's dot placement scatters" if scatters else
               f"each a little off its site, the {len(shown)} farthest in findings of their own")
        add("dot_displaced", f"{len(ks)} {'more ' if shown else ''}dots displaced across the sheet "
            f"({100 * len(ks) / len(a):.0f} % of its dots; median {np.median(off):.2f} mm, the most "
            f"{off.max():.2f} mm: dot {int(a['dot'].iat[w])} of line {int(a_line[w]) + 1}, cell {int(a_cell[w]) + 1}): "
            f"{why}; each dot's distance from its lattice site is deviation_mm in dots.csv",
            ids=[i for _, i, _ in rest], claims=[c for _, _, cl in rest for c in cl], size_mm=float(np.median(off)))
        displaced = shown
    for k, dot_id, claims in displaced:
        dx, dy = float(a_rx[k]) - ref_x - float(ex[k]), float(a_ry[k]) - ref_y - float(ey[k])
        li, ce, dot = int(a_line[k]), int(a_cell[k]), int(a["dot"].iat[k])
        add("dot_displaced", f"dot {dot} of line {li + 1}, cell {ce + 1} displaced {np.hypot(dx, dy):.2f} mm "
            f"({abs(dx):.2f} mm {_dir(dx, 'right', 'left')}, {abs(dy):.2f} mm {_dir(dy, 'down', 'up')})",
            ids=[dot_id], claims=claims, line=li + 1, cell=ce + 1, dot=dot,
            size_mm=float(np.hypot(dx, dy)), dx_mm=float(dx), dy_mm=float(dy))
    # ---- runs of cells
    for line, lo, hi, off, whole in runs:
        ids = a_id[(a_line == line) & (a_cell >= lo) & (a_cell <= hi)].tolist()
        claims = unclaimed((v_line == line) & (
            ((v_kind == "cell") & np.isin(v_cell, [lo - 1, hi]))
            | ((v_kind == "position") & np.isin(v_a, ids))))
        what = f"line {line + 1} shifted" if whole else (
            f"cells {lo + 1}-{hi + 1} of line {line + 1} shifted" if hi > lo
            else f"cell {lo + 1} of line {line + 1} shifted")
        add("line_shifted" if whole else "cells_shifted", f"{what} {abs(off):.2f} mm {_dir(off, 'right', 'left')} "
            "(along the line)", ids=ids, claims=claims, line=line + 1, cell=lo + 1, cell_last=hi + 1,
            size_mm=float(off), dx_mm=float(off), dy_mm=0.0)
    # ---- lines across
    for line, mdl in line_models.items():
        if mdl["kind"] is None:
            continue
        ids = a_id[a_line == line].tolist()
        claims = unclaimed(((v_kind == "line") & np.isin(v_line, [line - 1, line]))
                           | ((v_kind == "position") & np.isin(v_a, ids)))
        s = mdl["size"]
        if mdl["kind"] == "line_shifted":
            text = f"line {line + 1} shifted {abs(s):.2f} mm {_dir(s, 'down', 'up')}"
        elif mdl["kind"] == "line_skewed":
            text = (f"line {line + 1} skewed: its end {abs(s):.2f} mm {_dir(s, 'lower', 'higher')} than its start "
                    f"(shifted {abs(mdl['shift']):.2f} mm {_dir(mdl['shift'], 'down', 'up')} on average)")
        else:
            text = (f"line {line + 1} bent: its middle {abs(s):.2f} mm {_dir(s, 'lower', 'higher')} than its ends")
        add(mdl["kind"], text, ids=ids, claims=claims, line=line + 1, size_mm=float(s), dx_mm=0.0,
            dy_mm=float(mdl["shift"]))
    _leftovers(viol, explained, add, d)


def _leftovers(viol, explained, add, d=None):
    rest = viol[explained[viol.index.to_numpy()] == 0]
    if not len(rest):  # (nothing left: no filter and groupby of an empty frame)
        return
    rest = rest[~rest["kind"].isin(CONTENT_KINDS + CONTENT_LINE_KINDS)]
    # each (kind, line) group by its rows' positions, in groupby's order (its keys sorted), and its worst row by
    # numpy: a frame per group and its idxmax cost ~1 ms each (the same rows: the first of the largest deviations,
    # NaN skipped; a group of NaN deviations only goes through idxmax, as before)
    groups = rest.groupby(["kind", "line"]).indices
    dev = (rest["value_mm"] - rest["nominal_mm"]).abs().to_numpy(float)
    value, nominal, cell, lo, hi, id_a, id_b = (rest[c].to_numpy() for c in (
        "value_mm", "nominal_mm", "cell", "min_mm", "max_mm", "id_a", "id_b"))
    labels = rest.index.to_numpy()
    for (kind, line) in sorted(groups):
        pos = groups[(kind, line)]
        dv = dev[pos]
        if np.isnan(dv).all():
            g = rest.iloc[pos]
            w = pos[g.index.get_loc((g["value_mm"] - g["nominal_mm"]).abs().idxmax())]
        else:
            w = pos[int(np.nanargmax(dv))]
        ids = set(id_a[pos].tolist()) | set(id_b[pos].tolist())
        add("other", f"{_PITCH_LABEL.get(kind, kind)} out of tolerance in line {line + 1}: {len(pos)} place(s), worst "
            f"{value[w]:.3f} mm in cell {int(cell[w]) + 1} (nominal {nominal[w]:.2f}, "
            f"tolerance {lo[w]:.2f}-{hi[w]:.2f})", ids=ids, claims=labels[pos].tolist(), line=line + 1,
            cell=int(cell[w]) + 1, value_mm=float(value[w]), nominal_mm=float(nominal[w]),
            size_mm=float(value[w] - nominal[w]))


class _Ideal:
    """Ideal lattice site (sheet frame, mm) from the fitted pitches (nominal where undetermined)."""

    def __init__(self, lat: dict, meas: pd.DataFrame):
        def get(key, kind, default):
            v = lat.get(key)
            if isinstance(v, (int, float)) and np.isfinite(v):
                return float(v)
            t = _tol(meas, kind)
            return t[0] if t else default

        self.cp = get("cell_pitch_mm", "cell", 6.0)
        self.lp = get("line_pitch_mm", "line", 10.0)
        self.dph = get("dot_pitch_h_mm", "dot_horizontal", 2.5)
        self.dpv = get("dot_pitch_v_mm", "dot_vertical", 2.5)

    def __call__(self, line, cell, dot):
        col, row = (int(dot) - 1) // 3, (int(dot) - 1) % 3
        return float(cell * self.cp + col * self.dph), float(line * self.lp + row * self.dpv)


def _med(x) -> float:
    """np.median's value of `x` (0 for none): the middle of the sorted values, or the mean of the two middle
    ones, NaN if any is NaN (np.median's own overhead was most of :func:`_split`'s cost on the short arrays)."""
    n = len(x)
    if not n:
        return 0.0
    s = np.sort(x)  # (NaN sorts last)
    if np.isnan(s[-1]):
        return float("nan")
    h = n // 2
    return float(s[h]) if n % 2 else float((s[h - 1] + s[h]) / 2)


def _segments(cells: np.ndarray, off: np.ndarray, thr: float, depth: int = 3):
    """Split a line's per-cell offsets (mm) into runs of equal offset: [(first cell, last cell, offset)].

    The line is cut where the offset steps by more than `thr`, at the cut whose two sides
    fit their medians best (:func:`_split`, three levels deep); then neighbouring runs whose
    offsets differ by no more than `thr` are one run (the levels cut every piece that holds
    a step, which can leave one run in pieces)."""
    cells, off = np.asarray(cells), np.asarray(off, np.float64)
    segs = _split(cells, off, thr, depth)
    # merge the closest neighbouring pair within thr, its offset the median of all its cells, until none is left
    while len(segs) > 1:
        steps = [abs(b[2] - a[2]) for a, b in zip(segs, segs[1:])]
        k = int(np.argmin(steps))
        if steps[k] > thr:
            break
        lo, hi = segs[k][0], segs[k + 1][1]
        segs[k:k + 2] = [(lo, hi, _med(off[(cells >= lo) & (cells <= hi)]))]
    return segs


def _split(cells: np.ndarray, off: np.ndarray, thr: float, depth: int):
    med = _med
    if len(cells) == 0:
        return []
    best = None
    if depth > 0 and len(cells) >= 2:
        # of the cuts with a step over thr, the one whose two runs fit their medians best
        for k in range(1, len(cells)):
            a, b = med(off[:k]), med(off[k:])
            cost = np.abs(off[:k] - a).sum() + np.abs(off[k:] - b).sum()
            if abs(b - a) > thr and (best is None or cost < best[0]):
                best = (cost, k)
    if best is None:
        return [(int(cells[0]), int(cells[-1]), med(off))]
    k = best[1]
    return _split(cells[:k], off[:k], thr, depth - 1) + _split(cells[k:], off[k:], thr, depth - 1)


def _line_model(x: np.ndarray, ry: np.ndarray, thr: float) -> dict:
    """The simplest of shift / skew / bend that fits a line's offsets across (mm); kind None: in place."""
    xc = x - x.mean() if len(x) else x
    span = float(x.max() - x.min()) if len(x) else 0.0
    shift = float(np.median(ry)) if len(ry) else 0.0
    res0 = ry - shift
    pred = np.full(len(ry), shift)
    out = {"kind": None, "shift": shift, "size": shift, "pred": pred}
    if len(ry) >= 6 and span > 0:
        good = np.abs(res0 - np.median(res0)) < 3 * thr + 0.2 * np.abs(xc) / max(span, 1e-9)
        b1 = np.polyfit(xc[good], ry[good], 1) if good.sum() >= 3 else None
        b2 = np.polyfit(xc[good], ry[good], 2) if good.sum() >= 6 else None
        # bent: sag of the parabola over half the line; skewed: rise over the line
        sag = float(b2[0] * (span / 2) ** 2) if b2 is not None else 0.0
        rise = float(b1[0] * span) if b1 is not None else 0.0
        if abs(sag) > thr and abs(sag) > 0.5 * abs(rise):
            p = np.polyval(b2, xc)
            return {"kind": "line_bent", "shift": float(np.mean(p)), "size": -sag, "pred": p}
        if abs(rise) > thr:
            p = np.polyval(b1, xc)
            return {"kind": "line_skewed", "shift": float(b1[1]), "size": rise, "pred": p}
    if abs(shift) > thr:
        out["kind"] = "line_shifted"
    return out

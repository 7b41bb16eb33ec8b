"""Braille standard profiles: nominal dimensions and tolerances (mm), one YAML file each."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .errors import BrailleCheckError

QUANTITIES = ("dot_pitch_mm", "cell_pitch_mm", "line_pitch_mm", "dot_diameter_mm")


@dataclass
class Tolerance:
    nominal: float
    min: float
    max: float
    source: str = ""
    note: str = ""


@dataclass
class Profile:
    """A braille standard's nominal values and tolerances (mm), with the sources they come from."""

    name: str
    title: str
    dot_pitch_mm: Tolerance
    cell_pitch_mm: Tolerance
    line_pitch_mm: Tolerance
    dot_diameter_mm: Tolerance
    max_position_deviation_mm: float
    sources: list = field(default_factory=list)
    path: str = ""
    # dot height (photometric stereo, --lights): per-dot limits, percentile rules
    # [{percent, min}] ("at most percent % of the readings below min mm"), required shape
    dot_height_mm: Tolerance | None = None
    dot_height_percentiles: list = field(default_factory=list)
    dot_shape: str = ""

    def as_dict(self) -> dict:
        d = {"name": self.name, "title": self.title, "sources": self.sources, "file": self.path,
             "max_position_deviation_mm": self.max_position_deviation_mm}
        for q in QUANTITIES:
            t = getattr(self, q)
            d[q] = {"nominal": t.nominal, "min": t.min, "max": t.max, "source": t.source, "note": t.note}
        if self.dot_height_mm is not None:
            t = self.dot_height_mm
            d["dot_height_mm"] = {"nominal": t.nominal, "min": t.min, "max": t.max if math.isfinite(t.max) else None,
                                  "source": t.source, "note": t.note, "percentiles": self.dot_height_percentiles}
        return d


def known_profiles() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("braillecheck.profiles").iterdir() if p.name.endswith(".yaml"))


def _num(value, where, key):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BrailleCheckError(f"{where}: '{key}' must be a number, got {value!r}")
    if not math.isfinite(value):
        raise BrailleCheckError(f"{where}: '{key}' must be finite")
    if value < 0:
        raise BrailleCheckError(f"{where}: '{key}' must not be negative ({value})")
    return float(value)


def parse_profile(data, where: str) -> Profile:
    if not isinstance(data, dict):
        raise BrailleCheckError(f"{where}: a standard profile is a YAML mapping")
    tols = {}
    for q in QUANTITIES:
        if q not in data:
            raise BrailleCheckError(f"{where}: missing required key '{q}'")
        t = data[q]
        if not isinstance(t, dict):
            raise BrailleCheckError(f"{where}: '{q}' must be a mapping with nominal, min and max")
        for k in ("nominal", "min", "max"):
            if k not in t:
                raise BrailleCheckError(f"{where}: '{q}' lacks '{k}'")
        nominal, lo, hi = (_num(t[k], where, f"{q}.{k}") for k in ("nominal", "min", "max"))
        if lo > hi:
            raise BrailleCheckError(f"{where}: '{q}': min {lo} is greater than max {hi}")
        if not lo <= nominal <= hi:
            raise BrailleCheckError(f"{where}: '{q}': nominal {nominal} is outside [{lo}, {hi}]")
        if hi == 0:
            raise BrailleCheckError(f"{where}: '{q}': max must be positive")
        tols[q] = Tolerance(nominal, lo, hi, str(t.get("source", "")), str(t.get("note", "")))
    pos = data.get("position_deviation_mm", {"max": 0.2})
    if not isinstance(pos, dict) or "max" not in pos:
        raise BrailleCheckError(f"{where}: 'position_deviation_mm' must be a mapping with 'max'")
    pmax = _num(pos["max"], where, "position_deviation_mm.max")
    if tols["cell_pitch_mm"].min <= tols["dot_pitch_mm"].max:
        raise BrailleCheckError(f"{where}: the cell pitch must be larger than the dot pitch")
    sources = data.get("sources", [])
    if isinstance(sources, str):
        sources = [sources]
    prof = Profile(str(data.get("name", Path(where).stem)), str(data.get("title", data.get("name", ""))),
                   tols["dot_pitch_mm"], tols["cell_pitch_mm"], tols["line_pitch_mm"], tols["dot_diameter_mm"],
                   pmax, list(map(str, sources)), where)
    _parse_height(data, where, prof)
    return prof


def _parse_height(data: dict, where: str, prof: Profile) -> None:
    """Optional dot_height_mm: {nominal, min, max (optional: none), source, note,
    percentiles: [{percent, min}]} and dot_shape: domed."""
    t = data.get("dot_height_mm")
    if t is None:
        return
    if not isinstance(t, dict) or "nominal" not in t:
        raise BrailleCheckError(f"{where}: 'dot_height_mm' must be a mapping with nominal (and min, max)")
    nominal = _num(t["nominal"], where, "dot_height_mm.nominal")
    lo = _num(t.get("min", 0.0), where, "dot_height_mm.min")
    hi = _num(t["max"], where, "dot_height_mm.max") if t.get("max") is not None else math.inf
    if lo > hi:
        raise BrailleCheckError(f"{where}: 'dot_height_mm': min {lo} is greater than max {hi}")
    rules = []
    for i, r in enumerate(t.get("percentiles") or []):
        if not isinstance(r, dict) or "percent" not in r or "min" not in r:
            raise BrailleCheckError(f"{where}: dot_height_mm.percentiles[{i}] needs percent and min")
        pct = _num(r["percent"], where, f"dot_height_mm.percentiles[{i}].percent")
        if not 0 <= pct < 100:
            raise BrailleCheckError(f"{where}: dot_height_mm.percentiles[{i}].percent must be in [0, 100)")
        rules.append({"percent": pct, "min": _num(r["min"], where, f"dot_height_mm.percentiles[{i}].min")})
    prof.dot_height_mm = Tolerance(nominal, lo, hi, str(t.get("source", "")), str(t.get("note", "")))
    prof.dot_height_percentiles = rules
    shape = str(data.get("dot_shape", "") or "")
    if shape not in ("", "domed"):
        raise BrailleCheckError(f"{where}: dot_shape '{shape}': only 'domed' is known")
    prof.dot_shape = shape


def load_profile(name_or_path: str) -> Profile:
    """A braille standard's tolerances: a shipped profile by name or a user's YAML file.

    Parameters
    ----------
    name_or_path : str
        ``marburg-medium``, ``nls-800``, ``ada-2010``, ``california-sign``, or a YAML file with the
        same keys.

    Returns
    -------
    Profile
        Nominal values and limits (mm) of dot, cell and line pitch, dot diameter and position.
    """
    import yaml

    p = Path(name_or_path)
    if p.suffix.lower() in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise BrailleCheckError(f"{p}: no such profile file")
        where = str(p)
        text = p.read_text(encoding="utf-8", errors="replace")
    else:
        if name_or_path not in known_profiles():
            raise BrailleCheckError(f"unknown standard '{name_or_path}' (known: {', '.join(known_profiles())}, "
                                    "or a YAML file)")
        where = f"{name_or_path}.yaml"
        text = resources.files("braillecheck.profiles").joinpath(where).read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        at = f" at line {line + 1}" if line is not None else ""
        raise BrailleCheckError(f"{where}: not valid YAML{at}") from exc
    return parse_profile(data, where)

"""findings._leftovers (the violations no cause claimed: one "other" finding per kind and line) as its numpy pass
gives them against the pandas groupby / idxmax pass it replaced (session 26, #17): the same findings in the same
order, the worst place the first of the largest deviations with NaN skipped, ties included."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from braillecheck import findings as fd


def _reference(viol, explained, add):
    """The replaced pass, row by row in pandas (session 25's code)."""
    rest = viol[explained[viol.index.to_numpy()] == 0]
    if not len(rest):
        return
    rest = rest[~rest["kind"].isin(fd.CONTENT_KINDS + fd.CONTENT_LINE_KINDS)]
    for (kind, line), g in rest.groupby(["kind", "line"]):
        worst = g.loc[(g["value_mm"] - g["nominal_mm"]).abs().idxmax()]
        ids = set(g["id_a"]) | set(g["id_b"])
        add("other", f"{fd._PITCH_LABEL.get(kind, kind)} out of tolerance in line {line + 1}: {len(g)} place(s), worst "
            f"{worst['value_mm']:.3f} mm in cell {int(worst['cell']) + 1} (nominal {worst['nominal_mm']:.2f}, "
            f"tolerance {worst['min_mm']:.2f}-{worst['max_mm']:.2f})", ids=ids, claims=list(g.index), line=line + 1,
            cell=int(worst["cell"]) + 1, value_mm=float(worst["value_mm"]), nominal_mm=float(worst["nominal_mm"]),
            size_mm=float(worst["value_mm"] - worst["nominal_mm"]))


def _violations(rng, n):
    kinds = np.array(["cell", "line", "dot_horizontal", "position", "missing_dot"])
    nominal = {"cell": 6.2, "line": 10.0, "dot_horizontal": 2.5, "position": 0.0, "missing_dot": np.nan}
    kind = kinds[rng.integers(0, len(kinds), n)]
    nom = np.array([nominal[k] for k in kind])
    # values on a 0.05 mm grid: equal deviations within a group (the first one is the worst)
    value = nom + np.round(rng.normal(0, 0.2, n) / 0.05) * 0.05
    value[rng.random(n) < 0.15] = np.nan
    v = pd.DataFrame({"kind": kind, "line": rng.integers(0, 6, n), "cell": rng.integers(0, 30, n),
                      "id_a": rng.integers(0, 400, n), "id_b": rng.integers(-1, 400, n), "value_mm": value,
                      "nominal_mm": nom, "min_mm": nom - 0.1, "max_mm": nom + 0.1})
    return v.set_index(rng.permutation(np.arange(1000, 1000 + n)))


def _run(f, viol, explained):
    found = []

    def add(cause, description, ids=(), claims=(), **kw):
        found.append((cause, description, sorted(ids), list(claims), sorted(kw.items())))

    f(viol, explained.copy(), add)
    return found


@pytest.mark.parametrize("seed", range(40))
def test_leftovers_are_the_groupby_passes(seed):
    rng = np.random.default_rng(seed)
    viol = _violations(rng, int(rng.integers(1, 120)))
    explained = np.where(rng.random(2000) < 0.3, 1, 0)
    ref = new = None
    try:
        ref = _run(_reference, viol, explained)
    except ValueError as e:  # (a group whose deviations are all NaN: idxmax refuses it, and so must the new pass)
        with pytest.raises(ValueError, match=str(e)):
            _run(fd._leftovers, viol, explained)
        return
    new = _run(fd._leftovers, viol, explained)
    assert new == ref


def test_leftovers_keep_the_first_of_equal_deviations_and_skip_nan():
    viol = pd.DataFrame({"kind": ["cell"] * 4, "line": [2] * 4, "cell": [7, 3, 5, 9], "id_a": [1, 2, 3, 4],
                         "id_b": [5, 6, 7, 8], "value_mm": [np.nan, 6.5, 5.9, 6.6], "nominal_mm": [6.2] * 4,
                         "min_mm": [6.1] * 4, "max_mm": [6.3] * 4}, index=[10, 11, 12, 13])
    found = _run(fd._leftovers, viol, np.zeros(20, np.int64))
    assert len(found) == 1
    cause, text, ids, claims, kw = found[0]
    # |6.5 - 6.2| and |5.9 - 6.2| are equal in decimals but not in floats; 6.6's deviation is the largest
    assert dict(kw)["cell"] == 10 and "worst 6.600 mm in cell 10" in text
    assert claims == [10, 11, 12, 13] and ids == [1, 2, 3, 4, 5, 6, 7, 8]
    assert found == _run(_reference, viol, np.zeros(20, np.int64))

"""Which face of the sheet the dots were seen from, from how its cells read (the light's sign on one-kind sheets).

To first order a bump lit from one side looks like a pit lit from the other, so a sheet with one
kind of dot does not tell the light's sign by its shading (see :mod:`braillecheck.dots.light`).
What does differ is how the cells read: a one-sided sheet seen from its back shows its cells
mirrored, left column and right swapped and the lines starting together at the right margin.
These cues read the assigned cells; they are statistics of the text, not physics: a page of
tables or of right-aligned numbers reads "mirrored" as printed (DSBI's M+3, a table of contents,
does, strongly), and a short or random text says little. They are reported, not acted on
(benchmarks/README.md, "The light's sign on one-kind sheets, session 8").
"""

from __future__ import annotations

import numpy as np

from ..lazy_pandas import pd

#: |score| under this: the cells say nothing about the face
WEAK_SCORE = 2.0


def mirror_cells(cells: pd.DataFrame) -> pd.DataFrame:
    """The same cells seen from the other face: dots 1-3 and 4-6 swapped, cells counted from the right.

    `cells`: one row per dot with ``line``, ``cell``, ``dot`` (1-6). Returns a new frame.
    """
    out = cells.copy()
    out["dot"] = np.where(out["dot"] <= 3, out["dot"] + 3, out["dot"] - 3)
    out["cell"] = int(out["cell"].max()) - out["cell"] if len(out) else out["cell"]
    return out


def reading_cues(cells: pd.DataFrame) -> dict:
    """How strongly the assigned cells read as printed (> 0) or mirrored (< 0).

    Parameters
    ----------
    cells : pandas.DataFrame
        One row per placed dot: ``line``, ``cell``, ``dot`` (1-6, dot 1 top left), as the lattice
        assigned them; rows with a negative line are ignored.

    Returns
    -------
    dict
        ``cells`` (how many), ``column_z``: (dots in the left column - right) / sqrt(all), a
        binomial z (braille codes use the left column more: dot 1 is in 8 of the letters a-j);
        ``dot14_z``: the same for dot 1 against dot 4; ``alignment``: the share of lines (of 2 or
        more cells) starting at the page's most common first cell minus the share ending at its
        most common last cell (text starts together at the left margin and ends raggedly);
        ``score``: column_z / 2 + 4 alignment, the two independent cues on one scale
        (about 1 per unit of evidence, see benchmarks/sign_cues.py); ``row_z``: (dots in the top row
        (1, 4) - the bottom row's (3, 6)) / sqrt(both), not in the score: a back view laid upside down reads
        as printed by the columns and margins, and its rows say so (the text is flipped top to bottom).
    """
    a = cells[cells["line"] >= 0]
    left = int((a["dot"] <= 3).sum())
    right = int((a["dot"] >= 4).sum())
    d1, d4 = int((a["dot"] == 1).sum()), int((a["dot"] == 4).sum())
    column_z = (left - right) / np.sqrt(max(left + right, 1))
    dot14_z = (d1 - d4) / np.sqrt(max(d1 + d4, 1))
    top, bottom = int(a["dot"].isin([1, 4]).sum()), int(a["dot"].isin([3, 6]).sum())
    row_z = (top - bottom) / np.sqrt(max(top + bottom, 1))
    per_line = a.groupby("line")["cell"].agg(["min", "max", "nunique"])
    per_line = per_line[per_line["nunique"] >= 2]
    if len(per_line) >= 3:
        start = per_line["min"].value_counts().iloc[0] / len(per_line)
        end = per_line["max"].value_counts().iloc[0] / len(per_line)
        alignment = float(start - end)
    else:
        alignment = 0.0
    n_cells = int(a.groupby(["line", "cell"]).ngroups) if len(a) else 0
    return {"cells": n_cells, "column_z": round(float(column_z), 2), "dot14_z": round(float(dot14_z), 2),
            "alignment": round(alignment, 2), "score": round(float(column_z / 2 + 4 * alignment), 2),
            "row_z": round(float(row_z), 2)}


def light_name(light_unit) -> str:
    """The ``light`` option that names a light towards `light_unit` (image x, y): a side within
    20 deg of it (``top`` is towards -y), else its angle in degrees."""
    angle_deg = float(np.degrees(np.arctan2(light_unit[1], light_unit[0]))) % 360
    for name, at_deg in (("right", 0.0), ("bottom", 90.0), ("left", 180.0), ("top", 270.0)):
        if abs((angle_deg - at_deg + 180) % 360 - 180) <= 20:
            return name
    return f"{angle_deg:.0f}"


def face_evidence(dots: pd.DataFrame, info: dict, forced_turn: int | None = None) -> dict | None:
    """What the cells say about the face, where the light's sign was a guess; updates `info`.

    Only for a sheet whose sign the detector called weak (``info["light_sign"] == "weak"``: one kind
    of dot, taken for this side's bumps). The recto's placed dots are read (:func:`reading_cues`);
    the result goes to ``info["light_sign_reading"]`` and the weak-sign warning is replaced by one
    that says what the cells suggest and names what reads them the other way. The
    sign itself is not changed: the cue is the text's statistics (see the module's note).

    Parameters
    ----------
    dots : pandas.DataFrame
        The sheet's dots with ``side``, ``line``, ``cell``, ``dot`` (after the lattice).
    info : dict
        The detector's notes (``light_sign``, ``light_vector``, ``warnings``).
    forced_turn : int, optional
        An orientation given (deg) that the sheet contradicts (``pipeline._contradicted_turn``): cells read mirrored
        are then said as that turn's reading, not as a sheet seen from its back.

    Returns
    -------
    dict or None
        The cues, or None when the sign was not weak or no recto dot was placed.
    """
    # (a sheet of both kinds whose tied templates left the sign to both faces' cells has its own note,
    # :func:`cells_sign_note`, which names side='both': it is not one kind of dot; review 17b)
    if info.get("light_sign") != "weak" or "light_vector" not in info or info.get("light_sign_cells"):
        return None
    recto = dots[(dots["side"] == "recto") & (dots["line"] >= 0)]
    if recto.empty:
        return None
    cues = reading_cues(recto[["line", "cell", "dot"]])
    # named in the input image's frame, as --light takes it (the dots were found on a rectified image)
    to_image = np.asarray(info.get("frame_to_image", np.eye(2)), float)
    here = to_image @ np.asarray(info["light_vector"], float)
    other = light_name(-here)
    me = light_name(here)
    if cues["score"] <= -WEAK_SCORE and forced_turn is not None:  # (review 27 M5: not a sheet's back)
        reading = "mirrored"
        says = (f"but its cells read mirrored (score {cues['score']:+.1f} over {cues['cells']} cells) as the "
                f"orientation given reads them (orientation={forced_turn}, which the sheet contradicts: the warning "
                f"above): drop it before reading them as a sheet seen from its back; give light={me} to be sure")
    elif cues["score"] <= -WEAK_SCORE:
        reading = "mirrored"
        says = (f"but its cells read mirrored (score {cues['score']:+.1f} over {cues['cells']} cells), as a sheet seen "
                f"from its back does (or a page of right-aligned text): if these are the pits of a sheet seen from "
                f"its back, inspect them with side='verso' (the light then from {other}); if not, give light={me} to "
                f"be sure")
    elif cues["score"] >= WEAK_SCORE:
        reading = "as printed"
        says = (f"and its cells read as printed (score {cues['score']:+.1f} over {cues['cells']} cells), which agrees: "
                f"to be sure, give the side the light comes from, light={me} (a sheet seen from its back and laid "
                f"upside down reads as printed too: its pits are then inspected with side='verso')")
    else:
        reading = "undecided"
        says = (f"and its cells do not tell the face (score {cues['score']:+.1f} over {cues['cells']} cells, "
                f"{WEAK_SCORE:g} needed): to be sure, give the side the light comes from (light={me} if this reading "
                f"is right, light={other} if not), or side='verso' for the pits of a sheet seen from its back")
    cues.update(reading=reading, other_light=other)
    info["light_sign_reading"] = cues
    warnings = info.setdefault("warnings", [])
    text = f"the light's sign is a guess: one kind of dot on the sheet, read as this side's bumps lit from {me}, {says}"
    # a warning also where the cells read as printed: a sheet seen from its back and laid upside down
    # reads as printed too (its mirror image turned by 180 deg is only flipped top to bottom)
    at = next((i for i, w in enumerate(warnings) if w.startswith("the light's sign is a guess")), None)
    if at is not None:
        warnings[at] = text
    else:
        warnings.append(text)
    return cues


#: a sheet with both kinds of dot whose two templates are this close in width (either way) has no sign from the
#: templates: under a light 55-60 deg high a bump lit from one side and a pit lit from the other are nearly the same
#: image, shadows included (rendered: RMS radii within 0.2 %, capture_random seeds 43, 72; DSBI's two-kind pages,
#: flatbed: 3.4-33 %)
TIED_WIDTH_RATIO = 1.02


def tied_width(info: dict) -> bool:
    """Whether the light's sign was decided by the template-width cue on a sheet with both kinds of dot whose
    templates are as wide within :data:`TIED_WIDTH_RATIO` (the cue is then a coin flip)."""
    cue = info.get("sign_cue") or {}
    if "wider template" not in str(info.get("light", "")) or "light_vector" not in info:
        return False
    ratio = float(cue.get("ratio", 0.0))
    return ratio > 0 and 1 / TIED_WIDTH_RATIO < ratio < TIED_WIDTH_RATIO


def two_face_evidence(dots: pd.DataFrame, info: dict) -> dict | None:
    """Both faces' cells on a sheet with both kinds of dot whose templates did not tell the light's sign.

    Read as the light was guessed, the recto's cells and the verso's (mirrored, as seen from the back) each read
    as printed; with the sign the wrong way round each side's dots are the other face's text seen through the
    paper, and both read mirrored. The two faces' :func:`reading_cues` scores are added (independent texts); a
    sum at or under -:data:`WEAK_SCORE` says the guess is the wrong way round. The cue is the text's statistics
    (see the module's note), used only where the shading has no answer (:func:`tied_width`).

    Returns
    -------
    dict or None
        ``recto``, ``verso`` (each side's cues), ``score`` (their sum), ``turn`` (the guess is the wrong way
        round), ``cells_say`` (``as guessed``, ``turned round`` or ``undecided``: always where a face has no
        placed dot, as with one side inspected), the template ``ratio``; None where it does not apply (no tie).
        Recorded in ``info["light_sign_cells"]``.
    """
    if not tied_width(info):
        return None
    placed = dots[dots["line"] >= 0]
    faces = {side: placed[placed["side"] == side] for side in ("recto", "verso")}
    cues = {side: reading_cues(f[["line", "cell", "dot"]]) for side, f in faces.items()}
    score = round(cues["recto"]["score"] + cues["verso"]["score"], 2)
    says = "turned round" if score <= -WEAK_SCORE else "as guessed" if score >= WEAK_SCORE else "undecided"
    if any(f.empty for f in faces.values()):  # one face read (side='recto' or 'verso'): said, not acted on
        says = "undecided"
    out = {"recto": cues["recto"], "verso": cues["verso"], "score": score, "cells_say": says,
           "turn": says == "turned round", "ratio": info["sign_cue"]["ratio"]}
    info["light_sign_cells"] = out
    return out


def cells_sign_note(info: dict, cue: dict, light: str, turned: bool) -> None:
    """The notes of a sheet whose light's sign the two faces' cells decided or could not (:func:`two_face_evidence`):
    ``light_sign`` (``cells``, or ``weak`` where they did not tell), ``light_sign_cells`` and a warning naming the
    light (`light`: the ``--light`` value of the sign used, in the input image's frame)."""
    info["light_sign_cells"] = dict(cue, turned=turned)
    ratio = f"the bumps' and the pits' templates are as wide (ratio {cue['ratio']:.3f}: a steep light)"
    recto, verso = cue["recto"], cue["verso"]
    faces = (f"recto {recto['score']:+.1f} over {recto['cells']} cells, verso {verso['score']:+.1f} over "
             f"{verso['cells']}")
    if cue["cells_say"] == "undecided":
        info["light_sign"] = "weak"
        text = (f"the light's sign is a guess: {ratio}, and the two faces' cells do not tell it either (score "
                f"{cue['score']:+.1f}: {faces}; {WEAK_SCORE:g} needed): inspected with the light from {light}; if "
                f"the two sides come out swapped, give the light's side the other way round (side='both' reads "
                f"both faces' cells)")
    else:
        info["light_sign"] = "cells"
        how = "turned round: inspected as with" if turned else "as guessed:"
        text = (f"the light's sign from the cells: {ratio}; both faces' cells read as printed with the light from "
                f"{light} (score {abs(cue['score']):.1f}: {faces} as first read), {how} light={light}. The text's "
                f"statistics, not the shading: give the light's side to be sure")
        info["light"] = f"auto, sign from both faces' cells ({how} light={light}); {info.get('light', '')}"
    warnings = [w for w in info.get("warnings", []) if not w.startswith("the light's sign")]
    warnings.append(text)
    info["warnings"] = warnings

"""The light a batch's sheets share: lent to the sheets whose light's sign is a guess.

A sheet with one kind of dot (bumps only, or pits only: a one-sided sheet scanned from its back)
does not tell bumps lit from one side from pits lit from the other (:mod:`braillecheck.dots.light`,
``detection.light_sign: "weak"``). A sheet with both kinds does: the wider dot template is the
bumps' (right on all 23 of DSBI's two-kind pages where it applies, by 3.4-33 %). On a fixed rig
the light comes from the same side of the image for every sheet, whichever way a sheet lies and
whichever face is up: a flatbed scanner's lamp sits on one side of its sensor line, and a camera on
a stand with its lamp does not move between sheets. So in a batch captured on one rig, the sheets
that decided their light lend its direction (in the input image's frame) to the sheets whose sign
was a guess, which are inspected again as if ``--light`` had been given.

The evidence must hold together: at least :data:`MIN_LENDERS` sheets that decided, each by a clear
width margin (:data:`MIN_WIDTH_RATIO`), all within :data:`AGREE_DEG` of each other, and
the borrower's own light axis (measured on it, sign aside) within :data:`AGREE_DEG` of theirs.
Only a given scale (``--dpi``, ``--px-per-mm N``) or a ``--calibration`` counts as a fixed rig:
``--px-per-mm auto`` is for hand-held photos, whose light moves from shot to shot.
"""

from __future__ import annotations

import math

import numpy as np

from .dots.light import GIVEN_LIGHT_DOUBT_RATIO
from .dots.sign import light_name

#: sheets that decided the light's sign needed before it is lent (one wrong width cue alone
#: must not turn a batch's one-kind sheets round; two agreeing ones are two independent cues)
MIN_LENDERS = 2
#: the lenders' lights at most this far apart (deg); the borrower's own axis as close to their mean
#: (the named-side rule's reach: a scanner's lamp is a few deg off square, and a sheet is laid
#: a few deg askew: DSBI's 23 two-kind pages lie within 5.2 deg of each other, benchmarks/README.md)
AGREE_DEG = 20.0
#: a lender's bumps' template at least this much wider than its pits' (RMS radius ratio): the
#: margin at which a given light is doubted (DSBI's two-kind pages 1.034-1.326)
MIN_WIDTH_RATIO = GIVEN_LIGHT_DOUBT_RATIO


def light_record(detection: dict | None) -> dict | None:
    """How a sheet's light was found, in the input image's frame, for the batch (None: no light,
    e.g. ink).

    ``sign``: ``decided`` (both kinds of dot, the width cue), ``weak`` (a guess), ``colour`` (one kind,
    settled by the scan's colour: :func:`braillecheck.dots.light.glass_sign`), ``given`` (a ``--light``) or
    ``other`` (e.g. the threshold detector's majority); ``direction_deg``: towards
    the light, image x to the right, y down; ``width_ratio``: the bumps' template's RMS radius over
    the pits'.
    """
    if not detection or "light_vector" not in detection:
        return None
    to_image = np.asarray(detection.get("frame_to_image", np.eye(2)), float)
    v = to_image @ np.asarray(detection["light_vector"], float)
    how = str(detection.get("light", ""))
    if detection.get("light_sign") == "weak":
        sign = "weak"
    elif detection.get("light_sign") == "colour":  # one kind of dot, settled by the scan's colour: neither lends nor
        sign = "colour"  # borrows (the width cue's lenders are the batch's evidence)
    elif "wider template" in how:
        sign = "decided"
    elif how.startswith("given"):
        sign = "given"
    else:
        sign = "other"
    ratio = (detection.get("sign_cue") or {}).get("ratio")
    out = {"sign": sign, "direction_deg": round(float(math.degrees(math.atan2(v[1], v[0]))) % 360, 3),
           "width_ratio": ratio}
    cues = detection.get("light_sign_reading") or {}
    if cues.get("reading"):  # how a guessed light's cells read (dots.sign): named where the batch's light refuses it
        out["cells_read"] = {"reading": cues["reading"], "score": cues.get("score"), "row_z": cues.get("row_z")}
    return out


def _diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _axis_diff_deg(a: float, b: float) -> float:
    """The angle between two axes (directions with their sign left out), 0-90 deg."""
    d = _diff_deg(a, b)
    return min(d, 180.0 - d)


def rig(settings) -> tuple[bool, str]:
    """Whether the batch's captures come from a fixed rig (its light the same for every sheet), and
    the option that says so."""
    ppm = settings.px_per_mm
    if isinstance(ppm, str) and ppm.strip().lower() == "auto":
        return False, "--px-per-mm auto"
    if settings.calibration:
        return True, "--calibration"
    if settings.dpi is not None:
        return True, "--dpi"
    if ppm is not None:
        return True, "--px-per-mm"
    return False, "no scale"


def plan(records: list[dict], settings, enabled: bool = True) -> dict:
    """Which sheets borrow the batch's light, with what, and why (or why not).

    Parameters
    ----------
    records : list of dict
        The batch's sheet records; ``light`` from :func:`light_record`, ``id``.
    settings : InspectSettings
        The batch's settings (the light must be auto; the scale says whether the rig is fixed).
    enabled : bool
        False: ``--no-shared-light``.

    Returns
    -------
    dict
        ``lent`` (bool), ``reason`` (why not, '' when lent), ``weak`` (the ids whose sign was a
        guess), ``decided`` ({id: direction_deg} of the sheets that decided clearly), ``lenders``
        (the ids that lent), ``direction_deg`` (their mean), ``from`` (the named side or angle),
        ``agreement_deg`` (the largest angle between two decided sheets' lights), ``to``: one
        dict per borrower (``index``, ``id``, ``light``: the ``--light`` value it is inspected
        with, its own axis, ``turned``: whether its guess is turned round), ``refused``: {id:
        why} for the weak sheets not lent to although the batch could lend.
    """
    lights = [r.get("light") or {} for r in records]
    weak = [i for i, li in enumerate(lights) if li.get("sign") == "weak"]
    out = {"enabled": bool(enabled), "lent": False, "reason": "", "weak": [records[i]["id"] for i in weak],
           "decided": {}, "lenders": [], "direction_deg": None, "from": None, "agreement_deg": None, "to": [],
           "refused": {}}
    light = getattr(settings.dot_options, "light", "auto") if settings.dot_options is not None else "auto"
    if str(light) != "auto":
        out["reason"] = f"the light was given (--light {light})"
        return out
    if not weak:
        out["reason"] = "no sheet's light sign was a guess"
        return out
    fixed, how = rig(settings)
    decided = [i for i, li in enumerate(lights) if li.get("sign") == "decided"]
    strong = [i for i in decided if (lights[i].get("width_ratio") or 0) >= MIN_WIDTH_RATIO]
    # the sheets that decided, whether or not they are enough to lend (batch.json says who they were)
    out["decided"] = {records[i]["id"]: lights[i]["direction_deg"] for i in strong}
    if not enabled:
        out["reason"] = "turned off (--no-shared-light); give --light"
        return out
    if not fixed:
        out["reason"] = (f"{how}: hand-held photos, whose light moves from shot to shot, lend no light to each other; "
                         f"give --light" if how == "--px-per-mm auto" else f"{how}: not a fixed rig")
        return out
    if len(records) == 1:
        out["reason"] = ("it is the only sheet of this run (inspected in one batch with sheets of the same scanner or "
                         "camera that have both kinds of dot, it borrows their light; or give --light)")
        return out
    if len(strong) < MIN_LENDERS:
        weakly = len(decided) - len(strong)
        from .dots.light import SIGN_CUE_MIN_DOTS
        from .words import counted

        out["reason"] = (f"{counted(len(strong), 'sheet')} of this batch decided the light's sign (both kinds of dot, "
                         f"{SIGN_CUE_MIN_DOTS} strong ones each, the bumps' template {MIN_WIDTH_RATIO:g} times "
                         f"the pits' or wider"
                         + (f"; {weakly} more by a thinner margin" if weakly else "")
                         + f"), {MIN_LENDERS} needed; give --light")
        return out
    directions = [lights[i]["direction_deg"] for i in strong]
    spread = max(_diff_deg(a, b) for a in directions for b in directions)
    out["agreement_deg"] = round(spread, 2)
    if spread > AGREE_DEG:
        out["reason"] = (f"the {len(strong)} sheets that decided the light disagree (their lights up to {spread:.0f} "
                         f"deg apart, {AGREE_DEG:g} allowed): not one fixed light; give --light")
        return out
    angles = np.radians(directions)
    mean_deg = float(np.degrees(np.arctan2(np.sin(angles).sum(), np.cos(angles).sum()))) % 360
    out.update(lenders=[records[i]["id"] for i in strong], direction_deg=round(mean_deg, 2))
    out["from"] = light_name((math.cos(math.radians(mean_deg)), math.sin(math.radians(mean_deg))))
    for i in weak:
        own = lights[i]["direction_deg"]
        off = _axis_diff_deg(own, mean_deg)
        if off > AGREE_DEG:
            out["refused"][records[i]["id"]] = (
                f"its own light axis ({own:.0f} deg in the image) is {off:.0f} deg off the batch's "
                f"({mean_deg:.0f} deg, {AGREE_DEG:g} allowed): not lit as the batch's other sheets; give --light")
            continue
        turned = _diff_deg(own, mean_deg) > 90.0
        angle = (own + 180.0) % 360.0 if turned else own
        out["to"].append({"index": i, "id": records[i]["id"], "light": f"{angle:.3f}", "own_axis_deg": round(own, 2),
                          "turned": bool(turned)})
    out["lent"] = bool(out["to"])
    if not out["lent"]:
        out["reason"] = "no weak sheet is lit along the batch's light axis"
    return out


def borrowed_note(plan_: dict, to: dict, rig_how: str) -> str:
    """The note of a sheet inspected with the batch's light (stderr, summary.json ``notes``)."""
    n = len(plan_["lenders"])
    side = plan_["from"]
    where = f"the {side}, " if side in ("top", "bottom", "left", "right") else ""
    return (f"light borrowed from the batch: one kind of dot on this sheet (its light's sign a guess); {n} sheets of "
            f"the batch with both kinds decided the light, from {where}{plan_['direction_deg']:.0f} deg in the image "
            f"(within {plan_['agreement_deg']:.1f} deg of each other; a fixed rig, {rig_how}): inspected as with "
            f"--light {to['light']} (its own axis, "
            + ("turned round: the guess had its dots the wrong way round" if to["turned"] else "on the guess's side")
            + "); --no-shared-light turns this off")


def not_borrowed_note(reason: str) -> str:
    """The line for a weak sheet the batch could not lend a light to."""
    return f"no light could be borrowed from the batch: {reason}"


def mark_borrowed(summary: dict, shared: dict) -> None:
    """A sheet's summary as inspected with a borrowed light: ``shared_light``, ``detection.light_sign``
    ``"borrowed"`` and the note."""
    summary["shared_light"] = dict(shared, borrowed=True)
    summary.setdefault("detection", {})["light_sign"] = "borrowed"
    summary.setdefault("notes", []).append(shared["note"])


def confirmed_note(plan_: dict, rig_how: str) -> str:
    """The note of a weak sheet whose guess already lies on the batch's side (not inspected again)."""
    return (f"the light's sign on this sheet was a guess (one kind of dot); {len(plan_['lenders'])} sheets of the "
            f"batch with both kinds decided the light at {plan_['direction_deg']:.0f} deg in the image (a fixed rig, "
            f"{rig_how}), on the guess's side: the guess is confirmed and this reading stands")


def mark_confirmed(summary: dict, shared: dict, settled: str) -> None:
    """A weak sheet's summary when the batch's light confirms its guess: ``shared_light`` (``confirmed``),
    ``detection.light_sign`` ``"confirmed"`` and the note; the guess's warning (the texts starting with
    `settled`) is taken out of every place it was put: ``warnings``, ``detection.warnings`` and
    ``notes`` (what the commands print and the report shows)."""
    detection = summary.setdefault("detection", {})
    for holder, key in ((summary, "warnings"), (detection, "warnings"), (summary, "notes")):
        if key in holder:
            holder[key] = [w for w in holder[key] if not w.startswith(settled)]
    summary["shared_light"] = dict(shared, borrowed=False, confirmed=True)
    detection["light_sign"] = "confirmed"
    summary.setdefault("notes", []).append(shared["note"])


def mark_not_borrowed(summary: dict, reason: str) -> None:
    """A weak sheet's summary when no light was lent to it: ``shared_light`` and the note."""
    summary["shared_light"] = {"borrowed": False, "reason": reason}
    summary.setdefault("notes", []).append(not_borrowed_note(reason))

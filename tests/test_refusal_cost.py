"""Issue #17 (session 27): a refused sheet's scale search. DSBI's M+2, refused at its own 200 dpi, read the page 9
times more at other scales (4 s of its 4.8) to add nothing to its refusal. The search is screened at a quarter of the
pixels first (pipeline.SCALE_SCREEN_SHARE); the full-size search, whose scale the refusal words, runs only where the
screen reads the sheet at another scale."""

from __future__ import annotations

import pytest

from braillecheck import dots as dots_package
from braillecheck import pipeline
from braillecheck.dots import DotOptions
from braillecheck.errors import InspectionFailed
from braillecheck.pipeline import Inspector

SCALE_SCREEN_SHARE = getattr(pipeline, "SCALE_SCREEN_SHARE", 0.5)  # (the test runs on the code before the screen too)


def _refused(page, monkeypatch, **kw):
    """The refusal of `page` and the image heights the scale search detected dots at (selfcal's detect_dots: the
    pipeline's own detection is not counted)."""
    import cv2

    heights = []
    detect = dots_package.detect_dots

    def counted(img, *a, **k):
        heights.append(img.shape[0])
        return detect(img, *a, **k)

    monkeypatch.setattr(dots_package, "detect_dots", counted)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(dot_options=DotOptions(light="top", mode="embossed"), **kw).inspect(page)
    return str(exc.value), heights, cv2.imread(str(page), cv2.IMREAD_GRAYSCALE).shape[0]


def test_a_sheet_refused_at_its_own_scale_is_not_read_again_at_full_size(scan200, monkeypatch):
    """A recto scan inspected as verso at its own 200 dpi: refused (no pits), and its scale is right. The screen finds
    no other scale, so the search never reads the full image (main read it at 6 trial scales and their implied ones);
    the refusal names no scale."""
    msg, heights, full = _refused(scan200, monkeypatch, dpi=200.0, side="verso")
    assert heights, "the scale search did not run"
    assert all(abs(h - round(full * SCALE_SCREEN_SHARE)) <= 1 for h in heights), (heights, full)
    assert "reads as braille at about" not in msg and "is the scale right" not in msg, msg


def test_a_sheet_refused_at_a_wrong_scale_is_told_the_full_searchs_scale(scan200, monkeypatch):
    """The same scan told 400 dpi: the screen reads it at about half that, so the full-size search runs and the
    refusal says the scale it reads at (its words as before the screen)."""
    msg, heights, full = _refused(scan200, monkeypatch, dpi=400.0)
    assert any(h == full for h in heights), (heights, full)
    assert "reads as braille at about 7.87 px/mm (200 dpi), 0.50 times the scale given (--dpi 400): try --dpi 200" \
        in msg, msg

"""BRF, Unicode braille and PEF."""

import pytest

from braillecheck import braille as B
from braillecheck.errors import BrailleCheckError


def test_brf_table_is_the_north_american_one():
    assert B.cell_to_brf(B.dots_cell([1])) == "A"
    assert B.cell_to_brf(B.dots_cell([1, 2, 4, 5])) == "G"
    assert B.cell_to_brf(B.dots_cell([3, 4, 5, 6])) == "#"
    assert B.cell_to_brf(B.dots_cell([1, 2, 3, 4, 5, 6])) == "="
    assert B.cell_to_unicode(B.dots_cell([1, 2])) == "\u2803"


def test_brf_round_trip_and_pages():
    text = "AB C\n,HELLO\fPAGE2\n"
    pages = B.parse_brf(text)
    assert len(pages) == 2
    assert B.page_to_brf(pages[0]) == "AB C\n,HELLO"
    assert B.parse_brf("ab")[0] == B.parse_brf("AB")[0]


def test_pef_and_unicode():
    pages = B.parse_brf("AB\nCD\n")
    pef = B.page_to_pef(pages)
    assert B.parse_pef(pef) == pages
    assert B.parse_unicode(B.page_to_unicode(pages[0]))[0] == pages[0]


def test_bad_braille_text():
    with pytest.raises(BrailleCheckError, match="not North American ASCII braille"):
        B.parse_brf("A\u00e9")
    with pytest.raises(BrailleCheckError, match="not valid XML"):
        B.parse_pef("<pef><page>")

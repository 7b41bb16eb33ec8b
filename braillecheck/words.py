"""The messages' counted words: '1 sheet', '2 sheets' (new user 24: "1 sheet(s)", "1 hidden file(s)", "the job has 1
page(s)", "1 images but --lights has 2 entries")."""

from __future__ import annotations


def counted(n, word: str, many: str | None = None) -> str:
    """'1 image', '3 images' (`many`: the plural where it is not word + 's': 'matches', 'were')."""
    return f"{n} {word if n == 1 else (many or word + 's')}"

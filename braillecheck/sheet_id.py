"""Sheet ids: one unique, readable name per input file, derived from its path.

The id names the sheet's output folder and is its key in the combined CSV, in
``batch.json``, in ``summary.json`` and in the report. It is the file's stem, with
as many of its parent folders in front (joined by ``-``) as it takes to tell it
from every other input of the batch: ``a/page1.png`` and ``b/page1.png`` become
``a-page1`` and ``b-page1``; a file whose stem is unique keeps its stem.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

# (letters and digits of any script are kept: 'página-ü #3' is 'página-ü_3', not 'p_gina-_3')
_UNSAFE = re.compile(r"[^\w.+-]+")


def _clean(part: str) -> str:
    s = _UNSAFE.sub("_", part).strip("._") or "_"
    return s


#: the longest id (characters); longer ones are cut and told apart by a hash
MAX_ID_CHARS = 120


def sheet_ids(paths) -> list[str]:
    """Unique ids, in the order of `paths` (a list of file paths).

    Parameters
    ----------
    paths : sequence of str or Path
        The batch's input files.

    Returns
    -------
    list of str
        One id per path: safe as a folder name (letters and digits of any script, ``_._+-``), unique in the batch.
    """
    full = [Path(p).absolute() for p in paths]
    parts = [[_clean(q) for q in p.parent.parts[1:]] + [_clean(p.stem)] for p in full]
    depth = [1] * len(full)

    def ident(i):
        return "-".join(parts[i][-depth[i]:])

    for _ in range(max((len(p) for p in parts), default=1)):
        ids = [ident(i) for i in range(len(full))]
        groups: dict = {}
        for i, s in enumerate(ids):
            groups.setdefault(s, []).append(i)
        clash = [g for g in groups.values() if len(g) > 1]
        if not clash:
            return ids
        for g in clash:
            # same stem in one folder (page1.png and page1.jpg): the extension tells them apart
            suffixes = {full[i].suffix.lower() for i in g}
            same_dir = len({full[i].parent for i in g}) == 1
            for i in g:
                if same_dir and len(suffixes) == len(g):
                    parts[i][-1] = _clean(full[i].name)
                elif same_dir:  # names that cleaning made equal ('a?b.png', 'a b.png'): their folders tell nothing
                    # (climbing them put the absolute path in the id): a short hash of the file's own name
                    parts[i][-1] = f"{_clean(full[i].stem)}-{hashlib.sha1(full[i].name.encode()).hexdigest()[:8]}"
                elif depth[i] < len(parts[i]):
                    depth[i] += 1
    ids = [ident(i) for i in range(len(full))]
    # a folder name is at most 255 bytes: a long id keeps its end (the file's own name) and a hash of the full path
    ids = [s if len(s) <= MAX_ID_CHARS else f"{s[-(MAX_ID_CHARS - 9):].lstrip('-')}-"
           f"{hashlib.sha1(str(full[i]).encode()).hexdigest()[:8]}" for i, s in enumerate(ids)]
    seen: dict = {}
    for i, s in enumerate(ids):  # what cleaning made equal: a short hash of the full path
        if ids.count(s) > 1:
            ids[i] = f"{s}-{hashlib.sha1(str(full[i]).encode()).hexdigest()[:8]}"
        seen[s] = True
    return ids


def sheet_folders(folder: Path) -> list[Path]:
    """The sheet result folders (holding summary.json) directly inside `folder`, sorted."""
    return sorted(q for q in Path(folder).iterdir() if (q / "summary.json").is_file() and not q.name.startswith("."))

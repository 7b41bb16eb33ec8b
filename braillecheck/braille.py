"""Braille text formats: North American ASCII braille (BRF), Unicode braille, PEF.

A cell is represented as a 6-bit integer: bit k-1 set when dot k is raised
(dot 1 = 1, dot 2 = 2, dot 3 = 4, dot 4 = 8, dot 5 = 16, dot 6 = 32), exactly the
offset of the Unicode braille character from U+2800.
A page is a list of lines, each a list of cell values.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from .errors import BrailleCheckError

#: North American ASCII braille, indexed by the 6-dot cell value.
BRF_TABLE = " A1B'K2L@CIF/MSP\"E3H9O6R^DJG>NTQ,*5<-U8V.%[$+X!&;:4\\0Z7(_?W]#Y)="
_BRF_TO_CELL = {ch: i for i, ch in enumerate(BRF_TABLE)}
_BRF_TO_CELL.update({ch.lower(): i for ch, i in list(_BRF_TO_CELL.items()) if ch.isalpha()})
_BRF_TO_CELL.update({"`": 8, "{": 42, "|": 51, "}": 59, "~": 24})

PEF_NS = "http://www.daisy.org/ns/2008/pef"

Page = list[list[int]]


def cell_dots(cell: int) -> list[int]:
    """Dot numbers (1-6) raised in a cell value."""
    return [k + 1 for k in range(6) if cell >> k & 1]


def dots_cell(dots) -> int:
    value = 0
    for d in dots:
        value |= 1 << (int(d) - 1)
    return value


def cell_to_brf(cell: int) -> str:
    return BRF_TABLE[cell & 63]


def cell_to_unicode(cell: int) -> str:
    return chr(0x2800 + (cell & 63))


def page_to_brf(page: Page) -> str:
    return "\n".join("".join(cell_to_brf(c) for c in line).rstrip() for line in page)


def page_to_unicode(page: Page) -> str:
    return "\n".join("".join(cell_to_unicode(c) for c in line) for line in page)


def _page_lines(text: str):
    """Lines of each page (form feed separates pages), trailing blank lines dropped."""
    for page_text in text.replace("\r\n", "\n").replace("\r", "\n").split("\f"):
        lines = page_text.split("\n")
        while lines and not lines[-1].strip():
            lines.pop()
        yield lines


def parse_brf(text: str, source: str = "BRF") -> list[Page]:
    """Parse BRF text into pages (form feed separates pages)."""
    pages: list[Page] = []
    for lines in _page_lines(text):
        page: Page = []
        for lineno, line in enumerate(lines, 1):
            row = []
            for ch in line:
                if ch not in _BRF_TO_CELL:
                    raise BrailleCheckError(
                        f"{source}: line {lineno}: character {ch!r} is not North American ASCII braille"
                    )
                row.append(_BRF_TO_CELL[ch])
            page.append(row)
        pages.append(page)
    while len(pages) > 1 and not any(pages[-1]):
        pages.pop()
    return pages


def parse_unicode(text: str, source: str = "text") -> list[Page]:
    pages: list[Page] = []
    for lines in _page_lines(text):
        page: Page = []
        for lineno, line in enumerate(lines, 1):
            row = []
            for ch in line:
                if ch == " ":
                    row.append(0)
                elif 0x2800 <= ord(ch) <= 0x283F:
                    row.append(ord(ch) - 0x2800)
                elif 0x2840 <= ord(ch) <= 0x28FF:
                    raise BrailleCheckError(f"{source}: line {lineno}: 8-dot braille {ch!r} is not supported")
                else:
                    raise BrailleCheckError(f"{source}: line {lineno}: {ch!r} is not a Unicode braille character")
            page.append(row)
        pages.append(page)
    return pages


def parse_pef(text: str, source: str = "PEF") -> list[Page]:
    """Parse a PEF 1.0 document: every <page> of every volume/section, rows as lines."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise BrailleCheckError(f"{source}: not valid XML ({exc})") from None
    ns = {"p": PEF_NS}
    pages = root.findall(".//p:page", ns)
    if not pages and root.tag.split("}")[-1] == "pef":
        pages = [el for el in root.iter() if el.tag.split("}")[-1] == "page"]
    if root.tag.split("}")[-1] != "pef":
        raise BrailleCheckError(f"{source}: root element is <{root.tag}>, not a PEF <pef> document")
    out: list[Page] = []
    for page_el in pages:
        rows = [el for el in page_el.iter() if el.tag.split("}")[-1] == "row"]
        page = [parse_unicode((row.text or "").rstrip("\n"), source)[0][0] if (row.text or "") else [] for row in rows]
        out.append(page)
    if not out:
        raise BrailleCheckError(f"{source}: PEF document has no <page>")
    return out


def looks_like_print(path: str | Path) -> bool:
    """Whether a job file read as BRF mixes upper- and lower-case letters, as print text does: a BRF has one case
    (upper, or lower as many embossers' files), so a plain-English .txt given as the job reads as braille of
    another text (session 20's sweep: "wrong job", and a warning of the job's dots beyond the image's edge)."""
    try:
        text = _job_text(Path(path).read_bytes(), Path(path))
    except (OSError, BrailleCheckError):
        return False
    if any(0x2800 <= ord(ch) <= 0x28FF for ch in text) or text.lstrip().startswith(("<?xml", "<pef")):
        return False
    upper = sum(ch.isascii() and ch.isupper() for ch in text)
    lower = sum(ch.isascii() and ch.islower() for ch in text)
    return min(upper, lower) >= 2


def _image_kind(data: bytes) -> str:
    """'a PNG image' (JPEG, TIFF, BMP, GIF, WebP) by the first bytes, '' for anything else."""
    for magic, name in ((b"\x89PNG", "PNG"), (b"\xff\xd8\xff", "JPEG"), (b"II*\x00", "TIFF"), (b"MM\x00*", "TIFF"),
                        (b"GIF87a", "GIF"), (b"GIF89a", "GIF")):
        if data.startswith(magic):
            return f"a {name} image"
    if data[:2] == b"BM" and data[6:10] == b"\x00" * 4:  # (a BRF may begin with BM; a bitmap's reserved bytes are 0)
        return "a BMP image"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "a WebP image"
    return ""


#: control bytes a text braille file holds (tab, line feed, carriage return, form feed; DOS's end-of-file mark)
_TEXT_CONTROLS = frozenset(b"\t\n\r\x0c\x1a")


def _binary_said(raw: bytes) -> str:
    """What makes `raw` a binary file, not text ('binary: a zip archive (a Word .docx, an .odt), byte 0x03 at 3'), or
    '' for text (no control byte but those of text files)."""
    at = next((i for i, b in enumerate(raw) if (b < 0x20 and b not in _TEXT_CONTROLS) or b == 0x7F), None)
    if at is None:
        return ""
    what = ("a zip archive, as a Word .docx or an .odt is; " if raw[:2] == b"PK" else
            "a Word .doc or another OLE file; " if raw[:4] == b"\xd0\xcf\x11\xe0" else "")
    return f"binary: {what}byte 0x{raw[at]:02x} at offset {at}"


#: byte order marks of the Unicode encodings other than UTF-8 (a text editor's "Unicode" is UTF-16 LE), longest first
_BOMS = ((b"\xff\xfe\x00\x00", "utf-32-le", "UTF-32"), (b"\x00\x00\xfe\xff", "utf-32-be", "UTF-32"),
         (b"\xff\xfe", "utf-16-le", "UTF-16"), (b"\xfe\xff", "utf-16-be", "UTF-16"))
#: DOS's end-of-file mark (Ctrl-Z), which many braille editors write at a BRF's end
EOF_MARK = "\x1a"
SAVE_AS = "save it as ASCII (a BRF) or UTF-8 text"


def _unmarked_utf16(raw: bytes, p: Path) -> None:
    """Refuses UTF-16 text without its byte order mark (every other byte NUL), naming it."""
    pairs = raw[: len(raw) // 2 * 2]
    if len(pairs) >= 4 and (pairs[1::2].count(0) == len(pairs) // 2 or pairs[0::2].count(0) == len(pairs) // 2):
        raise BrailleCheckError(f"{p}: looks like UTF-16 text without its byte order mark (every other byte 0): "
                                f"{SAVE_AS}")


def _job_text(raw: bytes, p: Path) -> str:
    """A job file's text: UTF-16 / UTF-32 with a byte order mark read as such (late review 26 L4: a UTF-16 file was
    refused as "binary: byte 0x01"), else UTF-8, else Latin-1; one without its mark (every other byte NUL) refused
    naming the encoding. Ends at a Ctrl-Z (0x1A, DOS's end-of-file mark, which braille editors write: it was "not
    North American ASCII braille"); text after one is refused, not dropped unsaid."""
    for bom, codec, name in _BOMS:
        if raw.startswith(bom):
            try:
                text = raw[len(bom):].decode(codec)
            except UnicodeDecodeError as exc:
                raise BrailleCheckError(f"{p}: {name} text (its byte order mark) that does not decode at byte "
                                        f"{exc.start + len(bom)}: {SAVE_AS}") from None
            break
    else:
        _unmarked_utf16(raw, p)
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
    text = text.lstrip("\ufeff")
    if EOF_MARK in text:
        text, after = text.split(EOF_MARK, 1)
        if after.strip(EOF_MARK + " \t\r\n\f"):
            line = text.replace("\r\n", "\n").replace("\r", "\n").count("\n") + 1
            raise BrailleCheckError(f"{p}: a Ctrl-Z (0x1A, DOS's end-of-file mark) on line {line}, and text after "
                                    "it: the file ends there for DOS programs; remove the mark (or what follows it)")
    return text


def load_pages(path: str | Path) -> list[Page]:
    """Load a braille job: .brf, .pef or a text file of Unicode braille."""
    p = Path(path)
    if not p.is_file():
        raise BrailleCheckError(f"{p}: no such file")
    raw = p.read_bytes()
    from .fileio import _known_not_image

    kind = _known_not_image(raw) or _image_kind(raw)
    if kind:  # (a new user's PDF was read as BRF: "character '¬' is not North American ASCII braille")
        raise BrailleCheckError(f"{p}: {kind}, not a braille job; give the job's BRF, PEF or Unicode braille file "
                                "(the file the embosser was sent)")
    unicode = any(raw.startswith(bom) for bom, _, _ in _BOMS)
    if not unicode:
        _unmarked_utf16(raw, p)
    binary = "" if unicode else _binary_said(raw)
    if binary:  # (new user 26: a Word file gave "character '\\x03' is not North American ASCII braille", no hint)
        raise BrailleCheckError(f"{p}: not a BRF or text file ({binary}); export the job as BRF (or PEF, or Unicode "
                                "braille text) from the braille translator, the file the embosser was sent")
    text = _job_text(raw, p)
    suffix = p.suffix.lower()
    if suffix == ".pef" or text.lstrip().startswith("<?xml") or text.lstrip().startswith("<pef"):
        pages = parse_pef(text, str(p))
    elif any(0x2800 <= ord(ch) <= 0x28FF for ch in text):
        pages = parse_unicode(text, str(p))
    else:
        pages = parse_brf(text, str(p))
    if not any(cell for page in pages for line in page for cell in line):
        # bad input, not a sheet that fails (a new user's empty job read "wrong job: only 0 % of the dots agree")
        raise BrailleCheckError(f"{p}: holds no braille (no raised dot in it): give the job's BRF, PEF or "
                                "Unicode braille file")
    return pages


def page_to_pef(pages: list[Page], title: str = "braillecheck") -> str:
    cols = max((len(line) for page in pages for line in page), default=1)
    rows = max((len(page) for page in pages), default=1)
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<pef version="2008-1" xmlns="{PEF_NS}">',
        "<head><meta xmlns:dc=\"http://purl.org/dc/elements/1.1/\">",
        f"<dc:format>application/x-pef+xml</dc:format><dc:identifier>{title}</dc:identifier>",
        "</meta></head>",
        f'<body><volume cols="{cols}" rows="{rows}" rowgap="0" duplex="false"><section>',
    ]
    for page in pages:
        parts.append("<page>")
        for line in page:
            parts.append("<row>" + "".join(cell_to_unicode(c) for c in line) + "</row>")
        parts.append("</page>")
    parts.append("</section></volume></body></pef>")
    return "\n".join(parts) + "\n"

"""Reading images safely and writing files atomically."""

from __future__ import annotations

import contextlib
import glob
import os
import shlex
import struct
import sys
import tempfile
import threading
from collections import Counter
from pathlib import Path

import numpy as np

from .errors import BrailleCheckError
from .words import counted

#: Refuse images with more pixels than this before decoding them (overridable
#: with the environment variable BRAILLECHECK_MAX_PIXELS).
DEFAULT_MAX_PIXELS = 400_000_000

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm", ".ppm", ".webp")


def max_pixels() -> int:
    value = os.environ.get("BRAILLECHECK_MAX_PIXELS")
    if value:
        try:
            return int(value)
        except ValueError:
            raise BrailleCheckError(f"BRAILLECHECK_MAX_PIXELS={value!r} is not a whole number") from None
    return DEFAULT_MAX_PIXELS


def _header_size(data: bytes) -> tuple[int, int] | None:
    """Width and height from a PNG, JPEG or TIFF header, without decoding."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24:
        w, h = struct.unpack(">II", data[16:24])
        return w, h
    if data[:2] == b"\xff\xd8":
        i = 2
        while i + 9 < len(data):
            if data[i] != 0xFF:
                i += 1
                continue
            marker = data[i + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                i += 2
                continue
            seg_len = struct.unpack(">H", data[i + 2 : i + 4])[0]
            if marker in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF):
                h, w = struct.unpack(">HH", data[i + 5 : i + 9])
                return w, h
            i += 2 + seg_len
    return None


def _glob_once(pattern: str, again: list | None = None) -> list[str]:
    """``glob.glob(pattern, recursive=True)``, with each folder under a ``**`` searched once, by its real path:
    glob follows every linked folder and finds a folder linked inside itself at every depth, and two links back
    up a tree make 2^40 paths (new user 20: the command hung). `again` gets the linked folders not searched again
    (the note says them: new user 25, 123 glob paths taken as 3 files unsaid)."""
    parts = Path(pattern).parts
    if "**" not in parts:
        return glob.glob(pattern, recursive=True)
    k = parts.index("**")
    base = str(Path(*parts[:k])) if k else "."
    rest = str(Path(*parts[k + 1:])) if k + 1 < len(parts) else ""
    out: list[str] = []
    seen: set = set()
    for root in sorted(glob.glob(base)) if any(ch in base for ch in "*?[") else [base]:
        for folder, dirs, _ in os.walk(root, followlinks=True):
            real = os.path.realpath(folder)
            if real in seen:
                dirs[:] = []
                if again is not None:
                    again.append(folder)
                continue
            seen.add(real)
            dirs.sort()
            if rest:
                out += glob.glob(os.path.join(glob.escape(folder), rest), recursive=True)
            else:
                out.append(folder)
                out += [os.path.join(folder, f) for f in sorted(os.listdir(folder)) if not f.startswith(".")]
    return out


#: files a folder holds that are not read, and what to do with them (by suffix); any other suffix is "not an image"
_NOT_READ = {
    ".pdf": "a PDF, not an image: export its pages as images (e.g. pdftoppm -r 300 -png FILE page) and give those",
    **{heif: f"{heif[1:].upper()} is not read: save it as JPEG or PNG (e.g. heif-convert FILE out.jpg, or "
             "magick FILE out.png; on a Mac sips -s format jpeg FILE --out out.jpg)" for heif in (".heic", ".heif")},
    ".gif": "GIF is not read: save it as PNG (e.g. magick FILE out.png)",
    **{raw: "a camera raw file, not read: export it as TIFF, PNG or JPEG (e.g. dcraw -T FILE, or darktable-cli "
            "FILE out.tif)" for raw in (".dng", ".cr2", ".cr3", ".nef", ".arw", ".orf", ".rw2", ".raf")},
}
#: a file whose name's suffix is no image's: the folder's note and a file named directly say it alike (new user 27:
#: notes.txt named directly was "not a readable image (unknown format or corrupt data)")
NOT_AN_IMAGE = f"not an image: only {', '.join(IMAGE_SUFFIXES)} are read"
#: skipped files named one by one in a folder's note, then counted
_SKIPPED_NAMED = 20


def _skipped_note(skipped: list[Path]) -> str:
    """A folder's files that are not read, grouped by the reason (each group's names, `_SKIPPED_NAMED` at most, then
    a count, and its reason once: a DSBI folder's 20 annotation .txt files repeated one long reason 20 times, review
    23)."""
    def why(q: Path) -> str:
        return _NOT_READ.get(q.suffix.lower(), NOT_AN_IMAGE)

    groups: dict = {}
    for q in skipped:
        groups.setdefault(why(q), []).append(q.name)
    parts = []
    for reason, names in groups.items():
        more = f" and {len(names) - _SKIPPED_NAMED} more" if len(names) > _SKIPPED_NAMED else ""
        # (a command's FILE is the file's name where the group is one file)
        parts.append(f"{', '.join(names[:_SKIPPED_NAMED])}{more} "
                     f"({reason.replace('FILE', shlex.quote(names[0])) if len(names) == 1 else reason})")
    return f"{counted(len(skipped), 'file')} skipped, not read: {'; '.join(parts)}"


def _every_suffix_hint(folder: Path, images: list[Path]) -> str:
    """The patterns (quoted, space-separated) that take every one of `images` under `folder`: ``folder/**/*.SUF``
    for each suffix as spelt there, the commonest first ('**' matches the folder itself too)."""
    suffixes = [s for s, _ in Counter(q.suffix for q in images).most_common()] or [".jpg"]
    return " ".join(f"'{folder / '**' / ('*' + s)}'" for s in suffixes)


def _hidden_note(hidden: list[Path]) -> str:
    """'1 hidden file skipped (._scan.png: a Mac's resource fork?); name it to inspect it'."""
    names = ", ".join(q.name for q in hidden[:3]) + (" ..." if len(hidden) > 3 else "")
    # (only '._' files are a Mac's resource forks: a '.hidden.jpg' may be a real image)
    one = len(hidden) == 1
    forks = (f": a Mac's resource fork{'' if one else 's'}?" if all(q.name.startswith("._") for q in hidden) else "")
    return (f"{len(hidden)} hidden file{'' if one else 's'} skipped ({names}{forks}); name {'it' if one else 'one'} to "
            "inspect it")


def collect_images(items, what: str = "view", notes: list | None = None) -> list[Path]:
    """Expand files, folders and glob patterns into a sorted list of image files. What is left out or taken once
    (hidden files, subfolders' images not used, links looping, a file given twice) is said on stderr and, with
    `notes`, appended to it (a batch's batch.json keeps them)."""
    out: list[Path] = []

    def note(text: str) -> None:
        sys.stderr.write(f"braillecheck: note: {text}\n")
        if notes is not None:
            notes.append(text)

    unused_below = []  # (folder, the images in its subfolders, the glob that takes them)
    hidden: list[Path] = []  # a folder's hidden files (a Mac's ._ resource forks beside each scan): said, not read
    for item in items:
        s = str(item)
        p = Path(s)
        if p.is_dir():
            named = [q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES]
            hidden += sorted(q for q in named if q.name.startswith("."))
            # a link whose target is gone is an input that cannot be read, accounted for as one (not left out)
            found = sorted(q for q in named if not q.name.startswith(".") and (q.is_file() or
                                                                               (q.is_symlink() and not q.exists())))
            below = [q for q in p.rglob("*") if q.suffix.lower() in IMAGE_SUFFIXES and q.is_file() and q.parent != p]
            deeper = len(below)
            # the hint takes every image of the folder and its subfolders: one '**' pattern per suffix as spelt there
            # (a .png scan folder is not told *.jpg; '**/*.jpg' alone left the folder's own .JPG and .jpeg scans
            # out, glob's suffixes being case-sensitive: new user 23)
            hint = _every_suffix_hint(p, found + below)
            # a folder's other files (a PDF beside the scans, a raw file) are said, each with why, not skipped unsaid
            # (hidden ones, a desktop's .DS_Store, stay unsaid)
            skipped = sorted(q for q in p.iterdir() if q.suffix.lower() not in IMAGE_SUFFIXES
                             and not q.name.startswith(".") and q.is_file())
            if not found:
                mine = sorted(q for q in named if q.name.startswith("."))  # (new user 24: its hidden files unsaid)
                raise BrailleCheckError(f"{p}: folder holds no images" + (
                    f" ({deeper} in its subfolders, which are not searched: give {hint})" if deeper else "") + (
                    f" ({_skipped_note(skipped)})" if skipped else "") + (f" ({_hidden_note(mine)})" if mine else ""))
            if skipped:
                note(f"{p}: {_skipped_note(skipped)}")
            if deeper:  # said, not silently skipped (once every item is expanded: a glob given too may take them)
                unused_below.append((p, below, hint))
            out.extend(found)
        elif not p.exists() and any(ch in s for ch in "*?["):  # an existing file is itself, brackets or not
            again: list = []
            try:
                matched = _glob_once(s, again)
            except OSError as exc:  # (a path too long to search)
                raise BrailleCheckError(f"{s}: the pattern could not be searched: {exc.strerror or exc}") from None
            # a folder linked inside itself makes '**' find each file again at every depth of the loop (a sweep: ids
            # hundreds of characters long, then an internal error): each file once, by its shortest path
            # (a link whose target is gone is an input that cannot be read, accounted for as one)
            files = [q for q in matched if Path(q).is_file() or (Path(q).suffix.lower() in IMAGE_SUFFIXES and
                                                                 Path(q).is_symlink() and not Path(q).exists())]
            found, real = [], set()
            for q in sorted(files, key=lambda q: (q.count(os.sep), q)):
                if os.path.realpath(q) not in real:
                    real.add(os.path.realpath(q))
                    found.append(Path(q))
            looped = len(files) - len(found)
            if looped:
                note(f"{s}: {counted(looped, 'match', 'matches')} {'was' if looped == 1 else 'were'} the same files "
                     "again through linked folders (a folder linked inside itself?): each file used once")
            elif again:  # (the folders searched once: their files would have come again through the links)
                links = ", ".join(again[:3]) + (" ..." if len(again) > 3 else "")
                note(f"{s}: {counted(len(again), 'linked folder')} ({links}) {'leads' if len(again) == 1 else 'lead'} "
                     "to a folder searched already (a folder linked inside "
                     "itself?): searched once, each file used once")
            found.sort()
            if not found:
                raise BrailleCheckError(f"{s}: pattern matches no file")
            out.extend(found)
        else:
            if not p.exists() and not (what == "sheet" and p.is_symlink()):
                # (a sheet's link whose file is gone: an input that cannot be read, accounted for as one and the rest
                # inspected, as in a folder; new user 24: named, it refused the whole batch)
                raise BrailleCheckError(f"{p}: no such {what} file")
            out.append(p)
    if hidden:  # said, not silently skipped; led by their folders, as the other notes are (new user 25)
        folders = sorted({str(q.parent) for q in hidden})
        note(f"{', '.join(folders[:3])}{' ...' if len(folders) > 3 else ''}: {_hidden_note(hidden)}")
    taken = {os.path.abspath(q) for q in out}
    for p, below, hint in unused_below:
        deeper = sum(os.path.abspath(q) not in taken for q in below)
        if deeper:
            note(f"{p}: {counted(deeper, 'image')} in its subfolders {'is' if deeper == 1 else 'are'} not used; give "
                 f"{hint} in place of the folder to include them")
    seen, unique, twice = set(), [], []
    for p in out:
        key = os.path.abspath(p)
        if key not in seen:
            seen.add(key)
            unique.append(p)
        else:
            twice.append(p)
    if twice:  # said, not silently dropped
        note(f"{counted(len(twice), what)} given more than once, used once: "
             f"{', '.join(map(str, twice[:3]))}{' ...' if len(twice) > 3 else ''}")
    return unique


#: images read ahead by :func:`prefetch_gray`: (path, what) -> [thread, image, error, digest, the file's stat before,
#: colour]
_ahead: dict = {}


def prefetch_gray(path: str | os.PathLike, what: str = "image") -> None:
    """Start reading `path` as :func:`read_gray` does, in a thread; the next ``read_gray(path, what)`` takes its
    result (its image, or its error) once. The command reads its first sheet so while the pipeline's modules
    load (decoding, the grey conversion and the SHA-256 hold no GIL; issue #17)."""
    entry = [None, None, None, {}, None, {}]

    def read():
        entry[4] = _stat_key(path)
        try:
            entry[1] = _read_gray(path, what, entry[3], entry[5])
        except BaseException as exc:  # noqa: BLE001 - raised by read_gray, where the image is needed
            entry[2] = exc

    entry[0] = threading.Thread(target=read, name="prefetch", daemon=True)
    _ahead[(os.fspath(path), what)] = entry
    entry[0].start()


def drop_prefetched() -> None:
    """Forget the images :func:`prefetch_gray` read that were not taken (a command that ended before)."""
    for entry in list(_ahead.values()):
        entry[0].join()
    _ahead.clear()


def _stat_key(path) -> tuple | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_dev, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def read_gray(path: str | os.PathLike, what: str = "image", digest: dict | None = None,
              colour: dict | None = None) -> np.ndarray:
    """Read an image file as a float32 grey image in [0, 1].

    Accepts 8- and 16-bit, grey, colour and RGBA images (alpha is dropped).
    Raises BrailleCheckError with a one-line message for anything else. `digest`, when given, gets
    ``sha256``: the SHA-256 of the very bytes decoded (a file rewritten after the read does not change it).
    `colour`, when given, gets ``bgr``: the decoded colour image (H, W, 3), BGR as stored, of a colour file
    (the same decode as the grey image's; nothing for a grey file).
    """
    ahead = _ahead.pop((os.fspath(path), what), None) if _ahead else None
    if ahead is not None:
        ahead[0].join()
    if ahead is None or ahead[4] is None or ahead[4] != _stat_key(path):  # (a file changed since: read again)
        return _read_gray(path, what, digest, colour)
    if ahead[2] is not None:
        raise ahead[2]
    if digest is not None:
        digest.update(ahead[3])
    if colour is not None:
        colour.update(ahead[5])
    return ahead[1]


def _read_gray(path: str | os.PathLike, what: str = "image", digest: dict | None = None,
               colour: dict | None = None) -> np.ndarray:
    import cv2

    p = Path(path)
    if not p.exists():
        if p.is_symlink():  # (a batch folder's link whose target is gone: an input that cannot be read, said so)
            raise BrailleCheckError(f"{p}: a link to {os.readlink(p)}, which does not exist")
        raise BrailleCheckError(f"{p}: no such file")
    if p.is_dir():
        raise BrailleCheckError(f"{p}: is a folder, expected an {what} file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise BrailleCheckError(f"{p}: cannot read ({exc.strerror})") from None
    if not data:
        raise BrailleCheckError(f"{p}: empty file")
    if digest is not None:
        import hashlib

        digest["sha256"] = hashlib.sha256(data).hexdigest()
    size = _header_size(data)
    limit = max_pixels()
    if size is not None and size[0] * size[1] > limit:
        raise BrailleCheckError(
            f"{p}: {size[0]}x{size[1]} px is more than the limit of {limit:,} px "
            "(set BRAILLECHECK_MAX_PIXELS to raise it)"
        )
    if data[:4] in (b"II*\x00", b"MM\x00*"):
        try:
            pages = cv2.imcount(str(p))
        except cv2.error:
            pages = 1
        if pages > 1:
            raise BrailleCheckError(f"{p}: multi-page TIFF ({pages} pages); give one image per file")
    buf = np.frombuffer(data, dtype=np.uint8)
    try:
        img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    if img is None:
        kind = _known_not_image(data)
        if kind:  # (a PDF or an office file given by mistake: a new user was told "unknown format")
            # (the file's own name in the command, as the folder's note has it: new user 25, "file.pdf")
            advice = _EXPORT_ADVICE.replace("file.pdf", shlex.quote(p.name)) if kind == "a PDF document" else (
                _EXPORT_ADVICE)
            raise BrailleCheckError(f"{p}: {kind}, not an image; {advice}")
        if p.suffix.lower() in _NOT_READ:  # (a HEIC or a raw file named directly: the folder walker's advice; new user
            # 23 was told "not a readable image" only)
            raise BrailleCheckError(f"{p}: {_NOT_READ[p.suffix.lower()].replace('FILE', shlex.quote(p.name))}")
        if p.suffix.lower() not in IMAGE_SUFFIXES:  # (as the folder's note says it)
            raise BrailleCheckError(f"{p}: {NOT_AN_IMAGE}")
        raise BrailleCheckError(f"{p}: not a readable image (unknown format or corrupt data)")
    if _looks_truncated(data, p):
        raise BrailleCheckError(f"{p}: image file is truncated")
    if img.ndim == 3:
        if img.shape[2] == 4:
            img = img[:, :, :3]
        if img.shape[2] == 3:
            if colour is not None:
                colour["bgr"] = img
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        else:
            img = img[:, :, 0]
    if img.dtype == np.uint8:  # scaled in place: the same float32 division, one full-frame array less
        out = img.astype(np.float32)
        out /= 255.0
    elif img.dtype == np.uint16:
        out = img.astype(np.float32)
        out /= 65535.0
    elif img.dtype in (np.float32, np.float64):
        out = np.clip(img.astype(np.float32), 0, None)
        top = float(out.max()) if out.size else 1.0
        if top > 1.0:
            out /= top
    else:
        raise BrailleCheckError(f"{p}: unsupported pixel type {img.dtype}")
    if min(out.shape[:2]) < 16:
        raise BrailleCheckError(f"{p}: image is only {out.shape[1]}x{out.shape[0]} px, too small to inspect")
    return out


#: a sheet image with this many grey levels or fewer (and more than one) is bilevel: a 1-bit scan, thresholded or
#: dithered. Its dots' shading, which the detector reads (highlight and shadow, the base edge's ramp), is lost: an
#: Otsu-thresholded 300 dpi scan read 11 of 362 dots and passed, a dithered one 362 with 152 false diameters
BILEVEL_LEVELS = 2
#: or saved as JPEG (review 20: 34 levels, 99.9999 % of the pixels within 16/255 of black or white; a clean sheet
#: FAILed with 417 violations): BILEVEL_SHARE of the pixels (a clean ink label rendered: 99.2 %) within
#: BILEVEL_NEAR (of full scale) of the image's darkest or brightest level, at least BILEVEL_MIN_DARK at the
#: darkest, the two at least BILEVEL_SPAN apart (a greyscale scan's paper, its dots' shading and its shadows spread
#: between)
BILEVEL_NEAR = 16 / 255
BILEVEL_SHARE = 0.999
BILEVEL_MIN_DARK = 0.005
BILEVEL_SPAN = 0.5


def refuse_bilevel(gray: np.ndarray, path) -> None:
    """Raise BrailleCheckError for a bilevel sheet image (:data:`BILEVEL_LEVELS`, or nearly all of its pixels at
    its two extremes, :data:`BILEVEL_SHARE`); a sample of the pixels first, all of them only where the sample has
    so few levels."""
    sample = gray.ravel()[:: max(1, gray.size // 100_000)]
    if 1 < len(np.unique(sample)) <= BILEVEL_LEVELS:
        levels = len(np.unique(gray))
        if 1 < levels <= BILEVEL_LEVELS:
            raise BrailleCheckError(f"{path}: a bilevel image ({levels} grey levels: a 1-bit scan, thresholded or "
                                    "dithered): the dots' shading is lost; scan in greyscale (8-bit) or colour")
    lo, hi = float(sample.min()), float(sample.max())
    if hi - lo >= BILEVEL_SPAN:  # a bilevel scan saved as JPEG: two levels and the compression's ringing round them
        near_lo = float(np.mean(sample <= lo + BILEVEL_NEAR))
        near_hi = float(np.mean(sample >= hi - BILEVEL_NEAR))
        if near_lo >= BILEVEL_MIN_DARK and near_lo + near_hi >= BILEVEL_SHARE:
            raise BrailleCheckError(f"{path}: a bilevel image ({100 * (near_lo + near_hi):.1f} % of its pixels at "
                                    "its darkest or its brightest level: a 1-bit scan, thresholded or dithered, saved "
                                    "as JPEG?): the dots' shading is lost; scan in greyscale (8-bit) or colour")


def gray_of_array(image) -> np.ndarray:
    """An image given as an array, as a float32 grey image in [0, 1]: grey (H, W), or colour (H, W, 3) or
    (H, W, 4) in OpenCV's BGR(A) order as cv2.imread gives it; 8-bit values (0-255), 16-bit, or floats in
    [0, 1]. Anything else raises BrailleCheckError (a colour array raised a bare ValueError deep in the
    sheet finder)."""
    import cv2

    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16, np.float32):  # the types OpenCV converts
        try:
            img = img.astype(np.float32)
        except (TypeError, ValueError):
            raise BrailleCheckError(f"image: an array of {img.dtype} values; give numbers (8 or 16 bit, or "
                                    "floats in [0, 1])") from None
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(np.ascontiguousarray(img[:, :, :3]), cv2.COLOR_BGR2GRAY)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2 or img.size == 0:
        raise BrailleCheckError(f"image: an array of shape {img.shape}; give a grey (H, W) or colour (H, W, 3) image")
    out = img.astype(np.float32)
    if not np.isfinite(out).all():
        raise BrailleCheckError(f"image: {int(np.count_nonzero(~np.isfinite(out)))} of its {out.size} values are "
                                "not finite (NaN or infinite)")
    if img.dtype == np.uint16:
        out /= 65535.0
    elif img.dtype == np.uint8 or out.max() > 1.5:  # (floats above 1.5: 0-255 values, as before)
        out /= 255.0
    return out


#: what to do with a document given where an image is asked for
_EXPORT_ADVICE = ("scan or export the page as a PNG or TIFF image (300 dpi or finer for a scan) and give that "
                  "(e.g. `pdftoppm -r 300 -png file.pdf page`)")


def _known_not_image(data: bytes) -> str:
    """What a file that OpenCV cannot decode is, by its first bytes, where it is a common document format ('' if
    not one of them)."""
    head = data[:1024].lstrip()
    if head.startswith(b"%PDF"):
        return "a PDF document"
    if head.startswith(b"%!PS"):
        return "a PostScript document"
    if data[:4] == b"PK\x03\x04" and (b"word/" in data[:4096] or b"ppt/" in data[:4096] or b"xl/" in data[:4096]
                                        or b"mimetypeapplication/vnd.oasis" in data[:200]):
        return "an office document (a zip of XML)"
    if head[:5].lower() in (b"<!doc", b"<html") or head.startswith(b"<?xml") and b"<svg" in data[:2048]:
        return "an SVG drawing or a web page" if b"<svg" in data[:2048] else "a web page"
    return ""


def _looks_truncated(data: bytes, p: Path) -> bool:
    """OpenCV decodes truncated files partially (grey fill); catch the common cases."""
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return b"IEND" not in data[-64:]
    if data[:2] == b"\xff\xd8":
        return data.rstrip(b"\x00")[-2:] != b"\xff\xd9"
    return False


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) from the file header when possible, else by decoding."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(256 * 1024)
    except OSError:
        head = b""
    size = _header_size(head) if head else None
    if size is not None:
        return size
    img = read_gray(p)
    return img.shape[1], img.shape[0]


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, umask: int | None = None):
    """Yield a temporary path next to `target`; rename it over `target` on success.

    On any error the temporary file is removed and `target` is left untouched. `umask`: the process's
    (read here when not given).
    """
    target = Path(target)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BrailleCheckError(f"{directory}: cannot create output folder ({exc.strerror})") from None
    if not os.access(directory, os.W_OK):
        raise BrailleCheckError(f"{directory}: output folder is not writable")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp" + target.suffix, dir=directory)
    os.close(fd)
    umask = _umask() if umask is None else umask
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a result file should be as readable as any other
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise BrailleCheckError(f"{target}: cannot write ({exc.strerror or exc})") from exc
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


#: the files handed to threads by :func:`written_together` (per thread: the block that is open, or none)
_together = threading.local()


@contextlib.contextmanager
def written_together(workers: int = 4):
    """Within this block, :func:`write_text`, :func:`write_bytes` and :func:`write_image` of this thread hand
    each file to a few threads: its bytes written, flushed to the disk (``fsync``) and renamed into place there,
    an image encoded there first. The disk's flushes then overlap each other and the work that follows
    (a sheet's ten files: 70-110 ms of flushes one after the other, 40-70 ms together, on the sessions'
    machine; the overlay's PNG encoding, 0.12 s of CPU without the GIL, beside the CSVs). The block ends
    once every file is in place or has failed; the first failure (in the order the files were given) is
    raised then, as the same call would have raised it. Each file still appears under its name only whole
    and on the disk. Nested blocks are one."""
    if getattr(_together, "pool", None) is not None:
        yield
        return
    from concurrent.futures import ThreadPoolExecutor

    jobs = []
    # the umask read here, once, for every file of the block: reading it sets it (to 0, then back), which
    # must not happen while another thread creates a file or a folder
    _together.umask = _umask()
    _together.pool, _together.jobs = ThreadPoolExecutor(workers, thread_name_prefix="write"), jobs
    try:
        yield
    finally:
        pool, _together.pool, _together.jobs = _together.pool, None, None
        pool.shutdown(wait=True)  # also on an error or Ctrl-C: no file appears after the block has ended
    for job in jobs:
        job.result()


def _later(fn, *args) -> bool:
    """Run `fn(*args)` in the open :func:`written_together` block's threads, if this thread has one."""
    pool = getattr(_together, "pool", None)
    if pool is None:
        return False
    _together.jobs.append(pool.submit(fn, *args, umask=_together.umask))
    return True


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(target: str | os.PathLike, text: str) -> None:
    if not _later(_write_text, target, text):
        _write_text(target, text)


def _write_text(target: str | os.PathLike, text: str, umask: int | None = None) -> None:
    with atomic_path(target, umask) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def json_text(obj, indent: int | None = 2) -> str:
    """Strict JSON (RFC 8259) of a summary: NaN and infinities become null (Python's json would write
    NaN, which other readers refuse), numpy scalars and arrays plain numbers and lists, anything else
    its str()."""
    import json
    import math

    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, np.ndarray):
            return clean(o.tolist())
        if isinstance(o, (bool, np.bool_)):
            return bool(o)
        if isinstance(o, (np.integer, int)):
            return int(o)
        if isinstance(o, (np.floating, float)):
            return float(o) if math.isfinite(o) else None
        if o is None or isinstance(o, str):
            return o
        return str(o)

    return json.dumps(clean(obj), indent=indent, allow_nan=False)


def write_bytes(target: str | os.PathLike, data: bytes) -> None:
    if not _later(_write_bytes, target, data):
        _write_bytes(target, data)


def _write_bytes(target: str | os.PathLike, data: bytes, umask: int | None = None) -> None:
    with atomic_path(target, umask) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())


def write_csv(target: str | os.PathLike, frame) -> None:
    write_text(target, frame.to_csv(index=False, float_format="%.6g", lineterminator="\n"))


def write_image(target: str | os.PathLike, image: np.ndarray, jpeg_quality: int = 92, banded: bool = False) -> None:
    """Encode `image` by the target's suffix (PNG if none) and write it (in a :func:`written_together` block:
    encoded in its threads; `image` must not change until the block ends). `banded`: a PNG of an 8-bit grey or
    BGR image deflated in bands on threads (:func:`png_banded`: the same pixels as OpenCV's PNG, other bytes)."""
    if not _later(_write_image, target, image, jpeg_quality, banded):
        _write_image(target, image, jpeg_quality, banded)


def _write_image(target: str | os.PathLike, image: np.ndarray, jpeg_quality: int = 92, banded: bool = False,
                 umask: int | None = None) -> None:
    import cv2

    ext = Path(target).suffix.lower() or ".png"
    if banded and ext == ".png" and png_banded_fits(image):
        _write_bytes(target, png_banded(image), umask)
        return
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if ext in (".jpg", ".jpeg") else []
    ok, buf = cv2.imencode(ext, image, params)
    if not ok:
        raise BrailleCheckError(f"{target}: cannot encode image")
    _write_bytes(target, buf.tobytes(), umask)


#: :func:`png_banded`'s bands (a fixed number, so that an image's bytes do not depend on the machine's cores)
PNG_BANDS = 4
#: images of fewer filtered bytes than this are deflated in one band (threads cost more than they save)
PNG_BAND_MIN_BYTES = 1 << 20


def png_banded_fits(image: np.ndarray) -> bool:
    """Whether :func:`png_banded` writes `image`: 8-bit, grey (H, W) or BGR (H, W, 3)."""
    return (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.size > 0
            and (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)))


def png_banded(image: np.ndarray, bands: int = PNG_BANDS) -> bytes:
    """A PNG of an 8-bit grey or BGR image whose deflate stream is made in `bands` bands of rows, each on a
    thread of its own (zlib holds no GIL while it deflates; issue #17: the 3 MP view's 2124 x 1587 overlay,
    10.1 MB of pixels, took OpenCV 0.12 s on one core, the last wall of every inspection). Each row is
    filtered by PNG's "up" filter, each band deflated at zlib's level 1 with the 32 KiB before it as its
    dictionary, and every band but the last ends on a sync flush (a byte boundary), so the bands are one
    deflate stream, as a parallel gzip makes it: the same pixels as OpenCV's PNG (its "sub" filter, level 1,
    run-length strategy), a file about a quarter smaller (2.7 against 3.7 MB on that overlay)."""
    import struct
    import zlib

    if not png_banded_fits(image):
        raise ValueError("png_banded: an 8-bit grey (H, W) or BGR (H, W, 3) image")
    h, w = image.shape[:2]
    if image.ndim == 3:
        import cv2

        rows = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_BGR2RGB).reshape(h, w * 3)
    else:
        rows = np.ascontiguousarray(image)
    stride = rows.shape[1] + 1
    filtered = np.empty((h, stride), np.uint8)
    filtered[:, 0] = 2  # "up": each byte less the one above it (the first row less zeros)
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])
    data = filtered.reshape(-1)
    n = max(1, min(bands, h, data.size // PNG_BAND_MIN_BYTES))
    cuts = [round(k * h / n) * stride for k in range(n + 1)]
    parts: list = [None] * n  # each band's deflated bytes, or what it raised

    def deflate(k: int) -> None:
        a, b = cuts[k], cuts[k + 1]
        try:
            window = {"zdict": data[max(0, a - 32768):a].tobytes()} if a else {}
            co = zlib.compressobj(1, zlib.DEFLATED, -15, zlib.DEF_MEM_LEVEL, zlib.Z_DEFAULT_STRATEGY, **window)
            parts[k] = co.compress(data[a:b]) + co.flush(zlib.Z_FINISH if k == n - 1 else zlib.Z_SYNC_FLUSH)
        except BaseException as exc:  # noqa: BLE001 - raised below, in the caller's thread
            parts[k] = exc

    threads = [threading.Thread(target=deflate, args=(k,), name=f"png-band-{k}", daemon=True) for k in range(1, n)]
    for t in threads:
        t.start()
    try:
        deflate(0)
        check = zlib.adler32(data)
    finally:
        for t in threads:
            t.join()
    for p in parts:
        if isinstance(p, BaseException):
            raise p

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(body, zlib.crc32(kind)))

    header = struct.pack(">IIBBBBB", w, h, 8, 2 if image.ndim == 3 else 0, 0, 0, 0)
    idat = b"\x78\x01" + b"".join(parts) + struct.pack(">I", check)  # zlib's header (32 KiB window, fastest)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")

"""The tests' synthetic renders, cached on disk (#17: the suite's time).

A render is the tests' input, not what they test (test_scenes and test_synth, which test the renderer,
render for themselves: :data:`UNCACHED_MODULES`). Every call of the renderer's entry points
(:data:`ENTRY_POINTS`) is looked up by its arguments in a folder keyed by the renderer's source (every
braillecheck module that synth, scenes and synth_lit import, read from disk) and the versions of the
libraries it renders with (numpy's random draws, OpenCV's blur and JPEG, scipy): the same call renders
once per session however many tests and workers make it (a file lock per call), and, in pytest's cache
folder (``.pytest_cache``, removed by ``pytest --cache-clear``), once until that source changes.

A call is rendered as it always was (never cached) when its arguments do not name it stably (an object
without a repr of its value, e.g. a progress callback), when a test has monkeypatched any module-level
name of the renderer's modules (test_worn, test_guards, test_soft_edges change the dots or the paper
before they render), or in a nested call (render_lit_camera's generate). A writer's files (generate,
render_scanner_sheet, render_lit_*) are rendered into the cache entry and copied into the caller's
folder; its return value and a Scene are pickled, and each hit gets its own unpickled copy (a test that
changes its scene changes nothing for the next). By default the cache lives for one session (a temporary
folder shared by the xdist workers, removed at the end: :func:`folder`); ``BRAILLECHECK_RENDER_CACHE=1``
keeps it across runs in pytest's cache (a whole suite's is about 1 GB; ``--cache-clear`` and
``-p no:cacheprovider`` then render everything); ``0`` renders everything (the old behaviour). A value is pickled and
compressed (zlib level 1: a 1600 x 1200 scene's 3.9 MB in 1.1 MB, 0.03 s to write, 0.01 s to read).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
import pickle
import shutil
import sys
import threading
import zlib
from pathlib import Path

#: (module, function, the index of its output folder argument or None for a pure function)
ENTRY_POINTS = (("braillecheck.scenes", "render_condition", None), ("braillecheck.synth", "generate", 0),
                ("braillecheck.synth", "render_scanner_sheet", 0), ("braillecheck.synth_lit", "render_lit_scanner", 0),
                ("braillecheck.synth_lit", "render_lit_camera", 0))
#: the tests of the renderer itself: their renders are what they check (determinism, the pixels)
UNCACHED_MODULES = ("test_scenes", "test_synth")
_ROOTS = ("braillecheck.synth", "braillecheck.scenes", "braillecheck.synth_lit")

_state = threading.local()
_CURRENT_MODULE = [""]  # the running test's module (set by conftest)
_DIR: list = []  # [the cache folder of this source and these libraries]
_SNAPSHOT: dict = {}  # module name -> {attribute: id} when installed: a monkeypatched renderer is not cached
_STATS = {"hit": 0, "miss": 0, "bypass": 0}


def _closure() -> list[Path]:
    """The source files the renderer's entry points run: of synth, scenes and synth_lit the functions
    and classes the entry points reach (by name, at any depth: scenes' evaluation helpers, which import
    the pipeline, are not the render's), and every braillecheck module those import, whole (with what
    it imports, in any function), sorted."""
    import braillecheck

    pkg = Path(braillecheck.__file__).parent

    def path_of(name: str) -> Path | None:
        for p in (pkg / (name.replace(".", "/") + ".py"), pkg / name.replace(".", "/") / "__init__.py"):
            if p.exists():
                return p
        return None

    def imports(node, name: str) -> list[tuple[str, list[str]]]:
        """(module, names) of the braillecheck imports in `node` (module `name`, relative to the package)."""
        base = name.rsplit(".", 1)[0] if "." in name or path_of(name).name != "__init__.py" else name
        base = "" if "." not in name and path_of(name).name != "__init__.py" else base
        out = []
        for n in ast.walk(node):
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    parts = base.split(".") if base else []
                    parts = parts[: len(parts) - (n.level - 1)] if n.level > 1 else parts
                    mod = ".".join([*parts, *([n.module] if n.module else [])])
                elif n.module and n.module.startswith("braillecheck"):
                    mod = n.module.partition(".")[2]
                else:
                    continue
                names = [a.name for a in n.names]
                subs = [f"{mod}.{a}".lstrip(".") for a in names if path_of(f"{mod}.{a}".lstrip("."))]
                out.extend([(mod, names)] if mod else [])
                out.extend((m, []) for m in subs)
            elif isinstance(n, ast.Import):
                out.extend((a.name.partition(".")[2], []) for a in n.names if a.name.startswith("braillecheck."))
        return out

    trees: dict = {}
    defs: dict = {}
    alias: dict = {}  # module -> {local name: module} (from . import synth as S)
    todo = [(m.split(".", 1)[1], f) for m, f, _ in ENTRY_POINTS]
    reached: set = set()

    def load(r: str) -> bool:
        """Parse module r once; its module-level statements (run on import) reached."""
        if r in trees:
            return True
        if path_of(r) is None:
            return False
        t = trees[r] = ast.parse(path_of(r).read_text())
        defs[r] = {n.name: n for n in t.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
        alias[r] = {}
        for n in t.body:
            if not isinstance(n, (ast.FunctionDef, ast.ClassDef)):
                visit(r, n)
        return True

    def visit(r: str, node) -> None:
        for mod, names in imports(node, r):
            load(mod)
            todo.extend((mod, x) for x in names)
            if isinstance(node, ast.ImportFrom) or not names:
                for n in ast.walk(node):
                    if isinstance(n, ast.ImportFrom) and n.level == 1 and not n.module:
                        alias[r].update({(a.asname or a.name): a.name for a in n.names})
        for x in ast.walk(node):
            if isinstance(x, ast.Name) and x.id in defs[r]:
                todo.append((r, x.id))
            elif isinstance(x, ast.Attribute) and isinstance(x.value, ast.Name) and x.value.id in alias[r]:
                todo.append((alias[r][x.value.id], x.attr))

    while todo:
        r, f = todo.pop()
        if (r, f) in reached or not load(r) or f not in defs[r]:
            continue
        reached.add((r, f))
        visit(r, defs[r][f])
    return sorted(path_of(n) for n in trees)


def source_key() -> str:
    """A hash of the renderer's source files and the libraries' versions it renders with (and, once,
    the renderer's module names in _NAMES)."""
    import cv2
    import numpy
    import scipy

    import braillecheck

    pkg = Path(braillecheck.__file__).parent
    h = hashlib.sha256(f"{sys.version_info[:3]} {numpy.__version__} {cv2.__version__} {scipy.__version__}".encode())
    h.update(Path(__file__).read_bytes())  # this file: how an entry is stored
    names = []
    for path in _closure():
        rel = path.relative_to(pkg).with_suffix("")
        h.update(str(rel).encode() + b"\0" + path.read_bytes())
        name = ".".join(("braillecheck", *rel.parts))
        names.append(name[: -len(".__init__")] if name.endswith(".__init__") else name)
    _NAMES[:] = names
    return h.hexdigest()[:16]


_NAMES: list = []  # the renderer's modules (the closure's), by name


def _modules() -> dict:
    import importlib

    return {name: importlib.import_module(name) for name in _NAMES}


def _patched() -> bool:
    """Whether a module-level name of the renderer's modules is not what it was at install (monkeypatched)."""
    for name, mod in _modules().items():
        now = vars(mod)
        snap = _SNAPSHOT.get(name, {})
        if len(now) != len(snap) or any(id(now.get(k, _patched)) != v for k, v in snap.items()):
            return True
    return False


def _key(func: str, args: tuple, kwargs: dict) -> str | None:
    text = repr((func, args, sorted(kwargs.items())))
    if " at 0x" in text or "<locals>" in text:  # no stable name: a function, an object without a value repr
        return None
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _cached(module: str, func: str, out_arg, orig):
    @functools.wraps(orig)
    def wrapper(*args, **kwargs):
        if (not _DIR or getattr(_state, "depth", 0) or _CURRENT_MODULE[0] in UNCACHED_MODULES
                or (out_arg is not None and len(args) <= out_arg) or _patched()):
            _STATS["bypass"] += 1
            _state.depth = getattr(_state, "depth", 0) + 1
            try:
                return orig(*args, **kwargs)
            finally:
                _state.depth -= 1
        outdir = Path(args[out_arg]) if out_arg is not None else None
        rest = args[:out_arg] + args[out_arg + 1:] if out_arg is not None else args
        key = _key(f"{module}.{func}", rest, kwargs)
        if key is None:
            _STATS["bypass"] += 1
            return orig(*args, **kwargs)
        from filelock import FileLock

        entry = _DIR[0] / key
        with FileLock(str(entry) + ".lock"):
            if not (entry / "value.pickle").exists():
                _STATS["miss"] += 1
                tmp = Path(str(entry) + ".tmp")
                shutil.rmtree(tmp, ignore_errors=True)
                tmp.mkdir(parents=True)
                _state.depth = getattr(_state, "depth", 0) + 1
                try:
                    value = orig(*((*args[:out_arg], tmp / "files", *args[out_arg + 1:]) if outdir else args), **kwargs)
                finally:
                    _state.depth -= 1
                data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
                (tmp / "value.pickle").write_bytes(zlib.compress(data, 1))
                tmp.replace(entry)
                if outdir is None:
                    return value
            else:
                _STATS["hit"] += 1
        if outdir is not None:
            shutil.copytree(entry / "files", outdir, dirs_exist_ok=True)
        return pickle.loads(zlib.decompress((entry / "value.pickle").read_bytes()))

    wrapper._render_cache_orig = orig
    return wrapper


def install(folder: Path) -> None:
    """Cache the renderer's entry points in `folder` / the source key (older keys' folders there removed)."""
    if _DIR:
        return
    key = source_key()
    folder.mkdir(parents=True, exist_ok=True)
    _DIR.append(folder / key)
    _DIR[0].mkdir(exist_ok=True)
    for old in folder.iterdir():  # an older source's renders: never read again
        if old.is_dir() and old.name != key and len(old.name) == 16:
            shutil.rmtree(old, ignore_errors=True)
    mods = _modules()
    for module, func, out_arg in ENTRY_POINTS:
        orig = getattr(mods[module], func)
        setattr(mods[module], func, _cached(module, func, out_arg, orig))
    _SNAPSHOT.update({name: {k: id(v) for k, v in vars(mod).items()} for name, mod in mods.items()})


def stats() -> dict:
    return dict(_STATS)


#: the session's cache folder, in the environment of the process that made it (inherited by the xdist workers and
#: the scene processes they start); _SESSION: [that folder] in the process that made it, which removes it at the end
SESSION_ENV = "BRAILLECHECK_RENDER_CACHE_SESSION"
_SESSION: list = []


def folder(config) -> Path | None:
    """The cache's folder. ``BRAILLECHECK_RENDER_CACHE=1``: in pytest's cache, kept across runs (None without
    the cacheprovider plugin, and under ``--cache-clear``: every xdist worker clears the cache as it starts, one
    could remove what another is writing). ``=0``: None (every call renders). Unset (the default, CI's): a folder
    of this session's own, made by pytest's first process (the xdist controller, or the one process of
    ``-n 0``), shared by its workers and removed by :func:`session_end`: a render two tests or two workers make
    is rendered once, and nothing is kept after the run."""
    mode = os.environ.get("BRAILLECHECK_RENDER_CACHE", "")
    if mode == "0":
        return None
    if mode == "1":
        cache = getattr(config, "cache", None)
        if cache is None or config.getoption("cacheclear", False):
            return None
        return Path(cache.mkdir("braillecheck_renders"))
    if not os.environ.get(SESSION_ENV):
        import tempfile

        _SESSION.append(Path(tempfile.mkdtemp(prefix="braillecheck-renders-")))
        os.environ[SESSION_ENV] = str(_SESSION[0])
    return Path(os.environ[SESSION_ENV])


def session_end() -> None:
    """Remove the session's cache folder, in the process that made it (after its workers have ended)."""
    for path in _SESSION:
        shutil.rmtree(path, ignore_errors=True)
        if os.environ.get(SESSION_ENV) == str(path):
            del os.environ[SESSION_ENV]
    _SESSION.clear()

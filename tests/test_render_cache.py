"""tests/render_cache.py: a cached render is the render (the pixels, the truth, the files), each hit a copy
of its own, and a renderer a test has monkeypatched is never served from the cache."""

from __future__ import annotations

import filecmp

import numpy as np
import render_cache as RC

from braillecheck import scenes as SC
from braillecheck import synth as S

SMALL = SC.NOMINAL.replace(width_px=320, height_px=240)


def _original(module, name):
    f = getattr(module, name)
    return getattr(f, "_render_cache_orig", f)


def _cache_in(tmp_path, monkeypatch):
    """The cache's state as install() leaves it, in tmp_path (whether or not this session installed it)."""
    monkeypatch.setattr(RC, "_DIR", [tmp_path / "renders"])
    (tmp_path / "renders").mkdir()
    if not RC._NAMES:
        RC.source_key()
    monkeypatch.setattr(RC, "_SNAPSHOT", {n: {k: id(v) for k, v in vars(m).items()} for n, m in RC._modules().items()})
    monkeypatch.setattr(RC, "_CURRENT_MODULE", [""])
    monkeypatch.setattr(RC, "_STATS", {"hit": 0, "miss": 0, "bypass": 0})


def test_a_cached_render_is_the_render_and_each_hit_its_own_copy(tmp_path, monkeypatch):
    _cache_in(tmp_path, monkeypatch)
    orig = _original(SC, "render_condition")
    render = RC._cached("braillecheck.scenes", "render_condition", None, orig)
    want = orig(SMALL, seed=4)
    first, second = render(SMALL, seed=4), render(SMALL, seed=4)
    assert RC.stats() == {"hit": 1, "miss": 1, "bypass": 0}
    for got in (first, second):
        assert np.array_equal(got.image, want.image) and np.array_equal(got.paper_mask, want.paper_mask)
        assert got.truth == want.truth and got.condition == want.condition
    second.image[:] = 0  # a test that changes its scene changes nothing for the next
    assert np.array_equal(render(SMALL, seed=4).image, want.image)
    assert not np.array_equal(render(SMALL, seed=5).image, want.image)  # another seed, another render


def test_a_cached_writer_writes_the_same_files_and_truth(tmp_path, monkeypatch):
    _cache_in(tmp_path, monkeypatch)
    orig = _original(S, "render_scanner_sheet")
    render = RC._cached("braillecheck.synth", "render_scanner_sheet", 0, orig)
    spec = S.SheetSpec(pages_text=",AB\n#CD\n")
    want = orig(tmp_path / "plain", "x", spec, dpi=100, seed=3)
    for out in ("a", "b"):
        assert render(tmp_path / out, "x", spec, dpi=100, seed=3) == want
        same = filecmp.dircmp(tmp_path / "plain", tmp_path / out)
        names = [sorted(p.name for p in (tmp_path / d).iterdir()) for d in (out, "plain")]
        assert names[0] == names[1]
        assert not same.diff_files and not same.left_only and not same.right_only
    assert RC.stats() == {"hit": 1, "miss": 1, "bypass": 0}


def test_a_monkeypatched_renderer_is_rendered_not_served_from_the_cache(tmp_path, monkeypatch):
    _cache_in(tmp_path, monkeypatch)
    orig = _original(SC, "render_condition")
    render = RC._cached("braillecheck.scenes", "render_condition", None, orig)
    plain = render(SMALL, seed=4)
    monkeypatch.setattr(SC, "PAPER_SIZE_MM", (60.0, 40.0))  # as test_guards and test_sheet_marks do
    small_paper = render(SMALL, seed=4)
    assert RC.stats()["bypass"] == 1 and small_paper.truth["paper_share"] < plain.truth["paper_share"]


def test_the_key_covers_the_renderer_and_not_the_pipeline():
    """The renders are keyed by the source the renderer runs (synth, scenes, synth_lit and what they
    import), not by the inspection's modules (other builders' changes there keep the renders)."""
    RC.source_key()
    want = {"braillecheck.synth", "braillecheck.scenes", "braillecheck.synth_lit", "braillecheck.braille"}
    assert want <= set(RC._NAMES)
    assert "braillecheck.pipeline" not in RC._NAMES and not any(n.startswith("braillecheck.dots") for n in RC._NAMES)


def test_by_default_the_cache_lives_for_one_session_and_its_workers(tmp_path, monkeypatch):
    """Unset BRAILLECHECK_RENDER_CACHE: the first process makes a folder of the session's own and names it in its
    environment (which its xdist workers and scene processes inherit: they use it, and make none), and removes it
    at the end; 0 turns the cache off; 1 is pytest's cache, kept across runs."""
    import os
    from types import SimpleNamespace

    monkeypatch.delenv("BRAILLECHECK_RENDER_CACHE", raising=False)
    monkeypatch.delenv(RC.SESSION_ENV, raising=False)
    monkeypatch.setattr(RC, "_SESSION", [])
    config = SimpleNamespace(cache=None, getoption=lambda *a: False)
    made = RC.folder(config)
    assert made.is_dir() and os.environ[RC.SESSION_ENV] == str(made) and RC._SESSION == [made]
    (made / "entry").mkdir()
    monkeypatch.setattr(RC, "_SESSION", [])  # a worker: the controller's folder, none of its own
    assert RC.folder(config) == made and RC._SESSION == []
    RC.session_end()  # the worker ends: the folder stays for the others
    assert made.is_dir()
    monkeypatch.setattr(RC, "_SESSION", [made])
    RC.session_end()  # the controller ends: removed, and no longer named
    assert not made.exists() and RC.SESSION_ENV not in os.environ
    monkeypatch.setenv("BRAILLECHECK_RENDER_CACHE", "0")
    assert RC.folder(config) is None
    monkeypatch.setenv("BRAILLECHECK_RENDER_CACHE", "1")
    assert RC.folder(config) is None  # (no cacheprovider: -p no:cacheprovider)
    cache = SimpleNamespace(mkdir=lambda name: tmp_path / name)
    assert RC.folder(SimpleNamespace(cache=cache, getoption=lambda *a: False)) == tmp_path / "braillecheck_renders"

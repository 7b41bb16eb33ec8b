"""The suite's own machinery (tests/conftest.py): what it prerenders at the session's start."""

import conftest


def test_only_the_scene_fixtures_camera_presets_are_prerendered():
    # a test's own parametrized argument named `scene` (test_pages: "dark_lid", "spread") is no camera preset: the
    # second xdist worker started a process rendering "dark_lid" (which failed), and the wide scene was left to the
    # first test needing it, rendered in that test's process
    assert conftest._NEEDED <= set(conftest.PRESETS), conftest._NEEDED

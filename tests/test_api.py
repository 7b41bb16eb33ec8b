"""The public Python API: its names, and the README's example run as written."""

import json
import re
from pathlib import Path

import pytest

import braillecheck as bc

README = Path(__file__).resolve().parents[1] / "README.md"


def test_public_names_resolve_and_are_documented():
    import inspect

    for name in bc.__all__:
        obj = getattr(bc, name)
        if inspect.isfunction(obj):
            assert obj.__doc__ and "Parameters" in obj.__doc__, name
        elif inspect.isclass(obj):
            assert obj.__doc__ and obj.__doc__ != type.__doc__, name
    with pytest.raises(AttributeError):
        bc.no_such_name  # noqa: B018


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    section = README.read_text().split("## Python API", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    found, rendered, violations = map(int, re.search(r"(\d+) dots \((\d+) rendered\), (\d+) violations", out).groups())
    assert found == rendered and violations == 0, out
    assert {"dots.csv", "measurements.csv", "violations.csv", "summary.json"} <= {
        p.name for p in (tmp_path / "api-demo" / "out").iterdir()}
    summary = json.loads((tmp_path / "api-demo" / "out" / "summary.json").read_text())
    times_s = summary["timings_s"]
    # the total covers every stage, the grouping into findings included
    stages_s = sum(v for k, v in times_s.items() if k != "total")
    assert "findings" in times_s and times_s["total"] >= stages_s - 1e-3, times_s


def test_a_given_light_is_in_the_input_images_frame_whatever_the_rectified_frame():
    """--light names a side of the photo. With --px-per-mm auto the dots are found on the upright
    sheet: a photo turned by 90 deg, lit from its right, read with light='right' (before: 37 dots,
    18 violations, silently); and a given light the dots contradict is said, not only noted."""
    import cv2

    from braillecheck.options import DotOptions

    root = Path(__file__).resolve().parents[1]
    img = cv2.imread(str(root / "sample_data" / "sheet-clean.jpg"), cv2.IMREAD_GRAYSCALE)
    turned = cv2.rotate(img, cv2.ROTATE_90_CLOCKWISE) / 255.0
    res = bc.Inspector(px_per_mm="auto", dot_options=DotOptions(light="right")).inspect(turned)
    assert len(res.dots) == 362 and len(res.violations) == 0, res.summary["detection"]["light"]
    res = bc.Inspector(px_per_mm=10, dot_options=DotOptions(light="top")).inspect(turned)
    assert any("was given as top" in w for w in res.summary["detection"]["warnings"]), res.summary["detection"]


def test_an_image_given_as_an_array_is_read_as_its_file_would_be():
    """A colour array (cv2.imread's) raised a bare ValueError in the sheet finder; the API takes grey and
    colour arrays, 8- and 16-bit or float, as read_gray takes files, and refuses other shapes in one line."""
    import cv2
    import numpy as np

    from braillecheck.errors import BrailleCheckError
    from braillecheck.fileio import gray_of_array, read_gray

    path = Path(__file__).parents[1] / "sample_data" / "sheet-clean.jpg"
    grey = read_gray(path)
    colour = cv2.imread(str(path))
    for given in (colour, cv2.cvtColor(colour, cv2.COLOR_BGR2BGRA), colour.astype(np.uint16) * 257,
                  colour.astype(np.float64) / 255):
        assert np.abs(gray_of_array(given) - grey).max() < 2.5e-3, given.dtype
    with pytest.raises(BrailleCheckError, match=r"an array of shape \(4, 5, 2\)"):
        gray_of_array(np.zeros((4, 5, 2)))
    # (a review: strings raised a bare ValueError, NaN gave numpy's warnings and then "no sheet")
    with pytest.raises(BrailleCheckError, match="an array of object values"):
        gray_of_array(np.array([["a"] * 50] * 50, object))
    with pytest.raises(BrailleCheckError, match="2 of its 2500 values are not finite"):
        gray_of_array(np.where(np.eye(50, dtype=bool) & (np.arange(50) < 2), np.nan, 0.5))

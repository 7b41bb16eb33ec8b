"""Options are parsed once into typed values; errors name the library's parameters, the CLI its flags."""

import pickle

import pytest

from braillecheck.cli import as_flags
from braillecheck.errors import BrailleCheckError
from braillecheck.options import (
    Detector,
    DotOptions,
    DotSettings,
    InspectSettings,
    Light,
    Mode,
    Orientation,
    Side,
    Threshold,
)
from braillecheck.pipeline import Inspector


def test_values_parse():
    assert Light.parse("top").named_direction == (0.0, -1.0)
    assert Light.parse("-12.5") == Light("angle", -12.5)
    assert Threshold.parse("0.45") == Threshold("fixed", 0.45) and Threshold.parse("adaptive").method == "adaptive"
    assert Orientation.parse("270").quarter_turns == 3 and Orientation.parse("auto").is_auto
    assert Side.parse("both", "side").sides() == ("recto", "verso")
    s = DotSettings.parse(DotOptions(mode="ink", detector="threshold"))
    assert s.mode is Mode.INK and s.detector is Detector.THRESHOLD and f"{s.mode}" == "ink"


@pytest.mark.parametrize("kwargs, param", [
    ({"light": "sideways"}, "light"), ({"detector": "thresh"}, "detector"), ({"threshold": "1.5"}, "threshold"),
    ({"threshold": "mean"}, "threshold"), ({"mode": "paper"}, "mode"), ({"min_dot_mm": 0}, "min_dot_mm"),
    ({"mode": "ink", "detector": "matched"}, "detector"), ({"centre": "middle"}, "centre"),
])
def test_a_bad_dot_option_is_an_error_naming_its_parameter(kwargs, param):
    # an unknown detector used to take the threshold path silently
    with pytest.raises(BrailleCheckError) as exc:
        Inspector(dpi=200, dot_options=DotOptions(**kwargs))
    assert exc.value.param == param and param in str(exc.value) and "--" not in str(exc.value)


@pytest.mark.parametrize("kwargs, param", [({"side": "front"}, "side"), ({"orientation": "45"}, "orientation"),
                                           ({"dpi": -1}, "dpi"), ({"px_per_mm": 0}, "px_per_mm"),
                                           # (a review: a bare TypeError, and an error without its parameter
                                           # worded as the command line's flag)
                                           ({"dpi": "two hundred"}, "dpi"), ({"dpi": [200]}, "dpi"),
                                           ({"px_per_mm": "abc"}, "px_per_mm")])
def test_bad_inspector_settings_name_their_parameter(kwargs, param):
    scale = {} if "dpi" in kwargs or "px_per_mm" in kwargs else {"dpi": 200}
    with pytest.raises(BrailleCheckError) as exc:
        Inspector(**scale, **kwargs)
    assert exc.value.param == param and "--" not in str(exc.value)


def test_a_scale_given_as_text_is_read_as_the_command_line_reads_it():
    assert Inspector(dpi="200").px_per_mm == pytest.approx(200 / 25.4)
    assert Inspector(px_per_mm="7.5").px_per_mm == pytest.approx(7.5)


def test_inspector_leaves_the_callers_options_alone():
    opts = DotOptions(light="top")
    ins = Inspector(dpi=200, standard="nls-800", dot_options=opts)
    assert opts == DotOptions(light="top")  # nominal diameter 1.45 as given
    assert ins.dot_options.nominal_diameter_mm == pytest.approx(1.44) and ins.dot_settings.light == Light("top")


def test_settings_pickle_for_worker_processes():
    s = InspectSettings(dpi=200.0, dot_options=DotOptions(light="left"), side=Side.BOTH,
                        orientation=Orientation.parse("90"))
    t = pickle.loads(pickle.dumps(s))
    assert t == s and t.inspector().orientation.quarter_turns == 1


def test_cli_writes_parameters_as_flags():
    assert as_flags("light='sideways': use auto") == "--light sideways: use auto"
    assert as_flags("use detector='threshold' (or 'auto')") == "use --detector threshold (or 'auto')"
    assert as_flags("give the scale: calibration=camera.yaml, dpi=N or px_per_mm=N") == \
        "give the scale: --calibration camera.yaml, --dpi N or --px-per-mm N"
    assert as_flags("board='9': expected COLSxROWS") == "--board 9: expected COLSxROWS"

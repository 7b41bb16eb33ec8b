"""The inspection's settings, parsed once into typed values.

Strings from a user (``light="top"``, ``threshold="0.45"``, ``orientation="90"``...) are turned
into the values below in one place, here, when an :class:`~braillecheck.pipeline.Inspector` is
made (or :func:`~braillecheck.dots.detect_dots` is called with plain :class:`DotOptions`); the
stages receive only parsed values. An invalid value raises :class:`BrailleCheckError` naming the
library's parameter (``light='sideways'``); the CLI translates parameter names into its flags.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from enum import Enum

from .errors import BrailleCheckError

#: unit vectors (image x to the right, y down) pointing towards a light on each side of the image
LIGHT_DIRECTIONS = {"top": (0.0, -1.0), "bottom": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}


def bad_value(param: str, value, problem: str) -> BrailleCheckError:
    """The error for an invalid parameter: ``param='value': problem``, with `param` kept on it."""
    shown = f"{value:g}" if isinstance(value, float) else repr(value)  # 10, not 10.0, as the user typed it
    return BrailleCheckError(f"{param}={shown}: {problem}", param=param)


def parse_scale(calibration, px_per_mm, dpi) -> tuple[bool, float | None, tuple]:
    """Check the scale options as given: one of a calibration, `px_per_mm` (a number or ``"auto"``) and `dpi`.

    Returns ``(auto_scale, px_per_mm, scale_given)``: whether the scale is to be read from the sheet, the
    scale in px/mm (None for a calibration or ``auto``) and the option that gave it with its value as
    given (for the messages about it). Bad values raise BrailleCheckError naming the parameter; this
    runs before the pipeline's modules are loaded, so a mistyped scale fails at once.
    """
    auto_scale = isinstance(px_per_mm, str) and px_per_mm.strip().lower() == "auto"
    if isinstance(px_per_mm, str) and not auto_scale:
        try:
            px_per_mm = float(px_per_mm)
        except ValueError:
            raise bad_value("px_per_mm", px_per_mm, "a number, or auto") from None
    for name, value in (("dpi", dpi), ("px_per_mm", None if auto_scale else px_per_mm)):
        if isinstance(value, str):  # the library's callers may pass "200", as a command line does
            try:
                value = float(value)
            except ValueError:
                raise bad_value(name, value, "must be a positive number") from None
        elif value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
            raise bad_value(name, value, "must be a positive number")
        if name == "dpi":
            dpi = value
        else:
            px_per_mm = "auto" if auto_scale else value
    given = sum(x is not None for x in (calibration, px_per_mm, dpi))
    if given == 0:
        raise BrailleCheckError("give the scale: calibration=camera.yaml, dpi=N or px_per_mm=N "
                                "(px_per_mm=auto for an uncalibrated photo: reads the sheet, absolute sizes "
                                "not measured)",
                                param="calibration")
    if given > 1:
        raise BrailleCheckError("give only one of calibration=, dpi= and px_per_mm=", param="calibration")
    if dpi is not None:
        if not (dpi > 0 and math.isfinite(dpi)):
            raise bad_value("dpi", dpi, "must be a positive number")
        px_per_mm = dpi / 25.4
    if px_per_mm is not None and not auto_scale and not (px_per_mm > 0 and math.isfinite(px_per_mm)):
        raise bad_value("px_per_mm", px_per_mm, "must be a positive number")
    scale_given = ("dpi", dpi) if dpi is not None else ("px_per_mm", "auto" if auto_scale else px_per_mm)
    return auto_scale, (None if auto_scale else px_per_mm), scale_given


class _Choice(str, Enum):
    """A string choice; str() and format() give the plain value."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @classmethod
    def parse(cls, value, param: str):
        """The member named by `value` (a member or its string), else an error naming `param`."""
        try:
            return cls(value)
        except ValueError:
            names = [m.value for m in cls]
            raise bad_value(param, value, f"use {', '.join(names[:-1])} or {names[-1]}") from None


class Mode(_Choice):
    """What the dots are: found automatically, embossed (bumps and pits) or printed ink."""

    AUTO = "auto"
    EMBOSSED = "embossed"
    INK = "ink"


class Detector(_Choice):
    """How candidates are found: by the light-and-shadow matched filter or by thresholding."""

    AUTO = "auto"
    MATCHED = "matched"
    THRESHOLD = "threshold"


class Side(_Choice):
    """Which face's dots are measured: this side's bumps, the other side's pits, or both."""

    RECTO = "recto"
    VERSO = "verso"
    BOTH = "both"

    def sides(self) -> tuple[str, ...]:
        """The faces inspected, as the detector's side labels."""
        return ("recto", "verso") if self is Side.BOTH else (self.value,)


@dataclass(frozen=True)
class Light:
    """The light's direction: found from the image (auto), a named side of the image
    (sign and rough axis; the axis is measured within 20 deg of it), or an exact angle.

    Attributes
    ----------
    name : str
        ``auto``, ``top``, ``bottom``, ``left``, ``right`` or ``angle``.
    angle_deg : float or None
        For ``angle``: degrees, image x to the right, y down.
    """

    name: str = "auto"
    angle_deg: float | None = None
    #: the 2x2 linear map (row-major) that turns a direction in the input image into one in the
    #: image the dots are found on (a rectified or warped image may be turned, even mirrored,
    #: against the photo); None: the same frame. The light stays as given, in the input image.
    to_rect: tuple[float, float, float, float] | None = None

    @classmethod
    def parse(cls, value) -> Light:
        if isinstance(value, Light):
            return value
        text = str(value).strip()
        if text in ("auto", *LIGHT_DIRECTIONS):
            return cls(text)
        try:
            angle = float(text)
        except ValueError:
            raise bad_value("light", value, "use auto, top, bottom, left, right or an angle in degrees") from None
        if not math.isfinite(angle):
            raise bad_value("light", value, "an angle in degrees must be finite")
        return cls("angle", angle)

    @property
    def is_auto(self) -> bool:
        return self.name == "auto"

    @property
    def named_direction(self) -> tuple[float, float] | None:
        """Unit vector towards a named side (image x, y), or None."""
        return LIGHT_DIRECTIONS.get(self.name)

    def rect_direction(self) -> tuple[float, float] | None:
        """Unit vector towards the given light in the frame the dots are found in (see `to_rect`):
        a named side's or an angle's; None for auto."""
        if self.name == "angle":
            a = math.radians(self.angle_deg)
            v = (math.cos(a), math.sin(a))
        else:
            v = self.named_direction
        if v is None or self.to_rect is None:
            return v
        m = self.to_rect
        x, y = m[0] * v[0] + m[1] * v[1], m[2] * v[0] + m[3] * v[1]
        n = math.hypot(x, y)
        return (x / n, y / n) if n > 0 else v

    def image_angle_deg(self, unit) -> float:
        """The angle (deg, as an angle of ``light`` takes it: image x right, y down) in the input image
        of a direction `unit` in the frame the dots are found in (the inverse of `to_rect`)."""
        x, y = float(unit[0]), float(unit[1])
        if self.to_rect is not None:
            a, b, c, d = self.to_rect
            det = a * d - b * c
            if det != 0:
                x, y = (d * x - b * y) / det, (-c * x + a * y) / det
        return math.degrees(math.atan2(y, x))

    def __str__(self) -> str:
        return f"{self.angle_deg:g}" if self.name == "angle" else self.name


@dataclass(frozen=True)
class Threshold:
    """The threshold detector's method: Otsu, adaptive, or a fixed grey level in (0, 1)."""

    method: str = "otsu"  # otsu | adaptive | fixed
    level: float | None = None

    @classmethod
    def parse(cls, value) -> Threshold:
        if isinstance(value, Threshold):
            return value
        text = str(value).strip()
        if text in ("otsu", "adaptive"):
            return cls(text)
        try:
            level = float(text)
        except ValueError:
            raise bad_value("threshold", value, "use otsu, adaptive or a number between 0 and 1") from None
        if not 0 < level < 1:
            raise bad_value("threshold", value, "a fixed threshold is a grey level between 0 and 1")
        return cls("fixed", level)


@dataclass(frozen=True)
class Orientation:
    """How the sheet lies: found from the dots (None) or a given number of quarter turns (0-3)."""

    quarter_turns: int | None = None

    @classmethod
    def parse(cls, value) -> Orientation:
        if isinstance(value, Orientation):
            return value
        text = str(value).strip()
        if text == "auto":
            return cls(None)
        if text not in ("0", "90", "180", "270"):
            raise bad_value("orientation", value, "use auto, 0, 90, 180 or 270")
        return cls(int(text) // 90)

    @property
    def is_auto(self) -> bool:
        return self.quarter_turns is None


#: the highest min_strength (a share of the sheet's typical dot, 1 being its median dot): above it a sound sheet's own
#: dots fall under it (session 24, benchmarks/README.md: the nominal camera scene and a 200 dpi scan read all 362
#: dots up to 0.9, 17 and 29 of them left to the weak-site pass at 0.95; at 0.99 they read 205 and 217, at 1 163
#: and 165)
MAX_MIN_STRENGTH = 0.9
MIN_STRENGTH_RANGE = (f"out of its range, above 0 and at most {MAX_MIN_STRENGTH:g} (a share of the sheet's typical "
                      f"dot, 1 its median dot: above {MAX_MIN_STRENGTH:g} a sound sheet's own dots are dropped, half "
                      "of them at 1; the default is 0.4)")


@dataclass
class DotOptions:
    """How dots are detected, as a user gives it (strings); parsed into :class:`DotSettings`.

    Attributes
    ----------
    mode : str
        ``auto``, ``embossed`` or ``ink``.
    detector : str
        ``auto`` (matched for embossed dots, threshold for ink), ``matched`` or ``threshold``.
    threshold : str or None
        The threshold detector's ``otsu``, ``adaptive`` or a fixed grey level in (0, 1); None (the default):
        ``otsu``, not given (a value given, ``otsu`` too, is said where the sheet's detector does not use it).
    min_dot_mm : float
        Smallest dot diameter considered a dot, mm.
    nominal_diameter_mm : float
        Nominal dot diameter, mm (an Inspector sets it from its profile).
    min_pitch_mm : float
        Two dots are never closer than this, mm.
    light : str
        ``auto``, ``top``, ``bottom``, ``left``, ``right`` or an angle in degrees (image x to the
        right, y down).
    weighted_centroid : bool
        Threshold detector: centroids weighted by the dot-ness.
    centre : str
        ``peak`` or ``circle``: how a matched dot's centre is measured.
    min_strength : float
        Matched detector: a dot answers at least this share of the sheet's typical dot.
    """

    mode: str = "auto"
    detector: str = "auto"
    threshold: str | None = None
    min_dot_mm: float = 0.5
    nominal_diameter_mm: float = 1.45
    min_pitch_mm: float = 2.0
    light: str = "auto"
    weighted_centroid: bool = False
    centre: str = "peak"
    min_strength: float = 0.4


class CentreMethod(_Choice):
    """How a matched dot's centre is measured: the template peak (with the sheet's median offset
    to the base circles) or the base circle itself."""

    PEAK = "peak"
    CIRCLE = "circle"


@dataclass(frozen=True)
class DotSettings:
    """Parsed, validated :class:`DotOptions` (see there for the meaning)."""

    mode: Mode
    detector: Detector
    threshold: Threshold
    light: Light
    centre: CentreMethod
    min_dot_mm: float
    nominal_diameter_mm: float
    min_pitch_mm: float
    weighted_centroid: bool
    min_strength: float
    #: (N, 2) rectified pixels of the lattice's empty sites where a weak candidate stood out of the noise
    #: (:mod:`braillecheck.worn`): a candidate there is kept down to the joint fit's floor (None: none)
    weak_sites_px: object = None

    @classmethod
    def parse(cls, opts: DotOptions | DotSettings | None) -> DotSettings:
        """Settings from a DotOptions (None: the defaults; a DotSettings is returned as is)."""
        if isinstance(opts, DotSettings):
            return opts
        opts = opts if opts is not None else DotOptions()
        mode = Mode.parse(opts.mode, "mode")
        detector = Detector.parse(opts.detector, "detector")
        if detector is Detector.MATCHED and mode is Mode.INK:
            raise BrailleCheckError("the matched detector finds embossed dots by their highlight and shadow; "
                                    "ink dots have neither: use detector='threshold' (or 'auto')", param="detector")
        for name in ("min_dot_mm", "nominal_diameter_mm", "min_pitch_mm"):
            value = getattr(opts, name)
            if not (value > 0 and math.isfinite(value)):
                raise bad_value(name, value, "must be a positive, finite number of mm")
        if not 0 < opts.min_strength <= MAX_MIN_STRENGTH:
            raise bad_value("min_strength", opts.min_strength, MIN_STRENGTH_RANGE)
        return cls(mode=mode, detector=detector, threshold=Threshold.parse(
            "otsu" if opts.threshold is None else opts.threshold),
                   light=Light.parse(opts.light), centre=CentreMethod.parse(opts.centre, "centre"),
                   min_dot_mm=float(opts.min_dot_mm), nominal_diameter_mm=float(opts.nominal_diameter_mm),
                   min_pitch_mm=float(opts.min_pitch_mm), weighted_centroid=bool(opts.weighted_centroid),
                   min_strength=float(opts.min_strength))


@dataclass(frozen=True)
class InspectSettings:
    """What an :class:`~braillecheck.pipeline.Inspector` is made from, as one picklable value.

    The CLI builds it from its flags and hands it to :func:`~braillecheck.batch.run_batch`, which
    makes one Inspector per process from it (:meth:`inspector`). The fields are the Inspector's
    keyword arguments (see there); paths are strings so that the value pickles to worker processes.
    """

    calibration: str | None = None
    dpi: float | None = None
    px_per_mm: float | None = None
    standard: str = "marburg-medium"
    dot_options: DotOptions | None = None
    side: Side = Side.RECTO
    expect: str | None = None
    page: int = 1
    orientation: Orientation = Orientation()
    #: the words of the messages written (summary.json, batch.json): ``library`` (``light=top``) or ``cli``
    #: (``--light top``, as the command line that made the settings names it)
    messages: str = "library"

    def inspector(self):
        """A new Inspector with these settings (validates them: BrailleCheckError naming the parameter)."""
        from .pipeline import Inspector

        return Inspector(**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "messages"})

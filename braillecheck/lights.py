"""Light directions for photometric stereo: parsing ``--lights`` into unit vectors.

A light is given as ``DIRECTION[:ELEVATION_DEG]``. DIRECTION is where the light comes
from, as ``--light`` means it: ``top``, ``bottom``, ``left``, ``right`` or an azimuth in
degrees in the ``--light ANGLE`` convention (image x to the right, y down; the vector
(cos a, sin a) points towards the light: right = 0, bottom = 90, left = 180, top = 270
or -90). For a camera the image is the rectified sheet (the plane frame of the
calibration's reference view); for scans it is the first scan, to which the others are
registered. ELEVATION_DEG is the light's angle above the sheet's plane
(DEFAULT_ELEVATION_DEG when left out).

The unit vector towards the light is (cos e cos a, cos e sin a, sin e) in the frame
x right, y down, z out of the sheet towards the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import BrailleCheckError

#: Elevation above the sheet when an entry gives none: a raking light that casts clear
#: shading on 0.1-0.9 mm dots without shadowing most of a tall dot's far side.
DEFAULT_ELEVATION_DEG = 35.0

NAMED_AZIMUTH_DEG = {"right": 0.0, "bottom": 90.0, "left": 180.0, "top": 270.0}


@dataclass(frozen=True)
class Light:
    """One distant light: azimuth in the image plane and elevation above the sheet, degrees."""

    azimuth_deg: float
    elevation_deg: float
    label: str = ""

    @property
    def vector(self) -> np.ndarray:
        """Unit vector towards the light (x right, y down, z up out of the sheet)."""
        a, e = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])

    @property
    def direction_xy(self) -> np.ndarray:
        """Unit vector in the image plane towards the light."""
        a = math.radians(self.azimuth_deg)
        return np.array([math.cos(a), math.sin(a)])

    @property
    def detector_light(self) -> str:
        """The light as DotOptions.light takes it (an angle in degrees)."""
        return f"{self.azimuth_deg:g}"

    def as_dict(self) -> dict:
        return {"label": self.label, "azimuth_deg": self.azimuth_deg, "elevation_deg": self.elevation_deg,
                "vector": [round(float(v), 6) for v in self.vector]}


def parse_light(entry: str) -> Light:
    """'top', 'left:30', '45:20' -> Light. Raises BrailleCheckError on anything else."""
    text = entry.strip()
    if not text:
        raise BrailleCheckError("--lights: an empty entry; give DIRECTION[:ELEVATION_DEG] per image, e.g. top:35")
    direction, sep, elev = text.partition(":")
    direction = direction.strip().lower()
    if direction in NAMED_AZIMUTH_DEG:
        az = NAMED_AZIMUTH_DEG[direction]
    else:
        try:
            az = float(direction)
        except ValueError:
            raise BrailleCheckError(f"--lights '{entry}': direction must be top, bottom, left, right or an angle "
                                    "in degrees") from None
        if not math.isfinite(az):
            raise BrailleCheckError(f"--lights '{entry}': the angle must be finite")
        az = az % 360.0
    el = DEFAULT_ELEVATION_DEG
    if sep:
        try:
            el = float(elev)
        except ValueError:
            raise BrailleCheckError(f"--lights '{entry}': elevation '{elev}' is not a number of degrees") from None
        if not 3.0 <= el <= 89.0:
            raise BrailleCheckError(f"--lights '{entry}': elevation {el:g} deg is outside 3-89 deg above the sheet")
    return Light(az, el, text)


def parse_lights(spec: str | list[str]) -> list[Light]:
    """'top:35,left:35,bottom:35,right:35' (or a list of entries) -> [Light, ...]."""
    entries = spec.split(",") if isinstance(spec, str) else [e for s in spec for e in s.split(",")]
    lights = [parse_light(e) for e in entries]
    if len(lights) < 2:
        raise BrailleCheckError("--lights: photometric stereo needs at least 2 lights (one entry per image)")
    dirs = np.array([lt.direction_xy for lt in lights])
    # two lights from the same azimuth see the same slope component only: say so before any work
    if len(lights) >= 2 and np.linalg.matrix_rank(dirs, tol=0.2) < 2:
        raise BrailleCheckError("--lights: all lights come from one axis; their images only measure the slope "
                                "along it. Add a light from a side at 90 deg to the others")
    return lights


def light_matrix(lights: list[Light]) -> np.ndarray:
    """(N, 3) unit vectors towards the lights."""
    return np.array([lt.vector for lt in lights])

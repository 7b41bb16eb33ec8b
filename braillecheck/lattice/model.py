"""The lattice's data: the fitted ideal lattice and the search ranges it is fitted within."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import from_frame, to_frame


@dataclass
class LatticeFit:
    """The fitted ideal braille lattice of a sheet, on the plane (mm).

    Attributes
    ----------
    origin_mm : numpy.ndarray
        Plane position of dot 1, cell 0, line 0.
    rotation_deg : float
        Direction of the lines on the plane.
    dot_pitch_h_mm, dot_pitch_v_mm, cell_pitch_mm, line_pitch_mm : float
        The pitches: dot across and down within a cell, cell along a line, line down the page.
    n_lines, n_cells : int
        Lines and cells per line spanned.
    unassigned : int
        Detections not placed on a lattice site.
    quality : float
        Share of dots within 0.3 mm of their row and of their cell column.
    undetermined : list of str
        Pitches no pair of dots spans (one line, cell, column or row).
    model : str
        The map of the bent lattice the deviations are measured from (:mod:`.bend`).
    lines : list of dict
        Per line: offset, pitch to the next line, skew and bow, mm (:func:`.bend.line_geometry`).
    """

    origin_mm: np.ndarray
    rotation_deg: float
    dot_pitch_h_mm: float
    dot_pitch_v_mm: float
    cell_pitch_mm: float
    line_pitch_mm: float
    n_lines: int
    n_cells: int
    unassigned: int = 0
    quality: float = 0.0
    undetermined: list = None
    model: str = "similarity"
    lines: list = None
    #: the seed's rotation (rad) and pitches the fit's last stages started from (:func:`.fit.refit_lattice`)
    basis: tuple = field(default=None, repr=False, compare=False)

    def ideal(self, line, cell, dot) -> np.ndarray:
        """Plane positions (mm) of lattice sites (line, cell 0-based; dot 1-6)."""
        col = (np.asarray(dot) - 1) // 3
        row = (np.asarray(dot) - 1) % 3
        u = np.asarray(cell) * self.cell_pitch_mm + col * self.dot_pitch_h_mm
        v = np.asarray(line) * self.line_pitch_mm + row * self.dot_pitch_v_mm
        return self.to_plane(np.stack([u, v], -1))

    def to_plane(self, uv: np.ndarray) -> np.ndarray:
        """Plane points (mm) of sheet-frame points (mm: x along the lines, y down the page)."""
        return from_frame(uv, self.origin_mm, np.radians(self.rotation_deg))

    def to_sheet(self, xy: np.ndarray) -> np.ndarray:
        """Sheet-frame points (mm) of plane points (mm)."""
        return to_frame(xy, self.origin_mm, np.radians(self.rotation_deg))

    def as_dict(self) -> dict:
        """The fit for summary.json (undetermined pitches as None)."""
        out = {"origin_mm": [float(v) for v in self.origin_mm], "rotation_deg": self.rotation_deg,
               "dot_pitch_h_mm": self.dot_pitch_h_mm, "dot_pitch_v_mm": self.dot_pitch_v_mm,
               "cell_pitch_mm": self.cell_pitch_mm, "line_pitch_mm": self.line_pitch_mm,
               "n_lines": self.n_lines, "n_cells": self.n_cells, "unassigned": self.unassigned,
               "quality": self.quality, "model": self.model, "lines": self.lines or []}
        for k in self.undetermined or ():
            out[k] = None
        return out


@dataclass
class LatticePrior:
    """Search ranges (mm). The defaults cover every standard braille profile with room."""

    dot_pitch_mm: tuple = (1.8, 3.4)
    cell_pitch_mm: tuple = (4.5, 9.5)
    line_pitch_mm: tuple = (7.0, 15.0)
    nominal_cell_pitch_mm: float = 6.0
    nominal_line_pitch_mm: float = 10.0
    #: a detection farther than this from the site its line's neighbours predict is not assigned
    #: (0.4 of a dot pitch: beyond it a dot can no longer be told to belong to its site)
    stray_mm: float = 1.0
    #: below this share of dots on the lattice's rows and cell columns, the detections are not
    #: braille (stains on a page with no dots of this side; see benchmarks/README.md)
    min_quality: float = 0.35

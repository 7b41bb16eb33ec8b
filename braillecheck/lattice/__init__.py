"""Lattice: the sheet's rotation and pitches, and line / cell / dot number for every dot.

Input: dot centres on the plane (mm). Output: the same dots with `line`, `cell` (0-based,
position along the line) and `dot` (1-6), and a fitted ideal lattice (origin, rotation, dot /
cell / line pitches) for the deviation of each dot. :func:`fit_lattice` runs the stages:

1. :mod:`.pitch`: the dot pitch is the median nearest-neighbour distance; the rotation is the
   4-fold circular mean of the directions to neighbours at about that distance, refined to the
   sharpest rows;
2. :mod:`.rows`: dot rows are clusters of the rotated y coordinate; rows are labelled (line,
   row 0-2) by a Viterbi pass whose transitions expect the dot pitch within a line and the line
   pitch between lines (blank lines allowed);
3. :mod:`.columns`: the cell pitch is the mode of x distances within rows; the columns follow
   from the phase of x modulo the cell pitch (two slots, a dot pitch apart), refined by least
   squares;
4. :mod:`.fit`: stages 1-3 on a patch of the sheet give a rigid seed (:func:`.fit.seed_lattice`);
5. :mod:`.follow`: from the seed, each line and cell is followed over the sheet by local affine
   maps, so lines may bow, turn and change their distance (the sheet's rigid lattice is kept
   where it places more dots); every dot not placed gets a reason; :mod:`.blocks`: a block of
   text neither reached nor placed (beyond a stain, embossed apart) is read on its own rigid
   lattice and offset to the sheet's by whole lines and cells;
6. :mod:`.fit` / :mod:`.bend`: a robust fit of the rigid lattice (pitches, rotation), the bent
   lattice (the smoothest map that fits) each dot's deviation is measured from, and per line
   its offset, pitch to the next line, skew and bow; strays are unassigned.

:func:`fit_oriented` (:mod:`.orientation`) tries the sheet turned by 90 deg and upside down.
"""

from .fit import fit_lattice
from .model import LatticeFit, LatticePrior
from .orientation import fit_oriented, quarter_turn

__all__ = ["LatticeFit", "LatticePrior", "fit_lattice", "fit_oriented", "quarter_turn"]

"""Dot detection: from a rectified (metric) image to dot centres and diameters in mm.

:func:`detect_dots` runs the stages, each a module of its own:

1. :mod:`.contrast`: the sheet (paper mask) and the local contrast against its paper;
2. :mod:`.light`: the light's direction and which sign of the response is a bump;
3. candidates, by one of two detectors at about 8 px/mm:

   * :mod:`.matched` (default for embossed dots): the light-and-shadow matched filter, local
     maxima (:mod:`.peaks`), strengths and positions from a joint fit of the sheet's own dot
     templates (:mod:`.templates`);
   * :mod:`.threshold` (the original method; default for ink): threshold a dot-ness map, label
     connected components, take centroids;

4. :mod:`.base_circle`: at full resolution, a robust circle fit to each dot's base edge gives its
   diameter (and the centre for the threshold detector or ``centre="circle"``);
5. the table, with close detections of one side merged (:func:`.peaks.merge_close`).
"""

from ..options import LIGHT_DIRECTIONS, DotOptions, DotSettings
from .contrast import local_contrast, paper_mask
from .detect import DETECT_PX_PER_MM, detect_dots
from .light import SIGN_CUE_MIN_DOTS, light_direction

#: kept for callers of the former module: the light directions of ``light="top"`` and friends
LIGHTS = LIGHT_DIRECTIONS

__all__ = ["DETECT_PX_PER_MM", "LIGHTS", "SIGN_CUE_MIN_DOTS", "DotOptions", "DotSettings", "detect_dots",
           "light_direction", "local_contrast", "paper_mask"]

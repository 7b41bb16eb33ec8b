"""Small plane-geometry helpers shared by the stages: 2-D rotations and frames."""

from __future__ import annotations

import numpy as np


def rotation_2d(angle_rad: float) -> np.ndarray:
    """The 2 x 2 matrix turning plane vectors by `angle_rad` (radians, x towards y).

    Parameters
    ----------
    angle_rad : float
        Rotation angle in radians; positive turns the x axis towards the y axis.

    Returns
    -------
    numpy.ndarray
        ``[[cos, -sin], [sin, cos]]``, shape (2, 2). ``xy @ R.T`` turns row vectors by the angle,
        ``xy @ R`` turns them back.
    """
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def to_frame(xy: np.ndarray, origin: np.ndarray, angle_rad: float) -> np.ndarray:
    """Coordinates of plane points `xy` (N, 2) in a frame at `origin` whose x axis points at
    `angle_rad`: ``(xy - origin) @ R``. Same units as `xy`."""
    return (np.asarray(xy) - origin) @ rotation_2d(angle_rad)


def from_frame(uv: np.ndarray, origin: np.ndarray, angle_rad: float) -> np.ndarray:
    """Inverse of :func:`to_frame`: plane points of frame coordinates `uv` (N, 2)."""
    return np.asarray(uv) @ rotation_2d(angle_rad).T + origin


def rotation_z(angle_rad: float) -> np.ndarray:
    """The 3 x 3 rotation about the z axis by `angle_rad` (the plane's :func:`rotation_2d`, z kept)."""
    out = np.eye(3)
    out[:2, :2] = rotation_2d(angle_rad)
    return out


def board_object_points(cols: int, rows: int, square_mm: float, dtype=np.float64) -> np.ndarray:
    """A checkerboard's inner corners on its own plane (z = 0), mm, in OpenCV's order (x fastest).

    Parameters
    ----------
    cols, rows : int
        Inner corners along x and y (OpenCV's patternSize).
    square_mm : float
        Square size, mm.
    dtype : numpy dtype
        float32 for cv2.calibrateCamera, float64 elsewhere.

    Returns
    -------
    numpy.ndarray
        (cols * rows, 3) points; ``[:, :2]`` are the plane coordinates.
    """
    out = np.zeros((cols * rows, 3), dtype)
    out[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_mm
    return out

"""Camera model (pinhole + Brown-Conrady distortion) and the inspection plane.

The inspection plane is the plane of the reference board. Plane coordinates
(X_mm, Y_mm) are the board's own frame: origin at the first inner corner, X along
the board's columns, Y along its rows, in millimetres.
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import BrailleCheckError, no_plane_error

#: Iterate point undistortion to convergence (OpenCV's default is a fixed 5
#: iterations, which leaves visible error in the corners of wide lenses).
UNDISTORT_CRITERIA = (3, 200, 1e-10)  # COUNT + EPS, max iterations, epsilon (px)


@dataclass
class CameraModel:
    """A calibrated camera and, optionally, the plane the sheets lie on.

    Attributes
    ----------
    image_width_px, image_height_px : int
        The image size the calibration is for.
    camera_matrix : numpy.ndarray
        3 x 3 intrinsics, pixels.
    dist_coeffs : numpy.ndarray
        OpenCV distortion coefficients (k1, k2, p1, p2, k3, ...).
    plane_rvec, plane_tvec : numpy.ndarray or None
        Pose of the inspection plane (Rodrigues vector; translation in mm), None without a plane.
    rms_px : float or None
        The calibration's reprojection RMS, pixels.
    meta : dict
        Board, flags, time and other facts of the calibration.
    source : str
        The file it was read from.
    """

    image_width_px: int
    image_height_px: int
    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    plane_rvec: np.ndarray | None = None
    plane_tvec: np.ndarray | None = None
    rms_px: float | None = None
    meta: dict = field(default_factory=dict)
    source: str = ""
    #: The sheet's surface above the reference board's surface (towards the camera), mm;
    #: negative below. The inspection plane is the board's plane moved along its normal.
    plane_offset_mm: float = 0.0

    def __post_init__(self):
        self.camera_matrix = np.asarray(self.camera_matrix, dtype=np.float64).reshape(3, 3)
        self.dist_coeffs = np.asarray(self.dist_coeffs, dtype=np.float64).ravel()
        if self.plane_rvec is not None:
            self.plane_rvec = np.asarray(self.plane_rvec, dtype=np.float64).reshape(3)
            self.plane_tvec = np.asarray(self.plane_tvec, dtype=np.float64).reshape(3)
        self.validate()

    # -- checks -----------------------------------------------------------------
    def validate(self) -> None:
        where = self.source or "calibration"
        K = self.camera_matrix
        if not np.all(np.isfinite(K)) or not np.all(np.isfinite(self.dist_coeffs)):
            raise BrailleCheckError(f"{where}: camera matrix or distortion has non-finite values")
        if abs(np.linalg.det(K)) < 1e-9 or K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-6:
            raise BrailleCheckError(f"{where}: camera_matrix is not a valid (invertible) camera matrix")
        if self.dist_coeffs.size not in (0, 4, 5, 8, 12, 14):
            raise BrailleCheckError(
                f"{where}: distortion_coefficients has {self.dist_coeffs.size} values (expected 4, 5, 8, 12 or 14)"
            )
        if self.image_width_px <= 0 or self.image_height_px <= 0:
            raise BrailleCheckError(f"{where}: image size {self.image_width_px}x{self.image_height_px} is not valid")

    @property
    def has_plane(self) -> bool:
        return self.plane_rvec is not None

    @property
    def image_size(self) -> tuple[int, int]:
        return (self.image_width_px, self.image_height_px)

    def scaled_to(self, width_px: int, height_px: int) -> "CameraModel":
        """The same camera for an image resized by an exact integer factor."""
        fx = width_px / self.image_width_px
        fy = height_px / self.image_height_px
        K = self.camera_matrix.copy()
        K[0, :] *= fx
        K[1, :] *= fy
        # pixel centres: x' = s (x + 0.5) - 0.5
        K[0, 2] += 0.5 * fx - 0.5
        K[1, 2] += 0.5 * fy - 0.5
        meta = dict(self.meta)
        for key in ("intrinsics_covariance", "parameter_covariance"):
            if key in meta:  # fx, cx scale with the width, fy, cy with the height
                C = np.asarray(meta[key], dtype=np.float64)
                s = np.ones(len(C))
                s[[0, 2]], s[[1, 3]] = fx, fy
                meta[key] = C * s[:, None] * s[None, :]
        return CameraModel(width_px, height_px, K, self.dist_coeffs, self.plane_rvec, self.plane_tvec,
                           self.rms_px, meta, self.source, self.plane_offset_mm)

    # -- geometry ---------------------------------------------------------------
    def _plane_rt(self):
        import cv2

        if not self.has_plane:
            raise no_plane_error(self.source)
        R, _ = cv2.Rodrigues(self.plane_rvec)
        return R, self.sheet_tvec

    @property
    def sheet_tvec(self) -> np.ndarray:
        """Translation of the sheet's plane: the reference board's pose moved by
        `plane_offset_mm` along the board's normal, towards the camera when positive."""
        import cv2

        t = np.asarray(self.plane_tvec, dtype=np.float64)
        if not self.plane_offset_mm:
            return t
        n = cv2.Rodrigues(self.plane_rvec)[0][:, 2]
        if n @ t > 0:  # make n point from the plane towards the camera (at the origin)
            n = -n
        return t + float(self.plane_offset_mm) * n

    def plane_to_pixel(self, xy_mm: np.ndarray) -> np.ndarray:
        """Project plane points (N, 2) in mm to distorted image pixels (N, 2).

        The same model as cv2.projectPoints (checked to 1e-9 px in the tests), evaluated in
        numpy for the 4/5/8-coefficient models: projectPoints also computes Jacobians and
        takes ~1.2 s per megapixel, which dominated building a rectification map.
        """
        import cv2

        xy = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
        R, t = self._plane_rt()
        D = self.dist_coeffs
        if D.size > 8:
            obj = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
            px, _ = cv2.projectPoints(obj, self.plane_rvec, t, self.camera_matrix, D)
            return px.reshape(-1, 2)
        X = R[0, 0] * xy[:, 0] + R[0, 1] * xy[:, 1] + t[0]
        Y = R[1, 0] * xy[:, 0] + R[1, 1] * xy[:, 1] + t[1]
        Z = R[2, 0] * xy[:, 0] + R[2, 1] * xy[:, 1] + t[2]
        return self.normalized_to_pixel(X / Z, Y / Z)

    def normalized_to_pixel(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Apply Brown-Conrady distortion (k1 k2 p1 p2 [k3 [k4 k5 k6]]) and the camera matrix."""
        d = np.zeros(8)
        d[: min(8, self.dist_coeffs.size)] = self.dist_coeffs[:8]
        k1, k2, p1, p2, k3, k4, k5, k6 = d
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        K = self.camera_matrix
        return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)

    def undistort_normalized(self, px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) to ideal normalised coordinates, iterated to convergence."""
        import cv2

        pts = np.asarray(px, dtype=np.float64).reshape(-1, 1, 2)
        if len(pts) == 0:
            return np.zeros((0, 2))
        out = cv2.undistortPoints(pts, self.camera_matrix, self.dist_coeffs, criteria=UNDISTORT_CRITERIA)
        return out.reshape(-1, 2)

    def pixel_to_plane(self, px: np.ndarray) -> np.ndarray:
        """Image pixels (N, 2) to plane coordinates in mm (N, 2)."""
        R, t = self._plane_rt()
        n = self.undistort_normalized(px)
        rays = np.concatenate([n, np.ones((len(n), 1))], axis=1)
        # camera point X_c = R [X, Y, 0] + t = lam * ray  ->  plane point = R^T (lam ray - t)
        normal = R[:, 2]
        lam = (normal @ t) / (rays @ normal)
        pc = rays * lam[:, None] - t
        pw = pc @ R  # R^T applied row-wise
        return pw[:, :2]

    def plane_scale_px_per_mm(self, at_px=None) -> float:
        """Local scale (px per mm on the plane) around an image point (default: centre)."""
        if at_px is None:
            at_px = ((self.image_width_px - 1) / 2, (self.image_height_px - 1) / 2)
        c = self.pixel_to_plane(np.array([at_px]))[0]
        d = 0.5
        pts = np.array([c + [-d, 0], c + [d, 0], c + [0, -d], c + [0, d]])
        p = self.plane_to_pixel(pts)
        return float((np.linalg.norm(p[1] - p[0]) + np.linalg.norm(p[3] - p[2])) / (4 * d))

    def plane_tilt_deg(self) -> float:
        R, _ = self._plane_rt()
        return float(np.degrees(np.arccos(min(1.0, abs(R[2, 2])))))

    # -- files ------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write OpenCV FileStorage YAML atomically."""
        import cv2

        from .fileio import atomic_path

        with atomic_path(path) as tmp:
            fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
            if not fs.isOpened():
                raise OSError(f"cannot open {tmp} for writing")
            fs.write("calibration_time",
                     self.meta.get("calibration_time", _dt.datetime.now().isoformat(timespec="seconds")))
            fs.write("image_width", int(self.image_width_px))
            fs.write("image_height", int(self.image_height_px))
            fs.write("camera_matrix", self.camera_matrix)
            fs.write("distortion_coefficients", self.dist_coeffs.reshape(1, -1))
            if self.rms_px is not None:
                fs.write("avg_reprojection_error", float(self.rms_px))
            for key, value in self.meta.items():
                if key == "calibration_time":
                    continue
                _fs_write(fs, key, value)
            if self.has_plane:
                fs.write("plane_rvec", self.plane_rvec.reshape(3, 1))
                fs.write("plane_tvec", self.plane_tvec.reshape(3, 1))
                fs.write("plane_offset_mm", float(self.plane_offset_mm))
                fs.write("plane_tilt_deg", self.plane_tilt_deg())
                fs.write("plane_px_per_mm", self.plane_scale_px_per_mm())
            fs.release()


def _fs_write(fs, key: str, value) -> None:
    if isinstance(value, np.ndarray):
        fs.write(key, value.astype(np.float64) if value.dtype.kind == "f" else value)
    elif isinstance(value, bool):
        fs.write(key, int(value))
    elif isinstance(value, (int, np.integer)):
        fs.write(key, int(value))
    elif isinstance(value, (float, np.floating)):
        fs.write(key, float(value))
    elif isinstance(value, str):
        fs.write(key, value)
    elif isinstance(value, (list, tuple)):
        arr = np.asarray(value)
        if arr.dtype.kind in "fiu" and arr.size:
            fs.write(key, arr.astype(np.float64).reshape(1, -1))
        else:
            fs.write(key, "\n".join(str(v) for v in value))


# ---------------------------------------------------------------------------------
# Reading: OpenCV FileStorage YAML (ours and OpenCV's samples) and ROS camera_info.
# ---------------------------------------------------------------------------------

def _yaml_loader():
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def opencv_matrix(loader, node):
        m = loader.construct_mapping(node, deep=True)
        try:
            rows, cols = int(m["rows"]), int(m["cols"])
            data = np.asarray(m["data"], dtype=np.float64)
            return data.reshape(rows, cols)
        except (KeyError, ValueError, TypeError) as exc:
            raise yaml.YAMLError(f"bad opencv-matrix ({exc})") from exc

    def opencv_nd_matrix(loader, node):
        m = loader.construct_mapping(node, deep=True)
        try:
            return np.asarray(m["data"], dtype=np.float64).reshape([int(v) for v in m["sizes"]])
        except (KeyError, ValueError, TypeError) as exc:
            raise yaml.YAMLError(f"bad opencv-nd-matrix ({exc})") from exc

    Loader.add_constructor("!opencv-matrix", opencv_matrix)
    Loader.add_constructor("!opencv-nd-matrix", opencv_nd_matrix)
    return Loader


def _as_matrix(value, key: str, where: str) -> np.ndarray:
    if isinstance(value, dict) and "data" in value:
        try:
            rows = int(value.get("rows", 1))
            cols = int(value.get("cols", len(value["data"])))
            return np.asarray(value["data"], dtype=np.float64).reshape(rows, cols)
        except (ValueError, TypeError):
            raise BrailleCheckError(f"{where}: key '{key}' is not a valid matrix") from None
    try:
        return np.asarray(value, dtype=np.float64)
    except (ValueError, TypeError):
        raise BrailleCheckError(f"{where}: key '{key}' is not a valid matrix") from None


def load_camera(path: str | Path) -> CameraModel:
    """Read a calibration: braillecheck/OpenCV FileStorage YAML or ROS camera_info YAML.

    Parameters
    ----------
    path : str or pathlib.Path
        The calibration file.

    Returns
    -------
    CameraModel
        Intrinsics (pixels), distortion and, when the file has one, the inspection plane.

    Raises
    ------
    BrailleCheckError
        The file is missing, unreadable or not a valid calibration.
    """
    import yaml

    p = Path(path)
    where = str(p)
    if not p.exists():
        raise BrailleCheckError(f"{where}: no such calibration file")
    if p.is_dir():
        raise BrailleCheckError(f"{where}: is a folder, expected a calibration file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise BrailleCheckError(f"{where}: not a calibration file (not YAML text: an image or other binary file?); "
                                "give the camera.yaml that braillecheck calibrate wrote") from None
    except OSError as exc:
        raise BrailleCheckError(f"{where}: cannot read calibration file ({exc.strerror or exc})") from None
    if not text.strip():
        raise BrailleCheckError(f"{where}: empty calibration file")
    text = re.sub(r"^\s*%YAML[: ]?\d\.\d[^\n]*\n", "", text)
    text = text.replace("!!opencv-matrix", "!opencv-matrix").replace("!!opencv-nd-matrix", "!opencv-nd-matrix")
    try:
        data = yaml.load(text, Loader=_yaml_loader())
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "syntax error"
        raise BrailleCheckError(f"{where}: not a valid YAML calibration file ({first})") from exc
    if not isinstance(data, dict):
        raise BrailleCheckError(f"{where}: not a calibration file (expected a YAML mapping)")
    for key in ("camera_matrix", "distortion_coefficients", "image_width", "image_height"):
        if key not in data:
            alt = {"distortion_coefficients": "distortion_coefficients"}.get(key)
            raise BrailleCheckError(f"{where}: missing required key '{alt or key}'")
    K = _as_matrix(data["camera_matrix"], "camera_matrix", where)
    if K.size != 9:
        raise BrailleCheckError(f"{where}: key 'camera_matrix' must be 3x3")
    D = _as_matrix(data["distortion_coefficients"], "distortion_coefficients", where).ravel()
    try:
        w, h = int(data["image_width"]), int(data["image_height"])
    except (TypeError, ValueError):
        raise BrailleCheckError(f"{where}: image_width / image_height must be whole numbers") from None
    rvec = tvec = None
    if "plane_rvec" in data or "plane_tvec" in data:
        if "plane_rvec" not in data or "plane_tvec" not in data:
            raise BrailleCheckError(f"{where}: missing required key "
                                    f"'{'plane_tvec' if 'plane_rvec' in data else 'plane_rvec'}'")
        rvec = _as_matrix(data["plane_rvec"], "plane_rvec", where).ravel()
        tvec = _as_matrix(data["plane_tvec"], "plane_tvec", where).ravel()
        if rvec.size != 3 or tvec.size != 3:
            raise BrailleCheckError(f"{where}: plane_rvec and plane_tvec must have 3 values each")
    offset = data.get("plane_offset_mm", 0.0)
    if not isinstance(offset, (int, float)) or isinstance(offset, bool) or not np.isfinite(offset):
        raise BrailleCheckError(f"{where}: plane_offset_mm must be a number of mm")
    rms = data.get("avg_reprojection_error")
    meta = {k: v for k, v in data.items() if k in ("calibration_time", "board_width", "board_height", "square_size_mm",
                                                   "n_views", "distortion_model", "camera_name",
                                                   "calibration_failed_checks")}
    for key in ("board_width", "board_height"):  # the board's inner corners, read where a view of it is refused
        if key in meta and (isinstance(meta[key], bool) or not isinstance(meta[key], int) or meta[key] < 2):
            raise BrailleCheckError(f"{where}: {key} must be a whole number of inner corners (2 or more)")
    if ("board_width" in meta) != ("board_height" in meta):
        raise BrailleCheckError(f"{where}: missing required key "
                                f"'{'board_height' if 'board_width' in meta else 'board_width'}'")
    model = data.get("distortion_model")
    if model not in (None, "plumb_bob", "rational_polynomial"):
        raise BrailleCheckError(f"{where}: distortion_model '{model}' is not supported "
                                "(plumb_bob or rational_polynomial)")
    for key in ("std_deviations_intrinsics", "intrinsics_covariance", "parameter_covariance"):
        if key in data:
            meta[key] = _as_matrix(data[key], key, where)
    return CameraModel(w, h, K, D, rvec, tvec, float(rms) if isinstance(rms, (int, float)) else None, meta, where,
                       float(offset))

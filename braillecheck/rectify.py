"""Rectification: undistort and map the inspection plane onto a metric grid in one remap.

A rectified image has a known scale `px_per_mm`; its pixel (row i, column j) has
its centre at plane coordinates X = x0_mm + (j + 0.5) / s, Y = y0_mm + (i + 0.5) / s.
For a scanner (`--dpi`) the input image already is such a grid (x0 = y0 = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import CameraModel
from .errors import BrailleCheckError, no_plane_error

#: The largest rectified image we make (pixels); keeps a bad plane from eating memory.
MAX_RECTIFIED_PX = 80_000_000


@dataclass
class Rectifier:
    px_per_mm: float
    x0_mm: float
    y0_mm: float
    width_px: int
    height_px: int
    camera: CameraModel | None = None  # None: scanner mode, the image is the grid
    map_x: np.ndarray | None = None
    map_y: np.ndarray | None = None
    valid: np.ndarray | None = None

    @classmethod
    def for_scanner(cls, width_px: int, height_px: int, px_per_mm: float) -> "Rectifier":
        if not (px_per_mm > 0) or not np.isfinite(px_per_mm):
            raise BrailleCheckError(f"scale {px_per_mm} px/mm must be a positive number")
        return cls(float(px_per_mm), 0.0, 0.0, width_px, height_px)

    @classmethod
    def for_camera(cls, camera: CameraModel, px_per_mm: float | None = None, border_px: int = 2) -> "Rectifier":
        import cv2

        if not camera.has_plane:
            raise no_plane_error(camera.source)
        W, H = camera.image_size
        s = float(px_per_mm or round(camera.plane_scale_px_per_mm(), 2))
        # the plane area seen by the image: map the image border onto the plane
        n = 200
        t = np.linspace(0, 1, n)
        b = border_px
        edge = np.concatenate([
            np.stack([b + t * (W - 1 - 2 * b), np.full(n, b)], 1),
            np.stack([np.full(n, W - 1 - b), b + t * (H - 1 - 2 * b)], 1),
            np.stack([b + t * (W - 1 - 2 * b), np.full(n, H - 1 - b)], 1),
            np.stack([np.full(n, b), b + t * (H - 1 - 2 * b)], 1),
        ])
        xy = camera.pixel_to_plane(edge)
        if not np.all(np.isfinite(xy)):
            raise BrailleCheckError("the inspection plane is not in front of the camera everywhere in the image")
        (x0, y0), (x1, y1) = xy.min(0), xy.max(0)
        w, h = int(np.ceil((x1 - x0) * s)), int(np.ceil((y1 - y0) * s))
        if w * h > MAX_RECTIFIED_PX or w < 8 or h < 8:
            raise BrailleCheckError(f"the rectified sheet would be {w}x{h} px; check the calibration's plane and scale")
        # rectified pixel (j, i) -> plane (X, Y) -> camera ray: one homography G. OpenCV's
        # initUndistortRectifyMap computes exactly the distorted-pixel map for the virtual camera
        # G (as R^-1 with P = I), for every distortion model, ~20x faster than projecting points.
        R, _ = cv2.Rodrigues(camera.plane_rvec)
        A = np.array([[1 / s, 0, x0 + 0.5 / s], [0, 1 / s, y0 + 0.5 / s], [0, 0, 1.0]])
        G = np.column_stack([R[:, 0], R[:, 1], camera.sheet_tvec]) @ A
        map_x, map_y = cv2.initUndistortRectifyMap(camera.camera_matrix, camera.dist_coeffs, np.linalg.inv(G),
                                                   np.eye(3), (w, h), cv2.CV_32FC1)
        valid = (map_x >= 0) & (map_x <= W - 1) & (map_y >= 0) & (map_y <= H - 1)
        # plane points behind the camera project to garbage; mark them invalid too. The depth is
        # linear in (j, i): when it is clearly positive at the four corners it is everywhere, and the
        # full-frame float64 depth (a quarter of building the maps) is not needed
        corners = G[2, 0] * np.array([0, w - 1, 0, w - 1]) + G[2, 1] * np.array([0, 0, h - 1, h - 1]) + G[2, 2]
        if corners.min() <= 1e-9 * (abs(G[2, 0]) * w + abs(G[2, 1]) * h + abs(G[2, 2])):
            depth = G[2, 0] * np.arange(w)[None, :] + G[2, 1] * np.arange(h)[:, None] + G[2, 2]
            valid &= depth > 0
        return cls(s, float(x0), float(y0), w, h, camera, map_x, map_y, valid)

    def rectify(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rectified float32 image, valid mask)."""
        import cv2

        if self.camera is None:
            return image.astype(np.float32, copy=False), np.ones(image.shape[:2], dtype=bool)
        W, H = self.camera.image_size
        if image.shape[1] != W or image.shape[0] != H:
            raise BrailleCheckError(f"image is {image.shape[1]}x{image.shape[0]} px "
                                    f"but the calibration is for {W}x{H} px")
        out = cv2.remap(image.astype(np.float32, copy=False), self.map_x, self.map_y, cv2.INTER_CUBIC,
                        borderMode=cv2.BORDER_REPLICATE)
        return out, self.valid

    def rectify_reduced(self, image: np.ndarray, factor: int) -> np.ndarray:
        """`image` (H, W or H, W, C, any dtype) on the rectified grid reduced by the integer `factor`:
        (height // factor, width // factor[, C]) float32, each pixel the input area-averaged over about
        `factor` of its pixels about the centre of the rectified block (a cheap copy for coarse cues, e.g.
        the sheet finder's colour at ~1 px/mm: an area reduction of the input and a remap of the small copy,
        not the full-resolution remap)."""
        import cv2

        f = max(1, int(factor))
        img = np.asarray(image)
        if img.dtype not in (np.uint8, np.float32):
            img = img.astype(np.float32)
        if self.camera is None:
            h, w = img.shape[:2]
            return cv2.resize(img, (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA).astype(np.float32)
        H, W = img.shape[:2]
        small = cv2.resize(img, (max(1, W // f), max(1, H // f)), interpolation=cv2.INTER_AREA).astype(np.float32)
        c = f // 2  # (the rectified block's centre pixel)
        mx = (self.map_x[c::f, c::f][: self.height_px // f, : self.width_px // f] + 0.5) / f - 0.5
        my = (self.map_y[c::f, c::f][: self.height_px // f, : self.width_px // f] + 0.5) / f - 0.5
        return cv2.remap(small, np.ascontiguousarray(mx), np.ascontiguousarray(my), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    def rect_px_to_plane(self, xy_px: np.ndarray) -> np.ndarray:
        """Rectified pixel coordinates (pixel centres at integers) to plane mm."""
        xy = np.asarray(xy_px, dtype=np.float64).reshape(-1, 2)
        return np.stack([self.x0_mm + (xy[:, 0] + 0.5) / self.px_per_mm,
                         self.y0_mm + (xy[:, 1] + 0.5) / self.px_per_mm], 1)

    def plane_to_rect_px(self, xy_mm: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
        return np.stack([(xy[:, 0] - self.x0_mm) * self.px_per_mm - 0.5,
                         (xy[:, 1] - self.y0_mm) * self.px_per_mm - 0.5], 1)

    def plane_to_input_px(self, xy_mm: np.ndarray) -> np.ndarray:
        """Plane mm to the input image's pixels (exact forward camera model)."""
        if self.camera is None:
            return self.plane_to_rect_px(xy_mm)
        return self.camera.plane_to_pixel(xy_mm)

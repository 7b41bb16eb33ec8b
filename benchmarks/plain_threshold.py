"""The original method as a plain script, the yardstick of benchmarks/bench_inspect.py.

    python benchmarks/plain_threshold.py IMAGE CAMERA.yaml OUT.csv

Undistort the photo (cv2.undistort with the calibration's camera matrix and distortion),
take the local contrast against a median background, threshold it (Otsu), close the gap
between an embossed dot's highlight and shadow, label the connected components and take
their regionprops (centroid, equivalent diameter), and write them as CSV. No braillecheck
import: what a user would write with OpenCV and scikit-image alone.
"""

import sys


def main(image_path, camera_path, out_csv):
    import cv2
    import numpy as np
    from skimage.measure import label, regionprops

    fs = cv2.FileStorage(camera_path, cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    D = fs.getNode("distortion_coefficients").mat()
    px_per_mm = fs.getNode("plane_px_per_mm").real() or 10.0
    fs.release()
    img = cv2.imread(image_path, cv2.IMREAD_GRAYSCALE)
    und = cv2.undistort(img, K, D)
    k = int(6 * px_per_mm) | 1
    background = cv2.medianBlur(und, min(k, 255))
    contrast = np.abs(und.astype(np.float32) - background.astype(np.float32))
    contrast = cv2.GaussianBlur(contrast, (0, 0), 0.25 * px_per_mm)
    _, mask = cv2.threshold(np.clip(contrast, 0, 255).astype(np.uint8), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    r = max(3, int(0.75 * px_per_mm) | 1)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (r, r)))
    rows = []
    for p in regionprops(label(mask > 0, connectivity=2)):
        cy, cx = p.centroid
        rows.append(f"{cx:.3f},{cy:.3f},{p.equivalent_diameter_area / px_per_mm:.4f}")
    with open(out_csv, "w") as f:
        f.write("x_px,y_px,diameter_mm\n" + "\n".join(rows) + "\n")
    return len(rows)


if __name__ == "__main__":
    print(main(*sys.argv[1:4]))

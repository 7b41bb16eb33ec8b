"""Image helpers shared by the detection stages: the odd matched filter, noise level, sampling."""

from __future__ import annotations

import cv2
import numpy as np


def parallel_threads() -> int:
    """How many threads a stage may split its per-dot work over: 2 where OpenCV may use two threads or
    more, 1 where it is set to one (a batch's worker processes: the processes are the parallelism)."""
    return 2 if cv2.getNumThreads() >= 2 else 1


def odd_kernels(radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The two components of the odd matched filter for a dot of `radius_px`.

    Parameters
    ----------
    radius_px : float
        Nominal dot radius in pixels of the image to be filtered.

    Returns
    -------
    kx, ky : numpy.ndarray
        ``x * disc`` and ``y * disc`` over a soft disc a little larger than the dot, normalised;
        ``cos(a) * kx + sin(a) * ky`` is the signature of a bump lit from angle `a`.
    """
    # below ~1 px a disc holds the centre pixel only, whose x and y are 0: the kernel would vanish
    radius_px = max(float(radius_px), 1.0)
    r = int(np.ceil(radius_px * 1.25))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float32)
    rr = np.hypot(xx, yy)
    w = np.clip(radius_px * 1.15 - rr, 0, 1)  # soft disc a little larger than the dot
    kx, ky = xx * w, yy * w
    norm = np.sqrt((kx * kx).sum())
    return kx / norm, ky / norm


#: cv2.filter2D correlates float32 images in the Fourier domain for kernels of this many elements
#: or more (its threshold with SSE3), in tiles, at 2-5 times the cost of its direct path for the
#: dot filters; the direct path skips the kernel's zeros (most of a half disc, the ring round a disc)
_DFT_AREA = 130
#: the widest vector loop of cv2.filter2D's direct path, in float32 columns (AVX-512); see :func:`correlate`
_TAIL_COLUMNS = 16


def correlate(img: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REPLICATE)`` (centred odd kernel) by its direct path.

    A kernel of :data:`_DFT_AREA` elements or more is cut, after its all-zero border rows and
    columns, into bands of rows under that size, each correlated with the image on OpenCV's
    direct path, and the bands summed: the same correlation, to float32 rounding (about 1e-7 of
    the response, as the Fourier path's), at a fraction of its cost. A band that, with the
    kernel's centre row and column added (zeros: the direct path skips them), stays under that
    size is correlated with the image itself, anchored at the centre (OpenCV replicates the
    border); the others with the image padded by replication once, anchored at their corner,
    and cut. Either way every output pixel is the same sum of the same products (the same
    values bit for bit), without the padded copy and the cut's copy where they are not needed.
    """
    kernel = np.asarray(kernel, np.float32)
    if kernel.size < _DFT_AREA or img.ndim != 2:
        return cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REPLICATE)
    kh, kw = kernel.shape
    hy, hx = kh // 2, kw // 2
    rows, cols = np.flatnonzero(kernel.any(axis=1)), np.flatnonzero(kernel.any(axis=0))
    if not len(rows):
        return np.zeros(img.shape, np.result_type(img, np.float32))
    ca, cb = int(cols[0]), int(cols[-1]) + 1
    width = cb - ca
    band = max(1, (_DFT_AREA - 1) // width)
    height, img_width = img.shape
    padded = strip = None
    # OpenCV's last columns past its vector width take a scalar loop whose rounding differs (no fused
    # multiply-add): on the image itself they are taken from the padded form on a strip at the right edge
    # that starts on a multiple of the vector width, whose columns take the same loops as the whole
    # image's padded form
    x_s = max(0, (img_width - 2 * _TAIL_COLUMNS - hx) // _TAIL_COLUMNS * _TAIL_COLUMNS)
    lo = 0 if x_s == 0 else hx  # a strip's first hx columns lack their left neighbours
    sw = img_width - x_s
    out, owned = None, False  # the sum so far; whether it is an array of its own (summed into in place)
    for r0 in range(int(rows[0]), int(rows[-1]) + 1, band):
        r1 = min(r0 + band, int(rows[-1]) + 1)
        part = kernel[r0:r1, ca:cb]
        if not part.any():
            continue
        a0, a1, b0, b1 = min(r0, hy), max(r1, hy + 1), min(ca, hx), max(cb, hx + 1)  # with the centre
        if (a1 - a0) * (b1 - b0) < _DFT_AREA:
            k = np.zeros((a1 - a0, b1 - b0), np.float32)
            k[r0 - a0:r1 - a0, ca - b0:cb - b0] = part
            res = cv2.filter2D(img, -1, k, anchor=(hx - b0, hy - a0), borderType=cv2.BORDER_REPLICATE)
            if x_s + lo < img_width:  # the last columns from the padded strip (above)
                if strip is None:
                    strip = cv2.copyMakeBorder(img[:, x_s:], hy, hy, hx, hx, cv2.BORDER_REPLICATE)
                fixed = cv2.filter2D(strip[r0:r0 + height + r1 - r0 - 1, ca:ca + sw + width - 1], -1,
                                     np.ascontiguousarray(part), anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)
                res[:, x_s + lo:] = fixed[:height, lo:sw]
            whole = True
        else:
            if padded is None:
                padded = cv2.copyMakeBorder(img, hy, hy, hx, hx, cv2.BORDER_REPLICATE)
            # output (y, x) reads padded (y + r0 + j, x + ca + i) = img (y + r0 + j - hy, x + ca + i - hx)
            roi = padded[r0:r0 + height + r1 - r0 - 1, ca:ca + img_width + width - 1]
            res = cv2.filter2D(roi, -1, np.ascontiguousarray(part), anchor=(0, 0),
                               borderType=cv2.BORDER_REPLICATE)[:height, :img_width]
            whole = False
        if out is None:
            out, owned = res, whole
        elif owned:
            out += res
        else:
            out, owned = out + res, True
    return out if owned else np.ascontiguousarray(out)


def odd_responses(contrast: np.ndarray, radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The x and y responses of the odd matched filter (:func:`odd_kernels`) to `contrast`."""
    kx, ky = odd_kernels(radius_px)
    return correlate(contrast, kx), correlate(contrast, ky)


def half_responses(contrast: np.ndarray, light_unit, radius_px: float, responses=None):
    """Weighted mean contrast over the half of a disc towards the light and the half away from it.

    Parameters
    ----------
    contrast : numpy.ndarray
        Local contrast (float32, 0 on paper).
    light_unit : array_like
        Unit vector (image x, y) towards the light.
    radius_px : float
        Nominal dot radius, pixels.
    responses : tuple of numpy.ndarray, optional
        The odd filter's x and y responses (:func:`odd_responses`) if already at hand; the lit
        minus far difference is then their combination along `light_unit`, and only lit + far
        is filtered.

    Returns
    -------
    lit, far : numpy.ndarray
        Weights grow linearly with the distance along the light axis: ``lit - far`` is the odd
        matched filter along `light_unit`.
    """
    kx, ky = odd_kernels(radius_px)
    k = kx * light_unit[0] + ky * light_unit[1]
    if responses is None:
        lit = correlate(contrast, np.clip(k, 0, None))
        far = correlate(contrast, np.clip(-k, 0, None))
        return lit, far
    odd = responses[0] * np.float32(light_unit[0])
    odd += responses[1] * np.float32(light_unit[1])
    both = correlate(contrast, np.abs(k))
    lit = both + odd  # (both + odd) / 2 and (both - odd) / 2, in place
    lit *= 0.5
    far = np.subtract(both, odd, out=both)
    far *= 0.5
    return lit, far


def embossed_score(lit: np.ndarray, far: np.ndarray, response: np.ndarray) -> np.ndarray:
    """Dot-ness of an embossed dot, >= 0: a bump shows a highlight towards the light and a pit away
    from it. The edge of a stroke of ink, a stain or the page, and the dark side of a pit's shadow,
    have none."""
    return np.clip(np.maximum(np.minimum(lit, response), np.minimum(far, -response)), 0, None)


def embossed_mask(lit: np.ndarray, far: np.ndarray, response: np.ndarray, threshold: float) -> np.ndarray:
    """Where :func:`embossed_score` exceeds `threshold` (> 0), without the score image.

    The score is over `threshold` where the highlight and the response both are, or the far
    half and the negated response both are: the same pixels as ``embossed_score(...) >
    threshold``, in a few comparisons (each a pass over the image) instead of the score's min,
    max and clip.
    """
    t = np.float32(threshold)
    return ((lit > t) & (response > t)) | ((far > t) & (response < -t))


def embossed_at(lit: np.ndarray, far: np.ndarray, response: np.ndarray | None, threshold: float,
                idx: np.ndarray) -> np.ndarray:
    """:func:`embossed_mask` at the flat pixel indices `idx` only (the same comparisons, of the same
    float32 values); `response` None: ``lit - far`` there."""
    t = np.float32(threshold)
    lit_v, far_v = np.ravel(lit)[idx], np.ravel(far)[idx]
    r = lit_v - far_v if response is None else np.ravel(response)[idx]
    return ((lit_v > t) & (r > t)) | ((far_v > t) & (r < -t))


def noise_sigma(values: np.ndarray, minus: np.ndarray | None = None) -> float:
    """Robust noise level (1.4826 MAD) of an image, from every third pixel of every third row.

    With `minus`: of ``values - minus``, the difference taken at those pixels only.
    """
    v = values[::3, ::3].ravel() if minus is None else (values[::3, ::3] - minus[::3, ::3]).ravel()
    return float(1.4826 * median(np.abs(v - median(v)))) + 1e-9


#: arrays under this size go to numpy.median as they are
_MEDIAN_DIRECT = 100_000


def median(values: np.ndarray):
    """``numpy.median(values)`` (all elements), the same value, in a fraction of its time on large arrays.

    The two middle ranks are bracketed by ranks of a strided sample (a window a few standard
    deviations of the sample's rank wide), only the values inside the bracket are partitioned, and
    the counts below and inside it place the ranks exactly. Where the bracket misses (or there
    are NaNs), numpy.median itself.
    """
    v = np.asarray(values).ravel()
    n = v.size
    if n < _MEDIAN_DIRECT or v.dtype.kind != "f":
        return np.median(v)
    step = max(1, n // 20_000)
    sample = v[::step]
    m = sample.size
    reach = int(6 * np.sqrt(m) / 2) + 2  # the sample rank of the median: sd sqrt(m) / 2
    ranks = [max(0, m // 2 - reach), min(m - 1, m // 2 + reach)]
    lo, hi = np.partition(sample, ranks)[ranks]
    below = np.count_nonzero(v < lo)
    window = v[(v >= lo) & (v <= hi)]
    k1, k2 = (n - 1) // 2 - below, n // 2 - below
    if not (np.isfinite(lo) and np.isfinite(hi)) or k1 < 0 or k2 >= window.size \
            or below + window.size + np.count_nonzero(v > hi) != n:  # missed, or NaNs
        return np.median(v)
    part = np.partition(window, [k1, k2])
    if k1 == k2:
        return part[k1]
    return np.mean(part[[k1, k2]])  # as numpy.median averages the two middle values


def shrink(img: np.ndarray, factor: float) -> np.ndarray:
    """`img` reduced by `factor` >= 1 (area average); the image itself for factor 1.

    An integer factor averages whole blocks (the last partial ones dropped); any other takes the
    scale 1 / `factor` exactly, so that a pixel centre x of the copy is ``x * factor + (factor - 1) / 2``
    in `img` either way.
    """
    if factor == 1:
        return img
    if float(factor).is_integer():
        factor = int(factor)
        return cv2.resize(img, (img.shape[1] // factor, img.shape[0] // factor), interpolation=cv2.INTER_AREA)
    return cv2.resize(img, None, fx=1 / factor, fy=1 / factor, interpolation=cv2.INTER_AREA)


def shrink_mask(mask: np.ndarray, factor: float) -> np.ndarray:
    """`mask` on the grid :func:`shrink` makes: the pixels wholly inside it (the mask itself for factor 1)."""
    if factor == 1:
        return np.asarray(mask, bool)
    return shrink(np.asarray(mask).astype(np.float32), factor) > 0.999


def sample_patches(img: np.ndarray, centres_px: np.ndarray, xx: np.ndarray, yy: np.ndarray,
                   cubic: bool = False, replicate: bool = False, origin_px: tuple[int, int] = (0, 0)) -> np.ndarray:
    """``sample(img, centres_px[:, 0, None, None] + xx, centres_px[:, 1, None, None] + yy, replicate, cubic,
    origin_px)``: a patch of offsets (xx, yy) around each of the (N, 2) centres, (N,) + xx.shape float64.

    The pixel positions are summed in float64 straight into the float32 maps `sample` makes of
    them (the same values, without the float64 position arrays).
    """
    n = len(centres_px)
    X2 = np.empty((n, xx.size), np.float32)
    Y2 = np.empty((n, yy.size), np.float32)
    np.add(centres_px[:, 0, None], xx.reshape(1, -1), out=X2, casting="unsafe")
    np.add(centres_px[:, 1, None], yy.reshape(1, -1), out=Y2, casting="unsafe")
    if origin_px[0]:
        X2 -= np.float32(origin_px[0])
    if origin_px[1]:
        Y2 -= np.float32(origin_px[1])
    return _remap(img, X2, Y2, replicate, cubic).reshape((n,) + xx.shape).astype(np.float64)


def sample(img: np.ndarray, X: np.ndarray, Y: np.ndarray, replicate: bool = False, cubic: bool = False,
           origin_px: tuple[int, int] = (0, 0)) -> np.ndarray:
    """Bilinear (or bicubic) samples of `img` at pixel positions (X, Y), any shape.

    Pixel centres are at integers; outside the image the border value (`replicate`) or 0.
    cv2.remap, in chunks of rows it can take. Returns float64 of the shape of X.

    `origin_px` (integers x0, y0): `img` is the window of a larger image whose pixel (x0, y0) is
    its first, and X, Y are positions in the larger image: they are taken to float32 first and
    the origin subtracted then (exact in float32), so that the samples are those of the larger
    image at the same maps wherever the window holds the same pixel values.
    """
    shape = X.shape
    n = shape[0] if X.ndim > 1 else 1
    X2 = np.ascontiguousarray(X, dtype=np.float32).reshape(n, -1)
    Y2 = np.ascontiguousarray(Y, dtype=np.float32).reshape(n, -1)
    if origin_px[0]:  # (a new array: X2 may be X itself)
        X2 = X2 - np.float32(origin_px[0])
    if origin_px[1]:
        Y2 = Y2 - np.float32(origin_px[1])
    return _remap(img, X2, Y2, replicate, cubic).reshape(shape).astype(np.float64)


def _remap(img: np.ndarray, X2: np.ndarray, Y2: np.ndarray, replicate: bool, cubic: bool) -> np.ndarray:
    """cv2.remap of `img` at float32 maps (rows, columns), in chunks of rows it can take."""
    out = np.empty(X2.shape, np.float32)
    border = cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT
    src = np.ascontiguousarray(img, dtype=np.float32)
    interpolation = cv2.INTER_CUBIC if cubic else cv2.INTER_LINEAR
    for a in range(0, len(X2), 30000):
        out[a:a + 30000] = cv2.remap(src, X2[a:a + 30000], Y2[a:a + 30000], interpolation, borderMode=border,
                                     borderValue=0)
    return out

"""Image metrics for grading and comparing renders (8-bit RGB images, values as displayed).

* FLIP (NVIDIA's ꟻLIP, as the ``flip-evaluator`` package computes it, bit for bit:
  server/quality/flip.py): mean of the per-pixel perceptual error in [0, 1], LDR, the
  images taken as the sRGB values a screen shows (which is what our un-gamma'd output is),
  at its default 67 pixels per degree.
* PSNR in dB over RGB in [0, 1]; identical images are reported as 100 dB (JSON has no ∞).
* max_abs: the largest channel difference, in 8-bit levels (0–255).
* over_tolerance_pct: % of pixels whose largest channel difference exceeds ``tolerance``
  levels.
* SSIM (scikit-image, Wang et al. 2004: 7×7 window, per channel, averaged), data range 1;
  the window narrows for images smaller than 7 pixels a side.

A class grades every submission against the same reference images, so what FLIP and SSIM
compute of the reference alone (its filtered colour and features, its local means and
squares) is kept, keyed by the reference's pixels (:func:`_reference_planes`): a pair pays
for its submission's half and the comparison.  Same values, computed once.
"""

from __future__ import annotations

import hashlib
import math
import threading
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Literal, NamedTuple

import numpy as np

from server.encode import encode_png, png_data_url
from server.lru import LRU
from server.quality import flip

PSNR_IDENTICAL_DB = 100.0
METRICS = ("flip", "psnr", "max_abs", "ssim")
Metric = Literal["flip", "psnr", "max_abs", "ssim"]  # METRICS as a type
# Which way each metric passes: FLIP and max_abs at or below, PSNR and SSIM at or above.
LOWER_IS_BETTER = {"flip": True, "max_abs": True, "psnr": False, "ssim": False}


@dataclass
class Comparison:
    flip: float
    psnr: float
    max_abs: int
    over_tolerance_pct: float
    ssim: float
    worst_pixel: tuple[int, int]  # (row, col) of the largest difference
    heatmap_png: bytes  # FLIP's error map in the magma colour map

    def scores(self) -> dict:
        d = asdict(self)
        d.pop("heatmap_png")
        d["worst_pixel"] = list(self.worst_pixel)
        return d

    def heatmap_data_url(self) -> str:
        return png_data_url(self.heatmap_png)


def _round(x: float, digits: int = 6) -> float:
    return float(f"{x:.{digits}g}")  # stable text across runs and machines


def compare(reference: np.ndarray, test: np.ndarray, tolerance: int = 2) -> Comparison:
    """``reference``, ``test``: (H, W, 3) uint8 of the same shape."""
    if reference.shape != test.shape:
        raise ValueError(f"images differ in size: {reference.shape[:2]} vs {test.shape[:2]}")
    kept = _reference_planes(reference)
    ref, tst = kept.ref, test.astype(np.float64) / 255.0
    diff = np.abs(reference.astype(np.int16) - test.astype(np.int16)).max(axis=-1)
    mse = float(np.mean((ref - tst) ** 2))
    psnr = PSNR_IDENTICAL_DB if mse == 0 else min(PSNR_IDENTICAL_DB, 10 * math.log10(1.0 / mse))
    error_map, mean_flip = _flip_pair(kept.flip, _flip_planes(test))
    ssim = _ssim(kept, ref, tst)
    worst = np.unravel_index(int(np.argmax(diff)), diff.shape)
    return Comparison(
        flip=_round(mean_flip),
        psnr=_round(psnr),
        max_abs=int(diff.max()),
        over_tolerance_pct=_round(100.0 * float(np.mean(diff > tolerance))),
        ssim=_round(float(ssim)),
        worst_pixel=(int(worst[0]), int(worst[1])),
        heatmap_png=_heatmap(error_map),
    )


class _Reference(NamedTuple):
    """What the metrics compute of a reference image alone."""

    image: np.ndarray  # the reference itself, (H, W, 3) uint8
    flip: flip.Planes
    ssim: tuple[np.ndarray, np.ndarray] | None  # its local means and variances (3, H, W)

    @property
    def ref(self) -> np.ndarray:
        """The image in [0, 1] (float64, as compare() always took it): made again, not kept."""
        return self.image.astype(np.float64) / 255.0

    @property
    def nbytes(self) -> int:
        planes = [*self.flip.lab, self.flip.edge, self.flip.point, *(self.ssim or ())]
        return self.image.nbytes + sum(p.nbytes for p in planes)


# A class's references, kept in each render process: 4.5 MB each at 256² (a class's six
# scenes fit 14 times over), 18 MB at 512² (3 of them: a class of more scenes at 512², its
# pairs reaching each process in scene order, would find none kept).
_REFERENCES: LRU[_Reference] = LRU(64 * 2**20, weigh=lambda r: r.nbytes)
_REFERENCES_LOCK = threading.Lock()  # the queue worker compares pairs on threads


def _reference_planes(reference: np.ndarray) -> _Reference:
    """The reference's half of FLIP and SSIM, kept by its pixels' digest."""
    image = np.ascontiguousarray(reference)
    key = (image.shape, hashlib.blake2b(image.data, digest_size=16).digest())
    with _REFERENCES_LOCK:
        kept = _REFERENCES.get(key)
    if kept is None:
        kept = _Reference(image.copy(), flip.planes(image), _ssim_planes(image.astype(np.float64) / 255.0))
        with _REFERENCES_LOCK:
            _REFERENCES.put(key, kept)
    return kept


def _heatmap(error_map: np.ndarray) -> bytes:
    """FLIP's error map in the magma colour map as an 8-bit PNG (the service's encoder)."""
    return encode_png(np.ascontiguousarray(flip.heatmap(error_map)))


@lru_cache(maxsize=8)
def _identical(shape: tuple) -> Comparison:
    return Comparison(flip=0.0, psnr=PSNR_IDENTICAL_DB, max_abs=0, over_tolerance_pct=0.0, ssim=1.0,
                      worst_pixel=(0, 0), heatmap_png=_heatmap(np.zeros(shape, np.float32)))


def identical(shape: tuple) -> Comparison:
    """compare(a, a) for any ``a`` of this shape, without running the metrics: every score is
    at its best and the heatmap is FLIP's colour for no error (tests/unit: equal to compare's)."""
    return _identical(tuple(shape[:2]))


def _flip_planes(image: np.ndarray) -> flip.Planes:
    """A submission's half of FLIP."""
    return flip.planes(image)


def _flip_pair(reference: flip.Planes, test: flip.Planes) -> tuple[np.ndarray, float]:
    """FLIP's error map and its mean, from the two images' halves."""
    errors = flip.error_map(reference, test)
    return errors, flip.mean(errors)


def flip_mean(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean FLIP alone (no heatmap, no other metrics) of two 8-bit images (uint8, or any
    array of their levels), for sweeps."""
    a, b = (np.asarray(x) for x in (reference, test))
    return flip.mean(flip.error_map(flip.planes(_levels(a)), flip.planes(_levels(b))))


def _levels(image: np.ndarray) -> np.ndarray:
    levels = image.astype(np.uint8)
    if not np.array_equal(levels, image):
        raise ValueError("FLIP here takes 8-bit images: whole levels in 0–255")
    return levels


# scikit-image's SSIM (skimage.metrics.structural_similarity, its defaults but the data
# range): a 7×7 uniform window, the sample covariance, the mean over the image less the
# window's half at each border, per channel, then over the channels.  Written out so that
# the reference's local means and squares are computed once; the same calls on the same
# arrays in the same order, so the same value to the last bit (tests/unit/test_flip.py).
SSIM_WIN = 7
K1, K2 = 0.01, 0.03


def _ssim_planes(ref: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The reference's local means and variances, channel first; None for an image under
    the window (compared by the narrowed window instead)."""
    if min(ref.shape[0], ref.shape[1]) < SSIM_WIN:
        return None
    from scipy.ndimage import uniform_filter

    x = np.ascontiguousarray(ref.transpose(2, 0, 1))
    ux = uniform_filter(x, size=(1, SSIM_WIN, SSIM_WIN))
    uxx = uniform_filter(x * x, size=(1, SSIM_WIN, SSIM_WIN))
    return ux, COV_NORM * (uxx - ux * ux)


COV_NORM = SSIM_WIN**2 / (SSIM_WIN**2 - 1)  # the sample covariance


def _ssim(kept: _Reference, ref: np.ndarray, tst: np.ndarray) -> float:
    """scikit-image's arithmetic, step for step, in as few arrays as it takes (each fresh
    array is page faults: they were half of this function's time)."""
    if kept.ssim is None:
        from skimage.metrics import structural_similarity

        return _ssim_small(ref, tst, structural_similarity)
    from scipy.ndimage import uniform_filter

    size = (1, SSIM_WIN, SSIM_WIN)
    ux, vx = kept.ssim
    x = np.ascontiguousarray(ref.transpose(2, 0, 1))
    y = np.ascontiguousarray(tst.transpose(2, 0, 1))
    c1, c2 = (K1 * 1.0) ** 2, (K2 * 1.0) ** 2
    uy = uniform_filter(y, size=size)
    uxy = uniform_filter(x * y, size=size)
    np.multiply(y, y, out=y)
    uyy = uniform_filter(y, size=size)
    t = ux * uy
    np.multiply(uy, uy, out=y)  # uy²
    np.subtract(uyy, y, out=uyy)
    np.multiply(uyy, COV_NORM, out=uyy)  # vy = cov_norm (uyy − uy²)
    np.subtract(uxy, t, out=uxy)
    np.multiply(uxy, COV_NORM, out=uxy)  # vxy = cov_norm (uxy − ux uy)
    np.multiply(ux, ux, out=x)
    np.add(x, y, out=x)
    np.add(x, c1, out=x)  # B1 = ux² + uy² + C1
    np.multiply(t, 2, out=t)
    np.add(t, c1, out=t)  # A1 = 2 ux uy + C1 (2 (ux uy) is (2 ux) uy: a power of two)
    np.multiply(uxy, 2, out=uxy)
    np.add(uxy, c2, out=uxy)  # A2 = 2 vxy + C2
    np.add(vx, uyy, out=uyy)
    np.add(uyy, c2, out=uyy)  # B2 = vx + vy + C2
    np.multiply(t, uxy, out=t)
    np.multiply(x, uyy, out=x)
    np.divide(t, x, out=t)  # S = A1 A2 / (B1 B2)
    pad = (SSIM_WIN - 1) // 2
    per_channel = np.empty(t.shape[0], np.float64)
    for ch in range(t.shape[0]):
        per_channel[ch] = t[ch][pad:t.shape[1] - pad, pad:t.shape[2] - pad].mean(dtype=np.float64)
    return float(per_channel.mean())


def _ssim_small(ref: np.ndarray, tst: np.ndarray, structural_similarity) -> float:
    """scikit-image's SSIM with its window narrowed (odd) for images under 7 pixels; under 3
    pixels a side, the SSIM formula over the whole image (one window)."""
    side = min(ref.shape[0], ref.shape[1])
    if side >= 3:
        win = SSIM_WIN if side >= SSIM_WIN else (side if side % 2 else side - 1)
        return float(structural_similarity(ref, tst, channel_axis=2, data_range=1.0, win_size=win))
    c1, c2 = 0.01**2, 0.03**2
    mx, my = ref.mean(), tst.mean()
    vx, vy = ref.var(), tst.var()
    cov = ((ref - mx) * (tst - my)).mean()
    return float((2 * mx * my + c1) * (2 * cov + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2)))


def passes(metric: str, value: float, threshold: float) -> bool:
    return value <= threshold if LOWER_IS_BETTER[metric] else value >= threshold


def reason(metric: str, c: Comparison, threshold: float, tolerance: int) -> str:
    """One sentence a student can act on."""
    cmp = "above" if LOWER_IS_BETTER[metric] else "below"
    value = getattr(c, metric)
    row, col = c.worst_pixel
    return (
        f"{metric} {value:g} is {cmp} the threshold {threshold:g}; the largest difference, "
        f"{c.max_abs}/255, is at row {row}, column {col}, and {c.over_tolerance_pct:.3g} % of the "
        f"pixels differ by more than {tolerance}/255"
    )

"""Image metrics for grading and comparing renders (8-bit RGB images, values as displayed).

* FLIP (NVIDIA's ꟻLIP, the ``flip-evaluator`` package): mean of the per-pixel perceptual
  error in [0, 1], LDR, the images taken as the sRGB values a screen shows (which is what
  our un-gamma'd output is), at its default 67 pixels per degree.
* PSNR in dB over RGB in [0, 1]; identical images are reported as 100 dB (JSON has no ∞).
* max_abs: the largest channel difference, in 8-bit levels (0–255).
* over_tolerance_pct: % of pixels whose largest channel difference exceeds ``tolerance``
  levels.
* SSIM (scikit-image, Wang et al. 2004: 7×7 window, per channel, averaged), data range 1;
  the window narrows for images smaller than 7 pixels a side.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from server.encode import encode_png, png_data_url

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
    from skimage.metrics import structural_similarity

    if reference.shape != test.shape:
        raise ValueError(f"images differ in size: {reference.shape[:2]} vs {test.shape[:2]}")
    ref = reference.astype(np.float64) / 255.0
    tst = test.astype(np.float64) / 255.0
    diff = np.abs(reference.astype(np.int16) - test.astype(np.int16)).max(axis=-1)
    mse = float(np.mean((ref - tst) ** 2))
    psnr = PSNR_IDENTICAL_DB if mse == 0 else min(PSNR_IDENTICAL_DB, 10 * math.log10(1.0 / mse))
    error_map, mean_flip = _flip(ref, tst)
    ssim = _ssim(ref, tst, structural_similarity)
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


def _heatmap(error_map: np.ndarray) -> bytes:
    """FLIP's colour-mapped error map as an 8-bit PNG (the service's encoder)."""
    return encode_png(np.ascontiguousarray(np.clip(error_map[..., :3] * 255.0 + 0.5, 0, 255).astype(np.uint8)))


@lru_cache(maxsize=1)
def _zero_error_colour() -> np.ndarray:
    """The colour FLIP's error map gives an error of 0 (magma's darkest)."""
    z = np.zeros((8, 8, 3), np.float32)
    return np.asarray(_flip(z, z)[0])[0, 0, :3].copy()


@lru_cache(maxsize=8)
def _identical(shape: tuple) -> Comparison:
    error_map = np.broadcast_to(_zero_error_colour(), (shape[0], shape[1], 3))
    return Comparison(flip=0.0, psnr=PSNR_IDENTICAL_DB, max_abs=0, over_tolerance_pct=0.0, ssim=1.0,
                      worst_pixel=(0, 0), heatmap_png=_heatmap(error_map))


def identical(shape: tuple) -> Comparison:
    """compare(a, a) for any ``a`` of this shape, without running the metrics: every score is
    at its best and the heatmap is FLIP's colour for no error (tests/unit: equal to compare's)."""
    return _identical(tuple(shape[:2]))


def _flip(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, float]:
    """LDR FLIP of two images in [0, 1]: its error map and its mean."""
    import flip_evaluator

    error_map, mean, _ = flip_evaluator.evaluate(
        np.ascontiguousarray(reference, dtype=np.float32), np.ascontiguousarray(test, dtype=np.float32), "LDR"
    )
    return np.asarray(error_map), float(mean)


def flip_mean(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean FLIP alone (no heatmap, no other metrics) of two 8-bit images, for sweeps."""
    return _flip(reference / 255.0, test / 255.0)[1]


def _ssim(ref: np.ndarray, tst: np.ndarray, structural_similarity) -> float:
    """scikit-image's SSIM with its 7×7 window, narrowed (odd) for images under 7 pixels;
    under 3 pixels a side, the SSIM formula over the whole image (one window)."""
    side = min(ref.shape[0], ref.shape[1])
    if side >= 3:
        win = 7 if side >= 7 else (side if side % 2 else side - 1)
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

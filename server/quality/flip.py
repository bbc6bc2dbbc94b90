"""LDR ꟻLIP of two 8-bit sRGB images, as NVIDIA's ``flip_evaluator`` computes it, in numpy.

Why not the package: its C++ (FLIP.h, a scalar loop with a clamped index on every filter
tap) took 100 ms a 256² pair on one core, two thirds of what grading a pair cost.  This is
the same arithmetic in the same order, in float32 without fused multiply-adds (the
package's build, baseline x86-64), so the error map is the package's bit for bit where
numpy's float32 power is libm's powf (tests/unit/test_flip.py compares them).

FLIP is two halves.  Each image alone gives five planes: its spatially filtered colour in
CIELab with Hunt's adjustment (L, a, b) and its edge and point feature strengths.  The
pair's error combines the two images' planes pixel by pixel.  So a reference graded
against a class is filtered once (:func:`planes`, kept by the caller), and each pair pays
for its submission's half and the combination.

Kept as in the C++: the default 67 pixels per degree, edge-clamped borders, filters
normalised as FLIP.h does, and the mean summed in float32 in row order.

A port of NVIDIA's FLIP (flip_evaluator 1.7's FLIP.h), under its BSD-3-Clause licence:
its copyright notice and licence are in server/quality/LICENSE-FLIP.txt.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from server.quality.magma import MAGMA

F = np.float32
try:
    _libm = ctypes.CDLL("libm.so.6")  # glibc's: the package's expf and powf
except OSError:
    _libm = ctypes.CDLL(ctypes.util.find_library("m"))
for _name in ("expf", "powf"):
    getattr(_libm, _name).restype = ctypes.c_float
_libm.expf.argtypes = [ctypes.c_float]
_libm.powf.argtypes = [ctypes.c_float, ctypes.c_float]


def _expf(x) -> np.float32:
    """The C library's expf (the filters' weights are few: the package's own values)."""
    return F(_libm.expf(float(x)))


PI = F(3.14159265358979)
PI_SQ = PI * PI
GQC, GPC, GPT, GW, GQF = F(0.7), F(0.4), F(0.95), F(0.082), F(0.5)
# Pixels per degree: 0.7 m from a 0.7 m wide 3840-pixel screen (FLIP::Parameters).
PPD = F(0.7) * (F(3840.0) / F(0.7)) * (PI / F(180.0))
ILLUMINANT = np.array([0.950428545, 1.0, 1.088900371], F)
INV_ILLUMINANT = np.array([1.052156925, 1.0, 0.918357670], F)
RGB_TO_XYZ = np.array([[F(10135552.0) / F(24577794.0), F(8788810.0) / F(24577794.0), F(4435075.0) / F(24577794.0)],
                       [F(2613072.0) / F(12288897.0), F(8788810.0) / F(12288897.0), F(887015.0) / F(12288897.0)],
                       [F(1425312.0) / F(73733382.0), F(8788810.0) / F(73733382.0), F(70074185.0) / F(73733382.0)]], F)
XYZ_TO_RGB = np.array([[3.241003275, -1.537398934, -0.498615861],
                       [-0.969224334, 1.875930071, 0.041554224],
                       [0.055639423, -0.204011202, 1.057148933]], F)


def _mat(m: np.ndarray, c: list[np.ndarray]) -> list[np.ndarray]:
    """m × c as FLIP.h writes it, ((m0 c0 + m1 c1) + m2 c2), never a dot product (whose
    order and fused multiply-adds are BLAS's)."""
    return [m[i, 0] * c[0] + m[i, 1] * c[1] + m[i, 2] * c[2] for i in range(3)]


def _lab_hunt(rgb: list[np.ndarray]) -> list[np.ndarray]:
    """Linear RGB -> CIELab (D65) -> Hunt-adjusted (L, 0.01 L a, 0.01 L b)."""
    delta = F(6.0) / F(29.0)
    delta_cube = delta * (delta * delta)
    factor = F(1.0) / (F(3.0) * (delta * delta))
    term = F(4.0) / F(29.0)
    xyz = [v * INV_ILLUMINANT[i] for i, v in enumerate(_mat(RGB_TO_XYZ, rgb))]
    x, y, z = (np.where(v > delta_cube, np.power(v, F(1.0) / F(3.0)), factor * v + term) for v in xyz)
    lum = F(116.0) * y - F(16.0)
    hunt = F(0.01) * lum
    return [lum, hunt * (F(500.0) * (x - y)), hunt * (F(200.0) * (y - z))]


def _hyab(p: list[np.ndarray], q: list[np.ndarray]) -> np.ndarray:
    da, db = p[1] - q[1], p[2] - q[2]
    return np.abs(p[0] - q[0]) + np.sqrt(da * da + db * db)


def _powf(x: np.ndarray, y) -> np.ndarray:
    """x ** y through powf.  The exponent as a whole array: numpy takes a scalar (or a
    broadcast) 0.5 as sqrt, which powf(x, 0.5) is not always (61 in 100 000 differ)."""
    return np.power(x, np.full(x.shape, y, F) if np.ndim(y) == 0 else y)


def _one(c) -> list[np.ndarray]:
    return [np.array([v], F) for v in c]


# The largest colour distance (green to blue), powered: the colour error's scale.
CMAX = _powf(_hyab(_lab_hunt(_one((0, 1, 0))), _lab_hunt(_one((0, 0, 1)))), GQC)[0]
PCCMAX = GPC * CMAX


def _spatial_filters() -> np.ndarray:
    """(taps, 4): the weights for Y, Cx and Cz's two Gaussians (FLIP.h setSpatialFilters)."""
    b_max = max(F(0.0047), F(0.0053), F(0.04), F(1.0e-5), F(1.0e-5), F(0.025))
    radius = int(np.ceil(F(3.0) * np.sqrt(b_max / (F(2.0) * PI_SQ)) * PPD))
    dx = F(1.0) / PPD

    def g(x2, a, b):
        return F(a) * np.sqrt(PI / F(b)) * _expf(-PI_SQ * x2 / F(b))

    def g_sqrt(x2, a, b):
        return np.sqrt(F(a) * np.sqrt(PI / F(b))) * _expf(-PI_SQ * x2 / F(b))

    rows = []
    for x in range(2 * radius + 1):
        ix = F(x - radius) * dx
        ix2 = ix * ix
        rows.append([g(ix2, 1.0, 0.0047), g(ix2, 1.0, 0.0053), g_sqrt(ix2, 34.1, 0.04), g_sqrt(ix2, 13.5, 0.025)])
    w = np.array(rows, F)
    sums = [F(0.0)] * 4
    for row in w:
        sums = [s + v for s, v in zip(sums, row)]
    cz = F(1.0) / np.sqrt(sums[2] * sums[2] + sums[3] * sums[3])
    return w * np.array([F(1.0) / sums[0], F(1.0) / sums[1], cz, cz], F)


def _feature_filter() -> np.ndarray:
    """(taps, 3): a Gaussian and its first and second derivatives (FLIP.h setFeatureFilter)."""
    sd = F(0.5) * GW * PPD
    radius = int(np.ceil(F(3.0) * sd))
    rows, g_sum, d_pos, d_neg, dd_pos, dd_neg = [], F(0), F(0), F(0), F(0), F(0)
    for x in range(2 * radius + 1):
        xx = F(x - radius)
        g = _expf(-(xx * xx) / (F(2.0) * sd * sd))
        g_sum += g
        dg = -xx * g
        d_pos, d_neg = (d_pos + dg, d_neg) if dg > 0 else (d_pos, d_neg - dg)
        ddg = (xx * xx / (sd * sd) - F(1.0)) * g
        dd_pos, dd_neg = (dd_pos + ddg, dd_neg) if ddg > 0 else (dd_pos, dd_neg - ddg)
        rows.append((g, dg, ddg))
    return np.array([(g / g_sum, dg / (d_pos if dg > 0 else d_neg), ddg / (dd_pos if ddg > 0 else dd_neg))
                     for g, dg, ddg in rows], F)


SPATIAL = _spatial_filters()
FEATURE = _feature_filter()


def _filter(planes: np.ndarray, weights: np.ndarray, axis: int) -> np.ndarray:
    """Each of ``planes`` (C, H, W) convolved along ``axis`` (1: rows, 2: columns) with its
    column of ``weights`` (taps, C), borders clamped, summed tap by tap from the first."""
    r = (len(weights) - 1) // 2
    pad = [(0, 0)] * 3
    pad[axis] = (r, r)
    padded = np.pad(planes, pad, mode="edge")
    n = planes.shape[axis]
    acc = np.zeros(planes.shape, F)
    tmp = np.empty_like(acc)
    for t, w in enumerate(weights):
        np.multiply(padded[:, t:t + n] if axis == 1 else padded[:, :, t:t + n], w[:, None, None], out=tmp)
        acc += tmp
    return acc


class Planes(NamedTuple):
    """One image's half of FLIP: its filtered colour (L, a, b after Hunt) and features."""

    lab: list[np.ndarray]
    edge: np.ndarray
    point: np.ndarray


@lru_cache(maxsize=1)
def _linear_lut() -> np.ndarray:
    """8-bit sRGB level -> linear, as the package's sRGBToLinearRGB has each level."""
    s = (np.arange(256, dtype=np.float64) / 255.0).astype(F)  # compare()'s float64 / 255, as float32
    return np.where(s <= F(0.04045), s / F(12.92), _powf((s + F(0.055)) / F(1.055), F(2.4))).astype(F)


def planes(image: np.ndarray) -> Planes:
    """``image``: (H, W, 3) uint8, the sRGB values a screen shows."""
    lin = _linear_lut()[image]
    xyz = _mat(RGB_TO_XYZ, [lin[..., 0], lin[..., 1], lin[..., 2]])
    x, y, z = (v * INV_ILLUMINANT[i] for i, v in enumerate(xyz))
    yy, cx, cz = F(116.0) * y - F(16.0), F(500.0) * (x - y), F(200.0) * (y - z)

    # Colour: the CSF's Gaussians along rows, then columns; back to linear RGB, clamped.
    s = _filter(_filter(np.stack([yy, cx, cz, cz]), SPATIAL, 2), SPATIAL, 1)
    fy = (s[0] + F(16.0)) / F(116.0)
    xyz = [(fy + s[1] / F(500.0)) * ILLUMINANT[0], fy * ILLUMINANT[1], (fy - (s[2] + s[3]) / F(200.0)) * ILLUMINANT[2]]
    rgb = [np.minimum(np.maximum(v, F(0.0)), F(1.0)) for v in _mat(XYZ_TO_RGB, xyz)]

    # Features: the luminance in [0, 1] through the Gaussian's derivatives, separably.
    gray = yy * (F(1.0) / F(116.0)) + F(16.0) / F(116.0)
    fx = _filter(np.stack([gray, gray, gray]), FEATURE[:, [1, 2, 0]], 2)  # d/dx, d²/dx², blur
    d = _filter(fx[[0, 1, 2, 2]], FEATURE[:, [0, 0, 1, 2]], 1)  # dx, ddx, dy, ddy
    return Planes(_lab_hunt(rgb), np.sqrt(d[0] * d[0] + d[2] * d[2]), np.sqrt(d[1] * d[1] + d[3] * d[3]))


def error_map(ref: Planes, test: Planes) -> np.ndarray:
    """The per-pixel FLIP error in [0, 1] (H, W) float32 of two images' planes."""
    colour = _powf(_hyab(ref.lab, test.lab), GQC)
    colour = np.where(colour < PCCMAX, colour * (GPT / PCCMAX),
                      GPT + ((colour - PCCMAX) / (CMAX - PCCMAX)) * (F(1.0) - GPT))
    edge, point = np.abs(ref.edge - test.edge), np.abs(ref.point - test.point)
    feature = _powf((F(1.0) / np.sqrt(F(2.0))) * np.where(edge > point, edge, point), GQF)
    return _powf(colour, F(1.0) - feature)


def mean(errors: np.ndarray) -> float:
    """The mean as FLIP.h takes it: a float32 running sum in row order, over the count."""
    return float(np.add.accumulate(errors.ravel(), dtype=F)[-1] / F(errors.size))


@lru_cache(maxsize=1)
def magma_8bit() -> np.ndarray:
    """(256, 3) uint8: FLIP's magma as the heatmap's PNG has it (its float × 255 + 0.5)."""
    return np.clip(np.array(MAGMA, F) * F(255.0) + F(0.5), 0, 255).astype(np.uint8)


def heatmap(errors: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: each error's magma colour, indexed as FLIP.h's colorMap rounds."""
    return magma_8bit()[(errors * F(255.0) + F(0.5)).astype(np.int32) % 256]

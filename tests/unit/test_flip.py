"""The metrics written out (server/quality/flip.py, server/quality/metrics.py) against the
libraries they replace: NVIDIA's ``flip_evaluator`` for FLIP (its error map, mean and magma
heatmap) and scikit-image for SSIM, bit for bit, and compare() as it was built on them.

Bit for bit holds where numpy's float32 power is the C library's powf, as on the service's
x86-64 machines without AVX-512 (with it numpy may take SVML's, within an ulp): there the
error maps are held to 1e-6 instead, and the means to 6 significant digits, the digits a
grade reports."""

from __future__ import annotations

import math

import flip_evaluator
import numpy as np
import pytest
from skimage.metrics import structural_similarity

from server.encode import decode_png, encode_png
from server.quality import flip, metrics
from server.quality.metrics import compare

rng = np.random.default_rng(31)
_x = rng.random(4096).astype(np.float32)
# Whether this numpy's float32 power is libm's powf (the package's), on a sample.
EXACT = bool(np.array_equal(np.power(_x, np.full(_x.shape, np.float32(0.7))),
                            np.array([flip._libm.powf(float(v), 0.7) for v in _x], np.float32)))


def _noisy(shape, amplitude=40, seed=0) -> tuple[np.ndarray, np.ndarray]:
    g = np.random.default_rng(seed)
    a = g.integers(0, 256, (*shape, 3), dtype=np.uint8)
    return a, np.clip(a.astype(int) + g.integers(-amplitude, amplitude + 1, a.shape), 0, 255).astype(np.uint8)


def _smooth(h, w) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:h, 0:w]
    a = np.stack([xx * 255 // max(w - 1, 1), yy * 255 // max(h - 1, 1), (xx + yy) * 127 // max(h + w - 2, 1)], -1)
    a = a.astype(np.uint8)
    b = a.copy()
    b[h // 3:h // 2, w // 4:w // 2] = (255, 40, 0)  # a patch of another colour
    b[h // 2:, :w // 3] //= 2  # a darker region: an edge of the features' kind
    return a, b


# Sizes under the filters' widths (1×1, a row, a column), odd and even, and a grading size.
PAIRS = {
    "noise 256²": _noisy((256, 256)), "noise 64×48": _noisy((64, 48), 90, 1), "noise 7×5": _noisy((7, 5), seed=2),
    "noise 1×1": _noisy((1, 1), seed=3), "noise 2×3": _noisy((2, 3), seed=4), "noise 30×1": _noisy((30, 1), seed=5),
    "noise 300×17": _noisy((300, 17), 10, 6), "smooth 256²": _smooth(256, 256), "smooth 33×70": _smooth(33, 70),
    "identical": (_smooth(64, 64)[0], _smooth(64, 64)[0]), "black and white": (np.zeros((16, 16, 3), np.uint8),
                                                                                 np.full((16, 16, 3), 255, np.uint8)),
}


def _package(a: np.ndarray, b: np.ndarray):
    """What metrics.py called before: the images as float64 / 255, in float32."""
    fa, fb = ((x.astype(np.float64) / 255.0).astype(np.float32) for x in (a, b))
    gray, mean, _ = flip_evaluator.evaluate(fa, fb, "LDR", applyMagma=False)
    magma, _, _ = flip_evaluator.evaluate(fa, fb, "LDR")
    return gray[..., 0], mean, np.clip(magma * 255.0 + 0.5, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("name", list(PAIRS))
def test_flip_is_the_packages_error_map_mean_and_heatmap(name):
    a, b = PAIRS[name]
    gray, mean, heat = _package(a, b)
    errors = flip.error_map(flip.planes(a), flip.planes(b))
    assert errors.dtype == np.float32 and errors.shape == a.shape[:2]
    if EXACT:
        assert np.array_equal(errors, gray) and flip.mean(errors) == mean
        assert np.array_equal(flip.heatmap(errors), heat)
    else:
        assert np.abs(errors - gray).max() <= 1e-6
        assert f"{flip.mean(errors):.6g}" == f"{mean:.6g}"
        assert np.mean(flip.heatmap(errors) != heat) < 1e-3  # a rounding at a colour's edge


@pytest.mark.parametrize("name", [n for n, (a, _) in PAIRS.items() if min(a.shape[:2]) >= 7])
def test_ssim_is_scikit_images_to_the_last_bit(name):
    a, b = PAIRS[name]
    ref, tst = a / 255.0, b / 255.0
    expected = structural_similarity(ref, tst, channel_axis=2, data_range=1.0, win_size=7)
    kept = metrics._Reference(a, flip.planes(a), metrics._ssim_planes(ref))
    assert metrics._ssim(kept, ref, tst) == expected


def _compare_before(reference: np.ndarray, test: np.ndarray, tolerance: int = 2) -> dict:
    """compare() as it was, on the package and scikit-image (git show 443130b:server/quality/metrics.py)."""
    ref, tst = reference / 255.0, test / 255.0
    diff = np.abs(reference.astype(np.int16) - test.astype(np.int16)).max(axis=-1)
    mse = float(np.mean((ref - tst) ** 2))
    psnr = 100.0 if mse == 0 else min(100.0, 10 * math.log10(1.0 / mse))
    _, mean, heat = _package(reference, test)
    side = min(ref.shape[:2])
    win = 7 if side >= 7 else (side if side % 2 else side - 1)
    ssim = structural_similarity(ref, tst, channel_axis=2, data_range=1.0, win_size=win) if side >= 3 else None
    worst = np.unravel_index(int(np.argmax(diff)), diff.shape)
    out = {"flip": float(f"{mean:.6g}"), "psnr": float(f"{psnr:.6g}"), "max_abs": int(diff.max()),
           "over_tolerance_pct": float(f"{100.0 * float(np.mean(diff > tolerance)):.6g}"),
           "worst_pixel": [int(worst[0]), int(worst[1])], "heatmap": heat}
    if ssim is not None:
        out["ssim"] = float(f"{ssim:.6g}")
    return out


@pytest.mark.parametrize("name", list(PAIRS))
def test_compare_gives_what_it_gave_on_the_libraries(name):
    a, b = PAIRS[name]
    c = compare(a, b)
    before = _compare_before(a, b)
    scores = c.scores()
    heat = before.pop("heatmap")
    if "ssim" not in before:
        scores.pop("ssim")
    assert scores == before
    assert np.array_equal(decode_png(c.heatmap_png), heat) or not EXACT


def test_a_kept_reference_is_the_same_image_only():
    """Comparisons against one reference reuse its planes; a reference one pixel apart is
    another reference, never its neighbour's planes."""
    a, b = _smooth(64, 64)
    first = compare(a, b)
    assert compare(a, b) == first  # kept: the same answer
    a2 = a.copy()
    a2[40, 5] = (0, 255, 0)
    fresh = metrics._REFERENCES.capacity
    changed = compare(a2, b)
    metrics._REFERENCES.capacity = 0  # nothing kept: every half computed anew
    try:
        assert compare(a2, b) == changed and changed.flip != first.flip
    finally:
        metrics._REFERENCES.capacity = fresh


def test_a_class_of_six_scenes_at_256_keeps_all_six_references():
    """A render process meets a class's references in scene order, over and over: kept
    fewer than there are scenes, least recently used goes first, and none would be found."""
    references = [_noisy((256, 256), seed=100 + i)[0] for i in range(6)]
    test = _noisy((256, 256), seed=99)[0]
    for _ in range(2):
        for r in references:
            compare(r, test)
    keys = {(r.shape, metrics.hashlib.blake2b(r.data, digest_size=16).digest()) for r in references}
    assert all(metrics._REFERENCES.peek(k) is not None for k in keys)


def test_the_identical_shortcut_is_compares_answer_for_an_image_against_itself():
    a = _smooth(40, 24)[0]
    assert metrics.identical(a.shape) == compare(a, a)


def test_flip_mean_takes_levels_of_any_dtype_and_refuses_fractions():
    a, b = PAIRS["noise 64×48"]
    assert metrics.flip_mean(a.astype(np.float64), b.astype(np.float64)) == metrics.flip_mean(a, b) == pytest.approx(
        _package(a, b)[1], abs=0 if EXACT else 1e-7)
    with pytest.raises(ValueError, match="8-bit"):
        metrics.flip_mean(a / 255.0, b / 255.0)


def test_the_heatmap_png_round_trips_to_the_magma_colours():
    errors = np.linspace(0, 1, 256, dtype=np.float32).reshape(16, 16)
    png = metrics._heatmap(errors)
    assert np.array_equal(decode_png(png), flip.heatmap(errors)) and png == encode_png(flip.heatmap(errors))
    assert len({tuple(c) for c in flip.heatmap(errors).reshape(-1, 3)}) == 256  # every colour of the map

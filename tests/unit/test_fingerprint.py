"""scripts/fingerprint.py's own parts, without GL: its PNG decoder agrees with Pillow and
pypng on every filter type and both depths, the answers lose only what timing decides, and
the composed programs it hashes come out the same twice."""

from __future__ import annotations

import importlib.util
import io
import struct
import zlib
from pathlib import Path

import numpy as np
import png as pypng
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("fingerprint", ROOT / "scripts" / "fingerprint.py")
fingerprint = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fingerprint)


def _png(img: np.ndarray) -> bytes:
    """An 8-bit RGB PNG whose row y is filtered by PNG filter type y % 5 (none, sub, up,
    average, Paeth): every predictor the decoder must undo."""
    h, w, _ = img.shape
    raw = img.astype(np.int64).reshape(h, w * 3)
    rows = []
    for y in range(h):
        x = raw[y]
        a = np.concatenate([np.zeros(3, np.int64), x[:-3]])
        b = raw[y - 1] if y else np.zeros_like(x)
        c = np.concatenate([np.zeros(3, np.int64), b[:-3]])
        p = a + b - c
        pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
        pred = [np.zeros_like(x), a, b, (a + b) // 2, paeth][y % 5]
        rows.append(bytes([y % 5]) + ((x - pred) % 256).astype(np.uint8).tobytes())

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b"")


def _image(h: int = 20, w: int = 16) -> np.ndarray:
    """Gradients and noise, so that each predictor's choice between neighbours matters."""
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:h, 0:w]
    img = np.stack([x * 13, y * 11, (x * y) % 256], -1).astype(np.uint8)
    img[::3] = rng.integers(0, 256, img[::3].shape, dtype=np.uint8)
    return img


def test_the_decoder_undoes_every_filter_as_pillow_does():
    img = _image()
    data = _png(img)
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(data))), img)  # the PNG above is right
    assert fingerprint.decode_png(data) == b"16x20x3x8:" + img.tobytes()


def test_the_decoder_reads_16_bit_rows_as_pypng_does():
    img = ((np.arange(5 * 6 * 3).reshape(5, 6, 3) * 997) % 65536).astype(np.uint16)
    buf = io.BytesIO()
    pypng.Writer(6, 5, bitdepth=16, greyscale=False).write(buf, img.reshape(5, -1).tolist())
    assert fingerprint.decode_png(buf.getvalue()) == b"6x5x3x16:" + img.astype(">u2").tobytes()


def test_an_answer_loses_only_what_timing_decides():
    answer = {"points": [{"rmse": 1.5, "time_ms": 3.2, "times_ms": [3.2], "pareto": True, "scene": {"width": 64}}],
              "frontier": [0], "reference": {"kind": "analytic", "seconds": 0.4}, "timings_ms": {"draw": 1},
              "request_id": "abc", "coverage": 0.98}
    assert fingerprint.strip(answer) == {"points": [{"rmse": 1.5, "pareto": True, "scene": {"width": 64}}],
                                         "frontier": [0], "reference": {"kind": "analytic"}, "coverage": 0.98}
    drop = fingerprint.VOLATILE_KEYS | fingerprint.TRADEOFF_TIMED
    assert fingerprint.strip(answer, drop) == {"points": [{"rmse": 1.5, "scene": {"width": 64}}],
                                               "reference": {"kind": "analytic"}, "coverage": 0.98}


def test_the_scene_set_is_broad_and_its_programs_compose_the_same_twice():
    scenes = fingerprint.feature_scenes() | fingerprint.shader_scenes(ROOT)
    assert len(scenes) >= 150
    some = {k: scenes[k] for k in ("matrix/ggx/phong/spot", "cel/outline", "env/ggx_ibl_split_sum",
                                   "shader_corpus/webgl/point_light_300es", "grading_corpus/normals by M")}
    first, second, used = {}, {}, {}
    fingerprint.composed_programs(some, used, first)
    fingerprint.composed_programs(some, used, second)
    assert first == second and not [k for k in first if k.endswith("/error")]
    # Each scene's surface program, its bake's and its skybox's, and the fixed programs.
    assert {f"compose/scene/{k}/fragment" for k in some} <= set(first)
    assert "compose/outline/vertex" in first and "compose/harness/ggx/spot/fragment" in first

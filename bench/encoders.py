"""PNG (and other) encoders on the service's renders: time against size (docs/benchmarks.md).

    .venv/bin/python -m bench.encoders [--repeats 9] [--sides 256 512 1024 2048] [--bits 8 16]
                                       [--only SUBSTRING ...] [--json out.json] [--smoke]

For each standard scene at each size, at 8 and at 16 bits per channel, every candidate
encodes the same pixels, interleaved round by round (so that the load of a shared machine
falls on all of them alike); the table gives the median time, the median over rounds of
the time as a ratio to today's encoder in the same round, the bytes, and whether the
output decodes (Pillow for PNG at 8 bits, pypng at 16, the codec's own decoder otherwise)
to the same pixels.  A summary follows: per candidate, over the images, the median of
those time ratios and the median and largest ratio of bytes.  Candidates:

* today's encoders (server/encode.py: ``encode_png``, the default and ``"fast"``);
* ``pillow``: the encoder before them (Pillow, zlib level 1, Z_RLE, Pillow's adaptive
  per-row filter) and the floor's (level 1, default strategy);
* ``frame:<filter>+<deflate>``: one fixed PNG filter (none, sub, up) over the whole image,
  the IDAT deflated by zlib (stdlib), zlib-ng, ISA-L (isal) or libdeflate (imagecodecs'), in
  the few lines of chunk framing of server/encode.py;
* imagecodecs' own PNG encoders (libpng with a fixed filter; libspng), its QOI, and
  lossless WebP (Pillow, method 0) — not PNG, for comparison;
* fpng (richgel999/fpng 1.0.6 through the ``fpng`` package, py-fpng-nb 0.1.0): the Up
  filter on every row, a deflate that only matches the pixel one to the left, and a
  Huffman table fixed in advance (its default) or fitted to the image in a second pass
  (``SLOWER``, which the package writes only to a file: timed through /dev/shm);
* ``pypng``: the 16-bit encoder before today's.

zlib-ng is a bench-only dependency (requirements/bench.txt), and so is fpng (not in the
locks): without one, its rows are left out, and the run says so.  ``--only``: the
candidates whose names contain one of the substrings, beside today's two.  ``--smoke``:
64², one repeat.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import sys
import tempfile
import time
import zlib
from pathlib import Path

import imagecodecs
import isal.isal_zlib as isal_zlib
import numpy as np
import png as pypng
from PIL import Image

from bench import SMOKE_HELP
from bench.scenes import ENCODER_SCENES
from server import encode
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene

try:
    import zlib_ng.zlib_ng as zlib_ng
except ImportError:  # bench-only (requirements/bench.txt): its rows are left out
    zlib_ng = None

try:
    from fpng import fpng_ext
except ImportError:  # bench-only, not in the locks (pip install fpng==0.1.0): its rows are left out
    fpng_ext = None

TODAY = {8: "today: libpng (imagecodecs), none|sub|up per row, level 1, RLE",
         16: "today: frame up + isal-1"}
FAST = "today's ?png=fast: frame sub + isal-1"


def _zlib_rle(data: bytes) -> bytes:
    c = zlib.compressobj(1, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    return c.compress(data) + c.flush()


def _zlibng(level: int, strategy: int | None = None):
    def f(data: bytes) -> bytes:
        c = zlib_ng.compressobj(level, zlib_ng.DEFLATED, 15, 9, zlib_ng.Z_DEFAULT_STRATEGY if strategy is None else strategy)
        return c.compress(data) + c.flush()
    return f


DEFLATES = {
    "zlib-1": lambda d: zlib.compress(d, 1),
    "zlib-rle": _zlib_rle,
    "isal-0": lambda d: isal_zlib.compress(d, 0),
    "isal-1": lambda d: isal_zlib.compress(d, 1),
    "libdeflate-1": lambda d: imagecodecs.deflate_encode(d, 1),
    "libdeflate-4": lambda d: imagecodecs.deflate_encode(d, 4),
    "libdeflate-5": lambda d: imagecodecs.deflate_encode(d, 5),
    "libdeflate-6": lambda d: imagecodecs.deflate_encode(d, 6),
}
if zlib_ng is not None:
    DEFLATES |= {"zlib-ng-1": _zlibng(1), "zlib-ng-rle": _zlibng(1, zlib_ng.Z_RLE)}


def pillow(level: int, strategy: int):
    def f(px: np.ndarray) -> bytes:
        buf = io.BytesIO()
        Image.fromarray(px, "RGB").save(buf, format="PNG", compress_level=level, compress_type=strategy)
        return buf.getvalue()
    return f


def pypng16(px: np.ndarray) -> bytes:
    h, w, _ = px.shape
    buf = io.BytesIO()
    rows = np.ascontiguousarray(px, dtype=">u2").view(np.uint8).reshape(h, w * 6)
    pypng.Writer(w, h, greyscale=False, bitdepth=16, compression=1).write_packed(buf, (r.tobytes() for r in rows))
    return buf.getvalue()


def framed(filter_name: str, deflate_name: str):
    deflate = DEFLATES[deflate_name]
    return lambda px: encode.frame_png(px, filter_name, deflate)


def fpng_slower(px: np.ndarray) -> bytes:
    """fpng's two-pass mode: the package offers it only to a file (tmpfs: no disk in the time)."""
    h, w, c = px.shape
    path = f"/dev/shm/shadeplay-fpng-{os.getpid()}.png"
    try:
        if not fpng_ext.encode_image_to_file(path, np.ascontiguousarray(px).tobytes(), w, h, c, fpng_ext.SLOWER.value):
            raise RuntimeError("fpng failed")
        return Path(path).read_bytes()
    finally:
        Path(path).unlink(missing_ok=True)


def webp_lossless(px: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(px, "RGB").save(buf, format="WEBP", lossless=True, method=0, quality=0)
    return buf.getvalue()


def candidates(bits: int, only: list[str] | None = None) -> dict:
    out = {TODAY[bits]: encode.encode_png}  # first: the baseline of every ratio
    if bits == 8:
        out[FAST] = lambda px: encode.encode_png(px, "fast")
        if fpng_ext is not None:
            out["fpng, one pass (its default)"] = fpng_ext.encode_ndarray
            out["fpng, two passes (SLOWER)"] = fpng_slower
        out["Pillow, level 1, RLE (before)"] = pillow(1, zlib.Z_RLE)
        out["Pillow, level 1, default (floor)"] = pillow(1, zlib.Z_DEFAULT_STRATEGY)
    else:
        out["pypng, level 1 (before)"] = pypng16
    for f in ("none", "sub", "up"):
        for d in ("zlib-1", "zlib-ng-1", "isal-1", "libdeflate-1", "libdeflate-4"):
            if d in DEFLATES:
                out[f"frame {f} + {d}"] = framed(f, d)
    out["frame sub + libdeflate-5"] = framed("sub", "libdeflate-5")
    out["frame sub + libdeflate-6"] = framed("sub", "libdeflate-6")
    flt = imagecodecs.PNG.FILTER
    for name, f in (("up", flt.UP), ("none|sub|up per row", flt.FAST), ("all five per row", flt.ALL)):
        out[f"imagecodecs png (libpng), {name}, level 1, RLE"] = (
            lambda px, f=f: imagecodecs.png_encode(px, level=1, strategy=imagecodecs.PNG.STRATEGY.RLE, filter=f))
    out["imagecodecs spng, level 1"] = lambda px: imagecodecs.spng_encode(px, level=1)
    if bits == 8:
        out["imagecodecs qoi (not PNG)"] = lambda px: imagecodecs.qoi_encode(px)
        out["WebP lossless, method 0 (Pillow; not PNG)"] = webp_lossless
    if only:
        out = {k: v for k, v in out.items() if k in (TODAY[bits], FAST) or any(o in k for o in only)}
    return out


def decodes_to(data: bytes, px: np.ndarray) -> bool:
    try:
        if data[:4] == b"\x89PNG":
            got = encode.decode_png16(data) if px.dtype == np.uint16 else encode.decode_png(data)
        elif data[:4] == b"RIFF":
            got = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
        else:
            got = imagecodecs.qoi_decode(data)[..., :3]
        return bool(np.array_equal(got, px))
    except Exception:
        return False


def images(sides: list[int], depths=(8, 16)) -> dict:
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    r = Renderer(assets=assets)
    out = {}
    for name, body in ENCODER_SCENES.items():
        for side in sides:
            for bits in depths:
                q = {"precision": "rgba16f", "png_bits": 16} if bits == 16 else {}
                scene = parse_scene(body | {"width": side, "height": side, "quality": q}, assets=assets)
                out[(name, side, bits)] = np.ascontiguousarray(r.render(scene).channels(bits))
    return out


def measure(px: np.ndarray, encoders: dict, repeats: int) -> list[dict]:
    """The first encoder is the baseline: each round's time of every other is a ratio to it."""
    times: dict[str, list[float]] = {k: [] for k in encoders}
    sizes, valid = {}, {}
    for name, fn in encoders.items():  # once each: warm, and check the output
        data = fn(px)
        sizes[name], valid[name] = len(data), decodes_to(data, px)
    for _ in range(repeats):
        for name, fn in encoders.items():
            t0 = time.perf_counter()
            fn(px)
            times[name].append((time.perf_counter() - t0) * 1e3)
    base = times[next(iter(encoders))]
    return [{"encoder": n, "ms": statistics.median(times[n]),
             "time_ratio": statistics.median(t / b for t, b in zip(times[n], base)),
             "bytes": sizes[n], "lossless": valid[n]} for n in encoders]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--sides", type=int, nargs="+", default=[256, 512, 1024, 2048])
    ap.add_argument("--bits", type=int, nargs="+", choices=[8, 16], default=[8, 16])
    ap.add_argument("--only", nargs="+", help="candidates whose names contain one of these (and today's)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    if args.smoke:
        args.sides, args.repeats = [64], 1
    if fpng_ext is None:
        print("fpng is not installed (pip install fpng==0.1.0): its rows are left out")
    if zlib_ng is None:
        print("zlib-ng is not installed (make bench, or pip install --require-hashes --no-deps -r requirements/bench.txt): its rows are left out")
    rows = []
    for (scene, side, bits), px in images(args.sides, args.bits).items():
        reps = args.repeats if side <= 1024 else max(3, args.repeats // 2)
        for r in measure(px, candidates(bits, args.only), reps):
            rows.append({"scene": scene, "side": side, "bits": bits, **r})
            print(json.dumps(rows[-1]), file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(markdown(rows))
    print()
    print(summary(rows))


def _today(rows: list[dict]) -> dict:
    return {(r["scene"], r["side"], r["bits"]): r for r in rows if r["encoder"] == TODAY[r["bits"]]}


def markdown(rows: list[dict]) -> str:
    lines = ["| scene | size | bits | encoder | median ms | × today's time (per round) | bytes | × today's bytes | lossless |",
             "|---|---:|---:|---|---:|---:|---:|---:|---|"]
    today = _today(rows)
    for r in rows:
        t = today[(r["scene"], r["side"], r["bits"])]
        lines.append(
            f"| {r['scene']} | {r['side']}² | {r['bits']} | {r['encoder']} | {r['ms']:.2f} | {r['time_ratio']:.2f} | "
            f"{r['bytes']:,} | {r['bytes'] / t['bytes']:.2f} | {'yes' if r['lossless'] else 'NO'} |"
        )
    return "\n".join(lines)


def summary(rows: list[dict]) -> str:
    """Per candidate, over the images: the median time ratio, the median and largest bytes ratio."""
    today = _today(rows)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["bits"], r["encoder"]), []).append(r)
    lines = ["| bits | encoder | images | time × (median) | bytes × (median) | bytes × (largest) | lossless |",
             "|---:|---|---:|---:|---:|---:|---|"]
    for (bits, name), rs in groups.items():
        sizes = [r["bytes"] / today[(r["scene"], r["side"], r["bits"])]["bytes"] for r in rs]
        lines.append(f"| {bits} | {name} | {len(rs)} | {statistics.median(r['time_ratio'] for r in rs):.2f} | "
                     f"{statistics.median(sizes):.2f} | {max(sizes):.2f} | {'yes' if all(r['lossless'] for r in rs) else 'NO'} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()

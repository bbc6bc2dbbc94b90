"""A target's pixels read in the image's orientation and layout, straight into their arrays.

Decision (issue 31.2; the figures in docs/benchmarks.md): GL's rows run bottom-up and the
image's top-down, and the colour target is RGBA.  Reading RGBA and flipping and slicing it
in numpy cost 2.2–3.1 ms at 512² (numpy's copy of 3 channels out of 4 is the slow part).
Here the driver writes the rows top-first (GL_MESA_pack_invert: llvmpipe has it, and a read
with it costs what one that flips nothing does) and packs the RGB into the array the render
returns (0.4–0.5 ms at 512²); the alpha, the coverage, is a view into a second, RGBA read,
which is a memcpy in Mesa (0.05–0.2 ms; GL_ALPHA alone is packed as slowly as the RGB, and
core GL's read formats omit it).  A GL without the extension gets one row-reversing copy
(0.05 ms at 512²).

Rendering upside down instead, glClipControl(GL_UPPER_LEFT, ...) and no flip at all, was
measured and is not bit-identical: gl_FragCoord.y and dFdy change sign under it (the Monte
Carlo environment's per-pixel hash, a student's derivatives), and MSAA's sample pattern and
the fill rule's ties are not symmetric under the flip (up to 62/255 on edges).
"""

from __future__ import annotations

import moderngl
import numpy as np

from server.gpu.depth import gl

GL_PACK_INVERT_MESA = 0x8758
GL_NO_ERROR = 0
MODERNGL_DTYPES = {np.dtype(np.uint8): "f1", np.dtype(np.float32): "f4"}


def probe(ctx: moderngl.Context) -> bool:
    """Whether this GL writes a read's rows top-first (GL_MESA_pack_invert), found by reading
    a 1×2 target whose rows differ (an extension string can lie).  The context must be
    current; the caller's next job resets the GL state it leaves."""
    if "GL_MESA_pack_invert" not in ctx.extensions:
        return False
    g = gl()
    for _ in range(64):  # an error left before is not the probe's (bounded: a lost context repeats it)
        if g.get_error() == GL_NO_ERROR:
            break
    color = ctx.renderbuffer((1, 2), components=4)
    fbo = ctx.framebuffer(color_attachments=[color])
    try:
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        fbo.clear(1.0, 1.0, 1.0, 1.0, viewport=(0, 1, 1, 1))  # GL's row 1: the image's top
        out = np.zeros((2, 1, 3), np.uint8)
        _read_into(fbo, out, 3, invert=True)
        return g.get_error() == GL_NO_ERROR and out[:, 0, 0].tolist() == [255, 0]
    finally:
        fbo.release()
        color.release()


def read_image(fbo: moderngl.Framebuffer, invert_rows: bool, height: int, width: int,
               dtype: type) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) colour, C-contiguous, and (H, W) alpha, a view, of ``fbo``'s first
    attachment, row 0 the top (uint8 or float32, unclamped).  ``invert_rows``: the GL's
    (:func:`probe`)."""
    dtype = np.dtype(dtype)
    rgb = np.empty((height, width, 3), dtype)
    rgba = np.empty((height, width, 4), dtype)
    _read_into(fbo, rgb, 3, invert_rows)
    _read_into(fbo, rgba, 4, invert_rows)
    if not invert_rows:
        # A copy, not a view: numpy calls a flipped 1-pixel-wide view contiguous and hands it
        # on with its negative strides, which the PNG encoder refuses.
        return rgb[::-1].copy(), rgba[::-1, :, 3]
    return rgb, rgba[..., 3]


def _read_into(fbo: moderngl.Framebuffer, out: np.ndarray, components: int, invert: bool) -> None:
    g = gl()
    if invert:
        g.pixel_store(GL_PACK_INVERT_MESA, 1)
    try:
        fbo.read_into(out, components=components, alignment=1, dtype=MODERNGL_DTYPES[out.dtype])
    finally:
        if invert:
            g.pixel_store(GL_PACK_INVERT_MESA, 0)  # context state: every later read would inherit it

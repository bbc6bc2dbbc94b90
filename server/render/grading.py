"""Grading's render side: one pair's images rendered (or the reference image loaded, or
decoded from the PNG the web process's cache holds) and compared where the renderer is,
so that the metrics neither run on the web process's event loop nor wait for one another
across processes.  The web side (server/quality/grading.py: grade) builds the pairs and
assembles the grade.
"""

from __future__ import annotations

import asyncio
from functools import partial
from typing import Any, Awaitable, Callable

import numpy as np

from server.encode import decode_png, encode_png, png_data_url
from server.errors import ShadeplayError
from server.protocol import GradePair
from server.quality.metrics import compare, identical, passes, reason
from server.scene.schema import Scene

RenderPng = Callable[[Scene], Awaitable[bytes]]


def evaluate_pair(reference: Callable[[], np.ndarray], submission: Callable[[], np.ndarray] | None,
                  pair: GradePair) -> dict:
    """One scene's grade from its two images: ``submission`` None means the submission's
    scene is the reference's (the same canonical JSON), so its render is the same image.
    Errors are the entry's, as grade() reports them."""
    metric, threshold, tolerance = pair.metric, pair.threshold, pair.tolerance
    try:
        ref = reference()
    except ShadeplayError as exc:
        return {"passed": False, "error": exc.to_dict(), "reason": f"the reference could not be rendered: {exc.message}"}
    try:
        sub = ref if submission is None else submission()
    except ShadeplayError as exc:
        return {"passed": False, "error": exc.to_dict(), "reason": exc.message}
    images = {"images": pair_images(ref, sub, pair)} if pair.images else {}
    if ref.shape != sub.shape:
        msg = f"the reference image is {ref.shape[1]}×{ref.shape[0]}, the render {sub.shape[1]}×{sub.shape[0]}"
        return {"passed": False, "error": {"type": "size_mismatch", "message": msg}, "reason": msg, **images}
    c = identical(ref.shape) if sub is ref or np.array_equal(ref, sub) else compare(ref, sub, tolerance)
    ok = passes(metric, getattr(c, metric), threshold)
    return {"passed": ok, **c.scores(), "heatmap": c.heatmap_data_url(), **images,
            "reason": None if ok else reason(metric, c, threshold, tolerance)}


def pair_images(ref: np.ndarray, sub: np.ndarray, pair: GradePair) -> dict:
    """The pair's two images as PNG data URLs, encoded here, where the pixels are.  A
    reference that came as PNG bytes (the web process's cache) is left out: the web process
    has those bytes and fills it in (grade()), so they do not cross the pipe twice; the
    submission too when it is the reference's scene (the same image)."""
    out = {}
    if "png" not in pair.reference:
        out["reference"] = png_data_url(encode_png(np.ascontiguousarray(ref)))
    if pair.submission is not None:
        out["submission"] = png_data_url(encode_png(np.ascontiguousarray(sub)))
    elif "reference" in out:
        out["submission"] = out["reference"]
    return out


def grade_pair(render_pixels: Callable[[Scene], np.ndarray], assets, pair: GradePair) -> dict:
    """A render process's pair: rendered to pixels and compared here.  A reference sent as
    PNG bytes (8 bits, the encoder's lossless round trip of a render's pixels) decodes to
    the very pixels its render gives, so a cached reference grades bit for bit as one
    rendered here."""
    ref = pair.reference
    if "image" in ref:
        reference = partial(assets.image, ref["image"])
    elif "png" in ref:
        reference = partial(decode_png, ref["png"])
    else:
        reference = partial(render_pixels, ref["scene"])
    sub = pair.submission
    return evaluate_pair(reference, None if sub is None else partial(render_pixels, sub), pair)


class PngPairs:
    """A PairGrader (server/quality/grading.py) over a function scene -> PNG bytes: each
    pair's images rendered through it, decoded, and compared on a thread (the queue
    worker's grade, server/render/queue_worker.py)."""

    def __init__(self, render: RenderPng, assets) -> None:
        self.render, self.assets = render, assets

    async def grade_pair(self, pair: dict) -> dict:
        job = GradePair(**pair)
        if job.debug and job.debug.get("sleep_s"):
            # Test hook (sent only with SHADEPLAY_TEST_HOOKS), as a render process's pair sleeps.
            await asyncio.sleep(float(job.debug["sleep_s"]))
        images: dict[str, Any] = {}

        async def pixels(side: str, spec) -> None:
            try:
                if side == "reference" and "image" in spec:
                    images[side] = self.assets.image(spec["image"])
                else:
                    images[side] = decode_png(await self.render(spec["scene"] if side == "reference" else spec))
            except ShadeplayError as exc:
                images[side] = exc

        def get(side: str):
            def f():
                if isinstance(images[side], ShadeplayError):
                    raise images[side]
                return images[side]
            return f

        await pixels("reference", job.reference)
        if job.submission is not None and not isinstance(images["reference"], ShadeplayError):
            await pixels("submission", job.submission)
        sub = None if job.submission is None else get("submission")
        return await asyncio.to_thread(evaluate_pair, get("reference"), sub, job)

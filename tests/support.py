"""Shared measuring helpers for the tests (numpy only)."""

from __future__ import annotations

import numpy as np

from server.scene.parse import parse_scene


def scene(**fields):
    """A validated scene: the defaults of SCENE.md with ``fields`` replaced."""
    return parse_scene(fields)


def erode(mask: np.ndarray, iterations: int = 1) -> np.ndarray:
    """Binary erosion with a 3×3 square: keeps pixels whose neighbours are all set."""
    m = mask.copy()
    for _ in range(iterations):
        p = np.pad(m, 1, constant_values=False)
        out = np.ones_like(m)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                out &= p[dy : dy + m.shape[0], dx : dx + m.shape[1]]
        m = out
    return m


def errors_255(gpu: np.ndarray, reference_255: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """(max, RMS) of |gpu − reference| over ``mask``, in units of 1/255."""
    d = np.abs(gpu.astype(np.float64) - reference_255)[mask]
    assert d.size > 0, "the comparison mask is empty"
    return float(d.max()), float(np.sqrt(np.mean(d * d)))


def interior(reference_mask: np.ndarray, coverage: np.ndarray | None = None, margin: int = 2) -> np.ndarray:
    """Pixels away from the silhouette: inside the analytic surface (and fully covered by
    the mesh) with ``margin`` pixels to spare."""
    m = reference_mask.copy()
    if coverage is not None:
        m &= coverage >= 0.999
    return erode(m, margin)


def wait_for_job(client, url: str, timeout: float = 60, poll: float = 0.05) -> dict:
    """Poll GET ``url`` (a /v1/jobs/{id}) until the job is done or failed."""
    import time

    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        job = client.get(url).json()
        if job["status"] in ("done", "failed"):
            return job
        time.sleep(poll)
    raise AssertionError(f"job {url} did not finish in {timeout} s")

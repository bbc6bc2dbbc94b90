"""The free-space floor: writes that would fill the disk are refused before they start.

Uploads, bakes and new jobs call :func:`require_free` on the directory they write to; below
``SHADEPLAY_MIN_FREE_MB`` they get 507 ``insufficient_storage`` and nothing is written.
"""

from __future__ import annotations

import os

from server.errors import ShadeplayError

MiB = 1024 * 1024


def free_mb(path: str | os.PathLike) -> float:
    """Free space, MiB, for an unprivileged writer on the file system holding ``path``
    (its nearest existing parent, when ``path`` is not made yet)."""
    path = os.path.abspath(os.fspath(path))
    while not os.path.exists(path):
        parent = os.path.dirname(path)
        if parent == path:
            break
        path = parent
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize / MiB


def require_free(path: str | os.PathLike, min_free_mb: int, what: str) -> None:
    """Raise 507 insufficient_storage when ``path``'s file system is below the floor."""
    if min_free_mb <= 0:
        return
    free = free_mb(path)
    if free < min_free_mb:
        raise ShadeplayError(
            "insufficient_storage",
            f"{what} refused: the service's disk has {free:.0f} MiB free, below its floor of "
            f"{min_free_mb} MiB (SHADEPLAY_MIN_FREE_MB); try again later",
            status=507,
            headers={"Retry-After": "60"},
        )

from __future__ import annotations

import os
import tempfile

import pytest

# Uploaded assets of the test run go to a directory of its own, never ./data/assets.
os.environ.setdefault("SHADEPLAY_ASSET_DIR", tempfile.mkdtemp(prefix="shadeplay-assets-"))
os.environ.setdefault("SHADEPLAY_JOBS_DB", os.path.join(tempfile.mkdtemp(prefix="shadeplay-jobs-"), "jobs.sqlite3"))


@pytest.fixture(scope="session")
def assets():
    from server.assets.library import Assets
    from server.assets.store import AssetStore

    return Assets(AssetStore(os.environ["SHADEPLAY_ASSET_DIR"]))


@pytest.fixture(scope="session")
def renderer(assets):
    """An in-process renderer for GPU tests (the test process is not the web process)."""
    from server.gpu.renderer import Renderer

    return Renderer(assets=assets)


@pytest.fixture(scope="session")
def client():
    """The real app with two spawned render processes."""
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    with TestClient(create_app(Settings(workers=2))) as c:
        yield c

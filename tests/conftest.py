from __future__ import annotations

import os
import tempfile

import pytest

# Uploaded assets and jobs of the test run go to directories of their own, never ./data.
# This runs before any test module imports the server (get_settings() is cached once read).
os.environ.setdefault("SHADEPLAY_ASSET_DIR", tempfile.mkdtemp(prefix="shadeplay-assets-"))
os.environ.setdefault("SHADEPLAY_JOBS_DB", os.path.join(tempfile.mkdtemp(prefix="shadeplay-jobs-"), "jobs.sqlite3"))
# Each xdist worker inherits the controller's environment, so it gets its own subdirectory
# of those: two processes writing one store would see each other's files (an upload's
# temporary file among them).
_WORKER = os.environ.get("PYTEST_XDIST_WORKER")
if _WORKER and os.environ.get("SHADEPLAY_TEST_WORKER_DIRS") != _WORKER:
    os.environ["SHADEPLAY_ASSET_DIR"] = os.path.join(os.environ["SHADEPLAY_ASSET_DIR"], _WORKER)
    _jobs = os.environ["SHADEPLAY_JOBS_DB"]
    os.environ["SHADEPLAY_JOBS_DB"] = os.path.join(os.path.dirname(_jobs), _WORKER, os.path.basename(_jobs))
    os.makedirs(os.path.dirname(os.environ["SHADEPLAY_JOBS_DB"]), exist_ok=True)
    os.environ["SHADEPLAY_TEST_WORKER_DIRS"] = _WORKER  # once, should conftest be imported again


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

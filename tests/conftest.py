from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def renderer():
    """An in-process renderer for GPU tests (the test process is not the web process)."""
    from server.gpu.renderer import Renderer

    return Renderer()


@pytest.fixture(scope="session")
def client():
    """The real app with two spawned render processes."""
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    with TestClient(create_app(Settings(workers=2))) as c:
        yield c

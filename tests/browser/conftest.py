"""The playground's fixtures: one live server for the browser tests, a chromium per module, and a page
(desktop or phone) per test, whose end state is kept as a screenshot and which fails the
test on any page error or console error."""

from __future__ import annotations

import pytest

from tests.browser.chromium import chromium
from tests.browser.playground import ARTIFACTS, open_page
from tests.live import LiveServer


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    s = LiveServer(workers=2, data_dir=d)
    yield s
    s.stop()


# One chromium per module: a Playwright session may not nest inside another (test_decode.py
# launches its own).
@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


@pytest.fixture
def page(server, browser, request):
    page, errors = open_page(browser, server, request)
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    assert not errors, errors
    page.context.close()


@pytest.fixture
def phone(server, browser, request):
    page, errors = open_page(browser, server, request, viewport={"width": 390, "height": 844})
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=False)
    assert not errors, errors
    page.context.close()

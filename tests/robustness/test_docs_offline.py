"""/docs and /redoc work offline: Swagger UI and ReDoc come from static/vendor/ (built by
scripts/build-vendor.sh from npm, pinned by its lock, licence and version beside them), and
the pages reference no other host, in their HTML or in what a real browser then loads."""

from __future__ import annotations

import re
from urllib.parse import urlsplit

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from tests.browser.chromium import MISSING, MISSING_REASON, chromium
from tests.live import ROOT, LiveServer

PAGES = ("/docs", "/redoc")
# Any absolute or scheme-relative URL in the page: none may name a host.
ABSOLUTE = re.compile(r"""(?:https?:)?//[A-Za-z0-9.-]+""")


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(workers=1, log_level="WARNING"))) as c:
        yield c


@pytest.mark.parametrize("page", PAGES)
def test_docs_page_references_no_external_host(client, page):
    r = client.get(page)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert ABSOLUTE.findall(r.text) == [], f"{page} names a host"
    assets = re.findall(r"""(?:src|href)=["']([^"']+)["']""", r.text)
    assert any(a.endswith(".js") for a in assets), assets
    for asset in assets:
        got = client.get(asset)
        assert got.status_code == 200 and len(got.content) > 500, asset  # served, from static/vendor


@pytest.mark.parametrize("name, package", [("swagger-ui", "swagger-ui-dist"), ("redoc", "redoc")])
def test_vendored_docs_assets_carry_licence_and_version(name, package):
    d = ROOT / "static" / "vendor" / name
    assert (d / "LICENSE").read_text().strip()
    version = (d / "VERSION.txt").read_text()
    assert version.startswith(f"{package} ") and "sha512-" in version
    lock = (ROOT / "scripts" / "vendor" / "package-lock.json").read_text()
    assert f'"node_modules/{package}"' in lock and version.split()[1] in lock


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    d = tmp_path_factory.mktemp("docs")
    s = LiveServer(workers=1, data_dir=d)
    yield s
    s.stop()


@pytest.mark.skipif(MISSING, reason=MISSING_REASON)
@pytest.mark.parametrize("page, rendered", [("/docs", ".swagger-ui .opblock"), ("/redoc", "[data-section-id]")])
def test_docs_render_in_a_browser_loading_nothing_from_elsewhere(live, page, rendered):
    hosts: list[str] = []
    with chromium() as browser:
        context = browser.new_context()
        context.on("request", lambda req: hosts.append(urlsplit(req.url).netloc or req.url))
        tab = context.new_page()
        tab.goto(live.url + page)
        tab.wait_for_selector(rendered, timeout=60_000)  # the operations are drawn
    local = urlsplit(live.url).netloc
    assert hosts and set(hosts) <= {local, "data:"} | {h for h in hosts if h.startswith(("data:", "blob:"))}, set(hosts)

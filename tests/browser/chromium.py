"""Debian's chromium, driven by Playwright (its own browser download fails here): one place
for the binary and the flags every browser test launches it with."""

from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking")
# A skipif for tests that need the browser (make test installs it; a bare checkout may not).
MISSING = not Path(CHROMIUM).exists()
MISSING_REASON = "Debian's chromium is not installed (make test installs it)"


@contextlib.contextmanager
def chromium(*extra_flags: str):
    """A launched headless chromium, closed on exit."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=[*FLAGS, *extra_flags])
        try:
            yield browser
        finally:
            browser.close()

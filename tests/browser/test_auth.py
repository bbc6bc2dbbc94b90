"""The playground against each auth mode, in a real browser: with tokens required it asks
once (one dialog however many requests were turned away), says why it asks again after a
wrong token, renders with the right one and keeps it for the tab (a reload does not ask, a
new tab does); anonymous (optional) and local (off) use never see the dialog."""

from __future__ import annotations

import os
import subprocess

import pytest

from server.auth.tokens import TokenStore
from server.config import Settings
from tests.browser.playground import axe_violations, image_stats
from tests.live import LiveServer

# Counts the dialogs the page opens and the 401 answers it gets.
COUNT_DIALOGS = """
window.__dialogs = 0;
window.__401 = 0;
const showModal = HTMLDialogElement.prototype.showModal;
HTMLDialogElement.prototype.showModal = function () { window.__dialogs += 1; return showModal.call(this); };
const fetch0 = window.fetch;
window.fetch = async (...args) => { const r = await fetch0(...args); if (r.status === 401) window.__401 += 1; return r; };
"""
ASKING = "() => document.getElementById('token-dialog').open"
RENDERED = "() => window.__playground && window.__playground.appliedFull > 0"


@pytest.fixture(scope="module")
def required(tmp_path_factory):
    """A service that wants a token on every /v1 route, its tokens in a file."""
    d = tmp_path_factory.mktemp("auth-required")
    tokens = d / "tokens.json"
    store = TokenStore.open(Settings(tokens_file=str(tokens), jobs_db=str(d / "j.db")))
    s = LiveServer(workers=1, data_dir=d, auth="required", tokens_file=str(tokens))
    s.tokens = {"student": store.add("ada", "student")}
    yield s
    s.stop()


@pytest.fixture(scope="module")
def optional(tmp_path_factory):
    """A service where a token is optional (anonymous students), its tokens in the jobs database."""
    d = tmp_path_factory.mktemp("auth-optional")
    s = LiveServer(workers=1, data_dir=d, auth="optional")
    yield s
    s.stop()


def tab(browser_or_context, server, sent=None):
    """A new tab (in a new context, given the browser) at the playground, not yet waited on;
    ``sent`` collects the Authorization header of every /v1 request (None if absent)."""
    context = browser_or_context
    if hasattr(context, "new_context"):
        context = context.new_context(viewport={"width": 1280, "height": 800})
        context.add_init_script(COUNT_DIALOGS)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # A 401 or 403 is logged by chromium as a failed load: that is the answer under test.
    page.on("console", lambda m: m.type == "error" and not any(f"status of {c}" in m.text for c in (401, 403)) and errors.append(m.text))
    if sent is not None:
        page.on("request", lambda r: "/v1/" in r.url and sent.append(r.headers.get("authorization")))
    page.goto(server.url + "/")
    page.errors = errors
    return page


def submit(page, token):
    page.fill("#token-input", token)
    page.press("#token-input", "Enter")


def test_required_asks_once_says_why_and_keeps_the_token_for_the_tab(browser, required, tmp_path):
    token = required.tokens["student"]
    page = tab(browser, required)
    page.wait_for_function(ASKING)
    assert page.evaluate("() => document.activeElement.id") == "token-input"  # focus moved in
    assert required.client.get("/v1/assets").json()["message"] in page.inner_text("#token-reason")  # the server's words
    # Three more requests turned away while the dialog is open wait on the same dialog; a
    # fourth, aborted meanwhile (as the live preview aborts a superseded render), ends as an
    # AbortError and leaves the dialog to the others.
    page.evaluate("""() => import('/api.js').then((api) => {
        window.__waiting = Promise.all([api.getJson('/v1/assets'), api.getJson('/v1/assets'),
            api.postJson('/v1/render', {width: 16, height: 16}).then((r) => r.status)]);
        window.__abort = new AbortController();
        api.postJson('/v1/render', {width: 16, height: 16}, window.__abort.signal).then(() => 'sent', (e) => e.name)
            .then((how) => { window.__aborted = how; });
    })""")
    page.wait_for_function("() => window.__401 >= 5")
    page.evaluate("() => window.__abort.abort()")
    assert page.wait_for_function("() => window.__aborted").json_value() == "AbortError"
    assert page.evaluate(ASKING)
    submit(page, "spt_not-a-token")
    page.wait_for_function("() => document.getElementById('token-dialog').open && document.getElementById('token-reason').textContent.includes('did not accept')")
    assert page.evaluate("() => sessionStorage.getItem('shadeplay.token')") is None  # the rejected one is forgotten
    submit(page, token)
    page.wait_for_function(RENDERED)
    assert page.evaluate("() => window.__waiting.then(([a, b, render]) => [a.builtin.length > 0, b.builtin.length > 0, render])") == [True, True, 200]
    assert page.evaluate("() => window.__dialogs") == 2  # once at first, once after the wrong token
    stats = image_stats(page)
    assert stats["width"] == 512 and stats["pixels"] > 20_000 and stats["highlight"] > 0, stats  # the lit sphere
    assert page.evaluate("() => sessionStorage.getItem('shadeplay.token')") == token
    assert page.is_visible("#sign-out")
    page.click("#copy-curl")  # the command names the token, never holds it
    page.wait_for_function("() => window.__playground.copied")
    command = page.evaluate("() => window.__playground.copied")
    assert "$SHADEPLAY_TOKEN" in command and token not in command
    subprocess.run(["bash", "-c", command], cwd=tmp_path, env={**os.environ, "SHADEPLAY_TOKEN": token}, check=True, timeout=60)
    assert (tmp_path / "shadeplay.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    page.reload()  # same tab: the token stays
    page.wait_for_function(RENDERED)
    assert page.evaluate("() => window.__dialogs") == 0

    other = tab(page.context, required)  # a new tab of the same browser asks afresh: its own sessionStorage
    other.wait_for_function(ASKING)
    other.keyboard.press("Escape")  # "not now": no more questions, the 401 is an error in words
    other.wait_for_function("() => window.__playground.ready && document.getElementById('error').textContent.includes('Not rendered')")
    assert not other.evaluate(ASKING) and other.evaluate("() => window.__dialogs") == 1
    other.click("#sign-in")  # until the user asks to sign in
    other.wait_for_function(ASKING)
    assert axe_violations(other) == []  # the dialog, open
    submit(other, token)
    other.wait_for_function(RENDERED)
    assert other.evaluate("() => document.activeElement.id") == "sign-out"  # focus back in the header

    page.click("#sign-out")  # forgetting the token: the next request asks again
    assert page.evaluate("() => sessionStorage.getItem('shadeplay.token')") is None
    page.click("#render")
    page.wait_for_function(ASKING)
    assert page.errors == [] and other.errors == [], (page.errors, other.errors)
    page.context.close()


def test_a_role_too_low_is_an_error_not_a_question(browser, required):
    page = tab(browser, required)
    page.wait_for_function(ASKING)
    submit(page, required.tokens["student"])
    page.wait_for_function(RENDERED)
    got = page.evaluate("() => import('/api.js').then((api) => api.getJson('/healthz').then(() => null, (e) => [e.status, e.body.type]))")
    assert got == [403, "forbidden"]
    assert page.evaluate("() => window.__dialogs") == 1 and not page.evaluate(ASKING)
    page.context.close()


def test_optional_renders_anonymously_without_asking(browser, optional):
    sent = []
    page = tab(browser, optional, sent)
    page.wait_for_function(RENDERED)
    assert page.evaluate("() => window.__dialogs") == 0
    assert sent and set(sent) == {None}
    assert page.errors == []
    page.context.close()


def test_auth_off_never_asks_nor_sends_a_header(browser, server):
    sent = []
    page = tab(browser, server, sent)
    page.wait_for_function(RENDERED)
    assert page.evaluate("() => window.__dialogs") == 0
    assert sent and set(sent) == {None}
    assert not page.is_visible("#sign-out")
    assert page.errors == []
    page.context.close()


def test_a_request_aborted_while_its_401_body_arrives_ends_as_an_abort(browser, required):
    """The live preview aborts a superseded render at any moment, and ignores only an
    AbortError.  Here the abort lands after the 401's head and before its body is read, and
    the body's stream errors (Chromium rejects that read with a TypeError; a CI run caught
    the real race, where the request ended as an "http_error" ApiError, name "Error")."""
    page = tab(browser, required)
    page.wait_for_function(ASKING)
    how = page.evaluate("""() => import('/api.js').then((api) => {
        const abort = new AbortController();
        const fetch0 = window.fetch;
        window.fetch = async (path, init) => {
            // A 401 whose body never arrives: the abort errors its stream.
            const body = new ReadableStream({ start(c) {
                init.signal.addEventListener('abort', () => c.error(init.signal.reason), { once: true });
            } });
            queueMicrotask(() => abort.abort());
            return new Response(body, { status: 401, headers: { 'Content-Type': 'application/json' } });
        };
        return api.postJson('/v1/render', {width: 16, height: 16}, abort.signal)
            .then(() => 'sent', (e) => e.name).finally(() => { window.fetch = fetch0; });
    })""")
    assert how == "AbortError"
    page.context.close()

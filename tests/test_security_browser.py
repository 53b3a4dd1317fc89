"""Hardening, part 2, in a real browser (Debian's Chromium): links, foreign servers, rebinding.

An attacker runs its own viser server on another port of 127.0.0.1 that puts
``<img src=x onerror=...>`` into every page that connects to it (and would run any script it
likes with ``RunJavascriptMessage``). Opening the explorer with ``?websocket=`` naming that
server must not let any of it run: the server strips the override (a redirect), and even a
page that still has it in its URL cannot connect anywhere but its own origin (connect-src).

Skips without Chromium and Playwright; under CI (``CI`` set) fails instead, like
tests/test_browser.py.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
import viser
from browser import ARGS, CHROMIUM, ENABLE_HINT, MAX_TRIANGLES, PLOTS_READY, unavailable_reason
from scalejam_app.server import Explorer

reason = unavailable_reason()
if reason is not None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}", pytrace=False)
    pytest.skip(f"{reason}; {ENABLE_HINT}", allow_module_level=True)

BENIGN = ("GL Driver Message", "THREE.Clock", "GPU stall")
# Collects content-policy violations in the page (the worker's are seen by the attacker: none).
WATCH = ("window.__violations = []; document.addEventListener('securitypolicyviolation', "
         "e => window.__violations.push([e.violatedDirective, e.blockedURI]));")
PAYLOAD = '<img src=x onerror="window.__pwned = (window.__pwned || 0) + 1">'


@contextmanager
def browser_page(extra_args: tuple[str, ...] = ()) -> Iterator[Any]:
    """Chromium as tests/browser.py launches it (fresh profile), with extra arguments."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, tempfile.TemporaryDirectory(prefix="scalejam-chromium-") as ud:
        ctx = p.chromium.launch_persistent_context(
            ud, executable_path=CHROMIUM, args=[*ARGS, *extra_args], headless=True,
            viewport={"width": 1400, "height": 900})
        try:
            page = ctx.new_page()
            page.add_init_script(WATCH)
            yield page
        finally:
            ctx.close()


@pytest.fixture
def attacker():
    """A real viser server on another port that attacks every page connecting to it."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    connected: list[int] = []
    server.gui.add_html(PAYLOAD)

    @server.on_client_connect
    def _(client: viser.ClientHandle) -> None:
        connected.append(client.client_id)
        client.gui.add_html(PAYLOAD)
        client.run_javascript("window.__pwned = (window.__pwned || 0) + 100;")

    server.connected = connected  # type: ignore[attr-defined]
    yield server
    server.stop()


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


def test_the_page_renders_and_plots_under_its_content_policy(explorer):
    problems: list[str] = []
    with browser_page() as page:
        page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
                if m.type == "error" and not any(b in m.text for b in BENIGN) else None)
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        r = page.goto(explorer.url)
        assert r is not None and "frame-ancestors 'none'" in r.headers["content-security-policy"]
        page.wait_for_function(PLOTS_READY, timeout=90_000)
        # the scene draws the assemblies, not just the axes gizmo (about 1,200 triangles)
        assert page.evaluate(MAX_TRIANGLES, [10_000, 60_000]) > 10_000
        assert page.evaluate("document.querySelector('.js-plotly-plot').data.length") > 0
        assert page.evaluate("window.__violations") == []
    assert not problems, problems


def test_a_link_naming_an_attacker_server_is_stripped_and_nothing_of_it_runs(explorer,
                                                                              attacker):
    with browser_page() as page:
        port = explorer.port
        page.goto(f"http://127.0.0.1:{port}/?preset=tension&websocket=ws://127.0.0.1:"
                  f"{attacker.get_port()}")
        assert page.url == f"http://127.0.0.1:{port}/?preset=tension"  # the override is gone
        page.wait_for_function(PLOTS_READY, timeout=90_000)  # it talks to the explorer
        assert page.evaluate("window.__pwned") is None
    assert attacker.connected == []


def test_the_content_policy_alone_keeps_the_page_from_the_attacker(explorer, attacker):
    """As if the server had not stripped the link: the browser asks for the attacker's
    ``?websocket=`` URL, the explorer's real response (and policy) is served for it, and
    viser's client reads the override from the page's URL."""
    with browser_page() as page:
        port = explorer.port
        bad = f"http://127.0.0.1:{port}/?websocket=ws://127.0.0.1:{attacker.get_port()}"
        page.route(lambda u: "websocket=" in u,
                   lambda route: route.continue_(url=f"http://127.0.0.1:{port}/"))
        page.goto(bad)
        assert page.url == bad
        page.wait_for_function("() => document.querySelector('canvas') !== null",
                               timeout=90_000)  # the client is up and trying its server
        # the same request from the page itself: refused by connect-src, and reported
        outcome = page.evaluate("""([u, p]) => new Promise(res => {
            const ws = new WebSocket(u, [p]);
            ws.onopen = () => res('open'); ws.onerror = () => res('error'); })""",
                                [f"ws://127.0.0.1:{attacker.get_port()}",
                                 f"viser-v{viser.__version__}"])
        assert outcome == "error"
        page.wait_for_function("() => window.__violations.some(v => v[0] === 'connect-src')",
                               timeout=30_000)
        # markup that reaches the page cannot run script either
        page.evaluate("document.body.insertAdjacentHTML('beforeend', '<img id=probe src=x "
                      "onerror=\"window.__pwned = 1\">')")
        page.wait_for_function("() => window.__violations.some(v => v[0] === "
                               "'script-src-attr')", timeout=30_000)
        assert page.evaluate("window.__pwned") is None
    assert attacker.connected == []


def test_the_explorer_cannot_be_framed(explorer):
    with browser_page() as page:
        page.set_content(f'<iframe src="http://127.0.0.1:{explorer.port}/"></iframe>',
                         wait_until="load")
        (frame,) = page.main_frame.child_frames
        assert frame.url == "chrome-error://chromewebdata/"  # refused: frame-ancestors 'none'


def test_a_rebound_name_gets_no_page_and_no_session():
    """``evil.test`` resolves to 127.0.0.1 (DNS rebinding): its Host is refused."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    try:
        with browser_page(("--host-resolver-rules=MAP evil.test 127.0.0.1",)) as page:
            r = page.goto(f"http://evil.test:{ex.port}/")
            assert r is not None and r.status == 403
            assert "Host is not served here" in page.content()
            r = page.goto(f"http://localhost:{ex.port}/")  # a served name works
            assert r is not None and r.status == 200
            page.wait_for_function(PLOTS_READY, timeout=90_000)
        assert ex.policy.counts["refused: host"] >= 1
    finally:
        ex.stop()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, allowed_hosts=("evil.test",))
    try:  # a name the operator allowed is served
        with browser_page(("--host-resolver-rules=MAP evil.test 127.0.0.1",)) as page:
            page.goto(f"http://evil.test:{ex.port}/")
            page.wait_for_function(PLOTS_READY, timeout=90_000)
    finally:
        ex.stop()


def test_a_token_explorer_works_from_its_url_and_sets_no_cookie():
    token = Explorer.new_token()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token=token)
    try:
        with browser_page() as page:
            page.goto(ex.url + "?preset=tension")
            page.wait_for_function(PLOTS_READY, timeout=90_000)  # its websocket found the token
            assert page.context.cookies() == []
            assert page.evaluate("window.__violations") == []
            page.reload()  # viser's client wrote ?websocket= into the URL: still works
            page.wait_for_function(PLOTS_READY, timeout=90_000)
        with browser_page() as page:
            r = page.goto(f"http://127.0.0.1:{ex.port}/")
            assert r is not None and r.status == 403
    finally:
        ex.stop()


def test_the_tab_over_the_limit_gets_a_page_that_says_so():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, max_sessions=1)
    try:
        with browser_page() as first:
            second = first.context.new_page()  # another tab
            first.goto(ex.url)
            first.wait_for_function(PLOTS_READY, timeout=90_000)
            r = second.goto(ex.url)
            assert r is not None and r.status == 503
            assert "The explorer is full" in second.content()
    finally:
        ex.stop()

"""The explorer over real websockets on 127.0.0.1 (port 0), and the ``serve`` command."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest
from scalejam_app.server import Explorer
from serverproc import read_url
from viser_client import ViserTestClient


def test_port_zero_is_read_back(explorer):
    assert explorer.port > 0
    assert explorer.url == f"http://127.0.0.1:{explorer.port}"


def test_slider_change_updates_only_that_tabs_figure(explorer):
    a, b = ViserTestClient(explorer.port), ViserTestClient(explorer.port)
    try:
        ha, hb = a.wait_ready(), b.wait_ready()
        before_b = b.plot_json(hb)
        a.set_value(a.find("wire tension f_t [N]"), 6.0)
        assert a.wait_for(lambda: '"jammed (6 N)"' in a.plot_json(ha), 20)
        time.sleep(0.5)
        assert b.plot_json(hb) == before_b  # the other tab is untouched
        assert len(explorer.sessions) == 2
    finally:
        a.close()
        b.close()
    deadline = time.monotonic() + 10
    while explorer.sessions and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not explorer.sessions  # sessions are cleaned up on disconnect


def test_shared_mode_shows_one_state_to_every_viewer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, shared=True)
    a = b = None
    try:
        a, b = ViserTestClient(ex.port), ViserTestClient(ex.port)
        ha, hb = a.wait_ready(), b.wait_ready()
        a.set_value(a.find("wire tension f_t [N]"), 7.0)
        assert b.wait_for(lambda: '"jammed (7 N)"' in b.plot_json(hb), 20)
        assert a.wait_for(lambda: '"jammed (7 N)"' in a.plot_json(ha), 20)
    finally:
        for c in (a, b):
            if c is not None:
                c.close()
        ex.stop()


def _status(c: ViserTestClient) -> str:
    texts = [str(e["props"].get("_markdown", "")) for e in c.gui.values()
             if e["type"] == "GuiMarkdownMessage"]
    return next((t for t in texts if "present" in t.lower() or "Open:" in t), "")


def test_presenter_mode_says_who_presents_and_locks_the_controls_to_them():
    """Issue 10.10: presenter mode had no indicator and no lock."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, shared=True)
    a = b = None
    try:
        a, b = ViserTestClient(ex.port), ViserTestClient(ex.port)
        ha, hb = a.wait_ready(), b.wait_ready()
        assert a.wait_for(lambda: "Open:" in _status(a) and "2 viewers" in _status(a), 20)
        a.set_value(a.find_startswith("Present ("), True)  # a presents
        assert a.wait_for(lambda: "You present" in _status(a), 20)
        assert "1 other viewer watches." in _status(a)  # (a walk read "1 other viewer watch.")
        assert b.wait_for(lambda: "presents:" in _status(b) and "you watch" in _status(b), 20)
        b.set_value(b.find("wire tension f_t [N]"), 9.0)  # refused: b watches
        assert b.wait_for(lambda: any(m.get("type") == "NotificationShowMessage"
                                      and m["props"]["title"] == "Controls locked"
                                      for _, m in b.received), 20)
        a.set_value(a.find("wire tension f_t [N]"), 8.0)  # the presenter's change goes through
        assert b.wait_for(lambda: '"jammed (8 N)"' in b.plot_json(hb), 20)
        assert ex.shared_session.state.design.load.f_t == 8.0  # 9 never reached the model
        assert ex.guard.counts["refused: locked"] >= 1
        a.close()  # the presenter leaves: open to everyone again
        a = None
        assert b.wait_for(lambda: "Open:" in _status(b), 20)
        b.set_value(b.find("wire tension f_t [N]"), 9.5)
        assert b.wait_for(lambda: '"jammed (9.5 N)"' in b.plot_json(hb), 20)
        del ha
    finally:
        for c in (a, b):
            if c is not None:
                c.close()
        ex.stop()


def test_nan_from_a_client_never_reaches_the_page(explorer):
    c = ViserTestClient(explorer.port)
    try:
        h = c.wait_ready()
        before = c.plot_json(h)
        c.set_value(c.find("wire tension f_t [N]"), float("nan"))
        time.sleep(1.0)
        assert c.plot_json(h) == before
        assert "NaN" not in before
        assert explorer.guard.counts["refused: bad value"] >= 1  # dropped before the model
        assert next(iter(explorer.sessions.values())).state.design.load.f_t == 10.0
    finally:
        c.close()


def test_share_tunnel_is_never_opened(explorer):
    assert explorer.server.request_share_url() is None


# --- the serve command ----------------------------------------------------------------------------
def _serve(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "scalejam_app.cli", "serve", "--fast-render", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_serve_help():
    out = subprocess.run([sys.executable, "-m", "scalejam_app.cli", "serve", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for flag in ("--host", "--port", "--preset", "--shared", "--fast-render", "127.0.0.1",
                 "--token-file", "--allow-host", "--max-sessions", "--max-samples"):
        assert flag in out


@pytest.mark.parametrize(("args", "needle"), [
    (["--port", "70000"], "--port 70000"),
    (["--preset", "nope"], "invalid choice"),
    (["--bogus"], "unrecognized arguments"),
])
def test_serve_bad_flags_exit_2(args, needle):
    r = subprocess.run([sys.executable, "-m", "scalejam_app.cli", "serve", *args], capture_output=True,
                       text=True, check=False, timeout=60)
    assert r.returncode == 2
    assert needle in r.stderr


def test_serve_on_a_busy_port_says_where_it_really_serves():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        proc = _serve("--port", str(port))
        try:
            url = read_url(proc)
            served = int(url.rsplit(":", 1)[1])
            assert served != port
            c = ViserTestClient(served)
            c.wait_ready()
            c.close()
        finally:
            proc.terminate()
            _, err = proc.communicate(timeout=30)
        assert f"port {port} is in use; serving on {served}" in err


def test_python_m_app_serves_on_loopback_and_warns_for_other_hosts():
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app", "--port", "0", "--fast-render",
                             "--host", "0.0.0.0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        url = read_url(proc)
        assert url.startswith("http://localhost:")
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert "WARNING" in err and "anyone" in err

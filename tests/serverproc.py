"""Start ``scalejam serve`` in a subprocess (its own interpreter and GIL) and find its port."""

from __future__ import annotations

import http.client
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def read_url(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("scalejam explorer: "):
            return line.split()[2]
        if not line and proc.poll() is not None:
            break
    raise AssertionError("serve printed no URL")


@contextmanager
def served(*args: str) -> Iterator[tuple[subprocess.Popen, int]]:
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app", "--port", "0", "--fast-render", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = read_url(proc)
        yield proc, int(url.split("/")[2].rsplit(":", 1)[1])
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def _get(port: int, path: str, headers: dict[str, str] | None = None) -> str:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers=headers or {})
        return conn.getresponse().read().decode().strip()
    finally:
        conn.close()


def healthz(port: int) -> str:
    return _get(port, "/healthz")


def status(port: int, token: str | None = None) -> str:
    """The server's ``/status`` line (``ok sessions=N``); it needs the token if one is set."""
    return _get(port, f"/t/{token}/status" if token else "/status")


def wait_until(predicate: Callable[[], bool], timeout: float = 60.0, poll: float = 0.02) -> bool:
    """Wait for a condition the server reaches by itself (the timeout only bounds a hang)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)
    return True

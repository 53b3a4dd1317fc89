"""Start ``scalejam serve`` in a subprocess (its own interpreter and GIL) and find its port."""

from __future__ import annotations

import http.client
import subprocess
import sys
import time
from collections.abc import Iterator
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
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0", "--fast-render", *args],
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


def healthz(port: int) -> str:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", "/healthz")
        return conn.getresponse().read().decode().strip()
    finally:
        conn.close()

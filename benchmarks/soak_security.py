"""Memory and honest-client latency under the attacks of hardening parts 2 and 3 (issue 15's
items 2, 3, 5, 6 and 10; issue 18's items 1, 3, 7 and 8 as b1, b3, b7, b8, b9), against ``scalejam
serve`` in its own process on 127.0.0.1.

    python benchmarks/soak_security.py               # every attack
    python benchmarks/soak_security.py --only 5 6    # some of them
    python benchmarks/soak_security.py --seconds 5   # shorter floods

For each attack: the server's RSS before, at its peak (sampled every 20 ms) and after the
attacker has gone, and the round-trip median and p95 of an honest client that keeps changing
its wire tension at 5 Hz meanwhile (tests/viser_client.py, as in benchmarks/soak_app.py).
Attacks are bounded in count and time and go only to 127.0.0.1. A server whose RSS passes
``--rss-cap`` MB is killed (the attack was not refused) and the next attack gets a new server.

The server is token-protected (``--token-file``), as on a lab server. Attacks (figures as the
issue measured them before this hardening, where it gave some):
  1  1,000 page loads whose link names another websocket server (each must be redirected)
  2  a 1.1 KB parameter file with cycles = 100 and 1e6 steps per cycle (11 GB in 57 s)
  3  an upload declared as 100 B, then fifty 40 MiB parts (2,000 MiB buffered)
  5  one 43 MiB msgpack frame (+3.1 GB, every client frozen 3.3 s)
  6  "Download plots (HTML)" clicked 50 times a second (6.8 GB; other tabs waited 5-28 s)
  4  200 GuiFormDirtyMessages of 500 KB each (rebroadcast to every tab and kept)
  5  one 43 MiB msgpack frame (+3.1 GB, every client frozen 3.3 s)
  6  "Download plots (HTML)" clicked 50 times a second (6.8 GB; other tabs waited 5-28 s)
  8  1,000 handshakes with wrong tokens (non-ASCII ones gave 500), or only a cookie
  9  1,000 handshakes with a rebound Host (evil.test)
  10 500 sessions opened at once (3.8 GB, 1,038 threads; 3.0 GB still held after)
  b1 a state of 39 cycles at 5,000 steps, then "show the robustness band" (277 MB -> 3.9 GB
     peak, 4.7 GB after the tab closed)
  b3 pin, change a value, unpin, 30 times (345 -> 830 MB, about 16 MB a cycle)
  b7 the design map on, then wire-tension changes at 20 a second (an honest p95 34 -> 700 ms)
  b8 as b7, with a fit of the largest measurement the explorer takes running meanwhile (16
     curves, 20,000 points, every free parameter; two such fits: an honest p95 47 -> 779 ms)
  b9 b8 against an honest client whose design map is on (its map needs a study core too)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import msgspec
import numpy as np
import viser._messages as vm
import websockets

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from scalejam_app.controls import label_of  # noqa: E402
from scalejam_app.studies_panel import FIT_CANDIDATES  # noqa: E402
from serverproc import read_url, rss_mb, status  # noqa: E402
from viser_client import ViserTestClient  # noqa: E402

from scalejam_core.paramfile import dumps  # noqa: E402
from scalejam_core.scenario import Scenario  # noqa: E402

MiB = 1 << 20
TOKEN = "soak-token-0123456789"


class Server:
    """``python -m scalejam_app`` on port 0 with a token file, with an RSS sampler."""

    def __init__(self, *args: str, rss_cap_mb: float) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="scalejam-soak-")
        token_file = Path(self._dir.name) / "token"
        token_file.write_text(TOKEN)
        token_file.chmod(0o600)
        self.proc = subprocess.Popen([sys.executable, "-m", "scalejam_app", "--port", "0",
                                      "--fast-render", "--token-file", str(token_file), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        self.port = int(read_url(self.proc).split("/")[2].rsplit(":", 1)[1])
        self.cap = rss_cap_mb
        self.peak = 0.0
        self.killed = False
        self._stop = threading.Event()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def _sample(self) -> None:
        while not self._stop.wait(0.02):
            try:
                rss = rss_mb(self.proc.pid)
            except (OSError, RuntimeError):
                return
            self.peak = max(self.peak, rss)
            if rss > self.cap and not self.killed:
                self.killed = True
                self.proc.kill()

    def rss(self) -> float:
        return rss_mb(self.proc.pid)

    def reset_peak(self) -> float:
        self.peak = now = self.rss()
        return now

    def close(self) -> None:
        self._stop.set()
        self.proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.communicate(timeout=30)
        self._dir.cleanup()


def client(port: int) -> ViserTestClient:
    return ViserTestClient(port, token=TOKEN)


class Honest:
    """A client changing its own wire tension at 5 Hz (with its design map on, if asked: each
    change then waits for its map too); round-trip times while running."""

    def __init__(self, port: int, design_map: bool = False) -> None:
        self.c = client(port)
        self.plot = self.c.wait_ready()
        if design_map:
            self.c.set_value(self.c.find("show the design map"), True)
        self.slider = next(u for u, e in self.c.gui.items()
                           if str(e["props"].get("label", "")).endswith("f_t [N]"))
        self.times: list[float] = []
        self.errors = 0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            v = round(2.0 + 0.01 * (i % 500), 2)
            t0 = time.perf_counter()
            try:
                self.c.set_value(self.slider, v)
            except websockets.exceptions.ConnectionClosed:
                self.errors += 1
                return
            if self.c.wait_for(lambda v=v: f'"jammed ({v:g} N)"' in self.c.plot_json(self.plot),
                               60):
                self.times.append(time.perf_counter() - t0)
            else:
                self.errors += 1
                if self.c.closed:
                    return
            i += 1
            self._stop.wait(max(0.0, 0.2 - (time.perf_counter() - t0)))

    def __enter__(self) -> Honest:
        self._t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._t.join(timeout=90)

    def summary(self) -> str:
        if not self.times:
            return f"honest client: no round trip completed, {self.errors} timed out"
        return (f"honest client: {len(self.times)} round trips, median "
                f"{statistics.median(self.times) * 1e3:.0f} ms, p95 "
                f"{np.percentile(self.times, 95) * 1e3:.0f} ms, {self.errors} timed out")


def base_params() -> dict:
    """The tension preset's parameter file, as a dict."""
    return json.loads(dumps(Scenario.from_preset("tension")))


def _params_file(cycles: int, steps: int) -> bytes:
    doc = base_params()
    doc["protocol"]["cycles"], doc["protocol"]["steps_per_cycle"] = cycles, steps
    return json.dumps(doc).encode()


def _upload(c: ViserTestClient, data: bytes, declared: int, parts: list[bytes]) -> None:
    up = c.find("Load parameters (JSON)")
    c.send(vm.FileTransferStartUpload(source_component_uuid=up, transfer_uuid="t1",
                                      filename="p.json", mime_type="application/json",
                                      part_count=len(parts), size_bytes=declared))
    for i, part in enumerate(parts):
        c.send(vm.FileTransferPart(source_component_uuid=up, transfer_uuid="t1", part_index=i,
                                   content=part))


def attack_2(port: int, seconds: float) -> str:
    data = _params_file(cycles=100, steps=1_000_000)
    c = client(port)
    try:
        c.wait_ready()
        _upload(c, data, len(data), [data])
        refused = c.wait_for(lambda: any(m.get("type") == "NotificationShowMessage"
                                         for _, m in c.received), max(seconds, 30))
        note = next((m for _, m in c.received if m.get("type") == "NotificationShowMessage"),
                    None)
        return (f"{len(data)} B file, cycles=100, 1e6 steps/cycle: "
                + (f"refused: {json.dumps(note.get('props', note))[:160]}" if refused and note
                   else "no refusal seen"))
    finally:
        c.close()


def attack_3(port: int, seconds: float) -> str:
    c = client(port)
    sent = 0
    try:
        c.wait_ready()
        up = c.find("Load parameters (JSON)")
        c.send(vm.FileTransferStartUpload(source_component_uuid=up, transfer_uuid="t1",
                                          filename="p.json", mime_type="application/json",
                                          part_count=50, size_bytes=100))
        part = b"x" * (40 * MiB)
        deadline = time.monotonic() + seconds
        for i in range(50):
            if c.closed or time.monotonic() > deadline:
                break
            try:
                c.send(vm.FileTransferPart(source_component_uuid=up, transfer_uuid="t1",
                                           part_index=i, content=part))
                sent += 1
            except websockets.exceptions.ConnectionClosed:
                break
        c.wait_for(lambda: False, 5)
        return (f"declared 100 B, sent {sent} x 40 MiB parts before the server closed: "
                f"closed={c.closed} code={c.ws.close_code}")
    finally:
        c.close()


def attack_5(port: int, seconds: float) -> str:
    c = client(port)
    try:
        c.wait_ready()
        frame = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x",
                                        "updates": {"value": "9" * (43 * MiB)}})
        with contextlib.suppress(websockets.exceptions.ConnectionClosed):
            c.send_raw(frame)
        c.wait_for(lambda: False, min(seconds, 5))
        return f"one {len(frame) / MiB:.0f} MiB frame: closed={c.closed} code={c.ws.close_code}"
    finally:
        c.close()


def attack_6(port: int, seconds: float) -> str:
    c = client(port)
    clicks = 0
    try:
        c.wait_ready()
        button = c.find("Download plots (HTML, offline)")
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds and not c.closed:
            c.set_value(button, True)
            clicks += 1
            time.sleep(max(0.0, t0 + clicks / 50.0 - time.monotonic()))  # 50 clicks a second
        c.wait_for(lambda: False, 5)  # let the exports in flight finish
        downloads = sum(m.get("type") == "FileTransferStartDownload" for _, m in c.received)
        return f"{clicks} clicks in {seconds:g} s; {downloads} downloads started by the end"
    finally:
        c.close()


def attack_10(port: int, seconds: float) -> str:
    opened: list[ViserTestClient] = []
    refused = 0
    t0 = time.monotonic()
    for _ in range(500):
        if time.monotonic() - t0 > max(seconds, 60):
            break
        try:
            opened.append(client(port))
        except websockets.exceptions.InvalidStatus:
            refused += 1
    text = f"500 sessions tried: {len(opened)} opened, {refused} refused (503)"
    for c in opened:
        c.close()
    return text


def _notified(c: ViserTestClient, title: str, timeout: float) -> dict | None:
    def find() -> dict | None:
        return next((m["props"] for _, m in c.received
                     if m.get("type") == "NotificationShowMessage"
                     and m["props"].get("title") == title), None)

    c.wait_for(lambda: find() is not None, timeout)
    return find()


def attack_b1(port: int, seconds: float) -> str:
    data = _params_file(cycles=39, steps=5000)
    c = client(port)
    try:
        c.wait_ready()
        _upload(c, data, len(data), [data])
        if _notified(c, "File loaded", 60) is None:
            return "the 39-cycle state was not loaded"
        c.set_value(c.find("show the robustness band"), True)
        note = _notified(c, "Study not computed", max(seconds, 60))
        return ("39 cycles x 5,000 steps, band on: "
                + (f"refused: {note['body'][:150]}" if note else "no refusal seen"))
    finally:
        c.close()


def attack_b3(port: int, seconds: float) -> str:
    c = client(port)
    try:
        h = c.wait_ready()
        pin, unpin = c.find("Pin as A"), c.find("Unpin")
        f_t = c.find("wire tension f_t [N]")
        done = 0
        deadline = time.monotonic() + max(seconds, 60)
        for i in range(30):
            if time.monotonic() > deadline:
                break
            v = round(3.0 + 0.1 * i, 1)
            c.set_value(pin, True)
            c.set_value(f_t, v)
            if not c.wait_for(lambda v=v: f'"jammed ({v:g} N)"' in c.plot_json(h), 60):
                break
            c.set_value(unpin, True)
            done += 1
        return f"{done} pin / change / unpin cycles"
    finally:
        c.close()


def _drag_tension(c: ViserTestClient, seconds: float) -> int:
    """Change the wire tension 20 times a second for ``seconds``; the number of changes."""
    f_t = c.find("wire tension f_t [N]")
    sent, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        c.set_value(f_t, round(3.0 + 0.01 * (sent % 500), 2))
        sent += 1
        time.sleep(0.05)
    return sent


def attack_b7(port: int, seconds: float) -> str:
    c = client(port)
    try:
        c.wait_ready()
        c.set_value(c.find("show the design map"), True)
        sent = _drag_tension(c, seconds)
        return f"design map on, {sent} wire-tension changes at 20 a second"
    finally:
        c.close()


def _measurement(curves: int = 16, rows: int = 1250) -> bytes:
    """A measurement CSV of the tension preset's own curve, ``curves`` x ``rows`` points (the
    explorer's caps: 16 curves, 20,000 points)."""
    r = Scenario.from_preset("tension").with_steps(400).run().jammed
    idx = np.linspace(0, r.t.size - 1, rows).astype(int)
    lines = ["curve,displacement_m,force_N"]
    for k in range(curves):
        lines += [f"c{k},{r.displacement[i]:.6g},{r.force[i] * (1 + 0.01 * k):.6g}" for i in idx]
    return ("\n".join(lines) + "\n").encode()


def attack_b8(port: int, seconds: float) -> str:
    data = _measurement()
    c = client(port)
    try:
        c.wait_ready()
        up = c.find("Upload measurement (CSV)")
        c.send(vm.FileTransferStartUpload(source_component_uuid=up, transfer_uuid="m1",
                                          filename="m.csv", mime_type="text/csv", part_count=1,
                                          size_bytes=len(data)))
        c.send(vm.FileTransferPart(source_component_uuid=up, transfer_uuid="m1", part_index=0,
                                   content=data))
        if _notified(c, "Measurement loaded", 60) is None:
            return "the measurement was not loaded"
        for name in FIT_CANDIDATES:  # every free parameter
            c.set_value(c.find(label_of(name), "GuiCheckboxMessage"), True)
        c.set_value(c.find("show the design map"), True)
        c.set_value(c.find("Fit"), True)
        sent = _drag_tension(c, seconds)
        done = _notified(c, "Fit done", 0) or _notified(c, "Fit stopped", 0)
        bars = [e for e in c.gui.values() if e["type"] == "GuiProgressBarMessage"]
        bar = bars[-1]  # the fit's (the busy indicator comes first)
        return (f"fit of 16 curves x 1,250 points, 10 free, design map on, {sent} wire-tension "
                f"changes at 20 a second; fit {'ended' if done else 'still running'} by then "
                f"(its progress bar at {bar['value'] or 0:.0f}%)")
    finally:
        c.close()


def _raw(port: int, request: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(request)
        return s.recv(64)


def _handshakes(port: int, seconds: float, make: Callable[[int], bytes]) -> dict[bytes, int]:
    seen: dict[bytes, int] = {}
    t0 = time.monotonic()
    for i in range(1000):
        if time.monotonic() - t0 > max(seconds, 30):
            break
        head = _raw(port, make(i))[:12]
        seen[head] = seen.get(head, 0) + 1
    return seen


WS = (b"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
      b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n")


def attack_1(port: int, seconds: float) -> str:
    seen = _handshakes(port, seconds, lambda i: (
        f"GET /t/{TOKEN}/?websocket=ws://127.0.0.1:{1024 + i} HTTP/1.1\r\n"
        f"Host: 127.0.0.1:{port}\r\n\r\n").encode())
    return f"1,000 links with ?websocket=: responses {seen}"


def attack_4(port: int, seconds: float) -> str:
    c = client(port)
    try:
        c.wait_ready()
        t0 = time.monotonic()
        sent = 0
        while sent < 200 and time.monotonic() - t0 < seconds and not c.closed:
            c.send(vm.GuiFormDirtyMessage(uuid="x" * 500_000))
            sent += 1
        late = client(port)
        late.wait_for(lambda: any(m.get("type") == "ReplayDoneMessage"
                                  for _, m in late.received), 60)
        kept = sum(m.get("type") == "GuiFormDirtyMessage" for _, m in late.received)
        late.close()
        return f"{sent} x 500 KB GuiFormDirtyMessage: a tab opened later received {kept}"
    finally:
        c.close()


def attack_8(port: int, seconds: float) -> str:
    def make(i: int) -> bytes:
        kind = i % 3
        path = (b"/t/caf\xc3\xa9-" + str(i).encode() + b"/" if kind == 0 else
                b"/t/" + TOKEN[:-1].encode() + bytes([65 + i % 26]) + b"/" if kind == 1 else b"/")
        cookie = f"Cookie: scalejam_token={TOKEN}\r\n".encode() if kind == 2 else b""
        return (b"GET " + path + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n" + cookie + WS + b"\r\n")
    seen = _handshakes(port, seconds, make)
    return f"1,000 wrong tokens (non-ASCII, near misses, cookie only): {seen}"


def attack_9(port: int, seconds: float) -> str:
    seen = _handshakes(port, seconds, lambda i: (
        f"GET /t/{TOKEN} HTTP/1.1\r\nHost: evil.test:{port}\r\n"
        f"Origin: http://evil.test:{port}\r\n").encode() + WS + b"\r\n")
    return f"1,000 rebound-Host handshakes (with the token): {seen}"


ATTACKS: dict[str, Callable[[int, float], str]] = {
    "1": attack_1, "2": attack_2, "3": attack_3, "4": attack_4, "5": attack_5, "6": attack_6,
    "8": attack_8, "9": attack_9, "10": attack_10, "b1": attack_b1, "b3": attack_b3,
    "b7": attack_b7, "b8": attack_b8, "b9": attack_b8}
HONEST_MAPS = {"b9"}  # attacks whose honest client has its design map on


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", choices=list(ATTACKS), default=list(ATTACKS))
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each flood")
    ap.add_argument("--rss-cap", type=float, default=4000.0, metavar="MB",
                    help="kill the server above this RSS (default 4000 MB)")
    args = ap.parse_args(argv)
    server: Server | None = None
    for key in args.only:
        if server is None or server.killed or server.proc.poll() is not None:
            if server is not None:
                server.close()
            server = Server(rss_cap_mb=args.rss_cap)
        honest = Honest(server.port, design_map=key in HONEST_MAPS)
        with honest:
            time.sleep(2.0)  # warm-up round trips
            honest.times.clear()
            before = server.reset_peak()
            try:
                outcome = ATTACKS[key](server.port, args.seconds)
            except Exception as e:  # the server died under it, say
                outcome = f"attack ended with {type(e).__name__}: {e}"
            time.sleep(2.0)  # round trips after the attack too
        honest.c.close()
        if server.killed:
            after = "killed"
        else:
            deadline = time.monotonic() + 30
            while (status(server.port, TOKEN) != "ok sessions=0"
                   and time.monotonic() < deadline):
                time.sleep(0.2)
            time.sleep(2.0)  # the server gives freed memory back a second after the last tab
            after = f"{server.rss():.0f} MB"
        print(f"item {key}: {outcome}\n  RSS before {before:.0f} MB, peak {server.peak:.0f} MB, "
              f"after {after}"
              + (f" (RSS passed {args.rss_cap:.0f} MB: server killed, attack NOT refused)"
                 if server.killed else "")
              + f"\n  {honest.summary()}", flush=True)
    if server is not None:
        server.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

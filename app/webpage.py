"""viser's web page under a Content-Security-Policy, and the query keys that redirect it.

viser 1.1.1 ships its client as one HTML file: a loader ``<script data-p=... data-ss=...
data-cs=...>`` decodes a base-88, zstd-compressed payload (the CSS, then the JS) with a
WebAssembly zstd decoder and inserts the JS as an inline ``<script type=module>``. Both
scripts are inline, so a policy without ``'unsafe-inline'`` must name their hashes; the
second one's text exists only after decoding, so :func:`client_page` decodes the payload here
(the same base-88 alphabet and layout as viser's ``client/vite-plugin-compress-html.mts``) and
hashes what the loader will insert. The hashes are computed from the page viser actually
serves, at first use; ``tests/test_viser_internals.py`` checks the layout this relies on.

What the policy allows, and why (checked in Chromium by ``tests/test_security_browser.py``):

* ``script-src``: the two inline scripts by hash; ``'unsafe-eval'`` because viser delivers
  plotly.js (and the explorer its small client scripts) with ``RunJavascriptMessage``, which
  the client runs with ``new Function``; ``'wasm-unsafe-eval'`` for the loader's zstd decoder
  (implied by ``'unsafe-eval'`` but named so it survives if that one is ever dropped). No
  ``'unsafe-inline'``: markup that reaches the page (``<img onerror=...>``) cannot run.
* ``worker-src blob:``: the websocket runs in a worker that the bundle builds from a Blob.
* ``style-src 'unsafe-inline'``: the loader inserts the CSS as a ``<style>`` element and
  Mantine/emotion and plotly insert more at run time; styles cannot run script.
* ``img-src 'self' data: blob:``, ``font-src 'self' data:``: the favicon is a data: URL;
  textures and images the server sends are turned into blob: URLs.
* ``connect-src 'self' ws://HOST wss://HOST data: blob:``: the explorer's own origin and its
  websocket, nothing else; data:/blob: because the bundle fetches its inlined WebAssembly and
  images from such URLs (they reach no server).
* ``frame-ancestors 'none'`` (and ``X-Frame-Options: DENY``): no page may frame the explorer;
  ``default-src``, ``object-src``, ``base-uri`` and ``form-action`` are ``'none'``.
"""

from __future__ import annotations

import base64
import functools
import hashlib
import html
import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qsl, quote, urlsplit

import numpy as np
import viser
import zstandard

__all__ = ["CLIENT_OVERRIDE_KEYS", "ClientPage", "client_page", "content_security_policy",
           "security_headers", "strip_overrides"]

VISER_INDEX = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"

# Query keys with which viser's client takes its server from the page's URL instead of the
# page's own origin: ``websocket`` (App.tsx ``searchParamKey``: the websocket to connect to)
# and ``playbackPath`` (a recording fetched from any URL and played as if a server sent it).
CLIENT_OVERRIDE_KEYS = frozenset({"websocket", "playbackPath"})

_B88 = "".join(chr(c) for c in range(0x21, 0x7F) if chr(c) not in "\"&<>'`")
_LOADER = re.compile(r'<script data-p="([^"]*)" data-ss="(\d+)" data-cs="(\d+)">(.*?)</script>',
                     re.S)


def _from_base88(text: str) -> bytes:
    """viser's base-88 decoding: 5 characters -> 4 bytes, a final group of k chars -> k-1."""
    lut = np.zeros(128, dtype=np.uint64)
    lut[np.frombuffer(_B88.encode(), dtype=np.uint8)] = np.arange(88, dtype=np.uint64)
    codes = lut[np.frombuffer(text.encode("ascii"), dtype=np.uint8)]
    n = len(codes) // 5 * 5
    weights = np.array([88**4, 88**3, 88**2, 88, 1], dtype=np.uint64)
    whole = (codes[:n].reshape(-1, 5) * weights).sum(axis=1) & np.uint64(0xFFFFFFFF)
    out = whole.astype(">u4").tobytes()
    r = len(codes) - n
    if r:
        v = 0
        for c in codes[n:]:
            v = v * 88 + int(c)
        out += (v % 256 ** (r - 1)).to_bytes(r - 1, "big")
    return out


def _csp_hash(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode()).digest()).decode() + "'"


@dataclass(frozen=True)
class ClientPage:
    """The hashes of the two scripts viser's page runs inline."""

    loader_hash: str
    app_hash: str
    app_bytes: int
    css_bytes: int


@functools.cache
def client_page(path: Path = VISER_INDEX) -> ClientPage:
    text = path.read_text(encoding="utf-8")
    found = _LOADER.findall(text)
    if len(found) != 1:
        raise RuntimeError(f"{path}: expected one viser loader script, found {len(found)}")
    payload, ss, cs, loader = found[0]
    css_bytes, app_bytes = int(ss), int(cs)
    raw = zstandard.ZstdDecompressor().decompress(_from_base88(payload),
                                                  max_output_size=css_bytes + app_bytes)
    if len(raw) != css_bytes + app_bytes:
        raise RuntimeError(f"{path}: the loader payload decodes to {len(raw)} bytes, "
                           f"not {css_bytes + app_bytes}")
    # The loader inserts TextDecoder().decode(js): UTF-8, replacement characters, BOM dropped.
    app = raw[css_bytes:].decode("utf-8", errors="replace").removeprefix("\ufeff")
    return ClientPage(_csp_hash(loader), _csp_hash(app), app_bytes, css_bytes)


def content_security_policy(hostname: str | None = None, port: int | None = None) -> str:
    """The page's policy; ``hostname``/``port`` (already checked against the served hosts)
    name its websocket explicitly, besides ``'self'``."""
    page = client_page()
    connect = ["'self'"]
    if hostname and ":" not in hostname and re.fullmatch(r"[A-Za-z0-9.-]+", hostname):
        hp = f"{hostname}:{port}" if port else hostname
        connect += [f"ws://{hp}", f"wss://{hp}"]
    connect += ["data:", "blob:"]
    return "; ".join([
        "default-src 'none'",
        f"script-src {page.loader_hash} {page.app_hash} 'unsafe-eval' 'wasm-unsafe-eval'",
        "worker-src blob:",
        "style-src 'unsafe-inline'",
        "img-src 'self' data: blob:",
        "font-src 'self' data:",
        "connect-src " + " ".join(connect),
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'none'",
        "frame-ancestors 'none'",
    ])


def security_headers(csp: str, *, html_page: bool) -> dict[str, str]:
    headers = {
        "Content-Security-Policy": csp,
        "X-Frame-Options": "DENY",
        "X-Content-Type-Options": "nosniff",
        "Referrer-Policy": "no-referrer",  # the token may be in the page's path
        "Cross-Origin-Opener-Policy": "same-origin",
        "Cross-Origin-Resource-Policy": "same-origin",
    }
    if html_page:
        headers["Cache-Control"] = "no-store"
    return headers


def strip_overrides(path: str, *, drop: frozenset[str] = frozenset()) -> tuple[str, bool]:
    """(``path`` without viser's client-override query keys and ``drop``, whether any was
    there). Keys are compared as the browser's URLSearchParams reads them (percent-decoded)."""
    parts = urlsplit(path)
    pairs = parse_qsl(parts.query, keep_blank_values=True, errors="replace")
    kept = [(k, v) for k, v in pairs if k not in CLIENT_OVERRIDE_KEYS and k not in drop]
    if len(kept) == len(pairs):
        return path, False
    query = "&".join(f"{quote(k, safe='')}={quote(v, safe='')}" for k, v in kept)
    return parts.path + (f"?{query}" if query else ""), True


def message_page(title: str, body: str) -> bytes:
    """A small HTML page with no script (the "explorer is full" page)."""
    t, b = html.escape(title), html.escape(body)
    return (f"<!doctype html><html lang=en><head><meta charset=utf-8><title>{t}</title></head>"
            f"<body style=\"font-family:sans-serif;margin:3em\"><h1>{t}</h1><p>{b}</p>"
            "</body></html>\n").encode()

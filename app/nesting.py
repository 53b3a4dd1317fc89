"""A query inside a link's query (a pin's scenario, a pinned arm), written so that it survives
viser's client.

On every load viser's client rewrites the address bar with its parameters joined unescaped
(``client/src/SearchParamsUtils.ts``: "We're going to just not escape the string"), so
``pin.A=preset%3Dtension%26f_t%3D20`` became ``pin.A=preset=tension&f_t=20``: the pin lost its
tension, and ``f_t=20`` became the tab's own. A nested item (its name and its query) is
therefore escaped once more when written (:func:`nest`), and read back (:func:`unnest`) both
ways: after viser's rewrite (one level gone: the value holds its ``=`` again) or as written
(a link read directly, ``GET /api/metrics``, a test).
"""

from __future__ import annotations

from urllib.parse import quote, unquote

__all__ = ["nest", "unnest"]


def nest(prefix: str, name: str, query: str) -> tuple[str, str]:
    """A nested item's key (``prefix`` and its name) and query, the name and the query escaped
    once more (``urlencode`` escapes them again)."""
    return prefix + quote(name, safe=""), quote(query, safe="")


def unnest(name: str, value: str) -> tuple[str, str]:
    """A nested item as a link's query gave it: its name and its query. A query always has an
    ``=`` (``preset=...``, ``arm=...``); a value without one is still escaped once more."""
    if "=" in value:  # viser's client already took the extra level off (or an older link)
        return name, value
    return unquote(name), unquote(value)

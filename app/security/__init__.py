"""What viser 1.1.1 trusts and the explorer must not: hostile pages, links, files and clients.

viser applies any property a client names in a ``GuiUpdateMessage`` (its callback list
included), rebroadcasts some client messages to every tab, runs every callback on one shared
thread pool with an unbounded queue, accepts 50 MB frames and uploads of any size, and serves
its page to any ``Host`` and ``Origin``, with no content policy. This package puts checks in
front of it, at three places: the HTTP handshake (:mod:`app.security.http`), each websocket's
frames and messages (:mod:`app.security.gate`), and the GUI handler (:mod:`app.security.gui`).
:func:`install` puts all three in place for one server; :mod:`app.server` calls it, and gives
each tab a :class:`~app.security.work.TabWork` for its studies and fits.

All of it relies on viser internals (the handler registry, ``_message_consumer``, the
``serve`` call, ``_thread_executor``); ``tests/test_viser_internals.py`` fails if an upgrade
changes them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import viser

from .gate import gate_of, install_gate, install_pool_accounting
from .gui import GuiGuard, guard_gui
from .http import AccessPolicy, bind
from .work import StudySlots, TabWork

__all__ = ["StudySlots", "TabWork", "gate_of", "install"]

S = TypeVar("S", bound=viser.ViserServer)


def install(policy: AccessPolicy, make_server: Callable[[], S]) -> tuple[S, GuiGuard]:
    """Create the server with ``make_server()`` behind ``policy``: the handshake, the gate on
    each connection, the per-client pool accounting and the GUI guard. Returns (server, guard)."""
    install_gate()
    server = bind(policy, make_server)
    install_pool_accounting(server)
    guard = guard_gui(server.gui)
    return server, guard

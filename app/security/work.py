"""What one tab's studies and fit may take of a server: one core, counted against its client.

A tab's design map and robustness band (in its runner) and its fit (in a thread of its own)
each hold the tab's :class:`TabWork` while they run. Entering it counts the work against the
tab's client in its gate (:meth:`~app.security.gate.ConnectionGate.begin_work`: meanwhile that
client has one callback at a time in viser's pool), then takes the tab's own study core (its
studies and its fit never run at once) and then one of the server's study slots (a semaphore of
cores - 1 shared by every tab, so a core is always left for runs, which need no slot).
"""

from __future__ import annotations

import threading
from typing import Any

from .gate import ConnectionGate

__all__ = ["TabWork"]


class TabWork:
    """A context manager held by a tab's study or fit while it runs (see the module)."""

    def __init__(self, slots: Any, gate: ConnectionGate | None = None) -> None:
        self.slots = slots  # the server's study slots (a semaphore)
        self.gate = gate  # the tab's client's gate (None: not counted, e.g. presenter mode)
        self._core = threading.Lock()
        self._lock = threading.Lock()
        self.waiting = 0  # entered, not yet holding the tab's core and a server slot

    def __enter__(self) -> None:
        if self.gate is not None:
            self.gate.begin_work()
        with self._lock:
            self.waiting += 1
        self._core.acquire()
        self.slots.acquire()
        with self._lock:
            self.waiting -= 1

    def __exit__(self, *exc: object) -> None:
        self.slots.release()
        self._core.release()
        if self.gate is not None:
            self.gate.end_work()

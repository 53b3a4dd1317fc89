"""What one tab's studies and fit may take of a server: one core, counted against its client.

A tab's design map and robustness band (in its runner) and its fit (in a thread of its own)
each hold the tab's :class:`TabWork` while they run. Entering it counts the work against the
tab's client in its gate (:meth:`~app.security.gate.ConnectionGate.begin_work`: meanwhile that
client has one callback at a time in viser's pool), then takes the tab's own study core (its
studies and its fit never run at once) and then one of the server's study slots (a semaphore of
cores - 1 shared by every tab, so a core is always left for runs, which need no slot). The
slots and the tab's core serve their waiters first come, first served (:class:`StudySlots`),
and a fit, which can run for minutes, lets waiting studies (its own tab's, or another tab's)
go first between evaluations (:meth:`TabWork.pause`), so a fit keeps no study waiting long.
"""

from __future__ import annotations

import threading
from collections import deque

from .gate import ConnectionGate

__all__ = ["StudySlots", "TabWork"]


class StudySlots:
    """A semaphore of ``n`` slots that serves its waiters in the order they came."""

    def __init__(self, n: int) -> None:
        if n < 1:
            raise ValueError(f"study slots = {n}: must be at least 1")
        self._cv = threading.Condition()
        self._free = n
        self._queue: deque[object] = deque()

    @property
    def waiting(self) -> int:
        with self._cv:
            return len(self._queue)

    def acquire(self, blocking: bool = True) -> bool:
        with self._cv:
            if not self._queue and self._free:
                self._free -= 1
                return True
            if not blocking:
                return False
            me = object()
            self._queue.append(me)
            self._cv.wait_for(lambda: self._free > 0 and self._queue[0] is me)
            self._queue.popleft()
            self._free -= 1
            self._cv.notify_all()  # the next in line, if a slot is free for it too
            return True

    def release(self) -> None:
        with self._cv:
            self._free += 1
            self._cv.notify_all()


class TabWork:
    """A context manager held by a tab's study or fit while it runs (see the module)."""

    def __init__(self, slots: StudySlots, gate: ConnectionGate | None = None) -> None:
        self.slots = slots  # the server's study slots
        self.gate = gate  # the tab's client's gate (None: not counted, e.g. presenter mode)
        self.core = StudySlots(1)  # the tab's own: its studies and its fit take turns

    def __enter__(self) -> None:
        if self.gate is not None:
            self.gate.begin_work()
        self.core.acquire()
        self.slots.acquire()

    def pause(self) -> None:
        """Held: if the tab's own studies or another tab wait, let the one that has waited
        longest go first, and queue again."""
        if self.core.waiting or self.slots.waiting:
            self.slots.release()
            self.core.release()
            self.core.acquire()
            self.slots.acquire()

    def __exit__(self, *exc: object) -> None:
        self.slots.release()
        self.core.release()
        if self.gate is not None:
            self.gate.end_work()

"""viser's message buffers woken from any thread: a fix of viser 1.1.1's.

viser queues a message on the thread that sets a handle's property (a tab's runner, a control's
callback) and then wakes the connection's sender from that same thread with its buffer's
``asyncio.Event.set()``. asyncio's events are not thread-safe: ``set()`` walks the event's
waiters while the event loop may be adding or removing one, and now and then it raised
``RuntimeError: deque mutated during iteration`` out of the property's setter. The tab's
publish then stopped half-way: its metrics were sent, its plot was not, and the plot kept the
previous value for good while the model had computed the new one. With 20 protocol clients
driving their tabs at 5 Hz, a value was never shown in about 1 run in 7 on a 2-core machine
(``tests/test_hardening.py::test_short_load_and_churn``; the server's traceback named the
setter).

:func:`install` gives each buffer an event that, set from another thread, sets itself on its
loop's thread, one wake-up on its way at a time. The wake-up is no later than before: viser
follows each such ``set()`` with a ``call_soon_threadsafe(event.set)`` of its own, or sends
the batch at the end of an atomic block. viser reads the event nowhere else
(``tests/test_viser_internals.py`` checks both).
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Any

from viser.infra import _async_message_buffer as buffers

__all__ = ["AnyThreadEvent", "install"]


class AnyThreadEvent(asyncio.Event):
    """An ``asyncio.Event`` of ``loop`` that may be set from any thread."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self.home = loop
        self._queued = False  # a set on the loop's thread is on its way

    def set(self) -> None:
        try:
            here = asyncio.get_running_loop()
        except RuntimeError:  # a thread of its own, not an event loop's
            here = None
        if here is self.home:
            super().set()
            return
        # One wake-up on its way serves every set made before it runs (a batch queues
        # hundreds of messages): it is cleared on the loop before it sets, so a set after that
        # queues another.
        if self._queued:
            return
        self._queued = True
        with contextlib.suppress(RuntimeError):  # the loop is closed: nothing waits any more
            self.home.call_soon_threadsafe(self._set_here)

    def _set_here(self) -> None:
        self._queued = False
        super().set()


def install() -> None:
    """Every message buffer viser makes from now on (the server's, each connection's) wakes
    its sender safely from any thread. Idempotent."""
    cls: Any = buffers.AsyncMessageBuffer
    if getattr(cls.__init__, "_scalejam_wakeup", False):
        return
    real_init = cls.__init__

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        real_init(self, *args, **kwargs)
        self.message_event = AnyThreadEvent(self.event_loop)

    __init__._scalejam_wakeup = True  # type: ignore[attr-defined]
    cls.__init__ = __init__

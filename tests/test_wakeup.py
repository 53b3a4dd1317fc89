"""app/wakeup.py: viser's message buffers are woken safely from any thread.

viser 1.1.1 set its buffer's asyncio event from the thread that queued a message; that walks
the event's waiters off the loop's thread, and under load it raised "deque mutated during
iteration" out of a handle's setter (a tab's publish stopped half-way: its plot never showed the
value the model had computed). These pin that the waiters are only ever walked on the loop's
own thread, and that a set from another thread still wakes a waiter.
"""

from __future__ import annotations

import asyncio
import collections
import threading

import pytest
from scalejam_app import wakeup
from viser.infra._async_message_buffer import AsyncMessageBuffer


class _Watched(collections.deque):
    """A waiters' deque that records the thread of each walk over it."""

    def __init__(self, *args: object) -> None:
        super().__init__(*args)
        self.walked_on: list[int] = []

    def __iter__(self):  # type: ignore[no-untyped-def]
        self.walked_on.append(threading.get_ident())
        return super().__iter__()


@pytest.fixture
def loop():
    loop = asyncio.new_event_loop()
    t = threading.Thread(target=loop.run_forever, daemon=True)
    t.start()
    yield loop, t.ident
    loop.call_soon_threadsafe(loop.stop)
    t.join(10)
    loop.close()


def _set_from_this_thread_while_waited(loop, event) -> list[int]:
    """Park a waiter on ``event`` in ``loop``, set it from this thread, wait for the waiter."""
    walked: list[int] = []

    async def park() -> None:
        event._waiters = _Watched(event._waiters)  # type: ignore[attr-defined]
        waiting = asyncio.ensure_future(event.wait())
        await asyncio.sleep(0)  # the waiter is in the deque now
        parked.set()
        await waiting
        walked.extend(event._waiters.walked_on)  # type: ignore[attr-defined]

    parked = threading.Event()
    done = asyncio.run_coroutine_threadsafe(park(), loop)
    assert parked.wait(60)
    event.set()  # as viser's push() does, from the thread that queued a message
    # (a plain event set here does not even wake the loop's selector: viser's own
    # call_soon_threadsafe does, as this no-op does)
    loop.call_soon_threadsafe(lambda: None)
    done.result(60)  # the waiter woke
    return walked


def test_a_set_from_another_thread_walks_the_waiters_on_the_loop_only(loop):
    lp, loop_thread = loop
    walked = _set_from_this_thread_while_waited(lp, wakeup.AnyThreadEvent(lp))
    assert walked and set(walked) == {loop_thread}


def test_a_plain_asyncio_event_walks_them_on_the_setting_thread(loop):
    """What the fix is for: viser's own event, set from a thread, iterates its waiters there
    (the walk that met the loop's own changes to the deque)."""
    lp, _ = loop
    walked = _set_from_this_thread_while_waited(lp, asyncio.Event())
    assert threading.get_ident() in walked


def test_a_buffer_made_after_install_has_the_safe_event(loop):
    lp, _ = loop
    wakeup.install()
    wakeup.install()  # idempotent: one wrapper, not two
    buf = AsyncMessageBuffer(lp, persistent_messages=False)
    assert isinstance(buf.message_event, wakeup.AnyThreadEvent) and buf.message_event.home is lp
    assert getattr(AsyncMessageBuffer.__init__, "_scalejam_wakeup", False)


def test_an_event_of_a_closed_loop_is_set_quietly():
    lp = asyncio.new_event_loop()
    lp.close()
    wakeup.AnyThreadEvent(lp).set()  # nothing waits any more: no error


class _Recorder:
    """A loop that only records what is handed to it from another thread."""

    def __init__(self) -> None:
        self.handed: list = []

    def call_soon_threadsafe(self, fn, *args):  # type: ignore[no-untyped-def]
        self.handed.append(fn)


def test_sets_from_another_thread_share_one_wake_up_until_it_runs():
    """A batch of messages is one wake-up of the sender, not one per message."""
    home = _Recorder()
    event = wakeup.AnyThreadEvent(home)  # type: ignore[arg-type]
    for _ in range(100):
        event.set()
    assert len(home.handed) == 1 and not event.is_set()
    home.handed[0]()  # the loop runs it: the event is set, and a later set queues anew
    assert event.is_set()
    event.clear()
    event.set()
    assert len(home.handed) == 2

"""Latest-wins execution: one worker per session, stale requests dropped, never shown late.

viser runs ordinary callbacks on a thread pool, so slider events arrive concurrently and out of
step with the model. A session hands every new state to :meth:`LatestWins.submit`; the worker
always computes the newest request, and a result is published only if no newer request arrived
while it was being computed. A failure is reported (``on_error``) only for the newest request,
a result that could not be published too, as a :class:`PublishFailed` (its ``__cause__`` the
error); the worker goes on with the next request.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from typing import Generic, TypeVar

__all__ = ["LatestWins", "PublishFailed", "failure_note"]

Req = TypeVar("Req")
Res = TypeVar("Res")


class PublishFailed(RuntimeError):
    """A result was computed but publishing it raised (its ``__cause__``)."""


def failure_note(error: BaseException, what: str = "") -> tuple[str, str]:
    """The title and text that tell the user of a failed request (``what``: whose result,
    "arm " for the arm mode's)."""
    if isinstance(error, PublishFailed):  # computed, but not (all) shown
        return f"{what}not shown".capitalize(), f"The result {error}. Change a value to try again."
    return f"{what}not computed".capitalize(), f"{error}. The last good result stays on screen."


class LatestWins(Generic[Req, Res]):
    def __init__(self, fn: Callable[[Req], Res], on_result: Callable[[Res], None],
                 on_error: Callable[[BaseException], None]) -> None:
        self._fn, self._on_result, self._on_error = fn, on_result, on_error
        self._cv = threading.Condition()
        self._version = 0
        self._pending: tuple[int, Req] | None = None
        self._busy = False
        self._closed = False
        self.published = 0
        self.dropped = 0
        self.failed = 0
        self._thread = threading.Thread(target=self._run, name="scalejam-model", daemon=True)
        self._thread.start()

    def submit(self, request: Req) -> int:
        with self._cv:
            self._version += 1
            self._pending = (self._version, request)
            self._cv.notify_all()
            return self._version

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._pending is None and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                assert self._pending is not None
                version, request = self._pending
                self._pending = None
                self._busy = True
            try:
                try:
                    result = self._fn(request)
                except Exception as e:  # a model error must never kill the session
                    with self._cv:
                        latest = version == self._version
                    if latest:
                        self.failed += 1
                        self._report(e)
                    continue
                with self._cv:
                    stale = version != self._version
                if stale:
                    self.dropped += 1
                    continue
                try:
                    self._on_result(result)
                    self.published += 1
                except Exception as e:  # the server's log has the traceback; the user is told
                    traceback.print_exc()
                    self.failed += 1
                    with self._cv:
                        latest = version == self._version
                    if latest:  # (a newer request's result is on its way otherwise)
                        failure = PublishFailed(f"could not be shown: {e}")
                        failure.__cause__ = e
                        self._report(failure)
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def _report(self, error: BaseException) -> None:
        try:
            self._on_error(error)
        except Exception:  # telling the tab failed too (it has gone, say): the worker goes on
            traceback.print_exc()

    @property
    def pending(self) -> bool:
        """A newer request waits to be computed (so the busy indicator stays)."""
        with self._cv:
            return self._pending is not None

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every submitted request is computed (or dropped); False on timeout."""
        with self._cv:
            return self._cv.wait_for(lambda: self._pending is None and not self._busy, timeout)

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)

"""Playing the cycle: a per-session thread that advances the shown instant.

Idle sessions cost no wake-ups (the thread waits on an event); frames are paced at
``ANIMATION_HZ`` and the position advances by elapsed time, so a slow frame skips ahead
instead of queueing frames the renderer cannot draw.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable

__all__ = ["ANIMATION_HZ", "CYCLE_SECONDS_AT_1X", "Animator"]

ANIMATION_HZ = 30.0
CYCLE_SECONDS_AT_1X = 8.0  # one protocol cycle plays in this many seconds at speed 1


class Animator:
    """Calls ``advance(steps)`` about ANIMATION_HZ times a second while playing."""

    def __init__(self, advance: Callable[[int], None], samples: Callable[[], int]) -> None:
        self._advance = advance
        self._samples = samples  # samples per run of the result on screen (0: none yet)
        self._play = threading.Event()
        self._closed = threading.Event()
        self.speed = 1.0
        self._thread = threading.Thread(target=self._run, name="scalejam-animate", daemon=True)
        self._thread.start()

    @property
    def playing(self) -> bool:
        return self._play.is_set()

    def play(self, on: bool) -> None:
        if on:
            self._play.set()
        else:
            self._play.clear()

    def _run(self) -> None:
        carry = 0.0
        last = time.monotonic()
        while not self._closed.is_set():
            if not self._play.wait(timeout=1.0):
                last = time.monotonic()
                continue
            if self._closed.wait(1.0 / ANIMATION_HZ):
                return
            now = time.monotonic()
            dt, last = now - last, now
            n = self._samples()
            if n <= 1:
                continue
            carry += self.speed * (n - 1) * dt / CYCLE_SECONDS_AT_1X
            step = int(carry)
            carry -= step
            if step:
                try:
                    self._advance(step)
                except Exception:  # a failed frame must not stop the animation
                    traceback.print_exc()

    def close(self) -> None:
        self._closed.set()
        self._play.set()

"""A tab's collapsed folders mount their controls after its first plot (issue 16.4).

viser's client renders every folder's controls at once, collapsed or not: a tab's first load
mounted 140 inputs, and in SwiftShader that took 0.8 s of the page's main thread of the 3.8 s
before its first plot (a CPU profile of the page load; ``benchmarks/bench_app.py
--against-bare`` has the figure against a bare viser app). So the panel of a tab is built
through :class:`LazyGui`: each collapsed folder holds its controls in an unlabelled folder
inside it, hidden (viser's client renders no part of a hidden element), and every such folder
is shown once the page reports its first plot drawn (the hidden "page ready" number, which
``app/web/explorer.js`` writes to). A folder opened before then fills in when they come.
viser narrows a label column by a step per folder, the unlabelled one too; the page script
gives those labels the width of the labelled folders around them.

Only the mounting waits: every handle exists from the start, takes values and publishes as
before, and the client has each one's latest state when it mounts it. A client that runs no
page script (a protocol client) never reports, and its folders' controls stay unmounted,
which only a browser would see.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import Any

__all__ = ["LazyGui"]


class _LazyFolder:
    """``with``: the labelled folder, and inside it the hidden one its controls go into."""

    def __init__(self, owner: LazyGui, outer: Any) -> None:
        self._owner, self._outer = owner, outer
        self._body: Any = None

    def __enter__(self) -> Any:
        self._outer.__enter__()
        self._body = self._owner.body()
        self._body.__enter__()
        return self._outer

    def __exit__(self, *exc: object) -> None:
        assert self._body is not None
        self._body.__exit__(*exc)
        self._outer.__exit__(*exc)


class LazyGui:
    """A viser ``GuiApi`` whose collapsed folders mount their controls on :meth:`reveal`.

    Everything but ``add_folder`` is the wrapped API's own.
    """

    def __init__(self, gui: Any,
                 atomic: Callable[[], AbstractContextManager[Any]] = nullcontext) -> None:
        self._gui, self._atomic = gui, atomic
        self._lock = threading.Lock()
        self._bodies: list[Any] = []
        self.revealed = False
        # the hidden number the page reports its first plot to (app.security.gui lets it take
        # values: app.page.REPORT_IDS)
        self.ready = gui.add_number("page ready", 0, min=0, max=1, step=1, visible=False)
        self.ready.on_update(lambda _: self.reveal())

    def __getattr__(self, name: str) -> Any:
        return getattr(self._gui, name)

    def add_folder(self, label: str | None, *, expand_by_default: bool = True,
                   **kwargs: Any) -> Any:
        outer = self._gui.add_folder(label, expand_by_default=expand_by_default, **kwargs)
        if expand_by_default or label is None:
            return outer
        return _LazyFolder(self, outer)

    def body(self) -> Any:
        """A hidden unlabelled folder in the current container (shown if already revealed)."""
        with self._lock:
            body = self._gui.add_folder(None, visible=self.revealed)
            self._bodies.append(body)
        return body

    def reveal(self) -> None:
        """Mount every collapsed folder's controls (once, in one batch)."""
        with self._lock:
            if self.revealed:
                return
            self.revealed = True
            bodies = list(self._bodies)
        with self._atomic():
            for body in bodies:
                body.visible = True

"""A tab's scenario as a link, and its undo/redo history.

The page's address carries the scenario (``Scenario.to_query``: the preset, the reading and
what differs from it, in ``--set`` units), so a link reopens exactly that state and a reload
restores it. The token, if any, is never part of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlencode

from scalejam_core.scenario import Scenario

__all__ = ["HISTORY_LIMIT", "VIEWER_KEYS", "History", "link_for", "scenario_query"]

HISTORY_LIMIT = 200  # undo steps kept per tab
# Query keys viser's client reads for itself (client/src: App.tsx, DevSettingsStore.ts,
# SearchParamsUtils.ts): not part of a scenario, so not reported as unknown parameters.
VIEWER_KEYS = frozenset({
    "websocket", "playbackPath", "darkMode", "showStats", "fixedDpr", "logCamera",
    "dummyWindowDimensions", "dummyWindowTitle", "initialCameraPosition", "initialCameraLookAt",
    "initialCameraUp", "initialCameraFov", "initialCameraNear", "initialCameraFar",
})


def scenario_query(query: str) -> str:
    """A page's query without viser's own keys."""
    pairs = parse_qsl(query.lstrip("?"), keep_blank_values=True)
    return urlencode([(k, v) for k, v in pairs if k not in VIEWER_KEYS])


def link_for(origin: str, query: str) -> str:
    """The shareable URL of a scenario's query (``Scenario.to_query``) on an explorer at
    ``origin`` (scheme://host:port)."""
    return f"{origin.rstrip('/')}/?{query}"


@dataclass
class History:
    """Scenarios the user went through: undo walks back, redo forward, a new change forks."""

    present: Scenario
    _past: list[Scenario] = field(default_factory=list)
    _future: list[Scenario] = field(default_factory=list)
    limit: int = HISTORY_LIMIT

    def push(self, scenario: Scenario) -> None:
        """A new state the user made (equal states are not steps)."""
        if scenario == self.present:
            return
        self._past.append(self.present)
        del self._past[: max(0, len(self._past) - self.limit)]
        self._future.clear()
        self.present = scenario

    def undo(self) -> Scenario | None:
        if not self._past:
            return None
        self._future.append(self.present)
        self.present = self._past.pop()
        return self.present

    def redo(self) -> Scenario | None:
        if not self._future:
            return None
        self._past.append(self.present)
        self.present = self._future.pop()
        return self.present

    @property
    def can_undo(self) -> bool:
        return bool(self._past)

    @property
    def can_redo(self) -> bool:
        return bool(self._future)

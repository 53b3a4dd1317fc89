"""The explorer without a browser: one JSON route for a scenario's metrics.

``GET /api/metrics?<a link's query>`` (``preset=bending-bent&f_t=3``, the same query a shared
link carries) answers with the scenario the server understood, its link query, the items it
refused and the metrics that ``scalejam simulate --json`` prints. The route sits behind the
same token as the page (in the path ``/t/<token>/api/metrics``, ``?token=`` or
``Authorization: Bearer``) and runs within the same sample budget as a tab; a run over the
budget answers 422 with the core's message. Runs are one at a time per server.
"""

from __future__ import annotations

import http
import json
import threading
from collections.abc import Callable
from typing import Any

from scalejam_core.protocols import check_sample_budget
from scalejam_core.results import comparison_json
from scalejam_core.scenario import Scenario

from .links import scenario_query

__all__ = ["METRICS_PATH", "Reply", "api"]

METRICS_PATH = "/api/metrics"
Reply = tuple[int, bytes, str]  # HTTP status, body, content type


def _json(status: http.HTTPStatus, body: dict[str, Any]) -> Reply:
    return int(status), (json.dumps(body, allow_nan=False) + "\n").encode(), "application/json"


def metrics(query: str, max_samples: int) -> Reply:
    """The reply to ``GET /api/metrics?<query>`` (never raises for bad input)."""
    scenario, errors = Scenario.from_query(scenario_query(query))
    p = scenario.protocol
    try:
        if not scenario.auto_steps:
            check_sample_budget(p.n_samples, max_samples, cycles=p.cycles,
                                steps_per_cycle=p.steps_per_cycle)
        cmp = scenario.run(max_samples=max_samples)
    except ValueError as e:
        return _json(http.HTTPStatus.UNPROCESSABLE_ENTITY,
                     {"error": str(e), "query": scenario.to_query(), "refused": errors})
    return _json(http.HTTPStatus.OK, {"query": scenario.to_query(), "preset": scenario.preset,
                                      "reading": scenario.reading, "refused": errors,
                                      **comparison_json(cmp)})


def api(max_samples: int) -> Callable[[str, str], Reply | None]:
    """The server's API routes: ``(path, query) -> reply``, None for a path that is not one."""
    lock = threading.Lock()

    def route(path: str, query: str) -> Reply | None:
        if path != METRICS_PATH:
            return None
        with lock:
            return metrics(query, max_samples)

    return route

"""The explorer without a browser: one JSON route for a scenario's metrics.

``GET /api/metrics?<a link's query>`` (``preset=bending-bent&f_t=3``, the same query a shared
link carries) answers with the scenario the server understood, its link query, the items it
refused and the metrics that ``scalejam simulate --json`` prints. The route sits behind the
same token as the page (in the path ``/t/<token>/api/metrics``, ``?token=`` or
``Authorization: Bearer``) and runs within the same sample budget as a tab; a run over the
budget answers 422 with the core's message. Runs are one at a time per server.

A query with the arm mode's keys (``arm=3&jam=1&f_t2=2``, as an arm-mode link carries them)
answers with the arm instead (MODEL.md section 12, an extension): its tip metrics beside
"none", their ratios and the per-module rows, as ``scalejam arm --json`` prints them, run at
the scenario's steps and cycles and priced against the same budget as a tab's arm
(:func:`app.arm_model.compute_arm`).
"""

from __future__ import annotations

import http
import json
import threading
from collections.abc import Callable
from typing import Any
from urllib.parse import parse_qsl, urlencode

from scalejam_core.cli.arm import module_rows_json
from scalejam_core.protocols import check_sample_budget
from scalejam_core.results import comparison_json
from scalejam_core.scenario import Scenario

from .arm_model import ArmComputed, ArmState, compute_arm, is_arm_key, parse_arm_query
from .limits import DEFAULT_TAB_BUDGET
from .links import scenario_query

__all__ = ["METRICS_PATH", "Reply", "api"]

METRICS_PATH = "/api/metrics"
Reply = tuple[int, bytes, str]  # HTTP status, body, content type


def _json(status: http.HTTPStatus, body: dict[str, Any]) -> Reply:
    return int(status), (json.dumps(body, allow_nan=False) + "\n").encode(), "application/json"


def _arm_json(c: ArmComputed) -> dict[str, Any]:
    """An arm's run as ``scalejam arm --json`` gives it: tip metrics, ratios, modules."""
    r = c.result
    return {"state": c.state.to_query(), "command": c.command, "jammed": sorted(c.state.jam),
            "steps_per_cycle": c.protocol.steps_per_cycle, "cycles": c.protocol.cycles,
            "pattern": r.metrics.as_json(), "none": c.none.metrics.as_json(),
            "ratios": c.ratios.as_json(), "tip_stiffness_N_per_m": r.tip_stiffness_N_per_m,
            "end_force_over_peak": r.end_drift, "modules": module_rows_json(c.state.arm(), r)}


def _arm(scenario: Scenario, arm: ArmState, errors: list[str], max_samples: int,
         budget: int) -> Reply:
    query = f"{scenario.to_query()}&{arm.to_query()}"
    try:
        c = compute_arm(arm, scenario, max_samples=max_samples, budget=budget)
    except ValueError as e:  # over the budget, or a run that curls the arm (ArmRunError)
        return _json(http.HTTPStatus.UNPROCESSABLE_ENTITY,
                     {"error": str(e), "query": query, "refused": errors})
    return _json(http.HTTPStatus.OK, {"query": query, "preset": scenario.preset,
                                      "reading": scenario.reading, "refused": errors,
                                      "arm": _arm_json(c)})


def metrics(query: str, max_samples: int, budget: int = DEFAULT_TAB_BUDGET) -> Reply:
    """The reply to ``GET /api/metrics?<query>`` (never raises for bad input): the arm's
    with the arm mode's keys, else the scenario's."""
    pairs = parse_qsl(scenario_query(query), keep_blank_values=True)
    scenario, errors = Scenario.from_query(urlencode([(k, v) for k, v in pairs
                                                      if not is_arm_key(k)]))
    arm, arm_errors = parse_arm_query(query)
    errors += arm_errors
    if arm is not None:
        return _arm(scenario, arm, errors, max_samples, budget)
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


def api(max_samples: int, budget: int = DEFAULT_TAB_BUDGET) -> Callable[[str, str],
                                                                    Reply | None]:
    """The server's API routes: ``(path, query) -> reply``, None for a path that is not one
    (``budget``: a tab's, which an arm's runs are priced against)."""
    lock = threading.Lock()

    def route(path: str, query: str) -> Reply | None:
        if path != METRICS_PATH:
            return None
        with lock:
            return metrics(query, max_samples, budget)

    return route

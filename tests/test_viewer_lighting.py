"""Presenter mode lights the one shared scene for each viewer's own renderer (issue 16.4).

A software-rendering viewer of a ``--shared`` server is never sent the environment map or
shadow-casting lights (SwiftShader drew such frames at 2-3 per 1.5 s, and a new viewer's
panel waited behind them), while a GPU viewer is, on its own connection; what the shared
session asks for later (dark theme, high quality off) reaches the GPU viewers only, and no
viewer's report changes another's lighting or the scene they share.
"""

from __future__ import annotations

import json
import re
from typing import Any

import viser._messages as vm
from scalejam_app.server import Explorer
from viser_client import ViserTestClient

HELLO = re.compile(r'scalejam\.hello\("([0-9a-f]+)"\)')


class ReportingClient(ViserTestClient):
    """A viewer whose page script answers the server's report request with a renderer."""

    def __init__(self, port: int, *, software: bool) -> None:
        self.report = json.dumps({"renderer": {
            "name": "SwiftShader" if software else "ANGLE (NVIDIA)", "software": software}})
        self.reported: set[str] = set()  # the nonces this viewer's "page" answered
        super().__init__(port)

    def _apply(self, m: dict[str, Any]) -> None:
        if m.get("type") == "RunJavascriptMessage":
            self.reported.update(HELLO.findall(str(m.get("source", ""))))
        if (m.get("type") == "LocalStorageGetItemRequestMessage"
                and m["key"].removeprefix("scalejam.hello.") in self.reported):
            self.send(vm.LocalStorageGetItemResponseMessage(
                value=self.report, error=None, request_uuid=m["request_uuid"]))
            return
        super()._apply(m)

    def env_intensity(self) -> float | None:
        maps = [m for _, m in list(self.received) if m.get("type") == "EnvironmentMapMessage"
                and m.get("hdri_data") is not None]
        return float(maps[-1]["environment_intensity"]) if maps else None

    def notified(self, title: str) -> bool:
        return any(m.get("type") == "NotificationShowMessage" and m["props"]["title"] == title
                   for _, m in list(self.received))


def lighting(c: ViserTestClient) -> list[tuple[str, Any]]:
    """The lighting messages ``c`` received, in order: ("env", has a map), ("shadow", bool)."""
    out: list[tuple[str, Any]] = []
    for _, m in list(c.received):
        if m.get("type") == "EnvironmentMapMessage":
            out.append(("env", m.get("hdri_data") is not None))
        elif m.get("type") == "EnableLightsMessage":
            out.append(("shadow", bool(m["cast_shadow"])))
    return out


def _lit_fast(c: ViserTestClient) -> bool:
    return ("env", False) in lighting(c) and ("shadow", False) in lighting(c)


def _lit_high(c: ViserTestClient) -> bool:
    return ("env", True) in lighting(c) and ("shadow", True) in lighting(c)


def test_a_software_viewer_gets_the_cheap_lighting_and_a_gpu_viewer_the_high_quality():
    ex = Explorer(host="127.0.0.1", port=0, shared=True)  # high quality: the GPU path
    sw = gpu = silent = None
    try:
        sw = ReportingClient(ex.port, software=True)
        gpu = ReportingClient(ex.port, software=False)
        silent = ViserTestClient(ex.port)  # never reports: lit as a software viewer
        h_sw, h_gpu = sw.wait_ready(120), gpu.wait_ready(120)
        h_silent = silent.wait_ready(120)
        assert gpu.wait_for(lambda: _lit_high(gpu), 60)
        # a change after gpu is lit: anything broadcast before it has reached sw by then
        sw.set_value(sw.find("wire tension f_t [N]"), 7.0)
        assert sw.wait_for(lambda: '"jammed (7 N)"' in sw.plot_json(h_sw), 60)
        assert gpu.wait_for(lambda: '"jammed (7 N)"' in gpu.plot_json(h_gpu), 60)
        assert silent.wait_for(lambda: '"jammed (7 N)"' in silent.plot_json(h_silent), 60)
        for c in (sw, silent):
            assert ("env", True) not in lighting(c) and ("shadow", True) not in lighting(c)
            assert _lit_fast(c)
        assert sw.wait_for(lambda: sw.notified("Software rendering"), 60)  # and it is told
        assert not gpu.notified("Software rendering")
        assert ex.lighting is not None and len(ex.lighting.gpu) == 1  # the GPU viewer alone
    finally:
        for c in (sw, gpu, silent):
            if c is not None:
                c.close()
        ex.stop()


def test_the_shared_sessions_lighting_choices_reach_the_gpu_viewers_only():
    ex = Explorer(host="127.0.0.1", port=0, shared=True)
    sw = gpu = None
    try:
        sw = ReportingClient(ex.port, software=True)
        gpu = ReportingClient(ex.port, software=False)
        sw.wait_ready(120), gpu.wait_ready(120)
        assert gpu.wait_for(lambda: _lit_high(gpu), 60)
        assert sw.wait_for(lambda: sw.notified("Software rendering"), 60)
        bright = gpu.env_intensity()
        sw.set_value(sw.find("dark theme"), True)  # the session asks for a dimmer map
        assert gpu.wait_for(lambda: (gpu.env_intensity() or bright) < bright, 60)
        n = len(lighting(gpu))
        sw.set_value(sw.find("high-quality rendering"), False)  # the fast path for all
        assert gpu.wait_for(lambda: {("env", False), ("shadow", False)}
                            <= set(lighting(gpu)[n:]), 60)
        assert ("env", True) not in lighting(sw) and ("shadow", True) not in lighting(sw)
    finally:
        for c in (sw, gpu):
            if c is not None:
                c.close()
        ex.stop()

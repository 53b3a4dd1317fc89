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
from scalejam_app.scene import GeometryCache
from scalejam_app.server import Explorer
from viser_client import ViserTestClient

from scalejam_core.scenario import Scenario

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
        return any(n.startswith(f"{title}: ") for n in self.notifications())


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
        assert ex.viewers is not None and len(ex.viewers.gpu) == 1  # the GPU viewer alone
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


def _triangles(geom: Any) -> int:
    return int(geom.scale.faces.shape[0])


COARSE = GeometryCache().get(Scenario.from_preset("tension").design, fast=True)
FULL = GeometryCache().get(Scenario.from_preset("tension").design, fast=False)


def _scale_builds(c: ViserTestClient) -> int:
    """How many times ``c`` was sent the jammed assembly's scale meshes."""
    return sum(1 for _, m in list(c.received) if m.get("type") == "BatchedMeshesMessage"
               and m["name"] == "/jammed/scales")


def _posed(c: ViserTestClient, label: str) -> bool:
    """``c`` was sent the jammed label ``label``, and the instant after it (the wire's pull
    below the base, which follows the tension; viser sends only what changed, and at the
    run's first sample the scales stand where they stood)."""
    seen = False
    for _, m in list(c.received):
        if m.get("type") != "SceneNodeUpdateMessage":
            continue
        if m["name"] == "/jammed/label" and m["updates"].get("text") == label:
            seen = True
        elif seen and m["name"] == "/jammed/pull" and "points" in m["updates"]:
            return True
    return False


def test_each_viewer_draws_the_shared_module_pair_at_its_own_detail():
    """The meshes too, not only the lighting: a software viewer (or one that never reports)
    is sent the coarse meshes only, a GPU viewer the full detail, and every one of them is
    posed at the same result (issue 16.4: a software viewer drew the full 220k triangles, and
    a second viewer opened beside it took 1.64x the first's time to its first plot)."""
    assert _triangles(COARSE) < _triangles(FULL)  # the two details differ
    ex = Explorer(host="127.0.0.1", port=0, shared=True)  # high quality: the GPU path
    sw = gpu = silent = None
    try:
        sw = ReportingClient(ex.port, software=True)
        gpu = ReportingClient(ex.port, software=False)
        silent = ViserTestClient(ex.port)
        sw.wait_ready(120), gpu.wait_ready(120), silent.wait_ready(120)
        assert ex.viewers is not None
        assert sw.wait_for(lambda: sw.notified("Software rendering"), 60)
        assert gpu.wait_for(lambda: len(ex.viewers.gpu) == 1, 60)
        meshes = ex.viewers.meshes()
        assert len(meshes) == 3
        for cid, geom in meshes.items():
            assert geom is not None
            assert _triangles(geom) == _triangles(FULL if cid in ex.viewers.gpu else COARSE)
        builds = _scale_builds(sw)
        assert builds == 1  # the software viewer was never sent the full detail
        gpu.set_value(gpu.find("wire tension f_t [N]"), 7.0)
        for c in (sw, gpu, silent):
            assert c.wait_for(lambda c=c: _posed(c, "jammed (7 N)"), 60)
        # the session's high quality off: the GPU viewer too is drawn coarse; on again: full,
        # and the software viewer's meshes are never rebuilt
        gpu.set_value(gpu.find("high-quality rendering"), False)
        assert gpu.wait_for(lambda: all(
            g is not None and _triangles(g) == _triangles(COARSE)
            for g in ex.viewers.meshes().values()), 60)
        gpu.set_value(gpu.find("high-quality rendering"), True)
        assert gpu.wait_for(lambda: sorted(
            _triangles(g) for g in ex.viewers.meshes().values() if g is not None)
            == sorted([_triangles(COARSE)] * 2 + [_triangles(FULL)]), 60)
        gpu.set_value(gpu.find("wire tension f_t [N]"), 8.0)
        for c in (sw, gpu, silent):
            assert c.wait_for(lambda c=c: _posed(c, "jammed (8 N)"), 60)
        assert _scale_builds(sw) == builds
        # nor is any page told the session's detail: a software page keeps its own lower
        # resolution (app.page.PER_VIEWER)
        for c in (sw, gpu, silent):
            assert not any(m.get("type") == "RunJavascriptMessage"
                           and "scalejam.render(" in str(m.get("source", ""))
                           for _, m in list(c.received))
    finally:
        for c in (sw, gpu, silent):
            if c is not None:
                c.close()
        ex.stop()


def _scales_posed(c: ViserTestClient) -> bool:
    """``c`` was sent the jammed scales' meshes and then their poses."""
    built = False
    for _, m in list(c.received):
        if m.get("type") == "BatchedMeshesMessage" and m["name"] == "/jammed/scales":
            built = True
        elif (built and m.get("type") == "SceneNodeUpdateMessage"
              and m["name"] == "/jammed/scales" and "batched_positions" in m["updates"]):
            return True
    return False


def test_a_viewer_that_left_before_it_was_attached_is_not_kept_and_late_poses_do_not_stick():
    """viser runs a client's connect and disconnect callbacks on its pool in no fixed order;
    and a pose request read before a new geometry was published may arrive after it. Neither
    leaves a dead viewer posed forever nor a new one without a pose."""
    ex = Explorer(host="127.0.0.1", port=0, shared=True)
    a = b = None
    try:
        a = ViserTestClient(ex.port)
        a.wait_ready(120)
        assert ex.viewers is not None and ex.shared_session is not None
        (handle,) = ex.server.get_clients().values()
        ex.viewers.detach(handle)
        ex.viewers.detach(handle)  # its disconnect, before ...
        ex.viewers.attach(handle)  # ... its connect
        assert handle.client_id not in ex.viewers.meshes()
        old = ex.shared_session.latest
        assert old is not None
        a.set_value(a.find("mean coil diameter d_s [mm]"), 42.0)  # new meshes
        assert a.wait_for(lambda: ex.shared_session.latest is not None
                          and ex.shared_session.latest.geometry is not old.geometry
                          and ex.shared_session.runner.wait_idle(0.0), 60)
        ex.viewers.show_at(old.geometry, old.comparison, 0, old.state.design)  # late: old meshes
        b = ViserTestClient(ex.port)
        b.wait_ready(120)
        assert b.wait_for(lambda: _scales_posed(b), 60)  # a new viewer is built and posed
    finally:
        for c in (a, b):
            if c is not None:
                c.close()
        ex.stop()


def _arm_scale_builds(c: ViserTestClient) -> int:
    """How many arm modules' scale meshes ``c`` was sent (/arm/m<k>/scales)."""
    return sum(1 for _, m in list(c.received) if m.get("type") == "BatchedMeshesMessage"
               and m["name"].startswith("/arm/m") and m["name"].endswith("/scales"))


def test_the_arm_mode_draws_every_viewers_arm_at_its_own_detail():
    """The arm mode's arm was one server-wide scene at the shared session's detail: a
    software viewer drew every module in full. Now each viewer's arm is on its own scene, at
    its own detail, and the server-wide scene holds none."""
    ex = Explorer(host="127.0.0.1", port=0, shared=True)  # high quality: the GPU path
    sw = gpu = None
    try:
        sw = ReportingClient(ex.port, software=True)
        gpu = ReportingClient(ex.port, software=False)
        sw.wait_ready(120), gpu.wait_ready(120)
        assert ex.viewers is not None and ex.shared_session is not None
        assert gpu.wait_for(lambda: len(ex.viewers.gpu) == 1, 60)
        gpu.set_value(gpu.find("arm mode"), True)
        arms = ex.viewers.arm
        assert gpu.wait_for(lambda: all(len(g) == 3 for g in arms.meshes().values()), 60)
        for cid, geoms in arms.meshes().items():
            want = FULL if cid in ex.viewers.gpu else COARSE
            assert all(_triangles(g) == _triangles(want) for g in geoms)
        assert sw.wait_for(lambda: _arm_scale_builds(sw) >= 3, 60)
        assert gpu.wait_for(lambda: _arm_scale_builds(gpu) >= 3, 60)
        assert not ex.server.scene._handle_from_node_name.get("/arm"), "a server-wide arm"
        # a viewer that comes now gets the arm at once (coarse: it has not reported)
        late = ViserTestClient(ex.port)
        try:
            late.wait_ready(120)
            assert late.wait_for(lambda: _arm_scale_builds(late) == 3, 60)
            assert all(_triangles(g) == _triangles(COARSE) for g in arms.meshes()[
                max(arms.meshes())])  # (the newest viewer: the highest client id)
            # and the software viewer's three modules came once: never at the full detail
            assert _arm_scale_builds(sw) == 3
        finally:
            late.close()
    finally:
        for c in (sw, gpu):
            if c is not None:
                c.close()
        ex.stop()

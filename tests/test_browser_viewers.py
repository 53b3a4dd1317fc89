"""Presenter mode in Chromium: each viewer draws the shared scene for its own renderer.

Two tabs of one ``--shared`` explorer (high quality, the GPU path): one on SwiftShader as it
is, one whose WebGL reports a GPU's name. The software tab draws the coarse meshes without
an environment map or shadow-casting lights and is told why; the GPU tab gets the full meshes
and both (issue 16.4: the software viewer's panel waited behind high-quality frames). The
page's own report is what decides.
"""

from __future__ import annotations

import os

import pytest
from browser import ENABLE_HINT, MAX_TRIANGLES, PLOTS_READY, chromium_page, unavailable_reason
from scalejam_app.server import Explorer

WAIT = 180_000  # [ms] generous: the GPU tab draws high-quality frames under SwiftShader

reason = unavailable_reason()
if reason is not None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}", pytrace=False)
    pytest.skip(f"{reason}; {ENABLE_HINT}", allow_module_level=True)

# WebGL names a GPU instead of SwiftShader (UNMASKED_RENDERER_WEBGL = 0x9246)
FAKE_GPU = """(() => { for (const C of [WebGLRenderingContext, WebGL2RenderingContext]) {
  const get = C.prototype.getParameter;
  C.prototype.getParameter = function (p) {
    return p === 0x9246 ? "ANGLE (NVIDIA GeForce RTX 3060)" : get.call(this, p); }; } })();"""
SEEN = """(() => { const seen = window.scalejamSeen = [];
  new MutationObserver((ms) => { for (const m of ms) for (const n of m.addedNodes)
    if (n.textContent && seen.length < 2000) seen.push(n.textContent); })
  .observe(document, {childList: true, subtree: true}); })();"""
# the three.js scene's lighting: an environment map, and how many lights cast shadows
LIT = """() => { const s = window.__viserMutable && window.__viserMutable.scene;
  if (!s) return null; let shadows = 0;
  s.traverse((o) => { if (o.isLight && o.castShadow) shadows += 1; });
  return {env: s.environment !== null, shadows}; }"""
HAS_MAP = f"() => {{ const l = ({LIT})(); return !!(l && l.env && l.shadows > 0); }}"
TOLD = "() => window.scalejamSeen.some((s) => s.includes('Software rendering'))"
# the triangles of the page's last 3D frame (the tension preset's module pair: 23,608 at the
# coarse detail, 220,888 at the full; the bases, wires, arrows and grid add about 2,000)
DRAWN = "() => window.__viserTestpoints.rendererInfo.render.triangles"
COARSE_MAX, FULL_MIN = 60_000, 200_000


def test_a_software_tab_draws_the_shared_scene_cheaply_and_a_gpu_tab_in_high_quality():
    ex = Explorer(host="127.0.0.1", port=0, shared=True)
    try:
        with chromium_page() as sw:
            gpu = sw.context.new_page()
            gpu.add_init_script(FAKE_GPU)
            for page in (sw, gpu):
                page.add_init_script(SEEN)
                page.goto(ex.url)
                page.wait_for_function(PLOTS_READY, timeout=WAIT)
            gpu.wait_for_function(HAS_MAP, timeout=WAIT)
            assert sw.evaluate(LIT) == {"env": False, "shadows": 0}
            sw.wait_for_function(TOLD, timeout=WAIT)  # its report has been read
            assert sw.evaluate(LIT) == {"env": False, "shadows": 0}  # and changed nothing
            assert not gpu.evaluate(TOLD)
            # and each draws the module pair at its own detail (issue 16.4: the software tab
            # drew the full meshes, and held a core for them beside a second viewer's load)
            gpu.wait_for_function(f"() => ({DRAWN})() > {FULL_MIN}", timeout=WAIT)
            sw.wait_for_function(f"() => ({DRAWN})() > 0", timeout=WAIT)
            # the most any of its frames draws over a few of them (a frame's last render call
            # may be the axes gizmo's; a slow machine samples fewer frames, never a wrong one)
            assert 0 < sw.evaluate(MAX_TRIANGLES, [COARSE_MAX, 3000]) < COARSE_MAX
            assert ex.viewers is not None and len(ex.viewers.gpu) == 1
    finally:
        ex.stop()

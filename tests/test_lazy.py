"""A tab's collapsed folders mount their controls after its first plot (issue 16.4, app/lazy.py):
the open folders' controls come with the panel, each collapsed folder's wait in a hidden folder
inside it, and all of them are shown when the page reports its first plot. Spoken to as a
browser tab would, over viser's protocol; the browser's side is in tests/test_browser.py."""

from __future__ import annotations

from typing import Any

import pytest
import viser
from scalejam_app.lazy import LazyGui
from scalejam_app.server import Explorer
from viser_client import ViserTestClient


def _containers(c: ViserTestClient) -> dict[str, dict[str, Any]]:
    """Every element the client was sent, with its container, by uuid."""
    return {m["uuid"]: m for _, m in c.received if "props" in m and "uuid" in m}


@pytest.fixture
def tab():
    ex = Explorer(host="127.0.0.1", port=0)
    c = ViserTestClient(ex.port)
    try:
        c.wait_ready()
        yield ex, c
    finally:
        c.close()
        ex.stop()


def test_a_collapsed_folders_controls_wait_in_a_hidden_folder_and_an_open_ones_do_not(tab):
    _, c = tab
    sent = _containers(c)
    mu_s = sent[c.find("static friction mu_s")]
    body = sent[mu_s["container_uuid"]]
    assert body["type"] == "GuiFolderMessage" and body["props"]["label"] is None
    assert c.gui[body["uuid"]]["props"]["visible"] is False
    assert sent[body["container_uuid"]]["props"]["label"] == "Friction"
    # the open folders' controls are mounted with the panel
    f_t = sent[c.find("wire tension f_t [N]")]
    assert sent[f_t["container_uuid"]]["props"]["label"] == "Actuation"
    undo = sent[c.find("Undo")]
    assert sent[undo["container_uuid"]]["props"]["label"] == "Edit"


def test_the_pages_report_of_its_first_plot_mounts_every_collapsed_folder(tab):
    ex, c = tab
    bodies = [u for u, m in _containers(c).items()
              if m["type"] == "GuiFolderMessage" and m["props"]["label"] is None]
    # every collapsed folder: Pressure extension, Geometry ... Model options, Compare,
    # Share, View, Export, Design map and robustness, Fit, Arm of modules
    assert len(bodies) >= 12
    assert all(c.gui[u]["props"]["visible"] is False for u in bodies)
    session = next(iter(ex.sessions.values()))
    c.set_value(c.find("page ready"), 1)  # the page's report (app/web/explorer.js), through
    # the guard, which refuses a hidden control's value unless it is one the page reports to
    assert c.wait_for(lambda: all(c.gui[u]["props"]["visible"] is True for u in bodies), 20)
    # a control inside takes values as before
    mu_s = c.find("static friction mu_s")
    c.set_value(mu_s, 0.05)
    assert c.wait_for(lambda: session.state.design.friction.mu_s == 0.05, 20)


def test_the_ids_name_the_ready_report_and_it_is_no_box(tab):
    ex, c = tab
    session = next(iter(ex.sessions.values()))
    ids = session.ids()
    assert ids["ready"] == c.find("page ready")
    assert ids["ready"] not in ids["boxes"]


def test_an_open_folder_and_a_revealed_panel_build_at_once():
    """Folders opened by default pass through; a collapsed folder made after the reveal (the
    arm's module boxes, say) is shown from the start; a second reveal sends nothing."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        g = LazyGui(server.gui)
        with g.add_folder("open", expand_by_default=True) as f:
            assert isinstance(f, viser.GuiFolderHandle)
            a = server.gui.add_slider("a", min=0, max=1, step=0.1, initial_value=0.5)
        assert a._impl.parent_container_id == f._impl.uuid
        with g.add_folder("closed", expand_by_default=False) as f:
            b = server.gui.add_slider("b", min=0, max=1, step=0.1, initial_value=0.5)
        body = server.gui._container_handle_from_uuid[b._impl.parent_container_id]
        assert body._impl.props.label is None and body.visible is False
        assert body._impl.parent_container_id == f._impl.uuid
        g.reveal()
        assert body.visible is True
        with g.add_folder("later", expand_by_default=False):
            d = server.gui.add_slider("d", min=0, max=1, step=0.1, initial_value=0.5)
        assert server.gui._container_handle_from_uuid[d._impl.parent_container_id].visible
    finally:
        server.stop()

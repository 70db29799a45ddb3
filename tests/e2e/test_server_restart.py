"""An open dashboard across a restart of the server: the live stream reconnects by itself,
and the avatar's frame, whose viser client had stayed on the old server's scene,
disconnected for good, loads the new server's (on the viser port it now has)."""

from __future__ import annotations

import pytest

from tests.conftest import library_of
from tests.e2e.conftest import Server, screenshot


@pytest.fixture(scope="module")
def server(tmp_path_factory, default_templates):
    data = tmp_path_factory.mktemp("restart")
    # the simulator's exercise only: both servers' workers fitted all 132 templates for a
    # page that only has to reconnect
    library_of(default_templates, data / "templates", {"deep_squat"})
    server = Server(data)
    server.start()
    yield server
    server.stop()


def _avatar_connects(server: Server, page) -> None:
    """Wait in the page's own time: the page's requests pass through this process's route
    handler, which runs only while Playwright is called."""
    for _ in range(450):
        if server.get("/api/status")["viewers"] >= 1:
            return
        page.wait_for_timeout(200)
    raise AssertionError("the viser client in the frame never connected")


def test_the_avatar_comes_back_after_the_server_restarts(server, page):
    page.goto(server.url)
    _avatar_connects(server, page)
    server.stop()
    page.locator("[data-testid=state]", has_text="unreachable").wait_for()
    server.start()
    page.locator("[data-testid=state]", has_text="live").wait_for()
    _avatar_connects(server, page)
    page.frame_locator("#avatar").locator("canvas").first.wait_for()
    screenshot(page, "dashboard-after-restart")

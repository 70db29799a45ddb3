"""End-to-end fixtures: the real server (``kinefit serve`` on free ports, its own data folder)
and a real headless Chromium — Debian's, driven by Playwright; never a browser download.

Every page runs with the network to anything but this machine blocked, so a page that pulls
a script or font from a CDN fails here as it would in a gym without internet. Screenshots go
to ``tests/e2e/artifacts/`` (or ``KINEFIT_ARTIFACTS``).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import httpx2 as httpx
import pytest

from tests.conftest import copy_of_defaults

CHROMIUM = os.environ.get("KINEFIT_CHROMIUM", "/usr/bin/chromium")
ARTIFACTS = Path(os.environ.get("KINEFIT_ARTIFACTS", Path(__file__).parent / "artifacts"))
LOCAL = {"127.0.0.1", "localhost", "::1", "[::1]"}
ACCESS = re.compile(r'INFO: +[\d.:]+ - "[A-Z]+ ')  # uvicorn's line for each request
# How long a page has for any step: a click, an evaluate, a wait. Without a GPU the avatar's
# WebGL is drawn in software and the page's frames come slowly; on a busy CI machine one
# click waited more than Playwright's default 30 s. The tests check what the page does, not
# how fast a loaded machine lets it.
TIMEOUT_MS = 90_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """One ``kinefit serve`` on a data folder; ``start`` again after a kill or a ``stop``
    (same port and data, a new viser port: as a restart may give)."""

    def __init__(self, data, *, token: str | None = None, silent_s: float | None = None) -> None:
        self.data, self.port = data, _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen | None = None
        self.env = {**os.environ}
        if token is not None:
            self.env["KINEFIT_TOKEN"] = token
        if silent_s is not None:
            self.env["KINEFIT_WORKER_SILENT_S"] = str(silent_s)

    def start(self) -> None:
        """Start it and wait for the live source to run."""
        self.launch()
        self.until(lambda: self.get("/api/health")["state"] == "running", 90, "server up")

    def launch(self) -> None:
        """Start it, not waiting for anything."""
        log = open(self.data / "server.log", "a")  # noqa: SIM115 (the child keeps it)
        self.process = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--port", str(self.port), "--viser-port",
             str(_free_port()), "--data", str(self.data)],
            stdout=log, stderr=subprocess.STDOUT, env=self.env,
        )  # fmt: skip

    def until(self, check, timeout: float, what: str):
        """:func:`until`, explained on a timeout by the server's state and its log's end."""
        return until(check, timeout, what, explain=self.explain)

    def explain(self) -> str:
        parts = []
        for path in ("/api/status", "/api/health"):
            try:
                parts.append(f"{path}: {self.get(path)}")
            except httpx.HTTPError as error:
                parts.append(f"{path}: {error!r}")
        lines = (self.data / "server.log").read_text(errors="replace").splitlines()
        told = [line for line in lines if not ACCESS.match(line)]  # the polls said nothing
        return "\n".join([*parts, "server log without its requests, last lines:", *told[-40:]])

    def get(self, path: str) -> dict:
        response = httpx.get(self.url + path, timeout=5)
        response.raise_for_status()
        return response.json()

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()


def until(check, timeout: float, what: str, *, explain=None):
    """Poll ``check`` (exceptions count as not yet) until it is truthy. On a timeout the
    error says what was last seen, and ``explain()``'s text if given: a wait that fails
    once in many runs must leave enough behind to tell why."""
    deadline = time.monotonic() + timeout
    last: object = None
    while time.monotonic() < deadline:
        try:
            value = check()
            if value:
                return value
            last = value
        except (httpx.HTTPError, KeyError, TypeError) as error:
            last = error
        time.sleep(0.2)
    message = f"timed out after {timeout:.0f} s waiting for: {what} (last seen: {last!r})"
    if explain is not None:
        message += "\n" + explain()
    raise AssertionError(message)


@pytest.fixture(scope="module")
def server(tmp_path_factory, default_templates):
    """The app as a user starts it, after its first start (``test_first_start``: the default
    templates are in); yields its base URL. Module-scoped: it stops when its tests are done,
    so its worker does not load the CPU under the later tests."""
    port, viser_port = _free_port(), _free_port()
    data = tmp_path_factory.mktemp("kinefit-data")
    copy_of_defaults(default_templates, data / "templates")
    log = open(data / "server.log", "w")  # noqa: SIM115 (closed below)
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", str(port), "--viser-port",
         str(viser_port), "--data", str(data)],
        stdout=log, stderr=subprocess.STDOUT,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"server exited: {(data / 'server.log').read_text()[-2000:]}")
        try:
            if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.2)
    else:
        raise RuntimeError("server did not answer /api/health within 60 s")
    yield url
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
    log.close()


@pytest.fixture(scope="package")
def browser():
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        pytest.fail(
            f"no Chromium at {CHROMIUM}: the end-to-end tests need Debian's browser —"
            " run `apt-get install -y chromium` (make test does it when run as root)",
            pytrace=False,
        )
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--no-first-run"],
        )  # fmt: skip
        yield browser
        browser.close()


def _page(browser, refused_port: int | None = None):
    """A page whose requests to anything but this machine are refused (and recorded), and
    those to ``refused_port`` refused too (not recorded)."""
    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    context.set_default_timeout(TIMEOUT_MS)
    blocked: list[str] = []

    def only_local(route):
        url = urlparse(route.request.url)
        if refused_port is not None and url.port == refused_port:
            route.abort()
        elif route.request.url.startswith(("data:", "blob:")) or (url.hostname or "") in LOCAL:
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    context.route("**/*", only_local)
    page = context.new_page()
    page.blocked = blocked
    return context, page


@pytest.fixture
def page(browser, request):
    """The app's pages as a user sees them, the avatar's iframe included; for a test marked
    ``without_avatar``, with viser's port refused, so the iframe stays empty, as behind a
    firewall that lets only the app's port through. That mark is for the tests that do not
    look at the avatar: without a GPU Chromium draws its WebGL in software, ~1.1 cores of
    the two here whatever the window's size (measured in session 36), which the server, its
    worker and the suite's other module then do without."""
    refused = None
    if request.node.get_closest_marker("without_avatar"):
        server = request.getfixturevalue("server")
        refused = httpx.get(f"{server}/api/status").json()["viser_port"]
    context, page = _page(browser, refused)
    yield page
    context.close()


def screenshot(page, name: str) -> Path:
    """The page's picture in the artifacts. Chromium now and then refuses one capture with
    "Unable to capture screenshot" and takes the same picture when asked again (seen once
    in CI here, session 35, on the API docs page; robotframework-browser's CI saw it in
    ~7 % of runs on one leg, their issue #5237): that one error is asked again, once."""
    from playwright.sync_api import Error as PlaywrightError

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    try:
        page.screenshot(path=str(path))
    except PlaywrightError as exc:
        if "Unable to capture screenshot" not in str(exc):
            raise
        page.wait_for_timeout(500)
        page.screenshot(path=str(path))
    return path

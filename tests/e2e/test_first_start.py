"""A first start as a user sees it: the pages answer at once and say that the simulator's
exercises are being enrolled, and the live coach counts reps against them once they are in.
Before, the server answered nothing until the enrolment was done (12 s here)."""

from __future__ import annotations

from app.defaults import MARKER
from tests.e2e.conftest import Server, _page, screenshot

ENROLLING = "enrolling the simulator's exercises"
# every text the Train page's state pill showed, from the page's first script on
WATCH_STATE = """
window.states = [];
document.addEventListener("DOMContentLoaded", () => {
  const pill = document.getElementById("state");
  new MutationObserver(() => window.states.push(pill.textContent))
    .observe(pill, {childList: true, characterData: true, subtree: true});
});
"""


def test_a_first_start_answers_at_once_and_scores_reps_once_the_defaults_are_in(browser, tmp_path):
    server = Server(tmp_path)
    server.launch()
    try:
        health = server.until(lambda: server.get("/api/health"), 60, "the first answer")
        assert health["enrolling_defaults"]
        # the avatar refused (drawn in software it would take a core); nothing here shows it
        context, page = _page(browser, refused_port=health["viser_port"])
        coach = context.new_page()
        page.add_init_script(WATCH_STATE)
        page.goto(server.url)
        coach.goto(server.url + "/coach")
        page.locator("[data-testid=banner]", has_text=ENROLLING).wait_for()
        coach.locator("[data-testid=enrolling]").wait_for()
        assert coach.locator("#templates tbody tr").count() == 0
        screenshot(page, "first-start-enrolling")

        server.until(lambda: not server.get("/api/health")["enrolling_defaults"], 180, "defaults")
        enrolled = int((tmp_path / "templates" / MARKER).read_text().split()[0])
        assert enrolled == len(server.get("/api/templates")) > 100
        coach.locator("[data-testid=enrolling]").wait_for(state="hidden")
        coach.wait_for_function(
            "n => document.querySelectorAll('#templates tbody tr').length === n", arg=enrolled
        )  # listed without a reload
        page.wait_for_function(
            "text => !document.getElementById('banner').textContent.includes(text)", arg=ENROLLING
        )
        # the worker, started on the empty library, fits its coach when they come, the
        # frames stopped meanwhile: with no models there is nothing to judge reps by, and a
        # fit beside the frames took longer (they come mid-set: the first rep after may be
        # read as another exercise, see TemplateSegmenter._fits_better)
        server.until(
            lambda: (server.get("/api/status")["last_rep"] or {}).get("exercise") == "deep_squat",
            120,
            "a rep recognised as the simulator's deep squat",
        )
        page.wait_for_function("Number(document.getElementById('count').textContent) >= 1")
        shown = page.evaluate("window.states")
        told = [s for i, s in enumerate(shown) if i == 0 or s != shown[i - 1]]
        # said while the worker fitted them (a CI run missed it, its list cut short: whole here)
        assert "loading templates…" in told, " → ".join(told) + "\n" + server.explain()
        assert server.get("/api/status")["templates"] == "ready"
        screenshot(coach, "first-start-enrolled")
        assert not page.blocked, f"the pages reached outside: {page.blocked}"  # both pages'
        context.close()
    finally:
        server.stop()

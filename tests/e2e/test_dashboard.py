"""The product in a real browser: dashboard, avatar iframe, live reps, session exports, the
state display when the source fails, coach page (record, save, delete a template), /docs."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import httpx2 as httpx
import numpy as np
import pytest

from pipeline.io import write_sequence
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from tests.e2e.conftest import screenshot


def test_dashboard_shows_the_avatar_and_counts_reps(server, page):
    page.goto(server)
    page.wait_for_function(
        "() => Number(document.querySelector('[data-testid=rep-count]').textContent) >= 1",
    )
    page.wait_for_function("() => document.querySelector('#score').textContent.trim() !== '–'")
    frame = page.frame_locator("#avatar")
    frame.locator("canvas").first.wait_for()
    connected = False
    for _ in range(100):  # viser counts a client once its first camera message arrives
        if httpx.get(f"{server}/api/status").json()["viewers"] >= 1:
            connected = True
            break
        page.wait_for_timeout(200)
    assert connected, "the viser client in the iframe never connected"
    assert page.locator(".avatar-missing").count() == 0
    notice = frame.get_by_text("Software WebGL rendering detected")  # headless: no GPU
    if notice.count():
        notice.locator("xpath=../..").locator("button").first.click()
    page.wait_for_timeout(1500)  # let the avatar and the plot fill in for the picture
    screenshot(page, "dashboard")
    assert (
        page.locator("[data-testid=state]")
        .text_content()
        .strip()
        .endswith(("live", "no one in view"))
    )
    assert httpx.get(f"{server}/api/sessions").json()[0]["n_reps"] >= 1
    assert not page.blocked, f"the dashboard reached outside: {page.blocked}"


@pytest.mark.without_avatar
def test_the_live_page_sums_up_plots_speaks_and_exports(server, page):
    """The rest of the Train page once reps come, on a page without the avatar: its frame
    drawn in software took a core while these ran (split from the test above)."""
    page.goto(server)
    page.wait_for_function(
        "() => Number(document.querySelector('[data-testid=rep-count]').textContent) >= 1",
    )
    _range_names_the_plotted_joint(page)
    _the_session_is_summed_up_above_its_reps(page)
    _frames_the_page_missed_are_gaps_on_the_plot(page)
    _an_unknown_rep_points_to_the_coach_page(page)
    _cues_are_spoken_when_asked(page)
    _a_rep_row_opens_to_everything_the_coach_said(server, page)
    _exports_from_the_history(server, page)
    _sets_roll_over_by_themselves(page)  # last: it reloads the page
    assert not page.blocked, f"the dashboard reached outside: {page.blocked}"


def _range_names_the_plotted_joint(page) -> None:
    """The last rep's range is of the joint the plot shows when the rep moved it among its
    most (a squat's two hips), else of the joint that moved most."""
    squat = "{left_hip: 130.2, right_hip: 128.7, left_knee: 120.0}"
    assert page.evaluate(f"romText({squat}, 'right hip')") == "right hip 129°"
    assert page.evaluate(f"romText({squat}, 'right elbow')") == "left hip 130°"
    assert page.evaluate("romText({}, 'right hip')") == "–"


def _the_session_is_summed_up_above_its_reps(page) -> None:
    """A line per exercise (reps, good form, mean score, the fix said most often) and the
    reps like no exercise; the live session's own is shown."""
    page.wait_for_function("document.querySelectorAll('#summary li').length >= 1")
    shown = page.text_content("#summary li")
    assert " in good form, mean score " in shown, shown
    summary = {
        "exercises": [
            {
                "exercise": "deep_squat", "reps": 10, "standard": 7, "mean_score": 71.6,
                "work_on": [{"advice": "left knee: bend more", "reps": 3}],
            },
            {"exercise": "lateral_raise", "reps": 1, "standard": 0, "mean_score": 4, "work_on": []},
            {
                "exercise": "shoulder_press", "reps": 2, "standard": 0, "not_judged": 2,
                "mean_score": None, "work_on": [],
            },
        ],
        "unrecognised": 1,
    }  # fmt: skip
    assert page.evaluate("(s) => summaryLines(s)", summary) == [
        "deep squat: 10 reps, 7 in good form, mean score 72"
        " · work on: left knee: bend more (3 of 10)",
        "lateral raise: 1 rep, 0 in good form, mean score 4",
        "shoulder press: 2 reps, 0 in good form, 2 not judged (out of view)",  # no mean
        "1 rep not recognised",
    ]


def _frames_the_page_missed_are_gaps_on_the_plot(page) -> None:
    """Frames skipped while the tab was busy take as many samples, so the plot keeps the
    stream's time: a few are drawn across, more are a gap; a new source's indices start
    again without one."""
    played = """() => {
        const saved = { ...trace }, frame = (i, angle) => ({ i, t: 0, a: [angle, 1], n: 0 });
        Object.assign(trace, { live: [], ghost: [], marks: [], index: null });
        try {
            [[100, 10], [101, 11], [105, 15], [112, 8], [3, 20]].forEach(
                ([i, a]) => onFrame(frame(i, a)));
            return trace.live;
        } finally { Object.assign(trace, saved); }
    }"""
    assert page.evaluate(played) == [10, 11, 12, 13, 14, 15, *[None] * 6, 8, 20]


def _an_unknown_rep_points_to_the_coach_page(page) -> None:
    """Shown and read back in one call: the live reps keep coming and redraw the panel."""
    unknown = {
        "count": 1, "exercise": "unknown", "score": 0, "standard": False, "tempo_s": 2.0,
        "cues": ["not like any enrolled exercise"], "rom_deg": {},
    }  # fmt: skip
    shown = """(rep) => {
        showRep(rep);
        const items = [...document.querySelectorAll("#cues li")];
        const link = (li) => li.querySelector("a")?.getAttribute("href");
        return items.map((li) => [li.className, li.textContent, link(li)]);
    }"""
    cues = page.evaluate(shown, unknown)
    assert cues[0] == ["", "not like any enrolled exercise", None]
    assert cues[-1][0] == "hint" and cues[-1][2] == "/coach", cues
    cues = page.evaluate(shown, {**unknown, "exercise": "deep_squat", "cues": []})
    assert [c[0] for c in cues] == ["none"]  # a recognised rep: no hint
    advice = {**unknown, "exercise": "deep_squat", "cues": ["left knee: go about 5° deeper"]}
    assert [c[0] for c in page.evaluate(shown, {**advice, "standard": True})] == ["ok"]
    assert [c[0] for c in page.evaluate(shown, advice)] == [""]  # needs correction: a warning


def _sets_roll_over_by_themselves(page) -> None:
    """A target of reps per set, remembered over a reload; sets count from the next rep
    (set n is reps (n−1)·size+1 … n·size after the target was set), and the rep that
    finishes one is told (said too, once speech is on) with a rest clock."""
    progress = "([count, size]) => setProgress(count, size)"
    assert page.evaluate(progress, [0, 10]) == {"number": 1, "done": 0, "finished": False}
    assert page.evaluate(progress, [10, 10]) == {"number": 1, "done": 10, "finished": True}
    assert page.evaluate(progress, [11, 10]) == {"number": 2, "done": 1, "finished": False}
    assert page.evaluate(progress, [5, 0]) is None
    page.click("#speak")  # on
    page.fill("#set-size", "1")
    page.dispatch_event("#set-size", "change")
    count = int(page.text_content("#count"))
    finished = "$('set-progress').textContent.includes('rest')"
    page.wait_for_function(f"Number($('count').textContent) > {count} && {finished}")
    shown, count, base = page.evaluate(
        "[$('set-progress').textContent, Number($('count').textContent), setBase()]"
    )
    number = count - base
    assert base >= 0 and number >= 1
    assert shown.startswith(f"set {number} done — rest 0:0"), shown
    page.wait_for_function(f"$('spoken').textContent.includes('Set {number} done. Rest.')")
    page.click("#speak")  # and off again
    set_four = """() => {
        $('set-size').value = '4'; $('set-size').dispatchEvent(new Event('change'));
        return $('set-progress').textContent;
    }"""  # in one task, so no rep can come between
    assert page.evaluate(set_four) == "set 1 · 0 of 4"  # from the next rep on
    for typo in ("2.5", "0", "500"):  # no target (2.5 counted sets of 3): the last one stays
        page.fill("#set-size", typo)
        page.dispatch_event("#set-size", "change")
        assert page.input_value("#set-size") == "4"
        assert page.text_content("#set-progress").endswith(" of 4")
    page.reload()
    page.wait_for_function("$('set-progress').textContent.startsWith('set ')")
    assert page.input_value("#set-size") == "4"
    count, base = page.evaluate("[Number($('count').textContent), setBase()]")
    expected = page.evaluate("([n, size]) => setProgress(n, size)", [count - base, 4])
    shown = page.text_content("#set-progress")
    assert shown.startswith(f"set {expected['number']} "), shown
    page.fill("#set-size", "")
    page.dispatch_event("#set-size", "change")
    assert page.text_content("#set-progress") == ""
    assert "hidden" in page.get_attribute("#set-bar", "class")


def _cues_are_spoken_when_asked(page) -> None:
    """Off until clicked; then each new rep is said (the rep count, the score, the first
    cue, "°" read as degrees, a range's dash as "to"); the last rep the server repeats to
    a new connection is marked as earlier, not said again and not marked on the plot,
    whose trace began after it."""
    assert page.get_attribute("#speak", "aria-pressed") == "false"
    page.click("#speak")
    assert page.get_attribute("#speak", "aria-pressed") == "true"
    page.wait_for_function("document.getElementById('spoken').textContent !== ''")
    said, count = page.evaluate("[$('spoken').textContent, $('count').textContent]")
    assert said.startswith(f"said: “Rep {count}, ") and "°" not in said, said
    ranged = page.evaluate("spokenForm('elbows: bend about 35-45° less')")
    assert ranged == "elbows: bend about 35 to 45 degrees less"
    first_rep = """() => new Promise((resolve) => {
        const socket = new WebSocket(`ws://${location.host}/ws/live`);
        socket.onmessage = (event) => {
            const message = JSON.parse(event.data);
            if (message.type === "rep") { socket.close(); resolve(message); }
        };
    })"""
    repeated = page.evaluate(first_rep)
    assert repeated["earlier"] is True
    assert 0 <= repeated["end_index"] <= page.evaluate("trace.index")
    marks = """(rep) => {
        const n = trace.marks.length; markRep(rep); return [n, trace.marks.length];
    }"""
    before, after = page.evaluate(marks, repeated)
    assert after == before, "the repeated rep was marked on the plot where it did not end"
    ended_ten_frames_ago = """(rep) => {
        markRep({ ...rep, earlier: false, end_index: trace.index - 10 });
        return [trace.marks.at(-1).at, trace.live.length - 1];
    }"""
    at, last = page.evaluate(ended_ten_frames_ago, repeated)
    assert at == last - 10, "a rep is marked where it ended, not where it came"
    assert (
        page.evaluate(
            "(rep) => { $('spoken').textContent = ''; speak(rep); return $('spoken').textContent }",
            repeated,
        )
        == ""
    )
    # where-to-stand advice is said after the rep being said, a new rep over what was said
    queued = """(rep) => {
        const said = [];
        const synth = window.speechSynthesis, ownCancel = synth.cancel, ownSpeak = synth.speak;
        synth.cancel = () => said.push("cancel");
        synth.speak = (utterance) => said.push(utterance.text);
        try {
            speak(rep);
            showFraming({ advice: "Step back: your hands leave the top of the view" });
            speak(rep);
        } finally { synth.cancel = ownCancel; synth.speak = ownSpeak; showFraming(null); }
        return said;
    }"""
    said = page.evaluate(queued, {**repeated, "earlier": False, "count": 7})
    rep_said = f"Rep 7, {round(repeated['score'])}. "
    assert said[0] == "cancel" and said[1].startswith(rep_said), said
    assert said[2] == "Step back: your hands leave the top of the view.", said
    assert said[3] == "cancel" and said[4].startswith(rep_said) and len(said) == 5, said
    page.click("#speak")  # and off again
    assert page.get_attribute("#speak", "aria-pressed") == "false"


def _a_rep_row_opens_to_everything_the_coach_said(server, page) -> None:
    """Every cue, tempo, ranges, side and template under the row; still open after the next
    live rep redraws the list; closed by a second click."""
    row = page.locator("#reps tbody tr.clickable").last  # the session's first rep
    number = int(row.get_attribute("data-number"))
    session = httpx.get(f"{server}/api/sessions").json()[0]["id"]
    rep = next(
        r for r in httpx.get(f"{server}/api/sessions/{session}").json()["reps"]
        if r["number"] == number
    )  # fmt: skip
    row.click()
    detail = page.locator(f"#reps tr[data-number='{number}'] + tr.rep-detail")
    detail.wait_for()
    assert detail.locator("li").all_text_contents() == (rep["cues"] or ["good rep"])
    text = detail.text_content()
    assert f"tempo {rep['tempo_s']:.1f} s" in text and "range: " in text and "side: " in text
    count = int(page.text_content("#count"))
    page.wait_for_function(f"Number($('count').textContent) > {count}")
    page.wait_for_timeout(500)  # the list is fetched again after the rep
    detail.wait_for()
    page.locator(f"#reps tr[data-number='{number}']").click()
    detail.wait_for(state="detached")


def _exports_from_the_history(server, page) -> None:
    """The history's CSV and JSON links download the session with every stored rep."""
    row = page.locator("#sessions tbody tr").first
    row.wait_for()
    session = int(row.locator("td").first.text_content())
    stored = [r["id"] for r in httpx.get(f"{server}/api/sessions/{session}").json()["reps"]]
    with page.expect_download() as csv_download:
        row.get_by_role("link", name="CSV").click()
    assert csv_download.value.suggested_filename == f"kinefit-session-{session}.csv"
    text = Path(csv_download.value.path()).read_text()
    assert text.splitlines()[0].startswith("number,at,exercise,score,standard")
    assert len(list(csv.DictReader(io.StringIO(text)))) >= len(stored)
    with page.expect_download() as json_download:
        row.get_by_role("link", name="JSON").click()
    exported = json.loads(Path(json_download.value.path()).read_text())
    assert exported["id"] == session
    assert [r["id"] for r in exported["reps"]][: len(stored)] == stored  # nothing lost on the way


# Every text the state pill and the banner show, in order, in window.shown: a stall of a few
# seconds can come and go while a page drawn without a GPU is blocked (for 20 s here, with
# both cores busy), and a wait for it to be on the page now would miss it.
RECORD_STATE_TEXTS = """
window.shown = [];
addEventListener("DOMContentLoaded", () => {
  for (const id of ["state", "banner"]) {
    const element = document.getElementById(id);
    const record = () => window.shown.push(`${id}: ${element.textContent}`);
    const what = { childList: true, characterData: true, subtree: true };
    new MutationObserver(record).observe(element, what);
  }
});
"""


@pytest.mark.without_avatar
def test_the_dashboard_says_when_the_source_fails_and_recovers(server, page):
    page.add_init_script(RECORD_STATE_TEXTS)
    page.goto(server)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=state]').textContent.includes('live')",
    )
    fault = {"kind": "sim", "fault": {"kind": "stall", "after": 15, "seconds": 8.0}}
    httpx.post(f"{server}/api/source", json=fault).raise_for_status()
    stalled = "shown.findIndex((s) => s.startsWith('state: ') && s.includes('stalled'))"
    page.wait_for_function(f"() => {stalled} >= 0")
    page.wait_for_function(
        "() => shown.some((s) => s.startsWith('banner: ') && s.includes('No frame'))"
    )
    screenshot(page, "dashboard-stalled")  # still stalled unless the page was slow to say so
    page.wait_for_function(
        f"() => shown.slice({stalled}).some((s) => s.startsWith('state: ') && s.includes('live'))"
    )
    page.locator("[data-testid=banner]").wait_for(state="hidden")
    httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()
    _a_file_that_cannot_be_played_leaves_the_source_running(server)


def _a_file_that_cannot_be_played_leaves_the_source_running(server) -> None:
    sessions = len(httpx.get(f"{server}/api/sessions").json())
    refused = httpx.post(f"{server}/api/source", json={"kind": "replay", "path": __file__})
    assert refused.status_code == 422 and "test_dashboard.py:1: " in refused.json()["detail"]
    status = httpx.get(f"{server}/api/status").json()
    assert status["state"] != "error" and status["source"]["kind"] == "sim", status
    assert len(httpx.get(f"{server}/api/sessions").json()) == sessions  # no session begun
    missing = httpx.post(f"{server}/api/source", json={"kind": "replay", "path": "/no/such.npz"})
    assert missing.status_code == 422
    assert (
        missing.json()["detail"] == "/no/such.npz: no such file"
    )  # not pydantic's "Value error, …"
    assert [e["msg"] for e in missing.json()["errors"]] == ["/no/such.npz: no such file"]


@pytest.mark.without_avatar
def test_a_computer_slower_than_its_camera_is_shown_in_the_fps_pill(server, page):
    """A status as the worker sends it when a camera gives 30 frames a second and the
    worker takes 12 (the rest missed): the pill says so, in the warning colour, and goes
    back to plain when the worker keeps up."""
    page.goto(server)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=state]').textContent.includes('live')",
    )
    behind = {"state": "running", "fps": 12.0, "source_fps": 30.0, "missed": 540}
    shown = page.evaluate(  # read at once: the worker's own status comes every second
        """status => {
            onStatus({...lastStatus, ...status});
            const pill = document.querySelector("#fps");
            return {text: pill.textContent, cls: pill.className, title: pill.title};
        }""",
        behind,
    )
    assert shown["text"] == "12 of 30 fps" and "warn" in shown["cls"]
    assert "keeps up with 12 of the camera's 30" in shown["title"]
    page.wait_for_function(  # the simulator's own status: nothing missed
        "() => /^[0-9.]+ fps$/.test(document.querySelector('#fps').textContent)"
    )
    assert "warn" not in page.locator("#fps").get_attribute("class")


@pytest.mark.without_avatar
def test_the_plot_is_drawn_when_a_sample_comes_not_on_every_animation_frame(server, page):
    """Drawn on each of the browser's animation frames (60 a second; samples come at the
    camera's 30, or none), the page kept a core busy where the browser draws in software.
    Counted over 1.5 s of the live simulator, then 1.5 s with its samples held back (the
    plot's data unchanged, but for a rep's mark): draws, samples, animation frames."""
    page.goto(server)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=state]').textContent.includes('live')",
    )
    counted = page.evaluate(
        """() => new Promise((done) => {
            const phases = [], draw = drawPlot, sample = plotSample;
            let seen = null;
            const begin = (held) => {
                seen = { draws: 0, samples: 0, animationFrames: 0 };
                phases.push(seen);
                plotSample = (...args) => { seen.samples++; if (!held) sample(...args); };
            };
            drawPlot = (...args) => { seen.draws++; return draw(...args); };
            const tick = () => { seen.animationFrames++; requestAnimationFrame(tick); };
            begin(false);
            requestAnimationFrame(tick);
            setTimeout(() => begin(true), 1500);
            setTimeout(() => { drawPlot = draw; plotSample = sample; done(phases); }, 3000);
        })"""
    )
    streaming, held = counted
    assert streaming["samples"] >= 5 and 1 <= streaming["draws"] <= streaming["samples"] + 1
    assert held["animationFrames"] >= 5, counted  # else this would show nothing
    assert held["draws"] <= 2, counted  # a rep's mark may come


@pytest.mark.without_avatar
def test_a_pitched_cameras_levelling_is_told_on_the_source_pill(server, page):
    """A status as the worker sends it when the depth image's floor shows the camera
    pitched 15° down: the source pill says on hover that the skeleton is levelled; the
    simulator's own (level) status says the camera is level."""
    page.goto(server)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=state]').textContent.includes('live')",
    )
    title = page.evaluate(  # read at once: the worker's own status comes every second
        """status => {
            onStatus({...lastStatus, ...status});
            return document.querySelector("#source-label").title;
        }""",
        {"state": "running", "camera_pitch_deg": 15.2, "camera_roll_deg": 0.4},
    )
    assert title.startswith("The camera is pitched 15° down: the skeleton is levelled")
    page.wait_for_function(
        "() => document.querySelector('#source-label').title.startsWith('The camera is level')",
    )
    assert page.locator("[data-testid=banner]").is_hidden()


@pytest.mark.without_avatar
def test_a_take_recorded_on_the_coach_page_becomes_a_template(server, page):
    page.goto(f"{server}/coach")
    page.locator("#templates tbody tr").first.wait_for()
    page.click("#record-start")
    page.wait_for_function("() => Number(document.querySelector('#rec-frames').textContent) >= 45")
    page.reload()  # a take under way goes on (the page showed none, and Start threw it away)
    page.wait_for_function("() => !document.querySelector('#record-stop').disabled")
    # 100 frames outlast the simulator's rests (a session's first squat begins ~2.5 s in):
    # a take in which the body hardly moves is no template
    page.wait_for_function("() => Number(document.querySelector('#rec-frames').textContent) >= 100")
    page.click("#record-stop")
    page.locator("#trim").wait_for(state="visible")
    page.fill("#trim-start", "5")
    page.fill("#trim-end", "2")  # the end stops at the start: a start past the end saved nothing
    assert page.input_value("#trim-end") == "5"
    page.fill("#trim-end", str(int(page.get_attribute("#trim-end", "max"))))
    page.fill("#rec-exercise", "browser_move")
    page.fill("#rec-person", "bea")
    page.click("#save-take")
    page.locator("#templates td", has_text="browser_move").first.wait_for()
    page.click("#save-take")  # again: the same template twice would count twice in every score
    page.locator("#save-error", has_text="already saved as").wait_for()
    screenshot(page, "coach")
    listed = httpx.get(f"{server}/api/templates", params={"exercise": "browser_move"}).json()
    assert len(listed) == 1 and listed[0]["n_frames"] >= 40
    assert listed[0]["group"] == "person-bea"
    row = page.locator(f"#templates tr[data-id='{listed[0]['id']}']")
    assert row.locator("td.source small").text_content() == "bea"
    page.once("dialog", lambda dialog: dialog.accept())  # "Delete template …?"
    page.locator(f"#templates tr[data-id='{listed[0]['id']}'] button", has_text="Delete").click()
    page.locator(f"#templates tr[data-id='{listed[0]['id']}']").wait_for(state="detached")
    assert httpx.get(f"{server}/api/templates/{listed[0]['id']}").status_code == 404
    assert not page.blocked, f"the coach page reached outside: {page.blocked}"


@pytest.mark.without_avatar
def test_a_file_name_is_shown_as_text_never_as_markup(server, page):
    """An upload's file name is only a label: on the coach page it must not become HTML."""
    name = "<img src=x onerror=\"document.title='owned'\">squat.json"
    seq = httpx.get(f"{server}/api/templates").json()[0]
    body = httpx.get(f"{server}/api/templates/{seq['id']}").json()["sequence"]
    added = httpx.post(
        f"{server}/api/templates/upload",
        files={"file": (name, json.dumps(body), "application/json")},
        data={"exercise": "Label check"},
    )
    assert added.status_code == 201, added.text
    page.goto(f"{server}/coach")
    row = page.locator("#templates tr", has_text="Label check").first
    row.wait_for()
    assert row.locator("img").count() == 0 and page.title() != "owned"
    assert "<img" in row.locator("td.source").text_content()
    for template in added.json():
        httpx.delete(f"{server}/api/templates/{template['id']}")


@pytest.mark.without_avatar
def test_a_replayed_files_name_is_shown_as_text_in_the_session_history(server, page, tmp_path):
    """The history's rows were HTML built from the session's label, which holds the file's
    name: a replay of a file named as markup ran it on every later visit to the page."""
    seq = httpx.get(f"{server}/api/templates").json()[0]
    body = httpx.get(f"{server}/api/templates/{seq['id']}").json()["sequence"]
    path = tmp_path / "<img src=x onerror=\"document.title='owned'\">take.json"
    path.write_text(json.dumps(body))
    try:
        httpx.post(f"{server}/api/source", json={"kind": "replay", "path": str(path)})
        page.goto(server)
        row = page.locator("#sessions tr", has_text="take.json").first
        row.wait_for()
        assert row.locator("img").count() == 0 and page.title() != "owned"
        assert "<img" in row.text_content()
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()


@pytest.mark.without_avatar
def test_a_file_uploaded_on_the_coach_page_as_a_mistake_is_listed_under_its_exercise(
    server, page, tmp_path
):
    """The page offers what ``kinefit enroll --incorrect --error`` does; its template list,
    dozens long, filters by exercise and fits a laptop's screen (the Delete button was cut
    off at 1400 px)."""
    first = httpx.get(f"{server}/api/templates").json()[0]
    take = tmp_path / "squat_knees_in.json"
    take.write_text(
        json.dumps(httpx.get(f"{server}/api/templates/{first['id']}").json()["sequence"])
    )
    page.set_viewport_size({"width": 1280, "height": 900})
    page.goto(f"{server}/coach")
    page.locator("#templates tbody tr").first.wait_for()
    assert page.is_disabled("#upload-error-name")  # a correct reference has no mistake
    page.set_input_files("#upload input[type=file]", str(take))
    page.fill("#upload input[name=exercise]", "ui_upload")
    page.select_option("#upload-kind", "false")
    page.fill("#upload-error-name", "knees_caving")
    page.click("#upload button[type=submit]")
    page.locator("#upload-error", has_text="added 1 template").wait_for()
    added = httpx.get(f"{server}/api/templates", params={"exercise": "ui_upload"}).json()
    assert [(t["correct"], t["error"]) for t in added] == [(False, "knees_caving")]
    page.wait_for_function(  # the names enrolled are offered as the name is typed
        "[...document.querySelectorAll('#known-exercises option')].map((o) => o.value)"
        ".includes('ui_upload')"
    )
    page.fill("#upload input[name=exercise]", "UI Upload")  # another spelling: refused
    page.click("#upload button[type=submit]")
    page.locator("#upload-error", has_text="enrolled already as 'ui_upload'").wait_for()
    option = page.locator("#template-filter option[value=ui_upload]")
    assert option.text_content() == "ui upload (0 ref., 1 mistake)"
    page.select_option("#template-filter", "ui_upload")
    rows = page.locator("#templates tbody tr")
    page.wait_for_function("document.querySelectorAll('#templates tbody tr').length === 1")
    assert rows.first.locator("td").nth(1).text_content() == "knees_caving"
    listing = page.locator("#templates").locator("xpath=..")
    assert listing.evaluate("e => e.scrollWidth <= e.clientWidth"), "the list scrolls sideways"
    screenshot(page, "coach-upload-mistake")
    httpx.delete(f"{server}/api/templates/{added[0]['id']}").raise_for_status()


@pytest.mark.without_avatar
def test_a_file_scored_on_the_coach_page_lists_its_reps(server, page, tmp_path):
    """What ``kinefit score`` says of a file, on the page: two simulated squats, two rows."""
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=2, seed=9))
    squats = tmp_path / "two_squats.json"
    write_sequence(SkeletonSequence(30.0, "kinefit15", session.truth), squats)
    page.goto(f"{server}/coach")
    page.set_input_files("#score input[type=file]", str(squats))
    page.click("#score button[type=submit]")
    rows = page.locator("#scored tbody tr")
    page.wait_for_function("document.querySelectorAll('#scored tbody tr').length === 2")
    assert [rows.nth(i).locator("td").nth(1).text_content() for i in range(2)] == [
        "deep squat",
        "deep squat",
    ]
    screenshot(page, "coach-score")
    nobody = tmp_path / "nobody.json"  # its error stood above the squats' two rows
    write_sequence(SkeletonSequence(30.0, "kinefit15", np.full((60, 15, 3), np.nan)), nobody)
    page.set_input_files("#score input[type=file]", str(nobody))
    page.click("#score button[type=submit]")
    page.locator("#score-error", has_text="nobody.json: no joint is seen").wait_for()
    assert rows.count() == 0 and page.locator("#scored").is_hidden()
    assert not page.blocked, f"the coach page reached outside: {page.blocked}"


@pytest.mark.without_avatar
def test_a_source_with_a_camera_shows_its_picture_and_the_simulator_none(server, page, tmp_path):
    """The astronaut photo as a video: its picture in the avatar's corner, mirrored, until
    hidden; the simulator has no camera, so no picture."""
    from tests.pipeline.pose2d.reference import astronaut_video

    video = astronaut_video(tmp_path / "astronaut.mp4", 30)
    page.goto(server)
    httpx.post(
        f"{server}/api/source", json={"kind": "video", "path": str(video)}
    ).raise_for_status()
    try:
        page.wait_for_function(
            "() => !$('camera').classList.contains('hidden') && $('camera').naturalWidth === 320",
        )
        page.wait_for_timeout(500)
        screenshot(page, "dashboard-camera")
        page.click("#camera-toggle")
        assert page.evaluate("$('camera').classList.contains('hidden')")
        assert page.text_content("#camera-toggle") == "show camera"
        page.click("#camera-toggle")
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()
    page.wait_for_function("() => $('camera').classList.contains('hidden')")
    assert not page.blocked, f"the dashboard reached outside: {page.blocked}"


def test_api_docs_and_the_viser_client_load_offline(server, page):
    page.goto(f"{server}/docs")
    page.locator(".opblock").first.wait_for()
    screenshot(page, "docs")
    port = httpx.get(f"{server}/api/status").json()["viser_port"]
    page.goto(f"http://127.0.0.1:{port}/")
    page.locator("canvas").first.wait_for()
    assert not page.blocked, f"a page reached outside: {page.blocked}"


def test_the_avatar_draws_in_a_process_of_its_own(server, page):
    """Without a GPU the avatar's WebGL is drawn in software. In the page's process it took
    the page's main thread: a click on the coach page waited ~18 s. The two pages ask to be
    keyed by origin, so Chromium gives viser's iframe (same host, another port) a process of
    its own: an out-of-process frame is a target of its own to the DevTools protocol."""
    port = httpx.get(f"{server}/api/status").json()["viser_port"]
    devtools = page.context.new_cdp_session(page)
    for path in ("/", "/coach"):
        page.goto(f"{server}{path}")
        page.frame_locator("#avatar").locator("canvas").first.wait_for()
        targets = devtools.send("Target.getTargets")["targetInfos"]
        frames = [t["url"] for t in targets if t["type"] == "iframe"]
        assert f"http://127.0.0.1:{port}/" in frames, (path, targets)


@pytest.mark.without_avatar
def test_every_page_links_every_page_and_a_missing_report_says_how_to_make_one(server, page):
    """Its page cannot reach the avatar's port: the avatar's panel says so."""
    port = httpx.get(f"{server}/api/status").json()["viser_port"]
    for path in ("/", "/coach", "/report/"):
        page.goto(f"{server}{path}")
        links = page.locator("nav a").evaluate_all("links => links.map(a => a.textContent)")
        assert links == ["Train", "Coach", "API", "Report"], path
        if path != "/report/":
            notice = page.get_by_test_id("avatar-missing")
            notice.wait_for()
            assert f":{port}/, the avatar's port" in notice.text_content(), path
            assert page.locator("#avatar").get_attribute("src") is None, path
            screenshot(page, f"no-avatar{path.replace('/', '-').rstrip('-')}")
    # the server under test has no report in its data folder: the link gives a page, not JSON
    assert "kinefit eval sim --report" in page.get_by_test_id("report-command").inner_text()
    screenshot(page, "no-report")
    assert not page.blocked, f"a page reached outside: {page.blocked}"


def test_on_a_phone_nothing_is_wider_than_the_screen_and_the_avatar_keeps_viser_desktop(
    server, page
):
    """Below 576 px viser opens its controls as a sheet over the scene: the avatar's frame is
    laid out 600 px wide and scaled down to the screen instead."""
    page.set_viewport_size({"width": 400, "height": 860})
    for path in ("/", "/coach"):
        page.goto(f"{server}{path}")
        page.wait_for_function("document.getElementById('avatar').src !== ''")
        assert page.evaluate("document.documentElement.scrollWidth") <= 400, path
        frame = page.locator("#avatar")
        assert frame.evaluate("f => f.offsetWidth") >= 576, path  # what viser lays out for
        assert frame.evaluate("f => f.getBoundingClientRect().right") <= 400, path
        # the history's export links and the templates' Delete were out of sight, in boxes
        # that scrolled sideways
        listing = "#sessions" if path == "/" else "#templates"
        page.wait_for_function(f"document.querySelectorAll('{listing} tbody tr').length > 0")
        box = page.locator(listing).locator("xpath=..")
        assert box.evaluate("e => e.scrollWidth <= e.clientWidth"), f"{listing} scrolls"
    screenshot(page, "coach-phone")


@pytest.mark.without_avatar
def test_the_source_picker_shows_the_running_source_after_a_reload(server, page):
    """It showed "Simulator, deep squat, person 0, good form" whatever was running."""
    spec = {"kind": "sim", "exercise": "lateral_raise", "seed": 3}
    exercises = httpx.get(f"{server}/api/exercises").json()
    errors = next(e["form_errors"] for e in exercises if e["name"] == "lateral_raise")
    spec["form_error"] = errors[0]
    httpx.post(f"{server}/api/source", json=spec).raise_for_status()
    try:
        page.goto(server)
        page.wait_for_function(
            "() => document.getElementById('exercise-select').options.length > 0",
        )
        shown = page.evaluate(
            "() => { const f = document.getElementById('picker').elements;"
            " return [f.kind.value, f.exercise.value, f.form_error.value, f.seed.value]; }"
        )
        assert shown == ["sim", "lateral_raise", errors[0], "3"]
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()


@pytest.mark.without_avatar
def test_the_source_picker_follows_a_switch_made_elsewhere(server, page):
    """It was filled once, at load: after another client's switch (or a restart) it showed
    another source than the one running, and Switch then changed more than was asked."""
    page.goto(server)
    page.wait_for_function("() => document.getElementById('exercise-select').options.length")
    try:
        spec = {"kind": "sim", "exercise": "lateral_raise", "seed": 4}
        httpx.post(f"{server}/api/source", json=spec).raise_for_status()
        page.wait_for_function(
            "() => { const f = document.getElementById('picker').elements;"
            " return f.exercise.value === 'lateral_raise' && f.seed.value === '4'; }"
        )
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()


@pytest.mark.without_avatar
def test_the_reps_panel_follows_the_live_session_unless_an_older_one_is_picked(server, page):
    """After a switch (or a restart) the panel stayed on the session the page opened with."""
    page.goto(server)
    first = httpx.get(f"{server}/api/status").json()["session"]
    page.locator("#reps-title", has_text=f"session {first}").wait_for()
    page.wait_for_function(  # a session that ends with no rep is not listed, so not picked
        "() => Number(document.querySelector('[data-testid=rep-count]').textContent) >= 1"
    )
    try:
        spec = {"kind": "sim", "exercise": "lateral_raise"}
        second = httpx.post(f"{server}/api/source", json=spec).json()["session"]
        page.locator("#reps-title", has_text=f"session {second}").wait_for()
        newest = "() => document.querySelector('#sessions tbody tr td')?.textContent"
        page.wait_for_function(f"{newest} === '{second}'")
        page.locator(
            "#sessions tbody tr", has=page.locator(f"td:first-child:text-is('{first}')")
        ).click()
        page.locator("#reps-title", has_text=f"session {first}").wait_for()  # picked: it stays
        third = httpx.post(f"{server}/api/source", json={"kind": "sim"}).json()["session"]
        page.wait_for_function(f"{newest} === '{third}'")
        assert page.locator("#reps-title").text_content() == f"Reps — session {first}"
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()


@pytest.mark.without_avatar
def test_a_switch_to_a_source_that_sends_nothing_clears_the_old_sources_rep(server, page):
    """Switched to a webcam that is not there, the count, the phase and the last rep of the
    simulator stayed on screen as if they were the new source's."""
    page.goto(server)
    page.wait_for_function("() => document.querySelector('#score').textContent.trim() !== '–'")
    page.wait_for_function("() => document.getElementById('phase').textContent !== ''")
    try:
        page.select_option("#kind", "webcam")
        page.fill("input[name=device]", "9")
        page.click("#switch")
        page.wait_for_function(
            "() => document.querySelector('[data-testid=state]').textContent.includes('error')"
        )
        shown = page.evaluate(
            "() => ['count', 'phase', 'score', 'verdict', 'cues', 'tempo', 'rom'].map("
            "(id) => document.getElementById(id).textContent.trim())"
        )
        assert shown == ["0", "", "–", "–", "Cues appear here after each rep.", "–", "–"]
        assert page.locator("#picker-error").text_content() == ""
        assert page.text_content("#fps") == "– fps" and page.text_content("#latency") == "– ms"
        session = httpx.get(f"{server}/api/status").json()["session"]
        page.locator("#reps-title", has_text=f"session {session}").wait_for()  # not the old one
        assert page.locator("#reps tbody tr").count() == 0
        newest = "() => document.querySelector('#sessions tbody tr td')?.textContent"
        page.wait_for_function(f"{newest} === '{session}'")  # listed while open, rep or none
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()


@pytest.mark.without_avatar
def test_a_person_too_near_the_camera_is_told_over_the_avatar_to_step_back(server, page):
    """The simulated person put 1.5 m from the camera with the source picker: a press's
    raised hands, the head and the feet leave the images, the worker's advice shows over
    the avatar, and each rep says it was judged without the hands (or, failing only where
    nothing was seen, that it was not judged); back at 2.5 m it goes."""
    page.goto(server)
    page.wait_for_function(
        "() => document.getElementById('exercise-select').options.length > 0",
    )
    try:
        page.select_option("#exercise-select", "shoulder_press")
        page.fill("#picker input[name=distance]", "1.5")
        page.click("#switch")
        page.wait_for_function(
            "() => document.querySelector('[data-testid=framing]').textContent"
            ".startsWith('Step back: your ')",
        )
        assert page.locator("[data-testid=framing]").is_visible()
        assert "1.5 m" in page.locator("#source-label").text_content()
        shown = page.wait_for_function(  # and the reps say what they were judged without,
            """() => {  // or, when every fault was there, that they were not judged
              const note = [...document.querySelectorAll('#cues li')].map((li) => li.textContent)
                .find((t) => /^(Judged without|Not judged: the camera did not see) your .*hands/
                .test(t));
              const [verdict, score] = ['verdict', 'score'].map(
                (id) => document.getElementById(id).textContent);
              return note && {note, verdict, score};
            }""",
        ).json_value()  # read at once: the next rep may come between two reads
        not_judged = shown["note"].startswith("Not judged")
        assert (shown["verdict"] == "not judged") == not_judged, shown
        assert (shown["score"] == "–") == not_judged, shown  # no judgement, no number
        # the plot's rep marks in the page's colours: a canvas ignored "var(--muted)"
        assert page.evaluate("canvasColour('var(--muted)')") == "#94a3b8"
        page.evaluate("window.scrollTo(0, 0)")
        screenshot(page, "dashboard-step-back")
    finally:
        httpx.post(f"{server}/api/source", json={"kind": "sim"}).raise_for_status()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=framing]').classList.contains('hidden')",
    )

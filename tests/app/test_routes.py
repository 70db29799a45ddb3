"""The REST API with httpx (no worker, no viser): templates, score, sessions, errors."""

import csv
import io
import json
from datetime import UTC, datetime

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.server import create_app
from app.settings import Settings
from pipeline.coach.templates import TemplateLibrary
from pipeline.io import sequence_to_dict
from pipeline.sequence import SkeletonSequence
from pipeline.sim.exercises import get_exercise
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from tests.app.test_store import REP
from tests.conftest import copy_of_defaults
from tests.pipeline.io.test_ntu_skeleton import _file as _ntu_file


@pytest.fixture(scope="module")
def client(tmp_path_factory, default_templates):
    data = tmp_path_factory.mktemp("data")
    copy_of_defaults(default_templates, data / "templates")  # a first start's, made once
    settings = Settings(data_dir=data, avatar=False, worker=False)
    with TestClient(create_app(settings)) as client:
        yield client


NO_ONE = SkeletonSequence(30.0, "kinefit15", np.full((10, 15, 3), np.nan))  # no one in view


def _squats(reps: int = 2, seed: int = 9) -> SkeletonSequence:
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=reps, seed=seed))
    return SkeletonSequence(30.0, "kinefit15", session.truth)


def test_health_and_openapi_docs_served_locally(client):
    assert client.get("/api/health").json()["status"] == "ok"
    docs = client.get("/docs").text
    assert "/static/vendor/swagger-ui/swagger-ui-bundle.js" in docs and "cdn" not in docs
    assert client.get("/static/vendor/swagger-ui/swagger-ui-bundle.js").status_code == 200
    assert "/api/templates" in client.get("/openapi.json").json()["paths"]


def test_the_documented_422_is_the_422_sent(client):
    """/docs showed FastAPI's default, ``detail`` an array; the server sends a string and
    the problems in ``errors``."""
    documented = client.get("/openapi.json").json()["components"]["schemas"]
    shape = documented["HTTPValidationError"]
    assert shape["properties"]["detail"]["type"] == "string"
    assert set(shape["required"]) == {"detail", "errors"}
    sent = client.get("/api/sessions", params={"limit": -1}).json()
    assert isinstance(sent["detail"], str) and isinstance(sent["errors"], list)
    assert set(documented["ValidationError"]["required"]) <= set(sent["errors"][0])


def test_the_pages_with_the_avatar_ask_to_be_keyed_by_origin(client):
    """So a browser runs viser's iframe in a process of its own (see tests/e2e)."""
    for path in ("/", "/coach"):
        assert client.get(path).headers["origin-agent-cluster"] == "?1", path


def test_default_templates_are_enrolled_and_listed(client):
    exercises = {e["name"]: e for e in client.get("/api/exercises").json()}
    for name in ("deep_squat", "shoulder_press", "lateral_raise", "arnold_press", "deadlift"):
        assert exercises[name]["templates"] == 6 and exercises[name]["simulated"]
    assert "knees_caving" in exercises["deep_squat"]["form_errors"]
    deadlift = client.get("/api/templates", params={"exercise": "deadlift"}).json()
    errors = {e.name for e in get_exercise("deadlift").form_errors}
    assert sum(t["correct"] for t in deadlift) == 6  # three people, two reps each
    assert sorted(t["error"] for t in deadlift if not t["correct"]) == sorted([*errors] * 3)


def test_template_crud(client):
    body = {"exercise": "my_move", "sequence": sequence_to_dict(_squats(1).slice(60, 150))}
    created = client.post("/api/templates", json=body)
    assert created.status_code == 201
    template = created.json()
    assert template["exercise"] == "my_move" and template["n_frames"] == 90
    one = client.get(f"/api/templates/{template['id']}").json()
    assert len(one["sequence"]["frames"]) == 90
    assert client.delete(f"/api/templates/{template['id']}").status_code == 204
    assert client.get(f"/api/templates/{template['id']}").status_code == 404
    gone = client.delete(f"/api/templates/{template['id']}")
    assert gone.status_code == 404 and gone.json()["detail"] == f"no template {template['id']!r}"


def test_templates_enrolled_into_the_servers_folder_from_outside_are_listed(client):
    """``kinefit enroll`` into a running server's folder: the coach and ``/api/exercises``
    used such templates at once, but the listing and ``GET`` said 404 until a restart."""
    outside = TemplateLibrary(client.app.state.library.root)  # as the CLI opens it
    template = outside.add(_squats(1).slice(60, 150), "from_the_cli", source="cli.json")
    listed = client.get("/api/templates", params={"exercise": "from_the_cli"}).json()
    assert [t["id"] for t in listed] == [template.id]
    assert client.get(f"/api/templates/{template.id}").status_code == 200
    outside.remove(template.id)
    assert client.get("/api/templates", params={"exercise": "from_the_cli"}).json() == []


def test_upload_a_file_cut_into_reps(client, tmp_path):
    data = json.dumps(sequence_to_dict(_squats(2)))
    response = client.post(
        "/api/templates/upload",
        files={"file": ("squats.json", data, "application/json")},
        data={"exercise": "uploaded_squat", "split": "true"},
    )
    assert response.status_code == 201, response.text
    assert len(response.json()) == 2
    assert {t["group"] for t in response.json()} == {"squats.json"}  # one person's set
    for t in response.json():
        client.delete(f"/api/templates/{t['id']}")


def test_an_upload_names_whose_move_it_is(client):
    """References grouped by person: λ is calibrated across the groups (coach/form.py)."""
    data = json.dumps(sequence_to_dict(_squats(1)))
    files = {"file": ("take.json", data, "application/json")}
    named = client.post(
        "/api/templates/upload", files=files, data={"exercise": "anna_squat", "person": "anna"}
    )
    assert named.status_code == 201, named.text
    assert [t["group"] for t in named.json()] == ["person-anna"]
    client.delete(f"/api/templates/{named.json()[0]['id']}")
    bad = client.post(
        "/api/templates/upload", files=files, data={"exercise": "x", "person": "<b>anna</b>"}
    )
    assert bad.status_code == 422 and "person" in bad.json()["detail"]


@pytest.mark.parametrize(
    "body, message",
    [
        ({"exercise": "<b>squat</b>", "sequence": {}}, "must be 1-64 letters"),
        ({"exercise": "ok"}, "exactly one"),
        ({"exercise": "ok", "sequence": {"fps": -1, "frames": []}}, "fps"),
        ({"exercise": "ok", "recording": {"recording_id": 12345}}, "no recording"),
        ({"exercise": "ok", "recording": {"recording_id": 10**23}}, "less than or equal"),  # a 500
        ({"exercise": "ok", "sequence": sequence_to_dict(NO_ONE)}, "no joint is seen"),
        ({"exercise": "ok", "error": "knees", "sequence": {}}, "with correct: false"),
        ({"exercise": "ok", "correct": "yes", "sequence": {}}, "valid boolean"),
    ],
)
def test_bad_template_requests_say_why(client, body, message):
    """A mistake's label on a correct reference was stored as a mistake without a word,
    and ``"yes"`` taken for true."""
    response = client.post("/api/templates", json=body)
    assert 400 <= response.status_code < 500 and message in json.dumps(response.json()["detail"])


def test_score_gives_the_cli_rep_json(client):
    seq = _squats(2, seed=11)
    for request in (
        {"content": json.dumps(sequence_to_dict(seq))},
        {"files": {"file": ("s.json", json.dumps(sequence_to_dict(seq)), "application/json")}},
    ):
        result = client.post("/api/score", **request).json()
        assert len(result["reps"]) == 2
        rep = result["reps"][0]
        assert rep["exercise"] == "deep_squat" and 0 <= rep["score"] <= 100
        assert "unseen" not in rep  # the fields of `kinefit score --json`, no more
        assert {"start_frame", "end_frame", "template", "distance", "standard", "cues"} <= set(rep)


def test_a_rep_already_enrolled_is_a_conflict_and_a_still_take_no_template(client):
    """The same take saved twice (two pages, a script) counted twice in every score; a
    take of three frames or of someone standing still matched any still take at 99."""
    body = {"exercise": "twice", "sequence": sequence_to_dict(_squats(1).slice(60, 150))}
    first = client.post("/api/templates", json=body)
    assert first.status_code == 201
    again = client.post("/api/templates", json={**body, "correct": False})
    assert again.status_code == 409
    assert again.json()["detail"] == f"api: already enrolled as {first.json()['id']}, a reference"
    short = {"exercise": "twice", "sequence": sequence_to_dict(_squats(1).slice(60, 63))}
    response = client.post("/api/templates", json=short)
    assert response.status_code == 422 and "is too short for a rep" in response.json()["detail"]
    still = np.repeat(_squats(1).positions[:1], 60, axis=0)
    body = {
        "exercise": "twice",
        "sequence": sequence_to_dict(SkeletonSequence(30.0, "kinefit15", still)),
    }
    response = client.post("/api/templates", json=body)
    assert response.status_code == 422 and "the body hardly moves" in response.json()["detail"]
    assert [t["id"] for t in client.get("/api/templates?exercise=twice").json()] == [
        first.json()["id"]
    ]
    client.delete(f"/api/templates/{first.json()['id']}")


def test_a_form_with_two_files_or_names_is_refused_not_cut_to_the_last(client):
    data = json.dumps(sequence_to_dict(_squats(1)))
    two = [
        ("file", ("a.json", data, "application/json")),
        ("file", ("b.json", data, "application/json")),
    ]
    for url, form in (("/api/score", {}), ("/api/templates/upload", {"exercise": "two_files"})):
        response = client.post(url, files=two, data=form)
        assert response.status_code == 422, url
        assert response.json()["detail"] == "the form gives 'file' 2 times: send one file"
    assert client.get("/api/templates", params={"exercise": "two_files"}).json() == []
    names = {"exercise": ["first_name", "second_name"]}  # the last was kept
    response = client.post("/api/templates/upload", files=two[:1], data=names)
    assert response.status_code == 422
    assert response.json()["detail"] == "the form gives 'exercise' 2 times: send it once"
    assert client.get("/api/templates", params={"exercise": "second_name"}).json() == []


def test_score_rejects_what_it_cannot_read(client):
    assert client.post("/api/score", content=b"").status_code == 422
    bad = client.post("/api/score", content=b'{"fps": 30, "frames": [[1, 2]]}')
    assert bad.status_code == 422 and "cannot read" in bad.json()["detail"]
    assert "body" in bad.json()["detail"]  # names the input, not a temporary path
    short = json.dumps(sequence_to_dict(_squats(1).slice(60, 63)))
    whole = client.post("/api/score", params={"whole": True}, content=short)
    assert whole.status_code == 422  # 3 frames of a squat taken whole scored 92
    assert whole.json()["detail"] == (
        "body: 3 frames (0.10 s) is shorter than any rep the coach counts (0.6 s), and"
        " taken whole the file is one rep"
    )


def test_sessions_and_export(client):
    store = client.app.state.store
    session = store.start_session({"kind": "sim", "label": "simulator: deep_squat"})
    rep = _squats(1)
    result = client.post("/api/score", content=json.dumps(sequence_to_dict(rep))).json()["reps"]
    store.add_rep(session, result[0])
    detail = client.get(f"/api/sessions/{session}").json()
    assert detail["n_reps"] == 1 and detail["reps"][0]["exercise"] == "deep_squat"
    (summary,) = detail["summary"]["exercises"]
    assert summary["exercise"] == "deep_squat" and summary["reps"] == 1
    assert summary["mean_score"] == round(result[0]["score"], 1)
    assert detail["summary"]["unrecognised"] == 0
    csv = client.get(f"/api/sessions/{session}/export", params={"format": "csv"})
    assert csv.headers["content-type"].startswith("text/csv")
    assert csv.text.splitlines()[0].startswith("number,at,exercise,score")
    at = datetime.fromisoformat(csv.text.splitlines()[1].split(",")[1])  # a spreadsheet's time
    assert at.tzinfo == UTC and abs(at.timestamp() - detail["reps"][0]["at"]) < 1
    assert client.get(f"/api/sessions/{session}/export").json()["id"] == session
    assert client.get("/api/sessions/99999").status_code == 404
    for beyond_sqlite in (
        "/api/sessions/9223372036854775808",
        "/api/sessions/10000000000000000000/export",
    ):
        assert client.get(beyond_sqlite).status_code == 422  # it was a 500 (OverflowError)
    xml = client.get(f"/api/sessions/{session}/export", params={"format": "xml"})
    assert xml.status_code == 422


def test_another_spelling_of_an_enrolled_exercise_is_refused(client):
    """A new exercise "Deep Squat" beside the enrolled deep_squat would split it in two."""
    body = {"exercise": "Deep Squat", "sequence": sequence_to_dict(_squats(1))}
    response = client.post("/api/templates", json=body)
    assert response.status_code == 422, response.text
    assert "enrolled already as 'deep_squat'" in response.json()["detail"]


def test_a_rep_not_judged_is_marked_so_in_the_session_and_its_export(client):
    """A live rep that failed only where the camera saw nothing is listed, counted and
    exported with ``judged`` false, and kept out of the mean score."""
    store = client.app.state.store
    session = store.start_session({"kind": "sim", "label": "simulator: deep_squat"})
    (good,) = client.post("/api/score", content=json.dumps(sequence_to_dict(_squats(1)))).json()[
        "reps"
    ]
    store.add_rep(session, good)
    store.add_rep(session, {**good, "score": 2.0, "standard": False, "judged": False})
    detail = client.get(f"/api/sessions/{session}").json()
    assert [r["judged"] for r in detail["reps"]] == [True, False]
    assert detail["n_reps"] == 2 and detail["mean_score"] == round(good["score"], 1)
    (summary,) = detail["summary"]["exercises"]
    assert (summary["reps"], summary["not_judged"]) == (2, 1)
    assert summary["mean_score"] == round(good["score"], 1)
    rows = list(csv.DictReader(io.StringIO(client.get(
        f"/api/sessions/{session}/export", params={"format": "csv"}
    ).text)))  # fmt: skip
    assert [row["judged"] for row in rows] == ["True", "False"]
    assert rows[1]["score"] == rows[1]["standard"] == ""  # a spreadsheet's mean is the page's


def test_sessions_that_ended_with_no_rep_are_left_out_of_the_list_unless_asked_for(client):
    """Clicking through five sources left five empty sessions in the dashboard's history."""
    store = client.app.state.store
    skipped = store.start_session({"kind": "sim", "label": "one clicked past"})
    store.end_session(skipped)
    unknown = store.start_session({"kind": "sim", "label": "a rep like no exercise"})
    store.add_rep(unknown, {**REP, "exercise": "unknown"})
    store.end_session(unknown)
    running = store.start_session({"kind": "sim", "label": "the open one, no rep yet"})
    listed = [s["id"] for s in client.get("/api/sessions").json()]
    assert running in listed and unknown in listed and skipped not in listed
    every = client.get("/api/sessions", params={"include_empty": True}).json()
    assert skipped in [s["id"] for s in every]
    assert client.get(f"/api/sessions/{skipped}").json()["n_reps"] == 0  # still readable
    store.end_session(running)


def test_live_routes_need_the_worker(client):
    assert client.post("/api/source", json={"kind": "sim"}).status_code == 503
    assert client.post("/api/templates/record", json={"action": "start"}).status_code == 503
    assert client.get("/api/status").json()["state"] == "off"


def test_an_uploaded_datasets_file_name_says_whose_move_it_is(client):
    """NTU RGB+D names the performer in the file name (P007): the upload is grouped by them,
    as ``kinefit enroll`` groups the same file."""
    squat = _squats(1)
    xyz = np.zeros((squat.n_frames, 25, 3))
    xyz[:, : len(squat.positions[0])] = squat.positions  # any 25 points: the name is tested
    states = np.full((squat.n_frames, 25), 2)
    text = _ntu_file([[("7", xyz[t], states[t])] for t in range(squat.n_frames)])
    for name, group in (
        ("S001C001P007R001A001.skeleton", "subject-7"),
        ("my take?.skeleton", "my take?.skeleton"),
    ):
        files = {"file": (name, text, "text/plain")}
        response = client.post("/api/templates/upload", files=files, data={"exercise": "ntu_move"})
        assert response.status_code == 201, response.text
        assert [t["group"] for t in response.json()] == [group]
        client.delete(f"/api/templates/{response.json()[0]['id']}")


def test_a_take_trimmed_backwards_says_so(client):
    """A reversed or empty trim said the frames were outside the take."""
    take = client.app.state.store.add_recording(sequence_to_dict(_squats(1).slice(0, 30)))
    for (start, end), message in [
        ((10, 0), "trim 10-0: the end must come after the start"),
        ((5, 5), "trim 5-5: the end must come after the start"),
        ((0, 30), "trim 0-30 is outside the take's frames 0-29"),
        ((90, None), "trim start 90 is outside the take's frames 0-29"),  # "end after start"
    ]:
        trim = {"recording_id": take, "start": start, "end": end}
        response = client.post("/api/templates", json={"exercise": "ok", "recording": trim})
        assert response.status_code == 422 and response.json()["detail"] == message


def test_a_uiprmd_upload_says_what_it_lacks_without_the_servers_paths(client, uiprmd_dir):
    """The Angles file was "expected at /tmp/tmpifvdihrx/…", a folder of the server's."""
    path = uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz"
    files = {"file": (path.name, path.read_bytes(), "application/gzip")}
    response = client.post("/api/templates/upload", files=files, data={"exercise": "squat"})
    detail = response.json()["detail"]
    assert response.status_code == 422 and "/tmp" not in detail, detail
    assert "expected at m01_s01_e01_angles.txt.gz" in detail and "kinefit enroll" in detail

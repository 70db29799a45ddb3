"""Bad input (app/api/uploads.py, the template routes): malformed bodies never give a 5xx and
never leave a stored template behind; each refusal is a 4xx that says why."""

import copy
import gzip
import io
import json
import zipfile

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from app.server import create_app, jsonable
from app.settings import Settings
from app.sources import SourceSpec
from pipeline.io import sequence_to_dict
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession

FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    settings = Settings(
        data_dir=data, avatar=False, worker=False, enroll_defaults=False, max_upload_mb=1.0
    )
    with TestClient(create_app(settings), raise_server_exceptions=False) as client:
        yield client


@pytest.fixture(scope="module")
def squat() -> dict:
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=5))
    return sequence_to_dict(SkeletonSequence(30.0, "kinefit15", session.truth).slice(60, 150))


def _stored(client) -> list[str]:
    folder = client.app.state.library.root / "templates"
    return sorted(p.name for p in folder.iterdir())


def _refused(response) -> None:
    """A 4xx with a readable ``detail``; a 422, ours or pydantic's, also with ``errors``."""
    assert 400 <= response.status_code < 500, (response.status_code, response.text[:300])
    assert isinstance(response.json()["detail"], str) and response.json()["detail"]
    if response.status_code == 422:
        errors = response.json()["errors"]
        assert errors and all(isinstance(e["msg"], str) and e["msg"] for e in errors), errors
        for context in (e["ctx"] for e in errors if "ctx" in e):  # text, not Python reprs
            assert all(isinstance(v, str) and "Error(" not in v for v in context.values())
            assert not any("<class " in v for v in context.values()), context
        assert not any("<class " in e["msg"] for e in errors), errors


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=30,
)
sequence_like = st.fixed_dictionaries(
    {},
    optional={
        "fps": st.one_of(st.floats(), st.integers(), st.text(max_size=3)),
        "layout": st.sampled_from(["kinefit15", "coco18", "nope", ""]),
        "frames": st.one_of(
            json_values,
            st.lists(
                st.lists(st.lists(st.floats() | st.none(), max_size=4), max_size=16), max_size=4
            ),
        ),
        "confidence": json_values,
        "metadata": json_values,
    },
)


@FUZZ
@given(body=st.one_of(st.binary(max_size=400), sequence_like.map(lambda d: json.dumps(d).encode())))
def test_score_never_fails_on_malformed_bodies(client, body):
    response = client.post("/api/score", content=body)
    assert response.status_code < 500, response.text[:300]
    if response.status_code != 200:
        _refused(response)


@FUZZ
@given(
    sequence=sequence_like,
    exercise=st.sampled_from(["ok_move", "Bad Name", "../etc", "", "a" * 80]),
    name=st.sampled_from(["x.json", "../../etc/passwd", "..", "", "a\x00b.csv", "C:\\x\\y.npz"]),
)
def test_template_upload_and_create_refuse_garbage_and_store_nothing(
    client, sequence, exercise, name
):
    before = _stored(client)
    body = json.dumps(sequence, allow_nan=True).encode()
    upload = client.post(
        "/api/templates/upload",
        files={"file": (name, body, "application/json")},
        data={"exercise": exercise, "split": "true"},
    )
    created = client.post(
        "/api/templates",
        content=json.dumps({"exercise": exercise, "sequence": sequence}, allow_nan=True),
        headers={"Content-Type": "application/json"},
    )
    for response in (upload, created):
        assert response.status_code < 500, response.text[:300]
        if response.status_code != 201:
            _refused(response)
    for response in (upload, created):  # what was accepted is taken back: the folder as before
        if response.status_code == 201:
            items = response.json() if isinstance(response.json(), list) else [response.json()]
            for item in items:
                assert client.delete(f"/api/templates/{item['id']}").status_code == 204
    assert _stored(client) == before


def _npz_bomb() -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("positions.npy", b"\0" * (20 * 2**20))
    return out.getvalue()


@pytest.mark.parametrize(
    "data, status, message",
    [
        (b"\x89PNG\r\n\x1a\n" + b"\0" * 64, 415, "PNG image"),
        (b"\0\0\0\x18ftypmp42" + b"\0" * 64, 415, "MP4"),
        (b"[" * 100_000 + b"]" * 100_000, 422, "cannot read"),
        (b'{"fps": NaN, "frames": [[[0, 0, 1]]]}', 422, "fps"),
        (gzip.compress(b"0," * (6 * 2**20)), 413, "gzip"),
        (_npz_bomb(), 413, "NPZ"),
        (b"PK\x03\x04garbage", 422, "NPZ"),
        (b"   \n\t", 422, "empty"),
    ],
    ids=["png", "mp4", "deep-json", "nan-fps", "gzip-bomb", "zip-bomb", "bad-zip", "blank"],
)
def test_refusals_say_why(client, data, status, message):
    response = client.post("/api/score", content=data)
    assert response.status_code == status, response.text[:300]
    assert message in response.json()["detail"]
    _refused(response)  # our own 422s carry ``errors`` as pydantic's do


def test_size_and_value_limits(client, squat):
    too_far = copy.deepcopy(squat)
    too_far["frames"][0][0] = [1000.0, 0.0, 0.0]  # millimetres by mistake
    response = client.post("/api/templates", json={"exercise": "far_move", "sequence": too_far})
    assert response.status_code == 422 and "metres" in response.json()["detail"]
    _refused(response)
    pose = [[round(c, 2) for c in joint] for joint in squat["frames"][0]]
    long = {"fps": 30.0, "layout": "kinefit15", "frames": [pose] * 1900}  # > 1800 in one
    response = client.post("/api/templates", json={"exercise": "long_move", "sequence": long})
    assert response.status_code == 413 and "at most 1800" in response.json()["detail"]
    nested: object = squat
    for _ in range(40):
        nested = {"metadata": nested}
    body = {"exercise": "deep_move", "sequence": {**squat, "metadata": nested}}
    response = client.post("/api/templates", json=body)
    assert response.status_code == 422 and "nested deeper" in response.json()["detail"]
    unseen = {"fps": 30.0, "layout": "kinefit15", "frames": [[[None] * 3] * 15] * 10}
    response = client.post("/api/templates", json={"exercise": "ghost_move", "sequence": unseen})
    assert response.status_code == 422 and "no joint is seen" in response.json()["detail"]
    assert client.get("/api/sessions", params={"limit": -1}).status_code == 422


def test_non_finite_coordinates_are_missing_joints(client, squat):
    doc = copy.deepcopy(squat)
    doc["frames"][3][5] = [float("inf"), 0.0, 1.0]
    response = client.post("/api/score", content=json.dumps(doc, allow_nan=True))
    assert response.status_code == 200, response.text


def test_a_split_upload_is_all_or_nothing(client, squat):
    before = _stored(client)
    two_reps = {**squat, "frames": squat["frames"] + squat["frames"]}
    too_short = {**squat, "frames": squat["frames"][:1]}
    for doc in (too_short, two_reps):
        response = client.post(
            "/api/templates/upload",
            files={"file": ("t.json", json.dumps(doc), "application/json")},
            data={"exercise": "Bad Name" if doc is two_reps else "short_move", "split": "false"},
        )
        _refused(response)
    assert _stored(client) == before


def test_a_client_file_name_is_only_a_label(client, squat):
    response = client.post(
        "/api/templates/upload",
        files={"file": ("../../../../tmp/evil.json", json.dumps(squat), "application/json")},
        data={"exercise": "named_move"},
    )
    assert response.status_code == 201, response.text
    (template,) = response.json()
    assert template["source"].startswith("evil.json:")
    assert client.delete(f"/api/templates/{template['id']}").status_code == 204


def test_a_file_field_sent_as_text_is_refused_in_words(client):
    """FastAPI's own words were "Expected UploadFile, received: <class 'str'>"."""
    response = client.post("/api/templates/upload", data={"exercise": "abc", "file": "x"})
    _refused(response)
    assert response.json()["detail"] == "file: must be a file (the form sent text in this field)"


def test_a_validators_error_is_text_in_the_422s_errors():
    """pydantic puts the validator's exception in ``ctx``; it reached clients as the repr
    "{'error': ValueError('source replay needs a file path')}"."""
    with pytest.raises(ValidationError) as raised:
        SourceSpec.model_validate({"kind": "replay"})
    (error,) = jsonable(raised.value.errors())
    assert error["ctx"] == {"error": "source replay needs a file path"}
    assert "input" not in error  # the client sent it: not echoed back


def test_a_body_that_is_not_json_and_a_nan_distance_are_told_plainly(client):
    """They said "0: JSON decode error" (0: the character's place) and, for a distance of
    NaN, "Input should be less than or equal to 5"."""
    response = client.post(
        "/api/templates", content=b"notjson", headers={"Content-Type": "application/json"}
    )
    _refused(response)
    assert response.json()["detail"] == "the body is not JSON (Expecting value)"
    with pytest.raises(ValidationError, match="finite number"):
        SourceSpec.model_validate({"kind": "sim", "distance": float("nan")})
